"""Design sweeps (``casws.sweep``): a 3 x 3 sweep on two workers against the closed form of the two-leg
workspace, failed designs as rows, key and value parsing, one-line CLI errors, and the Dask path."""

from __future__ import annotations

import csv
import itertools
import json
import math
import sys

import pytest
import yaml

from casws import sweep as sweep_cli
from casws.errors import ModelError
from casws.result import Workspace
from casws.sweep import SweepError, parse_vary, run_sweep

from conftest import MODELS

TWO_LEG = MODELS / "two_leg_L1.yaml"      # annuli about A = (0, 0) and B = (4, 0); l1, l2 in [2.25, 3.25], [2.25, 3.75]
#: Traced chord polygons against the exact area: measured 1.7e-4 at most on the 3 x 3 sweep.
AREA_RTOL = 1e-3
COLUMNS = ["area", "components", "voids", "complete", "seconds", "subproblems", "failures", "error"]


def _lens(a, b, d):
    """Area of the intersection of discs of radii a and b whose centres are d apart."""
    if d >= a + b:
        return 0.0
    if d <= abs(a - b):
        return math.pi * min(a, b) ** 2
    alpha = math.acos((d * d + a * a - b * b) / (2 * d * a))
    beta = math.acos((d * d + b * b - a * a) / (2 * d * b))
    return a * a * alpha + b * b * beta - 0.5 * math.sqrt((-d + a + b) * (d + a - b) * (d - a + b) * (d + a + b))


def annuli_area(r1, R1, r2, R2, d=4.0):
    """Area of the intersection of annuli r1 <= |P - A| <= R1 and r2 <= |P - B| <= R2, |AB| = d
    (inclusion-exclusion over the four discs)."""
    return _lens(R1, R2, d) - _lens(r1, R2, d) - _lens(R1, r2, d) + _lens(r1, r2, d)


def _rows(path):
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return reader.fieldnames, list(reader)


def test_sweep_3x3_two_workers_against_closed_form(tmp_path, capsys):
    out = tmp_path / "out"
    rc = sweep_cli.main([str(TWO_LEG), "--vary", "l1.max=-25%,0,+25%", "--vary", "l2.max=-25%,0,+25%",
                         "--workers", "2", "--out", str(out), "--quiet"])
    assert rc == 0
    assert capsys.readouterr() == ("", "")                  # --quiet: no progress, no summary
    fields, rows = _rows(out / "sweep.csv")
    assert fields == ["design", "l1.max", "l2.max"] + COLUMNS
    assert len(rows) == 9
    # Product order, the first key slowest; values nominal * (0.75, 1, 1.25).
    for row, (i, j) in zip(rows, itertools.product(range(3), range(3))):
        R1, R2 = 3.25 * (0.75, 1, 1.25)[i], 3.75 * (0.75, 1, 1.25)[j]
        assert int(row["design"]) == 3 * i + j
        assert float(row["l1.max"]) == pytest.approx(R1, rel=1e-9)
        assert float(row["l2.max"]) == pytest.approx(R2, rel=1e-9)
        assert float(row["area"]) == pytest.approx(annuli_area(2.25, R1, 2.25, R2), rel=AREA_RTOL)
        # By hand: no point of the x-axis is in both annuli, so there are two mirror-image lobes.
        assert (row["components"], row["voids"], row["complete"], row["error"]) == ("2", "0", "true", "")
        assert float(row["seconds"]) > 0 and int(row["subproblems"]) > 0 and int(row["failures"]) >= 0
        ws = Workspace.from_json(out / "designs" / f"design_{3 * i + j:03d}.json")
        assert ws.complete and ws.area == pytest.approx(float(row["area"]), rel=1e-9)
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["schema"] == "casws.sweep/1" and doc["complete"] is True and doc["figure"] == "sweep.png"
    assert [v["key"] for v in doc["vary"]] == ["l1.max", "l2.max"]
    assert doc["vary"][0]["path"] == ["legs", 0, "max"] and doc["vary"][0]["labels"] == ["-25%", "0", "+25%"]
    assert len(doc["designs"]) == 9
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_failed_designs_are_rows(tmp_path, capsys):
    out = tmp_path / "out"
    rc = sweep_cli.main([str(TWO_LEG), "--vary", "l1.min=0,=3.5", "--vary", "base.B.x=0,=10",
                         "--workers", "1", "--out", str(out)])
    assert rc == 1                                           # not every design completed
    _, rows = _rows(out / "sweep.csv")
    assert [(r["l1.min"], r["base.B.x"]) for r in rows] == [("2.25", "4"), ("2.25", "10"), ("3.5", "4"),
                                                             ("3.5", "10")]
    assert rows[0]["complete"] == "true" and rows[0]["error"] == ""
    assert float(rows[0]["area"]) == pytest.approx(annuli_area(2.25, 3.25, 2.25, 3.75), rel=AREA_RTOL)
    # B 10 from A: the annuli (outer radii 3.25 and 3.75, 3.25 + 3.75 < 10) do not meet: an empty
    # workspace, which is a complete answer (area 0), not a failure.
    assert (rows[1]["complete"], float(rows[1]["area"]), rows[1]["components"], rows[1]["error"]) == \
        ("true", 0.0, "0", "")
    assert Workspace.from_json(out / "designs" / "design_001.json").stats["empty"] == \
        "the legs' reaches do not intersect"
    for r in rows[2:]:                                       # l1.min 3.5 > l1.max 3.25
        assert r["error"] == "invalid model: legs[0]: min must be less than max, got min 3.5 >= max 3.25"
        assert (r["complete"], r["area"], r["components"]) == ("false", "", "")
    assert sorted(p.name for p in (out / "designs").iterdir()) == ["design_000.json", "design_001.json"]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("[casws sweep ") for line in err)
    assert sum("FAILED" in line for line in err) == 2
    assert (out / "sweep.png").exists()


def test_incomplete_design_never_looks_complete(tmp_path):
    # K_max = 10 chord steps cannot close a loop of this workspace (248 sub-problems when complete).
    sw = run_sweep(TWO_LEG, ["l1.max=0"], workers=1, out=tmp_path, k_max=10)
    (row,) = sw.rows
    assert not sw.complete and row["complete"] is False and row["error"].startswith("incomplete: ")
    assert "K_max = 10" in row["error"]
    doc = json.loads((tmp_path / "designs" / "design_000.incomplete.json").read_text())
    assert doc["complete"] is False
    assert not (tmp_path / "designs" / "design_000.json").exists()


def test_parse_vary_keys_and_values():
    data = yaml.safe_load((MODELS / "haug_standard.yaml").read_text())
    src = "haug_standard.yaml"
    v = parse_vary("l1.max=-25%,0,+25%,=sqrt(3)", data, src)
    assert v.path == ("legs", 0, "max") and v.nominal == 2.0
    assert v.values == pytest.approx((1.5, 2.0, 2.5, math.sqrt(3)), rel=1e-15)
    assert v.labels == ("-25%", "0", "+25%", "=sqrt(3)")
    v = parse_vary("xi2.min=+10%,=-60deg", data, src)          # xi2: platform joint of leg 2, nominal -90deg
    assert v.path == ("joint_limits", 1, "min")
    assert v.values == pytest.approx((math.radians(-99), math.radians(-60)), rel=1e-12)
    assert parse_vary("zeta3.max=0", data, src).path == ("joint_limits", 5, "max")
    assert parse_vary("base.C.x==-1.5", data, src).values == (-1.5,)
    assert parse_vary("platform.B.y==0.5", data, src).path == ("platform", "B", 1)
    v = parse_vary("legs[2].min=-10%", data, src)
    assert v.path == ("legs", 2, "min") and v.values == pytest.approx((0.9,), rel=1e-15)
    assert parse_vary(("l3.max", ["0", 1.6]), data, src).values == pytest.approx((math.sqrt(3), 1.6))


@pytest.mark.parametrize("argv, what", [
    (["--vary", "l9.max=0"], "two_leg_L1.yaml: l9.max: not a numeric parameter of the model"),
    (["--vary", "l1.max"], "two_leg_L1.yaml: l1.max: expected KEY=VALUES"),
    (["--vary", "l1.max=2.5"], "two_leg_L1.yaml: l1.max: ambiguous value '2.5'"),
    (["--vary", "l1.max=x%"], "l1.max: bad relative value 'x%'"),
    (["--vary", "l1.max==sqrt("], "l1.max: bad absolute value '=sqrt('"),
    (["--vary", "l1.max=0,"], "l1.max: empty value in the list"),
    (["--vary", "l1.max=0", "--vary", "legs[0].max=+5%"], "legs[0].max: varied twice (also as l1.max)"),
    (["--vary", "base.A.x=+10%"], "base.A.x: a relative change +10% of the nominal value 0 changes nothing"),
    (["--vary", "xi1.min=0"], "xi1.min: the model has no joint limit on leg 'l1' at the platform"),
    (["--vary", "phi.max=0"], "phi.max: the model gives no orientation limits"),
    (["--vary", "name=0"], "name: not a numeric parameter"),
    (["--vary", "l1.max=0", "--workers", "0"], "--workers: must be a positive integer, got 0"),
    (["--vary", "l1.max=0", "--workspace", "total", "--phi-range", "1", "0"], "--phi-range: MIN must be less than MAX"),
    (["--vary", "l1.max=0", "--workspace", "constant", "--phi", "x/2"], "--phi: must be an angle (radians, or with a trailing 'deg'), got 'x/2'"),
    (["--vary", "l1.max=0", "--method", "grid"], "--method: invalid choice"),
    ([], "the following arguments are required: --vary"),
])
def test_bad_input_one_line_exit_2(argv, what, tmp_path, capsys):
    try:
        rc = sweep_cli.main([str(TWO_LEG)] + argv + (["--out", str(tmp_path / "o")] if argv else []))
    except SystemExit as exc:                                # argparse's errors
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("casws: error: ") and what in lines[0], err
    assert not (tmp_path / "o").exists()


def test_library_input_errors():
    with pytest.raises(SweepError, match="unknown trace option 'k_maxx'"):
        run_sweep(TWO_LEG, ["l1.max=0"], k_maxx=3)
    with pytest.raises(SweepError, match="--solver: must be one of lfopc, ipopt"):
        run_sweep(TWO_LEG, ["l1.max=0"], solver="snopt")
    with pytest.raises(ModelError, match="two_leg_L1.yaml: --vary: give at least one KEY=VALUES"):
        run_sweep(TWO_LEG, [])


def test_bad_model_file_exit_2(tmp_path, capsys):
    assert sweep_cli.main([str(tmp_path / "none.yaml"), "--vary", "l1.max=0"]) == 2
    assert capsys.readouterr().err.strip() == f"casws: error: {tmp_path / 'none.yaml'}: (file): cannot read: " \
                                              "No such file or directory"


def test_more_than_two_keys_no_figure(tmp_path, capsys):
    # One design, invalid (l1.min > l1.max): nothing is traced.
    rc = sweep_cli.main([str(TWO_LEG), "--vary", "l1.min==3.5", "--vary", "l1.max=0", "--vary", "l2.max=0",
                         "--out", str(tmp_path)])
    assert rc == 1
    assert "no figure: 3 varied keys" in capsys.readouterr().out
    assert not (tmp_path / "sweep.png").exists()
    assert json.loads((tmp_path / "sweep.json").read_text())["figure"] is None


def test_workspace_class_forwarded(tmp_path):
    """The constant-orientation class reaches every design: the nominal design's area is the
    exact grid's (0.5%), the enlarged leg gives no less, and each lies in its maximal workspace."""
    from casws.grid import grid_workspace
    from casws.model import load_model
    maximal = run_sweep(MODELS / "haug_standard.yaml", ["l1.max=0,+25%"], workers=1)
    const = run_sweep(MODELS / "haug_standard.yaml", ["l1.max=0,+25%"], workers=1, workspace="constant", phi=0.0)
    assert const.complete and maximal.complete
    for m, c, res in zip(maximal.rows, const.rows, const.results):
        assert res["workspace"] == "constant" and res["orientation"] == {"phi": 0.0}
        assert 0 < c["area"] <= m["area"] * (1 + 1e-3)      # the constant-orientation workspace lies in the maximal
    ref = grid_workspace(load_model(MODELS / "haug_standard.yaml"), n=200, bbox="tight", workspace="constant",
                         phi=0.0)
    assert const.rows[0]["area"] == pytest.approx(ref.area, rel=5e-3)
    assert const.rows[1]["area"] >= const.rows[0]["area"] * (1 - 1e-3)


def test_workspace_class_errors_exit_2(capsys):
    assert sweep_cli.main([str(TWO_LEG), "--vary", "l1.max=0", "--workspace", "constant"]) == 2
    assert capsys.readouterr().err.strip() == "casws: error: --phi: is required for the constant workspace"


def test_dask_missing_extra_exit_2(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)   # import distributed -> ImportError
    assert sweep_cli.main([str(TWO_LEG), "--vary", "l1.max=0", "--dask", "local", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "casws: error: --dask: dask.distributed is not installed; pip install 'casws[dask]'"


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed", reason="the dask extra is not installed "
                                                            "(pip install 'casws[dask]')")
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        sw = run_sweep(TWO_LEG, ["l1.max=-25%,0,+25%"], dask=cluster.scheduler_address, out=tmp_path)
        assert "run_design" in cluster.scheduler.task_prefixes  # _run_design ran on the cluster
    assert sw.complete and len(sw.rows) == 3
    for row, f in zip(sw.rows, (0.75, 1.0, 1.25)):
        assert row["area"] == pytest.approx(annuli_area(2.25, 3.25 * f, 2.25, 3.75), rel=AREA_RTOL)
    assert len(_rows(tmp_path / "sweep.csv")[1]) == 3


def test_negative_angles_stay_values():
    from casws.errors import protect_negative_values
    argv = ["m.yaml", "--phi", "-30deg", "--phi-range", "-pi/2", "-1", "--out", "-d", "--quiet"]
    assert protect_negative_values(argv, {"--phi": 1, "--phi-range": 2}) == [
        "m.yaml", "--phi", " -30deg", "--phi-range", " -pi/2", " -1", "--out", "-d", "--quiet"]
