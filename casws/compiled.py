"""Compiled CasADi functions, cached on disk between runs.

CasADi's virtual machine evaluates a small function in about a microsecond;
the same function generated as C and compiled with the machine's compiler
runs several times faster.  :func:`compiled` returns the compiled version of
a Function when the cache holds it, and otherwise queues a background build
and returns the Function unchanged (or, with ``swap=True``, a callable that
switches to the library as soon as it lands), so that a run never waits for
gcc and the next run is fast.  ``CASWS_NO_COMPILE=1`` or a missing
compiler: the Function is always returned as it is.

The builds, in the caller or in the run's build process (``python -m
casws.compiled --serve``: the build delay, the at-exit builds, idle
priority, its lifetime), are those of :mod:`casws.build_process`
(:func:`start_build`); this module holds the cache keys and the cache.

The cache is ``$CASWS_CACHE`` if set, else ``$XDG_CACHE_HOME/casws`` or
``~/.cache/casws``.  A library is named by :func:`library_name`: a prefix
and a hash of the CasADi version, the compiler flags, what its functions
are made of (for :func:`compiled`, the serialized Function) and the source
of every module that generates them (this one and :mod:`casws.build_process`,
and for LFOPC's kernels the modules that build them, with every casws module they import:
:func:`casws.sources.source_digest`), so that a library made by other code
is never loaded.  :func:`lookup` finds a library (on disk, or being built
for this process), :func:`build` starts one (or joins the one running) and
returns a :class:`Build` to poll; :func:`compiled` and LFOPC
(:mod:`casws.solvers.lfopc.library`) both go through them.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import threading
from pathlib import Path

import casadi as ca

from . import build_process
from .build_process import FLAGS, cache_dir, compiler, start_build
from .fastcall import FastCall
from .sources import source_digest

__all__ = ["Build", "build", "cache_dir", "compiler", "compiled", "library_name", "lookup", "start_build",
           "unavailable"]

_LOCK = threading.Lock()       # guards _BUILDS


def unavailable() -> str:
    """Why this process compiles nothing (``"CASWS_NO_COMPILE is set"``, ``"no C compiler
    found"``), or ``""``."""
    if os.environ.get("CASWS_NO_COMPILE"):
        return "CASWS_NO_COMPILE is set"
    if compiler() is None:
        return "no C compiler found"
    return ""


# --------------------------------------------------------------------------
# Cache keys and the cache: a library on disk, or one being built for this process.
# --------------------------------------------------------------------------
def library_name(prefix: str, flags, parts=(), modules=()) -> str:
    """``<prefix>_<key>``: the name of the library of the cache built from ``parts`` (what the
    functions are made of: serialized Functions, layouts) by the code of ``modules``.

    The key hashes the CasADi version, the compiler flags, the parts and
    :func:`source_digest` of this module and :mod:`casws.build_process` (code
    generation) and of ``modules``
    with every casws module they import, so that a change to any code that
    shapes the generated functions gives a new name: a stale library is
    never loaded.
    """
    h = hashlib.sha256()
    h.update(ca.__version__.encode() + b"\0" + " ".join(flags).encode() + b"\0")
    h.update(source_digest(__name__, build_process.__name__, *modules).encode())
    for part in parts:
        h.update(b"\0" + (part.encode() if isinstance(part, str) else bytes(part)))
    return f"{prefix}_{h.hexdigest()[:24]}"


_BUILDS: dict = {}             # library path -> Build still running for this process


class Build:
    """A library of the cache being built (:func:`build`).

    Attributes
    ----------
    name, flags, lib, log
        The library's name, compiler flags and paths.
    error : str
        Why the build failed (the tail of its log), once :meth:`poll` says so.
    """

    def __init__(self, name: str, flags, proc, lib: Path, log: Path):
        self.name, self.flags, self.proc, self.lib, self.log = name, tuple(flags), proc, lib, log
        self.error = ""

    def poll(self, wait=False):
        """Path of the library once built, None while running, False on failure (:attr:`error`).

        ``wait``: wait for it, at most 600 s (a queued job is sent at once).
        """
        if wait:
            try:
                self.proc.wait(timeout=600)
            except subprocess.TimeoutExpired:
                self.proc.kill()            # (a queued job cannot be withdrawn: then it goes on)
        rc = self.proc.poll()
        if rc is None and wait:
            rc = -1
            self.log.write_text("casws build failed: not finished after 600 s\n")
        if rc is None:
            return None
        with _LOCK:
            if _BUILDS.get(str(self.lib)) is self:
                del _BUILDS[str(self.lib)]
        if rc == 0 and self.lib.exists():
            return self.lib
        try:
            self.error = self.log.read_text()[-2000:]
        except OSError:
            self.error = ""
        self.error = self.error or f"compiler exit status {rc}"
        return False


def lookup(name: str):
    """The library ``name`` of the cache: its Path if built, the :class:`Build` making it for
    this process, or None."""
    lib = cache_dir() / f"{name}.so"
    if lib.exists():
        return lib
    with _LOCK:
        return _BUILDS.get(str(lib))


def build(name: str, flags, functions=None, recipe=None, idle=True, at_exit=None, soon=False):
    """Build the library ``name`` of the cache (arguments of :func:`start_build`).

    Returns its Path if it is built already, else a :class:`Build`.  A
    background build (``idle``) already running for this process is joined;
    a caller that waits (``idle=False``) builds here, at normal priority,
    even then, and gets a finished Build.  Raises when the job cannot be made.
    """
    lib = cache_dir() / f"{name}.so"
    if not idle:
        return Build(name, flags, *start_build(functions, name, flags, idle=False, recipe=recipe))
    with _LOCK:
        if lib.exists():
            return lib
        running = _BUILDS.get(str(lib))
        if running is None:
            running = _BUILDS[str(lib)] = Build(name, flags, *start_build(
                functions, name, flags, recipe=recipe, at_exit=at_exit, soon=soon))
    return running


def compiled(f: ca.Function, flags=FLAGS, swap=False, soon=False):
    """The compiled version of ``f`` if it is in the cache, else ``f`` (and a build is queued).

    The returned Function has the same name, inputs and outputs as ``f``.
    ``swap=True``: instead, a callable on numpy arrays that returns the list
    of outputs as 1-D arrays (:class:`casws.fastcall.FastCall`), whatever is
    cached: when the library is not cached yet, a :class:`Swapping` that
    evaluates ``f`` until the background build has landed and the library
    from then on.  ``soon``: build now rather than after the delay
    (:func:`start_build`).
    """
    if unavailable():
        return FastCall(f) if swap else f
    name = library_name(f"fn_{f.name()}", flags, (f.serialize(),))
    r = lookup(name)
    if isinstance(r, Path):
        try:
            g = ca.external(f.name(), str(r))
            return FastCall(g) if swap else g
        except Exception:  # a damaged library: rebuild it
            r.unlink(missing_ok=True)
            r = lookup(name)
    if r is None:
        try:
            build(name, flags, [f], soon=soon)
        except Exception:  # compilation is an optimisation only
            return FastCall(f) if swap else f
    return Swapping(f, cache_dir() / f"{name}.so") if swap else f


class Swapping:
    """``f`` until its library appears in the cache, then the library, called on numpy arrays
    (:class:`casws.fastcall.FastCall`: returns the list of outputs as 1-D numpy arrays).

    Looks for the library every :attr:`EVERY` calls (a ``stat``), so that a
    long run profits from a build that lands while it runs.
    """

    EVERY = 32

    def __init__(self, f: ca.Function, lib: Path):
        self.f, self.lib, self._n, self._done = f, lib, 0, False
        self._call = FastCall(f)

    def __call__(self, *args):
        if not self._done:
            self._n += 1
            if self._n % self.EVERY == 1 and self.lib.exists():
                try:
                    self.f = ca.external(self.f.name(), str(self.lib))
                    self._call = FastCall(self.f)
                except Exception:  # a damaged library: keep the VM
                    pass
                self._done = True
        return self._call(*args)


def _new_lock() -> None:
    """A forked child: a new lock (a thread of the parent may have held it at the fork)."""
    global _LOCK
    _LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_new_lock)


if __name__ == "__main__" and sys.argv[1:2] == ["--serve"]:
    # --parent PID: the run that started it (its parent, unless the run is gone already)
    raise SystemExit(build_process._serve(int(sys.argv[3]) if sys.argv[2:3] == ["--parent"] else None))
