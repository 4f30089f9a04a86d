"""The workspace classes (casws.workspaces): each class traced by the chord method against the
exact grid reference (casws.grid), nesting, a closed form, the derived models, the result
records and the command-line errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import casws
from casws import trace as trace_cli
from casws.grid import class_membership
from casws.model import load_model
from casws.result import Workspace
from casws.workspaces import check_spec

from conftest import MODELS

D = math.radians
#: Per model: PHI of the constant class and [MIN, MAX] of the inclusive and total classes
#: (M3: about the orientation of its largest constant-orientation workspace).
CASES = {"haug_standard": (0.0, (D(-10), D(10))), "merlet_M3_centroid": (D(40), (D(30), D(50)))}
AREA_TOL = 5e-3


def _spec(stem, workspace):
    phi, rng = CASES[stem]
    return {"constant": {"phi": phi}, "inclusive": {"phi_range": rng}, "total": {"phi_range": rng},
            "dextrous": {}, "maximal": {}}[workspace]


@pytest.mark.parametrize("stem", sorted(CASES))
@pytest.mark.parametrize("workspace", ["constant", "inclusive", "total"])
def test_class_area_against_grid(stem, workspace, traced_class, grid_class):
    """Area within 0.5% of the exact grid, same components and voids, complete."""
    ws = traced_class(stem, workspace, **_spec(stem, workspace))
    ref = grid_class(stem, workspace, **_spec(stem, workspace))
    assert ws.complete, ws.missing
    assert ref.area > 0
    assert ws.area == pytest.approx(ref.area, rel=AREA_TOL)
    assert (ws.n_components, ws.n_voids) == (ref.n_components, ref.n_voids)
    assert ws.workspace == workspace


@pytest.mark.parametrize("solver", ["lfopc", "ipopt"])
@pytest.mark.parametrize("workspace", ["constant", "inclusive", "total"])
def test_class_by_ray_method_both_solvers(workspace, solver, traced_class, grid_class):
    """The classes are derived models, so the modified ray method traces them too: haug_standard,
    both solvers, area within 0.5% of the exact grid of the class."""
    ws = traced_class("haug_standard", workspace, method="ray", solver=solver, **_spec("haug_standard", workspace))
    ref = grid_class("haug_standard", workspace, **_spec("haug_standard", workspace))
    assert ws.complete, ws.missing
    assert ws.workspace == workspace and ws.method == "ray" and ws.solver == solver
    assert (ws.n_components, ws.n_voids) == (ref.n_components, ref.n_voids)
    assert ws.area == pytest.approx(ref.area, rel=AREA_TOL)


@pytest.mark.parametrize("stem", sorted(CASES))
def test_dextrous_is_proven_empty(stem, traced_class, grid_class):
    """Neither model keeps leg 1 within its limits over a full turn: empty, complete, and the grid agrees."""
    ws = traced_class(stem, "dextrous")
    assert ws.complete and ws.loops == [] and ws.area == 0.0
    assert "leg l1" in ws.stats["empty"]
    assert grid_class(stem, "dextrous", n=80).area == 0.0


def test_dextrous_small_platform_closed_form(traced_class, grid_class):
    """A non-empty dextrous workspace: with leg-length limits only and every platform joint
    r = 0.25 from P, leg i keeps its length within [min, max] over a full turn exactly when
    min + r <= |P - base_i| <= max - r, so the workspace is an intersection of three annuli.
    Traced (72 orientations, then refined) against the grid's exact class (area 0.5%) and
    against those circles (every point within 1e-4 of the diameter of one of them)."""
    ws = traced_class("small_platform", "dextrous")
    ref = grid_class("small_platform", "dextrous", n=300)
    assert ws.complete, ws.missing
    assert ws.n_components == ref.n_components == 1 and ws.n_voids == ref.n_voids == 0
    assert ws.area == pytest.approx(ref.area, rel=AREA_TOL)
    model = load_model(MODELS / "small_platform.yaml")
    base = np.array([leg.base_xy for leg in model.legs])
    r = 0.25
    xy = np.vstack([lp.xy for lp in ws.loops])
    d = np.stack([np.hypot(*(xy - b).T) for b in base], axis=1)
    lo = np.array([leg.min for leg in model.legs]) + r
    hi = np.array([leg.max for leg in model.legs]) - r
    on_circle = np.min(np.abs(np.concatenate([d - lo, d - hi], axis=1)), axis=1)
    assert on_circle.max() <= 1e-4 * ws.diameter
    assert np.all(d >= lo - 1e-6) and np.all(d <= hi + 1e-6)
    assert class_membership(model, xy[:, 0], xy[:, 1], "dextrous", tol=1e-6 * ws.diameter).all()


@pytest.mark.parametrize("stem", sorted(CASES))
def test_traced_points_exact_membership_and_nesting(stem, traced_class):
    """Every traced boundary point of a class is (within 1e-6 of the diameter) a member of its class by
    the exact test, and of every larger class: total within constant (PHI in the range) within
    inclusive within maximal; the areas are ordered likewise."""
    m = load_model(MODELS / f"{stem}.yaml")
    phi, rng = CASES[stem]
    order = [("total", {"phi_range": rng}), ("constant", {"phi": phi}), ("inclusive", {"phi_range": rng}),
             ("maximal", {})]
    areas = []
    for i, (kind, kw) in enumerate(order):
        ws = traced_class(stem, kind, **kw)
        xy = np.vstack([lp.xy for lp in ws.loops])
        tol = 1e-6 * ws.diameter
        for bigger, bkw in order[i:]:
            assert class_membership(m, xy[:, 0], xy[:, 1], bigger, tol=tol, **bkw).all(), (kind, bigger)
        areas.append(ws.area)
    assert areas == sorted(areas) and areas[0] > 0
    # and points just outside the total boundary are outside the total class
    ws = traced_class(stem, "total", phi_range=rng)
    for lp in ws.loops:
        xy = lp.xy
        d = np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)
        out = xy + 1e-3 * ws.diameter * np.column_stack([d[:, 1], -d[:, 0]]) / np.hypot(*d.T)[:, None]
        assert not class_membership(m, out[:, 0], out[:, 1], "total", phi_range=rng).any()


def _annuli_upper_area(annuli, n=200001):
    """Area of the intersection of annuli (cx, r, R), centres on the x-axis, in y >= 0, by slices:
    at height y each annulus is one or two x-intervals, their intersection has an exact length;
    the lengths are integrated over y by Simpson's rule."""
    ys = np.linspace(0.0, min(R for _, _, R in annuli), n)
    total = np.zeros(n)
    for k, y in enumerate(ys):
        sets = []
        for cx, r, R in annuli:
            w = math.sqrt(max(R * R - y * y, 0.0))
            if y >= r:
                sets.append([(cx - w, cx + w)])
            else:
                v = math.sqrt(r * r - y * y)
                sets.append([(cx - w, cx - v), (cx + v, cx + w)])
        cur = sets[0]
        for s in sets[1:]:
            cur = [(max(a, c), min(b, d)) for a, b in cur for c, d in s if min(b, d) > max(a, c)]
        total[k] = sum(b - a for a, b in cur)
    h = ys[1] - ys[0]
    return h / 3 * (total[0] + total[-1] + 4 * total[1:-1:2].sum() + 2 * total[2:-1:2].sum())


def test_constant_haug_closed_form(traced_class, grid_class):
    """haug_standard at phi = 0: leg i needs |P - (b_i - p_i)| in [l_min, l_max] (4.15), and the joint
    limits of +-90deg at both ends say every leg points upwards, y_P >= 0 (the joints lie on the
    x-axis).  So the workspace is three annuli centred at (0, 0), (2, 0), (1, 0) cut by the x-axis."""
    exact = _annuli_upper_area([(0.0, math.sqrt(2), 2.0), (2.0, math.sqrt(2), 2.0), (1.0, 1.0, math.sqrt(3))])
    assert grid_class("haug_standard", "constant", phi=0.0).area == pytest.approx(exact, rel=5e-4)
    ws = traced_class("haug_standard", "constant", phi=0.0)
    assert ws.area == pytest.approx(exact, rel=AREA_TOL)
    for p in (q for lp in ws.loops for q in lp.points):
        assert p.phi == 0.0 and p.y >= -1e-9


def test_points_record_orientation(traced_class, tmp_path):
    """constant: phi = PHI; total: the worst phi of the range, at which an active constraint is at its
    limit; the legs are the model's at (x, y, phi); the JSON records the class and the orientation."""
    m = load_model(MODELS / "merlet_M3_centroid.yaml")
    phi, rng = CASES["merlet_M3_centroid"]
    ws = traced_class("merlet_M3_centroid", "total", phi_range=rng)
    pts = [p for lp in ws.loops for p in lp.points]
    assert all(rng[0] - 1e-12 <= p.phi <= rng[1] + 1e-12 for p in pts)
    inner = [p for p in pts if not p.bifurcation][:40]
    for p in inner:
        assert np.allclose(p.legs, m.legs_at(p.x, p.y, p.phi), atol=1e-9)
        marg = m.margins_at(p.x, p.y, p.phi)
        assert p.active and min(abs(marg[a]) for a in p.active) < 1e-5
    path = tmp_path / "t.json"
    ws.to_json(path)
    doc = json.loads(path.read_text())
    assert doc["workspace"] == "total" and doc["orientation"] == {"phi_range": list(rng)}
    back = Workspace.from_json(path)
    assert back.orientation == {"phi_range": list(rng)} and back.area == pytest.approx(ws.area, rel=1e-12)
    c = traced_class("merlet_M3_centroid", "constant", phi=phi)
    assert {p.phi for lp in c.loops for p in lp.points} == {phi}
    assert c.to_dict()["orientation"] == {"phi": phi}
    assert "constant, phi = 40 deg" in c.workspace_title


def test_constant_outside_orientation_limits_is_empty(model_writer):
    """PHI outside the orientation limits (2.3): an empty, complete result without a trace."""
    m = load_model(model_writer.good())
    ws = casws.trace_workspace(m, workspace="constant", phi=D(120))
    assert ws.complete and ws.area == 0.0 and ws.loops == [] and "orientation limits" in ws.stats["empty"]
    assert not class_membership(m, np.array([0.5]), np.array([1.2]), "constant", phi=D(120)).any()


def test_model_without_orientation_every_class_is_maximal(traced, traced_class):
    """two_leg_L3 has no orientation coordinate: the configuration does not depend on phi."""
    ws = traced_class("two_leg_L3", "total", phi_range=(D(-20), D(20)), solver="ipopt")
    assert ws.complete and ws.workspace == "total"
    assert ws.area == pytest.approx(traced("two_leg_L3").area, rel=1e-12)


@pytest.mark.parametrize("kw, what", [
    ({"workspace": "constant"}, "phi: is required"),
    ({"workspace": "total"}, "phi_range: is required"),
    ({"workspace": "maximal", "phi": 0.1}, "phi: only the constant"),
    ({"workspace": "dextrous", "phi_range": (0, 1)}, "phi_range: only the inclusive and total"),
    ({"workspace": "inclusive", "phi_range": (0.5, 0.2)}, "MIN must be less than MAX"),
    ({"workspace": "constant", "phi": 4.0}, "[-180deg, 180deg]"),
    ({"workspace": "tilted"}, "workspace: must be one of"),
])
def test_check_spec_errors(kw, what):
    with pytest.raises(ValueError) as exc:
        check_spec(**kw)
    assert what in str(exc.value)


@pytest.mark.parametrize("argv, what", [
    (["--workspace", "constant"], "--phi: is required for the constant workspace"),
    (["--workspace", "total", "--phi-range", "10deg", "-10deg"], "--phi-range: MIN must be less than MAX"),
    (["--phi", "0"], "--phi: only the constant workspace"),
    (["--workspace", "constant", "--phi", "10deg", "--phi-range", "-1", "1"], "--phi-range: only the inclusive"),
    (["--workspace", "dextrous", "--phi-range", "-pi/2", "1"], "--phi-range: only the inclusive"),
    (["--workspace", "constant", "--phi", "200deg"], "--phi: must be an angle in [-180deg, 180deg]"),
    (["--workspace", "constant", "--phi", "x"], "--phi: must be an angle"),
    (["--workspace", "inclusive"], "--phi-range: is required"),
    (["--workspace", "sideways"], "--workspace: invalid choice"),
])
def test_cli_class_errors_one_line_exit_2(argv, what, capsys):
    with pytest.raises(SystemExit) as exc:       # argparse's own errors exit from inside main
        raise SystemExit(trace_cli.main(argv + ["--quiet"]))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("casws: error: ") and what in lines[0], err


def test_cli_constant_and_grid(tmp_path, capsys):
    """A class through the command line, traced and by the grid, with negative angles in degrees."""
    docs = {}
    for method in ("chord", "grid"):
        out = tmp_path / f"{method}.json"
        rc = trace_cli.main([str(MODELS / "haug_standard.yaml"), "--workspace", "constant", "--phi", "-5deg",
                             "--method", method, "--grid", "150", "--out", str(out),
                             "--plot", str(tmp_path / f"{method}.png")])
        assert rc == 0
        docs[method] = json.loads(out.read_text())
        assert docs[method]["workspace"] == "constant"
        assert docs[method]["orientation"]["phi"] == pytest.approx(D(-5), abs=1e-15)
        assert (tmp_path / f"{method}.png").read_bytes()[:4] == b"\x89PNG"
    assert "workspace: constant, phi = -5 deg" in capsys.readouterr().out
    assert docs["chord"]["area"] == pytest.approx(docs["grid"]["area"], rel=AREA_TOL)


def test_report_class_rows(tmp_path):
    """The report's classes for haug_standard: PHI* = 0 (its largest constant-orientation workspace),
    +-10 degrees, each class within 0.5% of its grid, dextrous listed as proven empty."""
    from casws import report
    rows = report.class_rows(MODELS / "haug_standard.yaml", grid_n=100, fig_dir=tmp_path)
    by = {r["workspace"]: r for r in rows}
    assert list(by) == ["constant", "inclusive", "total", "dextrous"]
    assert by["constant"]["orientation"] == {"phi": 0.0}
    assert by["total"]["orientation"]["phi_range"] == pytest.approx([D(-10), D(10)], abs=1e-12)
    for kind in ("constant", "inclusive", "total"):
        r = by[kind]
        assert r["complete"] and abs(r["area_diff_rel"]) < AREA_TOL and r["grid_area"] > 0
        assert (tmp_path / r["figure"]).read_bytes()[:4] == b"\x89PNG"
    assert by["dextrous"]["area"] == 0 and by["dextrous"]["grid_area"] == 0 and "leg l1" in by["dextrous"]["empty"]
    md = "\n".join(report._class_lines(rows))
    assert "| total, phi in [-10, 10] deg |" in md and "empty: leg l1" in md
    assert report.class_rows(MODELS / "two_leg_L3.yaml") == []


# ------------------------------------------------------------------ regressions
def test_merlet_m3_c_total_two_lobes_complete(traced_class, grid_class):
    """merlet_M3_C, total class of [-55, -35] deg (the report's range): two lobes, as in the grid.
    The superset's corners between neighbouring copies of l1.min lay about 0.2 outside the
    worst-case boundary, 0.05 from a chord point: moved along their normals the two crossed and
    folded the loop (16 segments failed the check).  Complete now, area within 0.5% of the grid."""
    rng = (D(-55), D(-35))
    ws = traced_class("merlet_M3_C", "total", phi_range=rng)
    ref = grid_class("merlet_M3_C", "total", phi_range=rng, n=150)
    assert ws.complete, ws.missing
    assert ws.n_components == ref.n_components == 2 and ws.n_voids == ref.n_voids == 0
    assert ws.area == pytest.approx(ref.area, rel=AREA_TOL)
    m = load_model(MODELS / "merlet_M3_C.yaml")
    xy = np.vstack([lp.xy for lp in ws.loops])
    assert class_membership(m, xy[:, 0], xy[:, 1], "total", phi_range=rng, tol=1e-6 * ws.diameter).all()


def test_tight_grid_box_reaches_a_thin_wedge(traced_class, grid_class):
    """haug_l1max-dn_l2max-up at phi = 0: the workspace ends in a thin wedge at the corner (0, sqrt 2)
    (l1.min meets l3.max), thinner than a coarse cell of the tight box; the box used to stop at
    x = 0.039 and the grid lost 0.6% of the area.  The box now widens while members touch its edge."""
    ref = grid_class("haug_l1max-dn_l2max-up", "constant", phi=0.0, n=150)
    assert ref.bbox[0] < 0.0
    ws = traced_class("haug_l1max-dn_l2max-up", "constant", phi=0.0)
    assert ws.complete and ws.area == pytest.approx(ref.area, rel=1e-3)
    corner = min((p for lp in ws.loops for p in lp.points), key=lambda p: p.x)
    assert (corner.x, corner.y) == pytest.approx((0.0, math.sqrt(2.0)), abs=1e-6)


def test_total_proven_empty_by_the_classification(traced_class, grid_class):
    """haug_l1max-dn, total class of [-10, 10] deg: empty (the grid finds no member).  The exact
    classification certifies every cell of the legs' reach outside, which proves it empty: a
    complete result without loops."""
    rng = (D(-10), D(10))
    ws = traced_class("haug_l1max-dn", "total", phi_range=rng)
    assert ws.complete and ws.loops == [] and ws.area == 0.0
    assert "certified outside" in ws.stats["empty"]
    assert grid_class("haug_l1max-dn", "total", phi_range=rng, n=150).area == 0.0
    m = load_model(MODELS / "haug_l1max-dn.yaml")
    a, b = traced_class("haug_l1max-dn", "constant", phi=rng[0]), traced_class("haug_l1max-dn", "constant", phi=rng[1])
    for p, q in ((a, b), (b, a)):         # and the exact test agrees: no boundary point of one lies in the other
        xy = np.vstack([lp.xy for lp in p.loops])
        assert not class_membership(m, xy[:, 0], xy[:, 1], "constant", phi=q.orientation["phi"]).any()


def test_small_total_found_by_the_classification(traced_class, grid_class):
    """haug_l1min-dn_l2min-up, total class of [-10, 10] deg: a sliver 0.13 long and 0.015 wide (area
    0.00245), which a coarse sampling misses; the classification's cells are sized on the box where
    the workspace is, so it is found and traced: one component, area within 0.5% of the grid's."""
    rng = (D(-10), D(10))
    ws = traced_class("haug_l1min-dn_l2min-up", "total", phi_range=rng)
    ref = grid_class("haug_l1min-dn_l2min-up", "total", phi_range=rng, n=150)
    assert ws.complete, ws.missing
    assert ws.n_components == ref.n_components == 1
    assert ws.area == pytest.approx(ref.area, rel=AREA_TOL) and 0.002 < ws.area < 0.003


def test_merlet_m4_centroid_total_wedge_tip(traced_class, grid_class):
    """merlet_M4_centroid, total class of [-180, -170] deg: l3.min and l1.min meet in a thin wedge near
    (0.48, 0.78) whose tip lies several short segments ahead; the corner point used to fall back to
    the chord's middle and one segment failed the check.  Complete, area within 0.5% of the grid."""
    rng = (D(-180), D(-170))
    ws = traced_class("merlet_M4_centroid", "total", phi_range=rng)
    ref = grid_class("merlet_M4_centroid", "total", phi_range=rng, n=150)
    assert ws.complete, ws.missing
    assert ws.n_components == ref.n_components == 1
    assert ws.area == pytest.approx(ref.area, rel=AREA_TOL)


