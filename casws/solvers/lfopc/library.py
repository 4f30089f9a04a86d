"""The compiled library of one LFOPC kernel, in the cache of :mod:`casws.compiled`.

The library is found, built and waited for by :mod:`casws.compiled`
(:func:`~casws.compiled.lookup`, :func:`~casws.compiled.build`: the disk
cache, the run's one build process, the build delay, the at-exit builds);
this module holds LFOPC's policy on top of it.  The first build of a
kernel on a machine is :data:`QUICK` (gcc ``-O0`` needs ~0.35 s of CPU
against ~0.9 s at ``-O1`` for the chord kernel), so that it is ready while
the run that started it is still tracing; its code is ~1.6x slower than
``-O1``'s (still ~2.5x faster per sub-problem than IPOPT).  Once it is
loaded, the :data:`FINAL` (``-O1``) build follows in the background for
later runs; a quick build still held back when the run ends is made at
``-O1`` instead (its at-exit form).  ``-O2`` would run ~10% faster but
compiles ~1.7x longer.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca

from ... import compiled as cc
from .kernel import GENERATORS

__all__ = ["QUICK", "FINAL", "KernelLibrary"]

QUICK = ("-O0",)
FINAL = ("-O1",)


class KernelLibrary:
    """The library of one kernel: which one is in use, which build is pending, what failed.

    Parameters
    ----------
    kernel : Kernel
        Gives the names of the functions, what they are made of
        (:meth:`~.kernel.Kernel.key_parts`), the modules that generate them
        (:data:`~.kernel.GENERATORS`), and how to build them (here or by
        recipe in the build process).

    Attributes
    ----------
    pending : casws.compiled.Build or None
        The build this kernel waits for.
    flags : tuple or None
        Compiler flags of the library in use (None: the CasADi VM).
    error : str
        Why no library is (or will be) in use.
    """

    PREFIX = "lfopc"

    def __init__(self, kernel):
        self._names = tuple(kernel.function_names())
        self._key_parts, self._parts = kernel.key_parts, None
        self._modules = GENERATORS
        self._make, self._recipe = kernel.build_functions, kernel.recipe
        self._lib_names: dict = {}
        self.pending, self.flags, self.error = None, None, ""

    def name(self, flags) -> str:
        """The library's name in the cache for ``flags`` (:func:`casws.compiled.library_name`)."""
        flags = tuple(flags)
        if flags not in self._lib_names:
            if self._parts is None:          # (serializing the problem takes a few ms: only when needed)
                self._parts = self._key_parts()
            self._lib_names[flags] = cc.library_name(self.PREFIX, flags, self._parts, self._modules)
        return self._lib_names[flags]

    def find(self):
        """``(library or running build, flags)`` of the best in the cache (:data:`FINAL`, else
        :data:`QUICK`), or ``(None, None)``; when nothing can be compiled, :attr:`error` says why."""
        why = cc.unavailable()
        if why:
            self.error = why
            return None, None
        for flags in (FINAL, QUICK):
            r = cc.lookup(self.name(flags))
            if r is not None:
                return r, flags
        return None, None

    def start(self, flags):
        """Queue a background build (a :data:`QUICK` one has the :data:`FINAL` build as its
        at-exit form); the library if it is cached, the Build, or None (:attr:`error`)."""
        why = cc.unavailable()
        if why:
            self.error = why
            return None
        flags = tuple(flags)
        r = cc.lookup(self.name(flags))
        if r is not None:
            return r
        at_exit = (self.name(FINAL), FINAL) if flags != FINAL else None
        try:
            return cc.build(self.name(flags), flags, self._make, recipe=self._recipe(), at_exit=at_exit)
        except Exception as exc:  # compilation is an optimisation: fall back, never fail
            self.error = f"{type(exc).__name__}: {exc}"
            return None

    def build_now(self):
        """The :data:`FINAL` library, built here at normal priority if it is not cached, waited
        for; None on failure (:attr:`error`)."""
        name = self.name(FINAL)
        r = cc.lookup(name)
        if isinstance(r, Path):
            return r
        try:
            b = cc.build(name, FINAL, self._make, idle=False)
        except Exception as exc:  # compilation is an optimisation: fall back, never fail
            self.error = f"{type(exc).__name__}: {exc}"
            return None
        lib = b.poll(wait=True)
        if not lib:
            self.error = b.error or "compilation failed"
            return None
        return lib

    def open(self, now: bool, follow: bool):
        """The functions of the best cached library (name -> Function), or None.

        ``now``: the :data:`FINAL` one, built here if need be (a quick or a
        pending one does not do).  A pending build becomes :attr:`pending`.
        ``follow``: once a :data:`QUICK` library is in use, queue the
        :data:`FINAL` build.
        """
        r, flags = self.find()
        if now and not self.error and (not isinstance(r, Path) or flags != FINAL):
            r, flags = self.build_now(), FINAL
        return self._take(r, flags, follow)

    def advance(self, start: bool, follow: bool):
        """Queue the :data:`QUICK` build if ``start`` (and no library is in use, pending or
        failed); return the functions of a library that has landed since, else None."""
        fs = None
        if start and self.pending is None and self.flags is None and not self.error:
            fs = self._take(self.start(QUICK), QUICK, follow)
        b = self.pending
        if b is not None:
            r = b.poll()
            if r is False:
                self.pending = None
                if self.flags is None:          # a failed -O1 rebuild keeps the -O0 code
                    self.error = b.error or "compilation failed"
            elif r is not None:
                self.pending = None
                fs = self._take(r, b.flags, follow) or fs
        return fs

    def _take(self, r, flags, follow):
        """Use a lookup's or build's outcome: a running build becomes pending, a library is
        loaded (its functions returned); a loaded quick one queues the final build (``follow``)."""
        if isinstance(r, cc.Build):
            self.pending = r
            return None
        if r is None:
            return None
        try:
            fs = {name: ca.external(name, str(r)) for name in self._names}
        except Exception as exc:  # a stale or foreign library: stay in the VM
            self.error = f"{type(exc).__name__}: {exc}"
            return None
        self.flags = tuple(flags)
        if self.flags == QUICK and follow:
            fs = self._take(self.start(FINAL), FINAL, follow) or fs
        return fs
