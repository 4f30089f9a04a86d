"""Tracing spatial planes (issue 24): the Nategh-Agheli hexapod's slices and orientation
workspaces, judged by the independent scan-line grid of tests/spatial_reference.py; the result
document, the figure, the command line and its errors.

The judgement (:func:`spatial_reference.judge`): complete; the area within 0.5% of the grid's;
every traced point within 1e-6 of the grid boundary's diameter D of the boundary (the reference
sees members and non-members within that radius); every grid boundary point within 1% of D of
the traced loops.  The full matrix (more heights, orientations, both methods and solvers) is
``scripts/campaign.py --spatial`` and scripts/BENCHMARKS.md.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import casws
from casws.model import load_model
from casws.tracing import spatial_plane
from spatial_reference import judge

MODELS = Path(__file__).resolve().parents[1] / "models"


def load(stem):
    return load_model(MODELS / f"{stem}.yaml")


CASES = [
    ("nategh_agheli_hexapod", {"z": 650.0}, "chord", "lfopc"),
    ("nategh_agheli_hexapod", {"z": 580.0}, "ray", "lfopc"),             # 2 components, a void
    ("nategh_agheli_hexapod", {"z": 900.0, "orientation": (0.0, 0.25, 0.0)}, "chord", "ipopt"),
    ("nategh_agheli_interference", {"z": 700.0, "orientation": (0.0, 0.0, 0.3)}, "chord", "lfopc"),
    ("nategh_agheli_cones", {"z": 650.0}, "ray", "ipopt"),
    ("nategh_agheli_hexapod", {"position": (0.0, 0.0, 1000.0)}, "chord", "lfopc"),      # 4 components
    ("nategh_agheli_hexapod", {"position": (0.0, 150.0, 1000.0), "yaw": 0.3}, "ray", "lfopc"),
]


@pytest.mark.parametrize("stem, plane, method, solver", CASES,
                         ids=[f"{c[0][15:] or 'hexapod'}-{'-'.join(map(str, c[1].values()))}-{c[2]}-{c[3]}"
                              for c in CASES])
def test_planes_against_the_grid(stem, plane, method, solver):
    """Complete, and exact by the three measures of the module docstring (the grid: 200 rows of
    400 samples, crossings bisected to 1e-12 of the box; with interference, whose reference
    distances are slow, 100 rows of 250)."""
    model = load(stem)
    ws = casws.trace_workspace(model, method=method, solver=solver, **plane)
    pl = spatial_plane(model, **plane)
    rows, samples = (100, 250) if model.pairs else (200, 400)
    j = judge(ws, model, pl.kind, pl.fixed_values, pl.bbox(0.05), rows=rows, samples=samples)
    assert j["complete"], ws.missing
    assert j["area_error"] <= 5e-3 and j["off"] == 0 and j["coverage"] <= 1e-2, j
    assert ws.slice == pl.slice_record and ws.workspace == pl.kind and ws.stats["subproblems"] > 0


def test_a_slice_by_hand():
    """At z = 1000 with R = I the slice is the intersection of six discs of radius
    sqrt(1100^2 - 1000^2) = 458.26 about b_i - p_i (the inner spheres do not reach: z > l_min);
    each traced point lies on one of those circles (the active leg), to 1e-6 of its radius, and
    every point's leg lengths are |P + p_i - b_i|."""
    model = load("nategh_agheli_hexapod")
    ws = casws.trace_workspace(model, z=1000.0)
    r = math.sqrt(1100.0 ** 2 - 1000.0 ** 2)
    assert ws.complete and ws.n_components == 1 and ws.n_voids == 0
    for p in ws.loops[0].points:
        for k, leg in enumerate(model.legs):
            d = np.array([p.x, p.y, 1000.0]) + np.array(leg.platform_xyz) - np.array(leg.base_xyz)
            assert p.legs[k] == pytest.approx(float(np.linalg.norm(d)), abs=1e-9)
            if f"{leg.name}.max" in p.active:
                c = np.array(leg.base_xyz[:2]) - np.array(leg.platform_xyz[:2])
                assert abs(math.hypot(p.x - c[0], p.y - c[1]) - r) <= 1e-6 * r
        assert p.active and all(n.endswith(".max") for n in p.active)
    bif = ws.bifurcation_points
    assert len(bif) >= 3 and all(p.label.count("1") == 2 and len(p.active) == 2 for p in bif)


def test_the_result_document(tmp_path, validate):
    """The orientation plane's document has points {roll, pitch} (no x, y, phi), slice {position,
    yaw}, workspace orientation; it follows casws.result/1 and reads back to the same loops and
    area; a slice's has points {x, y, phi: null} and its base joints projected."""
    model = load("nategh_agheli_cones")
    ws = casws.trace_workspace(model, position=(0.0, 0.0, 800.0), yaw=0.1)
    doc = ws.to_dict()
    validate(doc)
    assert doc["workspace"] == "orientation" and doc["slice"] == {"position": [0.0, 0.0, 800.0], "yaw": 0.1}
    p = doc["loops"][0]["points"][0]
    assert {"roll", "pitch", "legs", "active"} <= set(p) and not {"x", "y", "phi"} & set(p)
    ws.to_json(tmp_path / "o.json")
    back = casws.Workspace.from_json(tmp_path / "o.json")
    assert back.area == pytest.approx(ws.area, rel=1e-12) and back.coords == ("roll", "pitch")
    assert back.slice == doc["slice"] and back.units == ("angle", "angle")
    sl = casws.trace_workspace(model, z=650.0).to_dict()
    validate(sl)
    assert sl["slice"] == {"z": 650.0, "orientation": [0.0, 0.0, 0.0]} and sl["workspace"] == "slice"
    assert sl["loops"][0]["points"][0]["phi"] is None and sl["base"]["B1"] == [305.4001, 111.1565]
    bad = dict(doc, loops=[{"component": 0, "kind": "outer", "closed": True, "points": [dict(p, x=1.0)]}])
    with pytest.raises(casws.ModelError, match=r"loops\[0\]\.points\[0\]\.x: unknown key"):
        casws.Workspace.from_dict(bad)


def test_an_empty_slice_is_proven(tmp_path, capsys):
    """z = 2000: no leg reaches (l_max = 1100): an empty result, complete, exit 0, saying why."""
    from casws.trace import main
    out = tmp_path / "w.json"
    assert main([str(MODELS / "nategh_agheli_hexapod.yaml"), "--z", "2000", "--out", str(out), "--plot",
                 str(tmp_path / "w.png"), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert doc["complete"] and doc["area"] == 0 and "no leg reaches z = 2000" in doc["stats"]["empty"]


def test_the_figure_of_a_slice(tmp_path):
    """Axis labels, the slice in the title, the base joints projected (six markers)."""
    model = load("nategh_agheli_hexapod")
    ws = casws.trace_workspace(model, z=800.0, orientation=(0.0, 0.0, 0.2))
    ax = ws.plot()
    assert ax.get_xlabel() == "x" and ax.get_ylabel() == "y"
    assert "slice z = 800, orientation (0, 0, 11.46) deg" in ax.get_title()
    texts = {t.get_text() for t in ax.texts}
    assert {f"B{k}" for k in range(1, 7)} <= texts
    ow = casws.trace_workspace(model, position=(0.0, 150.0, 1000.0))
    ax = ow.plot()
    assert ax.get_xlabel() == "roll (rad)" and "rad^2" in ax.get_title() and not any(t.startswith("B") for t in
                                                                                     (x.get_text() for x in ax.texts))
    ws.save_plot(tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 1000


@pytest.mark.parametrize("model, args, fragment", [
    ("haug_standard", ["--z", "3"], "haug_standard.yaml: --z: slices and orientation workspaces are for spatial"),
    ("nategh_agheli_hexapod", [], "nategh-agheli-hexapod is a spatial model, traced one plane at a time"),
    ("nategh_agheli_hexapod", ["--z", "800", "--position", "0", "0", "900"], "--z and --position:"),
    ("nategh_agheli_hexapod", ["--orientation", "0", "0", "0"], "--orientation: the orientation of a slice"),
    ("nategh_agheli_hexapod", ["--position", "0", "0", "900", "--orientation", "0", "0", "0"], "--orientation:"),
    ("nategh_agheli_hexapod", ["--yaw", "0.1"], "--yaw: the yaw of an orientation workspace"),
    ("nategh_agheli_hexapod", ["--z", "8oo"], "--z: must be a number, got '8oo'"),
    ("nategh_agheli_hexapod", ["--z", "800", "--orientation", "0", "x", "0"], "--orientation: must be an angle"),
    ("nategh_agheli_hexapod", ["--z", "800", "--gradient", "l1.max"], "--gradient: for planar models"),
    ("nategh_agheli_hexapod", ["--z", "800", "--method", "grid"], "--method grid: for planar models"),
    ("nategh_agheli_hexapod", ["--z", "800", "--workspace", "constant", "--phi", "0"], "--workspace: for planar"),
])
def test_bad_plane_options_are_one_line(model, args, fragment, capsys, tmp_path):
    from casws.trace import main
    assert main([str(MODELS / f"{model}.yaml"), *args, "--out", str(tmp_path / "w.json"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("casws: error: ") and "\n" not in err and fragment in err, err


def test_trace_workspace_refuses_what_does_not_fit():
    with pytest.raises(ValueError, match="for spatial models"):
        casws.trace_workspace(MODELS / "haug_standard.yaml", z=1.0)
    with pytest.raises(ValueError, match="one plane at a time"):
        casws.trace_workspace(MODELS / "nategh_agheli_hexapod.yaml")
    with pytest.raises(ValueError, match="no workspace classes"):
        casws.trace_workspace(MODELS / "nategh_agheli_hexapod.yaml", workspace="constant", phi=0.0, z=800.0)
    with pytest.raises(ValueError, match="finite numbers"):
        casws.trace_workspace(MODELS / "nategh_agheli_hexapod.yaml", z=float("nan"))


def test_a_set_that_wraps_round_the_torus_is_not_complete():
    """At (0, 0, 800) every orientation is reachable (the legs stay within [738, 988] mm whatever
    R): no window holds the set, and the result says so."""
    ws = casws.trace_workspace(MODELS / "nategh_agheli_hexapod.yaml", position=(0.0, 0.0, 800.0))
    assert not ws.complete and any("wrap" in m for m in ws.missing)
