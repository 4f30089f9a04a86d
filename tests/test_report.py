"""``python -m casws.report`` on a small model: report.md and report.json parsed and checked."""

from __future__ import annotations

import json

import numpy as np
import pytest

from casws import report
from casws.grid import annuli_area


def test_report_two_leg_L3(tmp_path):
    rc = report.main(["--out", str(tmp_path), "--models", "two_leg_L3", "--grid", "200"])
    assert rc == 0
    doc = json.loads((tmp_path / "report.json").read_text())
    assert [d["model"] for d in doc] == ["two_leg_L3"]
    grid = doc[0]["grid"]
    exact = annuli_area(1.75, 3.25, 1.75, 3.75, 4.0)
    assert grid["area"] == pytest.approx(exact, rel=2e-3)
    runs = {(r["method"], r["solver"]): r for r in doc[0]["runs"]}
    assert set(runs) == {("chord", "lfopc"), ("chord", "ipopt"), ("ray", "lfopc"), ("ray", "ipopt")}
    for r in runs.values():
        assert r["complete"] and r["components"] == 1 and r["voids"] == 0
        assert abs(r["area_diff_rel"]) < 5e-3
        assert r["area"] == pytest.approx(exact, rel=5e-3)
        # both directions of the Hausdorff distance: within 1% of the diameter
        assert r["hausdorff_traced_to_grid"] <= 1e-2 * r["diameter"]
        assert r["hausdorff_grid_to_traced"] <= 1e-2 * r["diameter"]
    md = (tmp_path / "report.md").read_text()
    assert "## two_leg_L3" in md and md.count("| chord |") == 2 and md.count("| ray |") == 2
    assert (tmp_path / "two_leg_L3.png").read_bytes()[:4] == b"\x89PNG"


def test_directed_hausdorff_hand_values():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    # a point 0.5 above the top edge, and the square's own vertices (distance 0)
    assert report.directed_hausdorff([[0.5, 1.5]], [(square, True)]) == pytest.approx(0.5)
    assert report.directed_hausdorff(square, [(square, True)]) == pytest.approx(0.0)
    # an open polyline lacks the closing edge (0,1)-(0,0): the nearest points are the corners
    assert report.directed_hausdorff([[-0.25, 0.5]], [(square, False)]) == pytest.approx(np.hypot(0.25, 0.5))


def test_report_models_in_parallel_keep_their_order(tmp_path):
    """Two worker processes: the sections come in the order asked, each with its own numbers."""
    rc = report.main(["--out", str(tmp_path), "--models", "two_leg_L3", "two_leg_L1", "--grid", "150",
                      "--workers", "2"])
    assert rc == 0
    doc = json.loads((tmp_path / "report.json").read_text())
    assert [d["model"] for d in doc] == ["two_leg_L3", "two_leg_L1"]
    exact = {"two_leg_L3": annuli_area(1.75, 3.25, 1.75, 3.75, 4.0),
             "two_leg_L1": annuli_area(2.25, 3.25, 2.25, 3.75, 4.0)}
    for d in doc:
        for r in d["runs"]:
            assert r["complete"] and r["area"] == pytest.approx(exact[d["model"]], rel=5e-3)
    md = (tmp_path / "report.md").read_text()
    assert md.index("## two_leg_L3") < md.index("## two_leg_L1")


def test_report_bad_workers_one_line(tmp_path, capsys):
    assert report.main(["--out", str(tmp_path), "--models", "two_leg_L3", "--workers", "0"]) == 2
    assert capsys.readouterr().err.strip() == "casws: error: --workers: must be a positive integer, got 0"
