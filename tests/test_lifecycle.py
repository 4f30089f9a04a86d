"""Background build processes (casws.compiled --serve) end, whatever became of the run that started them.

The compiler is a stand-in that fails after a second (or hangs), so these tests do not depend
on gcc's speed: what is tested is when the build process exits.  Each test gives its runs a
cache folder of their own, and a process belongs to the test when its environment has that
``CASWS_CACHE``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import MODELS

ROOT = MODELS.parent


def processes_of(cache) -> list:
    """``(pid, command line)`` of every process whose environment has ``CASWS_CACHE=cache``."""
    mark = f"CASWS_CACHE={cache}".encode() + b"\0"
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            if mark in (d / "environ").read_bytes():
                out.append((int(d.name), (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")))
        except OSError:                    # gone meanwhile, or not ours to read
            pass
    return out


def wait_none_left(cache, timeout) -> float:
    """Seconds until no process of ``cache`` is left; fails after ``timeout``."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        left = processes_of(cache)
        if not left:
            return time.monotonic() - t0
        time.sleep(0.2)
    pytest.fail(f"processes still there {timeout} s after the runs ended: {left}")


@pytest.fixture
def env(tmp_path):
    """The environment of a run: its own cache, a compiler that fails after 1 s, no build delay,
    short idle and drain times."""
    cc = tmp_path / "fake-cc"
    cc.write_text("#!/bin/sh\nsleep 1\nexit 1\n")
    cc.chmod(0o755)
    cache = tmp_path / "cache"
    e = dict(os.environ, CASWS_CACHE=str(cache), CC=str(cc), CASWS_BUILD_DELAY="0", CASWS_BUILD_DRAIN="8",
             CASWS_BUILD_IDLE="60", PYTHONPATH=str(ROOT))
    e.pop("CASWS_NO_COMPILE", None)
    yield e
    for pid, _ in processes_of(cache):    # never leave anything behind, even when a test fails
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


def _serve_cmd(parent):
    return [sys.executable, "-m", "casws.compiled", "--serve", "--parent", str(parent)]


def test_exits_when_its_run_is_gone_though_the_pipe_stays_open(env):
    """The orphan of the issue: the run is gone, another process still holds the pipe's write end.
    The build process notices that its parent is gone and exits (it used to wait forever)."""
    code = ("import os, subprocess, sys\n"
            "quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)\n"
            f"p = subprocess.Popen({_serve_cmd('PARENT')!r}[:-1] + [str(os.getpid())], stdin=subprocess.PIPE, "
            "start_new_session=True, **quiet)\n"                                      # as compiled._server does
            "h = subprocess.Popen(['sleep', '60'], pass_fds=(p.stdin.fileno(),), **quiet)\n"    # holds the write end
            "print(p.pid, h.pid, flush=True)\n"
            "os._exit(0)\n")                                                          # the run is gone
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    server, holder = map(int, res.stdout.split())
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60 and Path(f"/proc/{server}").exists() and b"casws" in Path(
                f"/proc/{server}/cmdline").read_bytes():
            time.sleep(0.1)
        assert not any(pid == server for pid, _ in processes_of(env["CASWS_CACHE"])), "the build process waits"
        assert Path(f"/proc/{holder}").exists()            # the pipe was open all along
    finally:
        os.kill(holder, signal.SIGKILL)


def test_exits_after_idle_time_with_a_live_run(env):
    """A live run that sends nothing: the build process goes after CASWS_BUILD_IDLE seconds."""
    p = subprocess.Popen(_serve_cmd(os.getpid()), stdin=subprocess.PIPE, env={**env, "CASWS_BUILD_IDLE": "1"},
                         start_new_session=True)
    try:
        assert p.wait(timeout=30) == 0
    finally:
        p.stdin.close()
        if p.poll() is None:
            p.kill()


def test_leaves_the_priority_of_its_callers_session_alone(env):
    """Started in the caller's session (not as compiled._server starts it), the build process
    must not lower that session's scheduling group to nice 19: it would slow the caller down."""
    group = Path("/proc/self/autogroup")
    if not group.exists():
        pytest.skip("no sched_autogroup")
    before = group.read_text()
    p = subprocess.Popen(_serve_cmd(os.getpid()), stdin=subprocess.PIPE, env={**env, "CASWS_BUILD_IDLE": "1"})
    try:
        assert p.wait(timeout=60) == 0
    finally:
        p.stdin.close()
    assert group.read_text() == before


def test_drain_time_bounds_a_hanging_compiler(env, tmp_path):
    """The run ended with a job queued whose compiler hangs: the build process stops it
    CASWS_BUILD_DRAIN seconds later, reports it in the job's log and leaves no build folder."""
    import casadi as ca
    cc = tmp_path / "hanging-cc"
    cc.write_text("#!/bin/sh\nexec sleep 300\n")
    cc.chmod(0o755)
    cache = Path(env["CASWS_CACHE"])
    cache.mkdir()
    x = ca.SX.sym("x")
    job = {"dir": str(cache), "name": "fn_hang", "flags": ["-O0"], "cc": str(cc),
           "functions": [ca.Function("f", [x], [x * x], ["x"], ["y"]).serialize()]}
    (cache / "job-1.json").write_text(json.dumps(job))
    p = subprocess.Popen(_serve_cmd(os.getpid()), stdin=subprocess.PIPE, text=True, start_new_session=True,
                         env={**env, "CASWS_BUILD_DRAIN": "1"})          # as compiled._server starts it
    p.stdin.write(str(cache / "job-1.json") + "\n")
    p.stdin.close()                                        # the run ends
    assert p.wait(timeout=60) == 0
    wait_none_left(cache, 10)                              # the compiler was stopped too
    assert "compiler stopped" in (cache / "fn_hang.log").read_text()
    assert not list(cache.glob("build-*")) and not (cache / "fn_hang.so").exists()


def _started(proc, cache, timeout=120):
    """Wait until the run ``proc`` has a build process (it is tracing and has queued builds)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if any("--serve" in cmd for _, cmd in processes_of(cache)) or proc.poll() is not None:
            return
        time.sleep(0.1)


def test_no_process_left_after_runs_that_end_each_way(env, tmp_path):
    """Runs that end normally, by an exception, by SIGTERM and SIGKILL, and a report and a sweep
    whose worker pools are shut down: then no casws process is left, within a bounded wait."""
    cache = env["CASWS_CACHE"]
    model = str(MODELS / "two_leg_L3.yaml")
    py = [sys.executable]
    runs = {
        "normal": py + ["-m", "casws", "trace", model, "--quiet", "--out", str(tmp_path / "a.json"),
                        "--plot", str(tmp_path / "a.png")],
        "exception": py + ["-c", f"import casws; casws.trace_workspace({model!r}); raise RuntimeError('boom')"],
        "sigterm": py + ["-m", "casws", "trace", str(MODELS / "haug_standard.yaml"), "--quiet", "--out",
                         str(tmp_path / "b.json"), "--plot", str(tmp_path / "b.png")],
        "sigkill": py + ["-m", "casws", "trace", str(MODELS / "haug_standard.yaml"), "--method", "ray", "--quiet",
                         "--out", str(tmp_path / "c.json"), "--plot", str(tmp_path / "c.png")],
        "report": py + ["-m", "casws", "report", "--models", "two_leg_L1", "two_leg_L3", "--no-classes",
                        "--grid", "40", "--workers", "2", "--time-limit", "1", "--out", str(tmp_path / "report")],
        "sweep": py + ["-m", "casws", "sweep", model, "--vary", "l1.max=0,+10%", "--workers", "2", "--quiet",
                       "--time-limit", "1", "--out", str(tmp_path / "sweep")],
    }
    procs = {k: subprocess.Popen(cmd, env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                 text=True) for k, cmd in runs.items()}
    try:
        for name, sig in (("sigterm", signal.SIGTERM), ("sigkill", signal.SIGKILL)):
            _started(procs[name], cache)
            procs[name].send_signal(sig)
        status = {k: p.wait(timeout=600) for k, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    assert status["normal"] == 0 and status["report"] == 0 and status["sweep"] in (0, 1), {
        k: procs[k].stderr.read()[-500:] for k in ("normal", "report", "sweep")}
    assert status["exception"] == 1 and "RuntimeError: boom" in procs["exception"].stderr.read()
    assert status["sigkill"] == -signal.SIGKILL and status["sigterm"] == 143
    waited = wait_none_left(cache, 60)
    assert waited < 60
    assert not Path(tmp_path / "c.json").exists() and not Path(tmp_path / "b.json").exists()
    assert json.loads((tmp_path / "b.incomplete.json").read_text())["stats"]["stopped"] == "interrupted"
