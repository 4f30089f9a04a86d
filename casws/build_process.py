"""The background builds of compiled CasADi functions: the run's build process and its queue.

:mod:`casws.compiled` names the libraries of the cache and finds them; this module makes them.
:func:`start_build` builds a job here (a caller that waits) or queues it for the run's build
process.

Background builds run in one build process per run (``python -m
casws.compiled --serve``).  A build is held back until the process's
first held-back request is a few seconds old (``CASWS_BUILD_DELAY``, default
3; later requests then go at once), or until the run ends if that is
sooner: a short run (a ``python -m casws.trace`` of a small model) does not
share the machine with the large builds (LFOPC's kernels), and they are
there for the next run; a long run gets its libraries while it runs.  A
small build that pays off within a short run (``soon=True``, the tracer's
feasibility oracle, a fraction of a second of gcc) is sent at once.  A job still held back when
the run ends is sent in its *at-exit* form when it has one (for LFOPC's
kernels: the optimized build for later runs instead of the quick ``-O0``
one meant to land within the run).  The build process is a fresh
interpreter (spawned, not forked, so that the run neither copies its memory
nor pays the copy-on-write faults of a forked child).  It runs in its own
session at idle priority (the scheduling group's nice value 19 and
``SCHED_IDLE``, else ``nice 19``), so that it only uses CPU time the run
leaves unused; it takes the jobs in the order they were sent, one at a time
(the first one lands soonest), rebuilds each job's functions from their
serialized form (or from a *recipe*: a module function and JSON arguments,
for functions that are costly to construct), C-generates them, compiles
them and moves the library into the cache.  When the run ends first (in
whatever way: normally, by an exception, by a signal, or its worker pool shut
down), the build process finishes its queue and then exits, so the libraries
are there for the next run; it never waits forever: it exits when its queue is
empty and no live run is attached, after ``CASWS_BUILD_IDLE`` seconds with
nothing to do, and at the latest ``CASWS_BUILD_DRAIN`` seconds after its run
ended (:class:`_Lifetime`); one compiler runs at most :data:`COMPILE_TIMEOUT` s.  A build that is waited for (``idle=False``) runs in the
caller at normal priority, and waiting for a held-back job sends it at once.

The cache is ``$CASWS_CACHE`` if set, else ``$XDG_CACHE_HOME/casws`` or
``~/.cache/casws`` (:func:`cache_dir`).  The C generation here shapes every
library, so this module is part of every library's cache key
(:func:`casws.compiled.library_name`).
"""

from __future__ import annotations

import atexit
import importlib
import json
import os
import queue
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

import casadi as ca

__all__ = ["FLAGS", "cache_dir", "compiler", "start_build"]

FLAGS = ("-O2",)
_SERVER = None                 # the build process of this run (subprocess.Popen)
_QLOCK = threading.Lock()      # guards the queue below and the start of _SERVER
_QUEUED: list = []             # jobs (_Job) not yet sent to the build process
_TIMER = None                  # sends them _build_delay() s after _FIRST
_PID = None                    # the process the queue belongs to (a forked child starts its own)
_FIRST = None                  # time.monotonic() of this process's first held-back job


def _build_delay() -> float:
    """Seconds a process holds its builds back, from its first queued one (``CASWS_BUILD_DELAY``)."""
    try:
        return max(0.0, float(os.environ.get("CASWS_BUILD_DELAY", "3")))
    except ValueError:
        return 3.0


def cache_dir() -> Path:
    """Directory of the on-disk cache of compiled functions."""
    env = os.environ.get("CASWS_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "casws"


def compiler():
    """Path of a C compiler ($CC, gcc, cc or clang), or None."""
    for cc in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cc and shutil.which(cc):
            return shutil.which(cc)
    return None


def _set_idle():
    """The calling thread (and what it starts) at idle priority: ``SCHED_IDLE``, else nice 19 (both
    per thread on Linux); with
    ``sched_autogroup``, its session's group at nice 19 too when the process leads its session (a new
    session is a new group, which would otherwise compete with the run's group as an equal whatever
    the priority inside it; the group of a session it does not lead, its caller's, is left alone)."""
    try:
        if os.getsid(0) == os.getpid():           # only a session of its own: never its caller's
            with open("/proc/self/autogroup", "w") as fh:
                fh.write("19")
    except OSError:
        pass
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        try:
            os.nice(19)
        except (AttributeError, OSError):
            pass


def _codegen(functions, tmp: str, cname: str):
    cg = ca.CodeGenerator(cname, {"with_header": False})
    for F in (functions() if callable(functions) else functions):
        cg.add(F)
    cwd = os.getcwd()
    try:
        os.chdir(tmp)
        cg.generate()
    finally:
        os.chdir(cwd)


#: Longest a compiler may run for one library (seconds): no build waits forever.
COMPILE_TIMEOUT = 600.0


def _compile(cmd, tmp: str, stop=None) -> None:
    """Run the compiler ``cmd``; raise on failure, after :data:`COMPILE_TIMEOUT` s, or as soon
    as ``stop()`` is true (the compiler is then killed)."""
    end = time.monotonic() + COMPILE_TIMEOUT
    with open(Path(tmp) / "cc.err", "w+") as err:      # a file, not a pipe: never full, never blocking
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err)
        while True:
            try:
                status = proc.wait(timeout=0.25)
                break
            except subprocess.TimeoutExpired:
                if time.monotonic() > end or (stop is not None and stop()):
                    proc.kill()
                    proc.wait()
                    raise RuntimeError("compiler stopped: " + ("the build process's time after its run ended "
                                       "is over" if stop is not None and stop() else
                                       f"it ran longer than {COMPILE_TIMEOUT:g} s")) from None
        if status != 0:
            err.seek(0)
            raise RuntimeError(f"compiler exit status {status}: {err.read()[-1500:]}")


def _build_here(functions, d: Path, name: str, flags, cc: str, stop=None) -> None:
    """C-generate ``functions`` and compile them into ``d/<name>.so`` (atomically), in this
    process; on failure the reason goes to ``d/<name>.log`` and the exception is raised.
    ``stop``: a callable, true when the build must end now (:func:`_compile`)."""
    d.mkdir(parents=True, exist_ok=True)
    _BUILD_DIRS.add(str(d))
    tmp = tempfile.mkdtemp(dir=d, prefix=f"build-{os.getpid()}-")
    lib, log = d / f"{name}.so", d / f"{name}.log"
    try:
        cname = f"{name}.c"
        _codegen(functions, tmp, cname)
        tmp_lib = Path(tmp) / f"{name}.so"
        _compile([cc, *flags, "-shared", "-fPIC", "-o", str(tmp_lib), str(Path(tmp) / cname), "-lm"], tmp, stop)
        os.replace(tmp_lib, lib)
        log.unlink(missing_ok=True)
    except BaseException as exc:
        try:
            log.write_text(f"casws build failed: {type(exc).__name__}: {exc}\n")
        except OSError:
            pass
        raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _job_functions(job):
    """The Functions of a build job: deserialized, or made by its recipe ``module:function``."""
    if "recipe" in job:
        mod, fn = job["recipe"].split(":")
        return list(getattr(importlib.import_module(mod), fn)(**job["args"]))
    return [ca.Function.deserialize(t) for t in job["functions"]]


def _build_job(job, stop=None) -> None:
    """Build one job (a dict: ``dir``, ``name``, ``flags``, ``cc`` and its functions or recipe)
    here; on failure the reason is in its log and the exception is raised."""
    _build_here(lambda: _job_functions(job), Path(job["dir"]), job["name"], job["flags"], job["cc"], stop)


def _env_seconds(name: str, default: float) -> float:
    try:
        return max(0.0, float(os.environ.get(name, default)))
    except ValueError:
        return default


class _Lifetime:
    """When the build process ends (:func:`_serve`).

    Its run has *ended* once stdin is closed (the run ended, whatever the way, or let it go) or
    the process that started it is no longer its parent and nothing it wrote is left unread (the
    run is gone while another process holds the pipe open).  Only the thread that reads stdin
    decides this (:meth:`note_end`): a job the run wrote just before it exited is read, and
    counted, before the run counts as ended.  The build process exits when nothing is queued or
    building and the run has ended, or when it has had nothing to do for ``CASWS_BUILD_IDLE``
    seconds (default 120: a live run that sends more later gets a new build process), and,
    whatever is left, ``CASWS_BUILD_DRAIN`` seconds (default 120) after its run ended.
    """

    def __init__(self, parent: int):
        self.parent, self.eof = parent, False
        self.idle, self.drain = _env_seconds("CASWS_BUILD_IDLE", 120.0), _env_seconds("CASWS_BUILD_DRAIN", 120.0)
        self.ended = None
        self.busy = time.monotonic()          # when the last job was queued or finished
        self.pending = 0                      # jobs queued or building
        self.lock = threading.Lock()
        self.current = None                   # the job building

    def note_end(self, unread: bool) -> None:
        """Mark the run ended if stdin is closed, or its parent is gone and ``unread`` is false
        (nothing is waiting in the pipe); called by the reader only."""
        if self.ended is None and (self.eof or (not unread and os.getppid() != self.parent)):
            self.ended = time.monotonic()

    def run_ended(self) -> bool:
        return self.ended is not None

    def stop(self) -> bool:
        """True once the time after the run's end is over: stop now, even a compiler running."""
        return self.run_ended() and time.monotonic() > self.ended + self.drain

    def done(self) -> bool:
        """True when nothing is queued or building and there is nothing more to wait for."""
        with self.lock:
            if self.pending:
                return False
        return self.run_ended() or time.monotonic() - self.busy > self.idle

    def count(self, n: int) -> None:
        with self.lock:
            self.pending += n
            self.busy = time.monotonic()


def _builder(jobs, life) -> None:
    """The build thread of :func:`_serve`: jobs one at a time, in order, at idle priority."""
    _set_idle()
    while True:
        job = life.current = jobs.get()
        try:
            d = Path(job["dir"])
            if d.is_dir() and not (d / f"{job['name']}.so").exists():     # else removed, or built meanwhile
                _build_job(job, life.stop)
        except BaseException:  # noqa: BLE001 - reported in the job's log; next job
            pass
        finally:
            life.current = None
            life.count(-1)


def _serve(parent=None) -> int:
    """The build process: jobs (paths of JSON files, one per line on stdin), built one at a time
    in order by a thread at idle priority, until nothing is queued or building and no live run is
    attached (:class:`_Lifetime`).

    The main thread reads stdin and decides when to end; it keeps the normal priority (it sleeps,
    and so gets the CPU at once when it wakes): an idle-priority process gets next to no CPU on a
    busy machine, and could then neither notice that its run is gone nor exit.  It reads what is
    in the pipe before it looks at whether the run is gone, so that the jobs a run sends as it
    exits are built.  At the end of the time after the run's end it stops what is still running:
    the compiler (the build process leads its own process group) and the build folder.
    """
    life = _Lifetime(os.getppid() if parent is None else parent)
    jobs: queue.Queue = queue.Queue()
    threading.Thread(target=_builder, args=(jobs, life), daemon=True).start()
    fd, buf = sys.stdin.fileno(), b""
    while True:
        unread = not life.eof and bool(select.select([fd], [], [], 0.25)[0])
        if unread:
            chunk = os.read(fd, 65536)
            life.eof = not chunk
            buf += chunk
            *lines, buf = buf.split(b"\n")
            if life.eof:
                lines.append(buf)
            for line in lines:
                _take_job(line.decode(errors="replace").strip(), jobs, life)
            continue                                  # the pipe again, before anything is decided
        life.note_end(unread)
        if life.done():
            return 0
        if life.stop():
            _abandon(life.current)
            return 0
        if life.eof:
            time.sleep(0.25)


def _take_job(path: str, jobs, life) -> None:
    """Queue the job in the file ``path`` (a line of the build process's stdin) and remove the
    file; a file removed or damaged meanwhile is no job."""
    if not path:
        return
    try:
        with open(path) as fh:
            job = json.load(fh)
        if job.get("dir") not in _SWEPT:
            _SWEPT.add(job.get("dir"))
            _remove_stale_builds(Path(job["dir"]))
        life.count(1)
        jobs.put(job)
    except (OSError, ValueError):
        pass
    finally:
        Path(path).unlink(missing_ok=True)


_SWEPT: set = set()            # cache folders whose stale build folders this process has removed


#: Age (seconds) after which a job file in the cache is one that no build process will take.
STALE_JOB_AGE = 3600.0


def _remove_stale_builds(d: Path) -> None:
    """Remove the build folders ``build-<pid>-*`` of ``d`` whose build process is gone (one
    killed before it could clean up), and the job files ``job-*.json`` older than
    :data:`STALE_JOB_AGE` (a build process takes its jobs within seconds and exits at most
    ``CASWS_BUILD_DRAIN`` seconds after its run: an old one was left by a build process that was
    killed first), so that they do not pile up in the cache."""
    for tmp in d.glob("build-*-*"):
        try:
            pid = int(tmp.name.split("-")[1])
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(tmp, ignore_errors=True)
        except (ValueError, IndexError, PermissionError, OSError):
            pass                                   # not ours to judge: a live process, or no pid
    old = time.time() - STALE_JOB_AGE
    for job in d.glob("job-*.json"):
        try:
            if job.stat().st_mtime < old:
                job.unlink()
        except OSError:
            pass


def _abandon(job) -> None:
    """End the build process now: its compilers killed (when it leads its process group, as
    :func:`_server` starts it), its build folders removed, the job building (if any) failed
    with the reason in its log."""
    if job is not None:
        try:
            (Path(job["dir"]) / f"{job['name']}.log").write_text(
                "casws build failed: compiler stopped: the build process's time after its run ended is over\n")
        except (OSError, KeyError, TypeError):
            pass
    if os.getpgrp() == os.getpid():
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        try:
            os.killpg(os.getpgrp(), signal.SIGTERM)          # the compilers; this process ignores it
        except OSError:
            pass
    for d in map(Path, list(_BUILD_DIRS)):
        for tmp in d.glob(f"build-{os.getpid()}-*"):
            shutil.rmtree(tmp, ignore_errors=True)


_BUILD_DIRS: set = set()       # cache folders this build process has built in (for _abandon)


def _server(fresh=False):
    """The build process of this run, started on first use, or anew when it has ended or
    ``fresh`` (call with ``_QLOCK`` held): ``python -m casws.compiled --serve``, which runs
    :func:`_serve`."""
    global _SERVER
    if fresh and _SERVER is not None:
        try:
            _SERVER.stdin.close()              # let the old one go
        except (OSError, ValueError):
            pass
    if fresh or _SERVER is None or _SERVER.poll() is not None:
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parent.parent)      # this casws, even if not installed
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ResourceWarning)
            _SERVER = subprocess.Popen([sys.executable, "-m", "casws.compiled", "--serve", "--parent",
                                        str(os.getpid())], stdin=subprocess.PIPE,
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, text=True,
                                       start_new_session=True, env=env)
    return _SERVER


def _send(jobs, at_exit=False) -> None:
    """Send ``jobs`` to the build process (starting it; call with ``_QLOCK`` held).  A build
    process that has ended (it had nothing to do for a while) is replaced once; a job that cannot
    be sent (no process can be started) is marked ``_FAILED``."""
    for job in jobs:
        if at_exit:
            job.to_at_exit()
        for fresh in (False, True):
            try:
                server = _server(fresh)
                server.stdin.write(job.path + "\n")
                server.stdin.flush()
                job.server = server
                break
            except (OSError, ValueError):          # ValueError: write to a closed pipe
                job.server = _FAILED


def _dispatch(at_exit=False) -> None:
    """Send the held-back jobs to the build process; at the run's end, in their at-exit form.
    A job that cannot be sent (the process is gone) is built here, waited for."""
    global _TIMER
    with _QLOCK:
        if _PID != os.getpid():
            return
        if _TIMER is not None:
            _TIMER.cancel()
            _TIMER = None
        jobs = list(_QUEUED)
        _QUEUED.clear()
        if jobs:
            _send(jobs, at_exit)
    for job in jobs:
        if job.server is _FAILED and not at_exit:
            job.build_here()


def _at_exit() -> None:
    try:
        _dispatch(at_exit=True)
    except Exception:  # noqa: BLE001 - builds are an optimisation; never fail the run's exit
        pass


atexit.register(_at_exit)


def _enqueue(job, soon=False) -> None:
    """Send ``job`` now (``soon``, or when the first held-back job of this process is older
    than :func:`_build_delay` seconds), else hold it back until then or until the run ends."""
    global _TIMER, _FIRST
    with _QLOCK:
        if _PID != os.getpid():           # first use, or a forked child without register_at_fork
            _reset_in_child(locks=False)
        now = time.monotonic()
        if _FIRST is None:
            _FIRST = now
        wait = _build_delay() - (now - _FIRST)
        if soon or wait <= 0:
            _send([job])
        else:
            _QUEUED.append(job)
            if _TIMER is None:
                _TIMER = threading.Timer(wait, _dispatch)
                _TIMER.daemon = True
                _TIMER.start()
    if job.server is _FAILED:
        job.build_here()


def _reset_in_child(locks=True) -> None:
    """A forked child: a new queue lock (a thread of the parent may have held it at the fork), and
    none of the parent's queue, timer or build process."""
    global _QLOCK, _TIMER, _SERVER, _PID, _FIRST
    if locks:
        _QLOCK = threading.Lock()
    _QUEUED.clear()
    _TIMER = _SERVER = _FIRST = None
    _PID = os.getpid()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_reset_in_child)


_FAILED = object()


class _Job:
    """A queued build, with the ``poll`` / ``wait`` / ``kill`` of :class:`subprocess.Popen`."""

    def __init__(self, path: str, job: dict, lib: Path, log: Path, at_exit=None):
        self.path, self.job, self.lib, self.log, self.returncode = path, job, lib, log, None
        self.at_exit, self.server = at_exit, None

    def to_at_exit(self) -> None:
        """Rewrite the job file in its at-exit form (another name and flags), if it has one."""
        if self.at_exit is None:
            return
        name, flags = self.at_exit
        self.job.update(name=name, flags=list(flags))
        with open(self.path, "w") as fh:
            json.dump(self.job, fh)

    def build_here(self) -> None:
        """Build in the caller (the build process is gone)."""
        try:
            _build_job(self.job)
        except Exception:  # noqa: BLE001 - reported in the log
            pass
        finally:
            Path(self.path).unlink(missing_ok=True)
        self.returncode = 0 if self.lib.exists() else 1

    def poll(self):
        if self.returncode is None:
            if self.lib.exists():
                self.returncode = 0
            elif self.log.exists() or (self.server is not None and self.server is not _FAILED
                                       and self.server.poll() is not None):
                self.returncode = 0 if self.lib.exists() else 1
        return self.returncode

    def wait(self, timeout=None):
        """Wait for the build (sending the queue now: a caller that waits wants it soon)."""
        if self.server is None:
            _dispatch()
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if end is not None and time.monotonic() > end:
                raise subprocess.TimeoutExpired("build", timeout)
            time.sleep(0.01)
        return self.returncode

    def kill(self):
        """A queued job cannot be withdrawn; the build process goes on with it."""


class _Done:
    """The ``poll`` / ``wait`` / ``kill`` of a build that ran in the caller (finished)."""

    def __init__(self, returncode: int):
        self.returncode = returncode

    def poll(self):
        return self.returncode

    def wait(self, timeout=None):
        return self.returncode

    def kill(self):
        """Nothing to stop."""


def start_build(functions=None, name: str = "", flags=FLAGS, idle=True, recipe=None, at_exit=None, soon=False):
    """Build ``functions`` into one library ``<cache>/<name>.so``.

    ``functions``: the CasADi Functions, or a callable that returns them;
    ``recipe``: ``("module:function", kwargs)`` (JSON-able) that makes them
    in the build process, for functions that are costly to construct (the
    caller then needs ``functions`` only for ``idle=False``).

    ``idle`` (a background build): the job is queued for the run's build
    process (module docstring) and the call returns at once; otherwise the
    code is generated and compiled here, at normal priority (for a caller
    that waits).  ``soon``: the job goes to the build process at once
    instead of after the delay (a quick build that pays off within the
    run).  ``at_exit``: ``(name, flags)`` of the build to make instead if
    the job is still held back when the run ends.  Returns ``(process,
    library path, log path)``: ``process`` has ``poll()`` (None while
    pending, 0 when the library is there, else non-zero with the reason in
    the log), ``wait(timeout)`` and ``kill()``.
    """
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    lib, log = d / f"{name}.so", d / f"{name}.log"
    log.unlink(missing_ok=True)
    cc = compiler()
    if idle:
        job = {"dir": str(d), "name": name, "flags": list(flags), "cc": cc}
        if recipe is not None:
            job["recipe"], job["args"] = recipe
        else:
            fs = functions() if callable(functions) else functions
            job["functions"] = [F.serialize() for F in fs]
        # The job goes to a file and only its path through the pipe: a pipe write larger than
        # the pipe's buffer would block the run until the idle build process gets the CPU.
        fd, path = tempfile.mkstemp(dir=d, prefix="job-", suffix=".json")
        with os.fdopen(fd, "w") as fh:
            json.dump(job, fh)
        j = _Job(path, job, lib, log, at_exit)
        _enqueue(j, soon)
        return j, lib, log
    if functions is None:
        functions = lambda: _job_functions({"recipe": recipe[0], "args": recipe[1]})  # noqa: E731
    try:
        _build_here(functions, d, name, flags, cc)
        return _Done(0), lib, log
    except Exception:  # noqa: BLE001 - reported in the log
        return _Done(1), lib, log
