"""casws.gradient: the exact area gradient of traced workspaces.

Checked against closed forms (the two-leg workspaces are intersections of annuli) and against
central differences of exact-grid areas (casws.grid, an independent method).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import casws
from casws.design import Design
from casws.gradient import GradientError, area_gradient
from casws.gradient_check import grid_gradient
from casws.grid import annuli_area
from casws.result import Workspace

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"


def _arc_in_annulus(R, d, r2, R2):
    """Length of the circle |P| = R inside the annulus r2 <= |P - c| <= R2, |c| = d (both halves)."""
    # |P - c|^2 = R^2 + d^2 - 2 R d cos(t): inside for cos(t) in [(R^2 + d^2 - R2^2), (R^2 + d^2 - r2^2)] / (2 R d)
    lo = np.clip((R * R + d * d - R2 * R2) / (2 * R * d), -1, 1)
    hi = np.clip((R * R + d * d - r2 * r2) / (2 * R * d), -1, 1)
    return 2 * R * (math.acos(lo) - math.acos(hi))


@pytest.fixture(scope="module")
def two_leg():
    d = Design.from_file(MODELS / "two_leg_L1.yaml", ["l1.max", "l2.max", "l1.min", "l2.min", "base.B.x"])
    return d, {(m, s): casws.trace_workspace(d.model, m, s) for m, s in (("chord", "lfopc"), ("ray", "ipopt"))}


def test_two_leg_leg_limits_are_arc_lengths(two_leg):
    """dA/d(l_i.max) is the length of the arcs where l_i.max is active, dA/d(l_i.min) minus it (closed
    forms by hand): within 1e-4 relative (measured: 1e-9, the trace's boundary points are exact
    and the 3-point rule on the circular arcs is exact to the polish tolerance)."""
    d, traces = two_leg
    r1, R1, r2, R2 = 2.25, 3.25, 2.25, 3.75
    D = 4.0
    expect = {"l1.max": _arc_in_annulus(R1, D, r2, R2), "l2.max": _arc_in_annulus(R2, D, r1, R1),
              "l1.min": -_arc_in_annulus(r1, D, r2, R2), "l2.min": -_arc_in_annulus(r2, D, r1, R1)}
    for ws in traces.values():
        assert ws.complete
        g = ws.area_gradient(d, details=True)
        assert g.stats["simpson"] == g.stats["segments"] and g.stats["outward_mismatch"] == 0
        for key, val in expect.items():
            assert g.gradient[key] == pytest.approx(val, rel=1e-4), key


def test_two_leg_base_coordinate_against_closed_form(two_leg):
    """dA/d(base.B.x) against central differences of annuli_area (1e-6 steps): a net of arcs of both
    signs, 1e-4 relative (measured 1.2e-7)."""
    d, traces = two_leg

    def area(t):
        return annuli_area(t[2], t[0], t[3], t[1], t[4])
    k = d.keys.index("base.B.x")
    th = d.theta.copy()
    h = 1e-6
    tp, tm = th.copy(), th.copy()
    tp[k] += h
    tm[k] -= h
    fd = (area(tp) - area(tm)) / (2 * h)
    for ws in traces.values():
        assert area_gradient(ws, d).gradient["base.B.x"] == pytest.approx(fd, rel=1e-4)


def test_merlet_against_grid_differences():
    """merlet_M3_centroid, four kinds of parameter, against central differences of exact-grid areas
    (n = 300, steps of 1%): within 1% (the issue's bound).  At n = 800 and 0.5% steps the largest
    difference over nine parameters is 3.2e-4 with both methods and both solvers
    (scripts/BENCHMARKS.md); at this size the grid's own error is the larger part."""
    d = Design.from_file(MODELS / "merlet_M3_centroid.yaml", ["triangle.r1", "triangle.mu", "l2.min", "base.F.y"])
    ws = casws.trace_workspace(d.model, "chord", "lfopc")
    g = ws.area_gradient(d)
    with pytest.warns(UserWarning):                    # the stepped triangles' r2 mismatch (0.5%)
        fd = grid_gradient(d, n=300, rel_step=1e-2)
    for key in d.keys:
        assert g[key] == pytest.approx(fd[key]["fd"], rel=1e-2), key


#: Haug's platform with some joint limits tightened so that they bound the workspace, at values that
#: make no corner degenerate.  (At +-45deg on every joint, seven constraints meet at (1, 1) and the
#: area is not differentiable in zeta1.min: one-sided differences -0.89 and -0.76.)
HAUG_LIMITS = {("l1", "platform"): ("-50deg", "90deg"), ("l2", "platform"): ("-90deg", "55deg"),
               ("l3", "platform"): ("-90deg", "90deg"), ("l1", "base"): ("-40deg", "90deg"),
               ("l2", "base"): ("-90deg", "43deg"), ("l3", "base"): ("-90deg", "90deg")}


def haug_variant(keys):
    data = yaml.safe_load((MODELS / "haug_standard.yaml").read_text())
    for jl in data["joint_limits"]:
        jl["min"], jl["max"] = HAUG_LIMITS[jl["leg"], jl["at"]]
    return Design(data, keys, source="haug-joint-limits")


def test_haug_joint_limits_against_grid_differences():
    """Three joint limits and a leg limit that bound the workspace of the Haug variant, against
    central differences of grid areas (n = 200, steps of 1%): within 1% (measured at n = 300:
    1.5e-3 at most, on xi2.max)."""
    d = haug_variant(["zeta1.min", "xi2.max", "zeta2.max", "l3.min"])
    ws = casws.trace_workspace(d.model, "chord", "ipopt")
    g = ws.area_gradient(d)
    assert all(abs(v) > 0.05 for v in g.values())     # all four bound the workspace
    fd = grid_gradient(d, n=200, rel_step=1e-2)
    for key in d.keys:
        assert g[key] == pytest.approx(fd[key]["fd"], rel=1e-2), key


def test_constant_class_against_grid_differences():
    """The constant-orientation class (phi fixed: dg/dtheta / |grad g| at PHI) of merlet_M3_centroid at
    -45deg against grid differences of the same class (n = 600): within 1%.  The area is strongly
    curved in l3.min here (one-sided differences with 1% steps: -3.23 and -2.34), so the steps are
    0.25%: the central difference then converges to the gradient (-2.820 at 0.5%, -2.829 at 0.25%,
    gradient -2.831)."""
    d = Design.from_file(MODELS / "merlet_M3_centroid.yaml", ["l1.max", "l3.min", "base.E.x"])
    phi = math.radians(-45)
    ws = casws.trace_workspace(d.model, "chord", "lfopc", workspace="constant", phi=phi)
    g = ws.area_gradient(d)
    fd = grid_gradient(d, n=600, rel_step=2.5e-3, workspace="constant", phi=phi)
    for key in d.keys:
        assert g[key] == pytest.approx(fd[key]["fd"], rel=1e-2), key


def test_errors_and_json(tmp_path):
    d = Design.from_file(MODELS / "two_leg_L1.yaml", ["l1.max"])
    ws = casws.trace_workspace(d.model, "chord", "lfopc")
    ws.gradient = ws.area_gradient(d)
    ws.to_json(tmp_path / "w.json")
    back = Workspace.from_json(tmp_path / "w.json")
    assert back.gradient == pytest.approx(ws.gradient)
    assert "gradient" not in Workspace.from_dict({**ws.to_dict(), "gradient": None}).to_dict()
    partial = Workspace.from_dict({**ws.to_dict(), "complete": False, "missing": ["a part"]})
    with pytest.raises(GradientError, match="incomplete"):
        partial.area_gradient(d)
    other = Design.from_file(MODELS / "two_leg_L2.yaml", ["l1.max"])
    with pytest.raises(GradientError, match="model"):
        ws.area_gradient(other)
    with pytest.raises(TypeError, match="Design"):
        ws.area_gradient(["l1.max"])


def test_trace_cli_gradient(tmp_path, capsys):
    from casws.trace import main
    out = tmp_path / "w.json"
    model = str(MODELS / "two_leg_L1.yaml")
    assert main([model, "--gradient", "l1.max,l2.min", "--out", str(out), "--plot", str(tmp_path / "w.png"),
                 "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert set(doc["gradient"]) == {"l1.max", "l2.min"}
    assert doc["gradient"]["l1.max"] == pytest.approx(_arc_in_annulus(3.25, 4.0, 2.25, 3.75), rel=1e-4)
    capsys.readouterr()
    for bad, what in ((["--gradient", "l1.maxx"], "l1.maxx: not a numeric parameter"),
                      (["--gradient", "l1.max", "--method", "grid"], "--gradient: needs a traced result")):
        assert main([model, *bad, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and what in err
