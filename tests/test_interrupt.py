"""Interrupted and bounded runs: ``time_limit`` and ``cancel`` (trace_workspace), --time-limit,
Ctrl-C and SIGTERM in the command lines.  Only the interface is used here: TraceOptions.time_limit
and .cancel (anything with ``is_set()``), so these tests hold for any tracer that implements it.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time

import pytest

import casws
from casws import report, sweep

from conftest import MODELS, validate_document

HAUG = str(MODELS / "haug_standard.yaml")
#: A short chord makes the trace long enough (about 20 s, 1,500 sub-problems) to be interrupted.
SLOW = ["--chord-length", "0.002"]


class After:
    """A cancel flag set after it has been asked ``n`` times (the tracer asks before every sub-problem)."""

    def __init__(self, n):
        self.n = n

    def is_set(self):
        self.n -= 1
        return self.n < 0


def _stopped(ws, reason):
    assert ws.complete is False
    assert ws.stats["stopped"] == reason
    assert ws.missing[0].startswith("stopped: ")
    validate_document(ws.to_dict())


def test_cancel_returns_what_was_traced():
    ws = casws.trace_workspace(HAUG, solver="ipopt", cancel=After(40))
    _stopped(ws, "interrupted")
    assert ws.missing[0] == "stopped: interrupted"
    assert 0 < ws.stats["subproblems"] <= 40
    assert ws.loops and not ws.loops[-1].closed                     # the loop being traced, open
    pts = [p for lp in ws.loops for p in lp.points]
    model = casws.load_model(HAUG)
    for p in pts:                                                   # traced points are real boundary points
        m = model.margins_at(p.x, p.y, p.phi)
        assert min(m.values()) > -1e-6 and min(m.values()) < 1e-5


def test_cancel_set_before_the_first_sub_problem():
    ev = threading.Event()
    ev.set()
    ws = casws.trace_workspace(str(MODELS / "two_leg_L3.yaml"), cancel=ev)
    _stopped(ws, "interrupted")
    assert ws.stats["subproblems"] == 0 and ws.area == 0


def test_time_limit():
    t = time.perf_counter()
    # a chord of 0.002 (hundreds of times the default's steps): never done within the limit,
    # however fast the machine or warm the cache
    ws = casws.trace_workspace(HAUG, method="ray", time_limit=1.0, chord_length=0.002)
    _stopped(ws, "time_limit")
    assert ws.missing[0] == "stopped: time limit of 1 s reached"
    assert time.perf_counter() - t < 60                             # a hang guard, not a timing


def _run_until(cmd, tmp_path, text="classified:"):
    p = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err = []
    for line in p.stderr:                                           # progress on stderr: tracing has started
        err.append(line)
        if text in line:
            break
    return p, err


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_writes_the_partial_result(sig, status, tmp_path):
    p, err = _run_until([sys.executable, "-m", "casws", "trace", HAUG, "--method", "ray", *SLOW, "--out", "ws.json",
                         "--plot", "ws.png", "--export", "ws.csv"], tmp_path)
    p.send_signal(sig)
    out, rest = p.communicate(timeout=120)
    err = "".join(err) + rest
    assert p.returncode == status, err
    assert "Traceback" not in err and "stopping at the next sub-problem" in err
    assert not (tmp_path / "ws.json").exists() and not (tmp_path / "ws.png").exists()   # nothing looks complete
    doc = json.loads((tmp_path / "ws.incomplete.json").read_text())
    validate_document(doc)
    assert doc["complete"] is False and doc["missing"][0] == "stopped: interrupted"
    assert doc["stats"]["stopped"] == "interrupted"
    assert (tmp_path / "ws.incomplete.csv").exists()
    assert not list(tmp_path.glob(".*.tmp*"))                      # no temporary file left


def test_second_ctrl_c_exits_at_once(tmp_path):
    p, _ = _run_until([sys.executable, "-m", "casws", "trace", HAUG, "--method", "ray", *SLOW, "--out", "ws.json",
                       "--plot", "ws.png"], tmp_path)
    p.send_signal(signal.SIGINT)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130 and "Traceback" not in err
    assert not (tmp_path / "ws.json").exists()


def test_trace_cli_time_limit(tmp_path, capsys):
    from casws import trace
    rc = trace.main([HAUG, *SLOW, "--time-limit", "1", "--out", str(tmp_path / "w.json"),
                     "--plot", str(tmp_path / "w.png"), "--quiet"])
    assert rc == 1
    assert "stopped: time limit of 1 s reached" in capsys.readouterr().err
    assert json.loads((tmp_path / "w.incomplete.json").read_text())["stats"]["stopped"] == "time_limit"
    assert trace.main([HAUG, "--time-limit", "0"]) == 2
    assert trace.main([HAUG, "--time-limit", "1", "--method", "grid"]) == 2


def test_sweep_time_limit_per_design_and_cancel(tmp_path):
    sw = sweep.run_sweep(str(MODELS / "two_leg_L3.yaml"), ["l1.max=0,+10%"], workers=1, out=tmp_path,
                         time_limit=0.01)
    assert [r["complete"] for r in sw.rows] == [False, False]
    assert all(r["error"].startswith("incomplete: stopped: time limit of 0.01 s reached") for r in sw.rows)
    sw = sweep.run_sweep(str(MODELS / "two_leg_L3.yaml"), ["l1.max=0,+10%,+20%"], workers=1, out=tmp_path / "c",
                         cancel=After(5))
    assert sw.stopped == "interrupted" and not sw.complete
    assert sw.rows[0]["error"].startswith("incomplete: stopped: interrupted")
    assert [r["error"] for r in sw.rows[1:]] == ["not run: interrupted"] * 2
    assert json.loads((tmp_path / "c" / "sweep.json").read_text())["stopped"] == "interrupted"


def test_report_time_limit_per_trace(tmp_path):
    assert report.main(["--models", "two_leg_L3", "--no-classes", "--grid", "40", "--workers", "1",
                        "--time-limit", "0.01", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "report.json").read_text())
    runs = doc[0]["runs"]
    assert len(runs) == 4 and all(r["complete"] is False and r["stopped"] == "time_limit" for r in runs)
    assert "NO: stopped: time limit of 0.01 s reached" in (tmp_path / "report.md").read_text()
