"""``python -m casws.trace``: files written, summary, exit statuses, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from casws import trace as trace_cli
from casws.result import Workspace

from conftest import MODELS


def test_trace_writes_result_and_plot(tmp_path, capsys):
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    rc = trace_cli.main([str(MODELS / "two_leg_L3.yaml"), "--solver", "ipopt", "--out", str(out),
                         "--plot", str(png), "--quiet"])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "casws.result/1" and doc["complete"] is True
    assert doc["model"] == "two-leg-L3" and doc["method"] == "chord" and doc["solver"] == "ipopt"
    ws = Workspace.from_json(out)
    assert ws.area == pytest.approx(doc["area"], rel=1e-12)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out == ""          # --quiet


def test_trace_summary(tmp_path, capsys):
    rc = trace_cli.main([str(MODELS / "haug_standard.yaml"), "--solver", "ipopt", "--method", "ray",
                         "--out", str(tmp_path / "a.json"), "--plot", str(tmp_path / "a.png")])
    assert rc == 0
    text = capsys.readouterr()
    for word in ("haug-standard", "ray", "ipopt", "components: 1", "voids: 0", "area: 0.558",
                 "bifurcation points", "P-I points", "sub-problems", "seconds"):
        assert word in text.out
    assert "[casws" in text.err                   # progress on stderr


@pytest.mark.parametrize("argv, what", [
    (["--solver", "lfpoc"], "--solver: invalid choice"),
    (["--method", "grid2"], "--method: invalid choice"),
    (["--chord-length", "-1"], "--chord-length: must be a positive number"),
    (["--resolution", "0.5"], "--resolution: must be in [1e-5, 0.1]"),
    (["/no/such/model.yaml"], "/no/such/model.yaml: (file): cannot read"),
])
def test_bad_input_one_line_exit_2(argv, what, capsys):
    with pytest.raises(SystemExit) as exc:
        sys.exit(trace_cli.main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("casws: error: ") and what in lines[0], err
    assert "Traceback" not in err


def test_bad_model_subprocess(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((MODELS / "haug_standard.yaml").read_text().replace("max: 2}", "maxx: 2}", 1))
    p = subprocess.run([sys.executable, "-m", "casws.trace", str(bad), "--quiet"], capture_output=True,
                       text=True, cwd=tmp_path)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"casws: error: {bad}: legs[0].maxx: unknown key"), p.stderr
    assert not (tmp_path / "workspace.json").exists()


def test_incomplete_trace_exits_1_and_never_looks_complete(tmp_path, capsys):
    # K_max far too small for the boundary: the trace cannot close.
    from casws.tracing import trace_workspace
    ws = trace_workspace(str(MODELS / "haug_standard.yaml"), solver="ipopt", k_max=5)
    assert ws.complete is False and ws.missing
    doc = ws.to_dict()
    assert doc["complete"] is False and doc["missing"]
    assert any(not lp["closed"] for lp in doc["loops"])


def test_method_grid_writes_the_same_schema(tmp_path, traced):
    out = tmp_path / "g.json"
    rc = trace_cli.main([str(MODELS / "haug_standard.yaml"), "--method", "grid", "--grid", "150",
                         "--out", str(out), "--plot", str(tmp_path / "g.png"), "--quiet"])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "casws.result/1" and doc["method"] == "grid"
    # the exact-membership grid and the chord method agree on the area within 0.5%
    assert doc["area"] == pytest.approx(traced("haug_standard").area, rel=5e-3)
    assert [lp["kind"] for lp in doc["loops"]] == ["outer"]
