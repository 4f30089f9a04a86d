"""Hostile input files through every command line: one line ``casws: error: <file>: (file): ...``, exit 2.

The model-file cases of the library are in tests/test_model.py (BAD); here each command line
gets the files nobody should write (5,000 brackets deep, 50 MB of one character, too many
values, a FIFO) and the JSON inputs (a result for casws.export, a previous report.json) get
theirs.  The time bound is a hang guard here (subprocess timeout); scripts/bench_hostile.py
measures the times.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from casws import crosscheck, export, grid, model, report, sweep, trace
from casws.optimize import cli as optimize_cli
from casws.result import Workspace

from conftest import MODELS

GOOD = (MODELS / "two_leg_L3.yaml").read_text()


def _yaml_files(d):
    files = {
        "deep-5000": ("name: x\nbase: {A: [0, 0]}\nlegs: " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
        "one-character-50MB": ("a" * 50_000_000, "too large: 50,000,000 bytes (the limit is 1,000,000 bytes)"),
        "too-many-values": (GOOD + "description: [" + ", ".join(["0"] * 20_000) + "]\n", "too many values"),
    }
    out = {}
    for name, (text, what) in files.items():
        path = d / f"{name}.yaml"
        path.write_text(text)
        out[name] = (path, what)
    fifo = d / "fifo.yaml"
    os.mkfifo(fifo)
    out["fifo"] = (fifo, "not a regular file")
    return out


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    return _yaml_files(tmp_path_factory.mktemp("hostile"))


def _argv(cmd, path, out):
    return {
        "model": [str(path)],
        "trace": [str(path), "--out", str(out / "w.json"), "--plot", str(out / "w.png"), "--quiet"],
        "sweep": [str(path), "--vary", "l1.max=0,+10%", "--out", str(out / "sweep"), "--quiet"],
        "grid": [str(path)],
        "crosscheck": [str(path), "--out", str(out / "cc")],
        "report": ["--models", str(path), "--out", str(out / "report")],
        "optimize": [str(path), "--vary", "l1.max=3:3.5", "--out", str(out / "optimize"), "--quiet"],
    }[cmd]


MAINS = {"model": model.main, "trace": trace.main, "sweep": sweep.main, "grid": grid.main,
         "crosscheck": crosscheck.main, "report": report.main, "optimize": optimize_cli.main}
CASES = ("deep-5000", "one-character-50MB", "too-many-values", "fifo")


def _one_line(err, path, what):
    assert err.count("\n") == 1 and err.endswith("\n"), err[:2000]
    assert err.startswith(f"casws: error: {path}: (file): "), err[:300]
    assert what in err and "Traceback" not in err


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("cmd", list(MAINS))
def test_every_command_line_refuses_hostile_models(cmd, case, hostile, tmp_path, capsys):
    path, what = hostile[case]
    assert MAINS[cmd](_argv(cmd, path, tmp_path)) == 2
    out, err = capsys.readouterr()
    assert out == ""
    _one_line(err, path, what)
    assert list(tmp_path.iterdir()) in ([], [tmp_path / "report"])        # nothing written (report: its folder)


@pytest.mark.parametrize("cmd", list(MAINS))
def test_deep_model_subprocess(cmd, hostile, tmp_path):
    """The issue's case as a user runs it: ``casws <command>`` on a file 5,000 brackets deep."""
    path, what = hostile["deep-5000"]
    res = subprocess.run([sys.executable, "-m", "casws", cmd] + _argv(cmd, path, tmp_path), capture_output=True,
                         text=True, timeout=60, cwd=tmp_path)
    assert res.returncode == 2 and res.stdout == ""
    _one_line(res.stderr, path, what)


def test_big_file_subprocess(hostile, tmp_path):
    path, what = hostile["one-character-50MB"]
    res = subprocess.run([sys.executable, "-m", "casws.trace"] + _argv("trace", path, tmp_path), capture_output=True,
                         text=True, timeout=60, cwd=tmp_path)
    assert res.returncode == 2 and res.stdout == ""
    _one_line(res.stderr, path, what)


# ------------------------------------------------------------ JSON inputs
def _result(tmp_path):
    doc = {"schema": "casws.result/1", "model": "m", "workspace": "maximal", "orientation": None, "method": "chord",
           "solver": "lfopc", "area": 1.0, "complete": True, "missing": [], "components": 1, "voids": 0,
           "bifurcation_points": 0, "pi_points": 0, "radiating_points": [],
           "loops": [{"component": 0, "kind": "outer", "closed": True,
                      "points": [{"x": x, "y": y, "phi": None, "legs": [1.0], "active": [], "bifurcation": False,
                                  "label": None, "pi_point": False} for x, y in ((0, 0), (1, 0), (1, 1), (0, 1))]}],
           "stats": {}, "base": {}, "options": {}}
    return doc


BAD_RESULTS = [
    ("deep-5000", lambda d: "[" * 5000 + "]" * 5000, "(file)", "nested too deeply"),
    ("deep-40", lambda d: "[" * 40 + "]" * 40, "(file)", "nested too deeply: more than 32 levels"),
    ("one-character-50MB", lambda d: "a" * 50_000_000, "(file)", "too large: 50,000,000 bytes (the limit is 32,000,000"),
    ("truncated", lambda d: json.dumps(d)[:200], "(file)", "not valid JSON"),
    ("not-an-object", lambda d: "[1, 2]", "(top level)", "must be a casws.result/1 object"),
    ("other-schema", lambda d: json.dumps({**d, "schema": "casws.sweep/1"}), "schema", "not a casws.result/1"),
    ("point-x-text", lambda d: json.dumps(d).replace('"x": 1,', '"x": "1",', 1), "loops[0].points[1].x",
     "must be a finite number"),
    ("point-unknown-key", lambda d: json.dumps(d).replace('"pi_point": false}', '"pi_point": false, "z": 1}', 1),
     "loops[0].points[0].z", "unknown key"),
    ("loop-kind", lambda d: json.dumps(d).replace('"outer"', '"inner"'), "loops[0].kind", "must be 'outer' or 'void'"),
    ("no-loops", lambda d: json.dumps({k: v for k, v in d.items() if k != "loops"}), "loops", "missing required key"),
]


def test_good_result_exports(tmp_path, validate):
    doc = _result(tmp_path)
    validate(doc)
    (tmp_path / "r.json").write_text(json.dumps(doc))
    assert export.main([str(tmp_path / "r.json"), "--to", str(tmp_path / "r.csv")]) == 0
    assert Workspace.from_json(tmp_path / "r.json").area == 1.0


@pytest.mark.hostile_files
@pytest.mark.parametrize("text, keypath, what", [c[1:] for c in BAD_RESULTS], ids=[c[0] for c in BAD_RESULTS])
def test_export_refuses_bad_results(text, keypath, what, tmp_path, capsys):
    path = tmp_path / "r.json"
    path.write_text(text(_result(tmp_path)))
    assert export.main([str(path), "--to", str(tmp_path / "r.geojson")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"casws: error: {path}: {keypath}: "), err[:300]
    assert what in err
    assert not (tmp_path / "r.geojson").exists()


@pytest.mark.hostile_files
@pytest.mark.parametrize("text, what", [
    ("[" * 5000 + "]" * 5000, "(file): nested too deeply"),
    ("{\"truncated\": [1, ", "(file): not valid JSON"),
    ("{\"a\": 1}", "(top level): must be a list of models"),
    ("[{\"model\": \"x\"}]", "[0]: not a model of a casws report"),
])
def test_report_refuses_a_bad_previous_report_before_any_work(text, what, tmp_path, capsys):
    (tmp_path / "report.json").write_text(text)
    assert report.main(["--models", "two_leg_L3", "--out", str(tmp_path), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"casws: error: {tmp_path / 'report.json'}: {what}"), err[:300]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]       # no work done
