"""The background build process of casws.compiled (casws.build_process): queued builds land in
the cache, a failed build says why, and a Swapping function moves to the library once it is there."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from casws import build_process as bp
from casws import compiled as comp


def _needs_compiler():
    if comp.compiler() is None or os.environ.get("CASWS_NO_COMPILE"):
        pytest.skip("no C compiler, or CASWS_NO_COMPILE set")


def _fn(name="sq"):
    x = ca.SX.sym("x", 2)
    return ca.Function(name, [x], [ca.vertcat(x[0] ** 2 + ca.sin(x[1]), x[0] * x[1])], ["x"], ["y"])


def test_queued_build_lands_and_matches_the_vm(monkeypatch, tmp_path):
    _needs_compiler()
    monkeypatch.setenv("CASWS_CACHE", str(tmp_path))
    f = _fn("sq_queued")
    job, lib, log = comp.start_build([f], "fn_test_queued", ("-O1",))
    assert job.poll() in (None, 0)                 # returns at once; the build process does the work
    assert job.wait(timeout=120) == 0 and lib.exists() and not log.exists()
    g = ca.external("sq_queued", str(lib))
    x = np.array([0.3, -1.2])
    assert np.max(np.abs(np.asarray(g(x)) - np.asarray(f(x)))) <= 1e-15
    assert not list(tmp_path.glob("job-*")) and not list(tmp_path.glob("build-*"))   # cleaned up


def test_failed_build_reports_the_compiler_error(monkeypatch, tmp_path):
    _needs_compiler()
    monkeypatch.setenv("CASWS_CACHE", str(tmp_path))
    job, lib, log = comp.start_build([_fn("sq_bad")], "fn_test_bad", ("-fno-such-option-casws",))
    assert job.wait(timeout=120) == 1
    assert not lib.exists()
    assert "casws build failed" in log.read_text() and "no-such-option" in log.read_text()
    # the build process goes on with the next job
    job2, lib2, _ = comp.start_build([_fn("sq_next")], "fn_test_next", ("-O0",))
    assert job2.wait(timeout=120) == 0 and lib2.exists()


def test_swapping_moves_to_the_library_when_it_lands(monkeypatch, tmp_path):
    _needs_compiler()
    monkeypatch.setenv("CASWS_CACHE", str(tmp_path))
    monkeypatch.setattr(comp, "_BUILDS", {})
    f = _fn("sq_swap")
    s = comp.compiled(f, swap=True)
    assert isinstance(s, comp.Swapping) and s.f is f     # not cached: the VM first
    x = np.array([1.5, 0.25])
    y0 = np.asarray(s(x))
    lib = s.lib
    for _ in range(12000):                               # until the library is there
        if lib.exists():
            break
        time.sleep(0.01)
    assert lib.exists()
    for _ in range(comp.Swapping.EVERY + 1):
        y = np.asarray(s(x))
    assert s.f is not f and s.f.name() == "sq_swap"      # the library's function from now on
    assert np.max(np.abs(y - y0)) <= 1e-15
    # a later run finds it cached: the library at once
    assert not isinstance(comp.compiled(f, swap=True), comp.Swapping)


def test_builds_are_held_back_for_the_delay_and_sent_when_waited_for(monkeypatch, fresh_queue):
    _needs_compiler()
    monkeypatch.setenv("CASWS_BUILD_DELAY", "600")
    f = _fn("sq_delay")
    job, lib, _ = comp.start_build([f], "fn_test_delay", ("-O0",))
    time.sleep(0.3)
    assert bp._SERVER is None and job.server is None and job.poll() is None     # held back: no gcc yet
    assert len(bp._QUEUED) == 1
    assert job.wait(timeout=120) == 0 and lib.exists()                         # waiting sends it now
    assert bp._SERVER is not None and bp._QUEUED == []
    bp._SERVER.stdin.close()                                                  # let that build process end


def test_builds_start_after_the_delay_without_a_wait(monkeypatch, fresh_queue):
    _needs_compiler()
    monkeypatch.setenv("CASWS_BUILD_DELAY", "0.2")
    job, lib, _ = comp.start_build([_fn("sq_timer")], "fn_test_timer", ("-O0",))
    for _ in range(12000):
        if lib.exists():
            break
        time.sleep(0.01)
    assert lib.exists() and job.server is bp._SERVER is not None
    # The process's first held-back job is older than the delay now: a new one goes at once.
    job2, _, _ = comp.start_build([_fn("sq_late")], "fn_test_late", ("-O0",))
    assert job2.server is bp._SERVER and bp._QUEUED == [] and bp._TIMER is None
    assert job2.wait(timeout=120) == 0
    bp._SERVER.stdin.close()


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, not reaped by a container's init, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def test_a_run_that_ends_first_leaves_the_at_exit_build(tmp_path):
    """A short run's queued builds go to the build process when it exits, in their at-exit form,
    and that process builds them before it exits (even when the run is gone before the build
    process has read its pipe)."""
    _needs_compiler()
    code = (
        "import atexit\n"
        # registered before casws's own handler, so run after it: the build process it started
        "atexit.register(lambda: print(b._SERVER.pid if b._SERVER else -1, flush=True))\n"
        "import casadi as ca\n"
        "from casws import build_process as b, compiled as c\n"
        "x = ca.SX.sym('x', 2)\n"
        "f = ca.Function('sq_exit', [x], [x[0] * x[1] + 1])\n"
        "c.start_build([f], 'fn_test_quick', ('-O0',), at_exit=('fn_test_final', ('-O1',)))\n"
        "assert b._SERVER is None\n"                  # nothing started while the run ran
    )
    env = dict(os.environ, CASWS_CACHE=str(tmp_path), CASWS_BUILD_DELAY="600", CASWS_BUILD_DRAIN="300")
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=120,
                         capture_output=True, text=True).stdout
    pid = int(out.split()[-1])
    assert pid > 0                                     # the at-exit handler started a build process
    end = time.monotonic() + 330                       # it ends by itself, at the latest the drain after the run
    while _alive(pid) and time.monotonic() < end:
        time.sleep(0.05)
    lib = tmp_path / "fn_test_final.so"
    log = tmp_path / "fn_test_final.log"
    assert lib.exists(), (sorted(p.name for p in tmp_path.iterdir()), log.exists() and log.read_text())
    assert not (tmp_path / "fn_test_quick.so").exists()
    g = ca.external("sq_exit", str(lib))
    assert float(g(np.array([2.0, -3.5]))) == -6.0


def test_one_build_per_library_and_lookup_finds_it(monkeypatch, fresh_queue):
    """build() joins the background build of a library already running; lookup() finds that
    Build while it runs and the library once it has landed; a waited-for build runs here."""
    _needs_compiler()
    monkeypatch.setenv("CASWS_BUILD_DELAY", "600")
    monkeypatch.setattr(comp, "_BUILDS", {})
    f = _fn("sq_once")
    name = comp.library_name("fn_sq_once", ("-O0",), (f.serialize(),))
    assert comp.lookup(name) is None
    b = comp.build(name, ("-O0",), [f])
    assert isinstance(b, comp.Build) and comp.lookup(name) is b and comp.build(name, ("-O0",), [f]) is b
    assert len(bp._QUEUED) == 1                                     # one job, held back
    lib = b.poll(wait=True)
    assert lib == fresh_queue / f"{name}.so" and lib.exists() and comp.lookup(name) == lib
    assert comp.build(name, ("-O0",), [f]) == lib                   # cached: nothing to build
    here = comp.build(comp.library_name("fn_sq_once", ("-O1",), (f.serialize(),)), ("-O1",), [f], idle=False)
    assert here.poll() == here.lib and bp._QUEUED == []             # built in the caller
    x = np.array([0.7, 2.0])
    assert np.max(np.abs(np.asarray(ca.external("sq_once", str(here.lib))(x)) - np.asarray(f(x)))) <= 1e-15
    bp._SERVER.stdin.close()


def test_library_name_covers_the_code_generator_and_what_is_built(monkeypatch):
    f, g = _fn("sq_a"), _fn("sq_b")
    n = comp.library_name("fn", ("-O2",), (f.serialize(),))
    assert n == comp.library_name("fn", ("-O2",), (f.serialize(),))
    assert n != comp.library_name("fn", ("-O1",), (f.serialize(),))
    assert n != comp.library_name("fn", ("-O2",), (g.serialize(),))
    from casws import sources
    read = sources._read_source
    for mod in (comp, bp):                      # compiled.py's or build_process.py's code generation changed
        path = comp.Path(mod.__file__).resolve()
        with monkeypatch.context() as mp:
            mp.setattr(sources, "_SOURCES", {})
            mp.setattr(sources, "_read_source", lambda p: read(p) + (b"#" if p.resolve() == path else b""))
            assert n != comp.library_name("fn", ("-O2",), (f.serialize(),)), mod.__name__


def test_source_imports_kept_on_disk_give_the_same_digest(monkeypatch, tmp_path):
    """The imports read back from <cache>/sources-imports.json give the digest that parsing
    gives; a damaged file is parsed again; an edited source has another key (parsed anew, so a
    new import in it counts)."""
    from casws import sources
    from casws.solvers.lfopc.kernel import GENERATORS
    monkeypatch.setenv("CASWS_CACHE", str(tmp_path))
    mods = ("casws.compiled", "casws.build_process", *GENERATORS)

    def fresh():
        monkeypatch.setattr(sources, "_SOURCES", {})
        monkeypatch.setattr(sources, "_DISK", {})
        return sources.source_digest(*mods), sources.source_modules(*mods)

    parsed = fresh()
    assert (tmp_path / "sources-imports.json").exists()
    assert fresh() == parsed                                   # from the file
    (tmp_path / "sources-imports.json").write_text("{not json")
    assert fresh() == parsed
    # an edited generator that now imports casws.grid: another digest, and grid among the modules
    path = comp.Path(sys.modules[GENERATORS[0]].__file__).resolve()
    read = sources._read_source
    monkeypatch.setattr(sources, "_read_source",
                        lambda p: read(p) + (b"\nfrom casws import grid\n" if p.resolve() == path else b""))
    digest, modules = fresh()
    assert digest != parsed[0] and "casws.grid" in modules and "casws.grid" not in parsed[1]


def test_build_process_removes_the_build_folders_of_dead_processes(tmp_path):
    """A build folder left by a build process that is gone is removed when a build process
    takes its first job in that cache; one of a live process is left alone."""
    from casws import build_process as bp
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f"build-{dead.pid}-abc"
    live = tmp_path / f"build-{os.getpid()}-xyz"
    for d in (stale, live):
        d.mkdir()
        (d / "f.c").write_text("int x;")
    job = tmp_path / "job-1.json"
    job.write_text(json.dumps({"dir": str(tmp_path), "name": "n", "flags": [], "cc": "cc", "functions": []}))
    # job files no build process took (it was killed first): one older than STALE_JOB_AGE goes,
    # a recent one (a live run's, not yet taken) stays
    left, recent = tmp_path / "job-old.json", tmp_path / "job-new.json"
    for f in (left, recent):
        f.write_text(job.read_text())
    t = time.time() - bp.STALE_JOB_AGE - 60.0
    os.utime(left, (t, t))
    import queue
    jobs = queue.Queue()
    bp._SWEPT.discard(str(tmp_path))
    bp._take_job(str(job), jobs, bp._Lifetime(os.getpid()))
    assert jobs.qsize() == 1 and not job.exists()
    assert not stale.exists() and live.exists()
    assert not left.exists() and recent.exists()
