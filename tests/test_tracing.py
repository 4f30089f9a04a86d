"""The tracer against closed forms (two-leg annuli) and the exact grid reference.

Tolerances: areas within 0.5% of the truth (issue 4); traced points feasible to
1e-6 of the workspace diameter; every reference boundary point within 1% of
the diameter of the traced polyline, and every traced point within 1e-3 of
the diameter of the reference boundary.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from casws.grid import annuli_area, membership
from casws.model import load_model
from casws.result import Workspace, shoelace, winding
from casws.tracing import TraceOptions, Tracer, _dist_to_polyline

from conftest import MODELS

TWO_LEG = {"two_leg_L1": (2.25, 3.25, 2.25, 3.75), "two_leg_L2": (2.0, 3.25, 2.0, 3.75),
           "two_leg_L3": (1.75, 3.25, 1.75, 3.75)}


def _closed_form_boundary_distance(xy, r1, R1, r2, R2):
    """Distance of points to the boundary of annulus(0; r1, R1) n annulus((4,0); r2, R2)."""
    d1 = np.hypot(xy[:, 0], xy[:, 1])
    d2 = np.hypot(xy[:, 0] - 4.0, xy[:, 1])
    return np.min(np.abs(np.column_stack([d1 - r1, d1 - R1, d2 - r2, d2 - R2])), axis=1)


@pytest.mark.parametrize("method, solver", [("chord", "ipopt"), ("chord", "lfopc"), ("ray", "ipopt"),
                                           ("ray", "lfopc")])
@pytest.mark.parametrize("stem", sorted(TWO_LEG))
def test_two_leg_against_annuli(traced, stem, method, solver):
    r1, R1, r2, R2 = TWO_LEG[stem]
    ws = traced(stem, method=method, solver=solver)
    exact = annuli_area(r1, R1, r2, R2, 4.0)
    assert ws.complete, ws.missing
    assert ws.area == pytest.approx(exact, rel=5e-3)
    diam = ws.diameter
    for lp in ws.loops:
        xy = lp.xy
        # every traced point is on the boundary of the intersection of the annuli
        assert _closed_form_boundary_distance(xy, r1, R1, r2, R2).max() <= 1e-6 * diam
        d1, d2 = np.hypot(*xy.T), np.hypot(xy[:, 0] - 4, xy[:, 1])
        assert np.all(d1 >= r1 - 1e-6 * diam) and np.all(d1 <= R1 + 1e-6 * diam)
        assert np.all(d2 >= r2 - 1e-6 * diam) and np.all(d2 <= R2 + 1e-6 * diam)


def test_two_leg_L1_has_two_components(traced):
    ws = traced("two_leg_L1")
    assert ws.n_components == 2
    assert ws.n_voids == 0
    ys = [lp.xy[:, 1].mean() for lp in ws.loops]
    assert min(ys) < 0 < max(ys)          # the lobes above and below the x-axis


def test_two_leg_bifurcation_points_are_circle_intersections(traced):
    ws = traced("two_leg_L3")
    r1, R1, r2, R2 = TWO_LEG["two_leg_L3"]
    bps = ws.bifurcation_points
    assert len(bps) >= 4
    for p in bps:
        d1, d2 = math.hypot(p.x, p.y), math.hypot(p.x - 4, p.y)
        assert min(abs(d1 - r1), abs(d1 - R1)) < 1e-7
        assert min(abs(d2 - r2), abs(d2 - R2)) < 1e-7
        assert len(p.active) == 2 and len(p.label) == 4 and "-" not in p.label   # e.g. "(10)"


@pytest.mark.parametrize("solver", ["ipopt", "lfopc"])
@pytest.mark.parametrize("stem", ["haug_standard", "haug_nonconvex", "merlet_M1_centroid", "merlet_M3_centroid",
                                  "merlet_M3_C_fig5-2", "merlet_M2_C", "merlet_M4_centroid"])
def test_chord_against_grid_reference(traced, grid_reference, stem, solver):
    # merlet_M2_C: with LFOPC a point past a P-I point used to lie 3e-4 of the diameter inside
    # (the on-boundary test below).  merlet_M4_centroid: a slit 0.06 wide joins the disc about
    # base joint D to the outside; the default chord (0.68) jumped it and traced a false void.
    ws = traced(stem, solver=solver)
    ref = grid_reference(stem)
    assert ws.complete, ws.missing
    assert ws.n_components == ref.n_components
    assert ws.n_voids == ref.n_voids
    assert ws.area == pytest.approx(ref.area, rel=5e-3)
    diam = ws.diameter
    model = load_model(MODELS / f"{stem}.yaml")
    traced_xy = np.vstack([lp.xy for lp in ws.loops])
    # every traced point is reachable (exact membership, independent of the optimizer path) ...
    assert membership(model, traced_xy[:, 0], traced_xy[:, 1], tol=1e-6 * diam).all()
    # ... and on the boundary: some point within 1e-4 of the diameter is not reachable
    eps = 1e-4 * diam
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = traced_xy[:, None, :] + eps * np.stack([np.cos(ang), np.sin(ang)], axis=1)[None]
    inside = membership(model, ring[..., 0].ravel(), ring[..., 1].ravel()).reshape(ring.shape[:2])
    assert (~inside).any(axis=1).all()
    ref_xy = np.vstack([np.asarray(lp["points"]) for lp in ref.loops])
    # every part of the true boundary is within 1% of the diameter of the traced polyline
    d_to_traced = np.min([_dist_to_polyline(ref_xy, lp.xy) for lp in ws.loops], axis=0)
    assert d_to_traced.max() <= 1e-2 * diam


def test_points_feasible_by_margins(traced):
    ws = traced("merlet_M3_centroid")
    model = load_model(MODELS / "merlet_M3_centroid.yaml")
    diam = ws.diameter
    for lp in ws.loops:
        for p in lp.points:
            if p.pi_point:
                continue      # a P-I point is an intersection in the x-y plane; its phi is not unique
            m = model.margins_at(p.x, p.y, p.phi)
            worst = min(v * (1.0 if not k.startswith("l") else 1.0) for k, v in m.items())
            assert worst >= -1e-6 * diam, (p, m)
            assert np.allclose(p.legs, model.legs_at(p.x, p.y, p.phi), atol=1e-9)


def test_merlet_M3_has_pi_points(traced):
    # Figure 4-9(c): a highly non-convex workspace whose boundary has P-I points.
    ws = traced("merlet_M3_centroid")
    assert len(ws.pi_points) >= 1


def test_loop_orientation_and_area_sum(traced):
    ws = traced("merlet_M3_C_fig5-2")
    for lp in ws.loops:
        a = shoelace(lp.xy)
        assert (a > 0) == (lp.kind == "outer")
    assert ws.area == pytest.approx(sum(shoelace(lp.xy) for lp in ws.loops), rel=1e-12)


def test_void_of_M3_C_fig5_2(traced, grid_reference):
    ws = traced("merlet_M3_C_fig5-2")
    ref = grid_reference("merlet_M3_C_fig5-2")
    assert ref.n_voids == 1
    assert ws.n_voids == 1
    assert ws.area == pytest.approx(ref.area, rel=5e-3)
    void = [lp for lp in ws.loops if lp.kind == "void"][0]
    ref_void = [np.asarray(lp["points"]) for lp in ref.loops if lp["kind"] == "void"][0]
    assert shoelace(void.xy) == pytest.approx(shoelace(ref_void), rel=2e-2)


def test_json_round_trip(traced, tmp_path):
    ws = traced("haug_standard")
    path = tmp_path / "ws.json"
    ws.to_json(path)
    import json
    doc = json.loads(path.read_text())
    assert doc["schema"] == "casws.result/1"
    assert doc["model"] == "haug-standard" and doc["workspace"] == "maximal"
    assert doc["method"] == "chord" and doc["solver"] == "ipopt"
    for key in ("area", "loops", "stats"):
        assert key in doc
    assert set(doc["stats"]) >= {"subproblems", "failed", "seconds"}
    pt = doc["loops"][0]["points"][0]
    assert set(pt) == {"x", "y", "phi", "legs", "active", "bifurcation", "label", "pi_point"}
    back = Workspace.from_json(path)
    assert back.area == pytest.approx(ws.area, rel=1e-12)
    assert len(back.loops) == len(ws.loops)


def test_haug_standard_111_point(traced):
    # The (111) bifurcation point of the standard case: legs (2, 2, sqrt 3) at (1, sqrt 3), phi = 0.
    ws = traced("haug_standard")
    p = min(ws.bifurcation_points, key=lambda q: math.hypot(q.x - 1, q.y - math.sqrt(3)))
    assert p.label == "(111)"
    assert p.x == pytest.approx(1.0, abs=1e-7) and p.y == pytest.approx(math.sqrt(3), abs=1e-7)
    assert p.phi == pytest.approx(0.0, abs=1e-7)


def test_two_leg_phi_is_null(traced):
    ws = traced("two_leg_L3")
    assert all(p.phi is None for lp in ws.loops for p in lp.points)


@pytest.mark.parametrize("stem", ["haug_standard", "merlet_M3_centroid", "two_leg_L1"])
def test_backends_trace_the_same_boundary(traced, stem):
    # Both backends solve the same sub-problems from the same starts: the same boundary.
    a, b = traced(stem, solver="ipopt"), traced(stem, solver="lfopc")
    assert a.area == pytest.approx(b.area, rel=1e-4)
    diam = a.diameter
    pa = np.vstack([lp.xy for lp in a.loops])
    for lp in b.loops:
        d = np.min([_dist_to_polyline(lp.xy, q.xy) for q in a.loops], axis=0)
        assert d.max() <= 1e-3 * diam


@pytest.mark.parametrize("solver", ["ipopt", "lfopc"])
@pytest.mark.parametrize("stem", ["haug_standard", "haug_nonconvex", "merlet_M3_C", "merlet_M3_C_fig5-2"])
def test_ray_method_against_grid_reference(traced, grid_reference, stem, solver):
    # merlet_M3_C (a C-shaped workspace, Figure 5-7) and merlet_M3_C_fig5-2 (whose radiating
    # point sees the void first) have type (ii) non-convexity (2.2.4): missed sections must be
    # remapped from new radiating points.
    ws = traced(stem, method="ray", solver=solver)
    ref = grid_reference(stem)
    assert ws.complete, ws.missing
    assert ws.n_components == ref.n_components and ws.n_voids == ref.n_voids
    assert ws.area == pytest.approx(ref.area, rel=5e-3)
    diam = ws.diameter
    xy = np.vstack([lp.xy for lp in ws.loops])
    model = load_model(MODELS / f"{stem}.yaml")
    assert membership(model, xy[:, 0], xy[:, 1], tol=1e-6 * diam).all()
    ref_xy = np.vstack([np.asarray(lp["points"]) for lp in ref.loops])
    d_to_traced = np.min([_dist_to_polyline(ref_xy, lp.xy) for lp in ws.loops], axis=0)
    assert d_to_traced.max() <= 1e-2 * diam


def test_ray_remapping_completes_merlet_M3_C(grid_reference):
    # From one radiating point the rays see only part of the C-shaped boundary: the sweep of
    # step (ii) alone fails the boundary check (or the jump rule of step (iv)); after the
    # automatic remapping (2.14)-(2.15) every segment passes and the area is the grid's.
    model = load_model(MODELS / "merlet_M3_C.yaml")
    tr = Tracer(model, "ray", "lfopc", TraceOptions())
    tr.feasible_samples()
    u0, w0 = tr.radiating_point()
    delta = math.radians(tr.opts.ray_step)
    first, _ = tr._drop_failed(tr.ray_sweep(u0, w0, 0.0, 2 * math.pi, delta, farthest=True))
    xy = np.array([p.u for p in first])
    assert tr._bad_segments(xy, [p.w for p in first], 0.25 * tr.l) or tr._missed_sections(first)
    assert abs(shoelace(xy) / grid_reference("merlet_M3_C").area - 1.0) > 5e-3
    pts, closed = tr.ray_loop(u0, w0)
    xy = np.array([p.u for p in pts])
    assert closed and not tr._bad_segments(xy, [p.w for p in pts], 0.25 * tr.l)
    assert len(tr.radiating) > 1                      # new radiating points were used
    assert shoelace(xy) == pytest.approx(grid_reference("merlet_M3_C").area, rel=5e-3)


@pytest.mark.parametrize("solver", ["ipopt", "lfopc"])
def test_merlet_M4_slit_retraced_locally(traced, solver):
    # The disc about D = (0, 0) is part of the outer boundary, reached through the slit: the
    # outer loop runs round it (D, not reachable, is outside the loop: winding 0), with chords
    # halved only there (down to below the slit's width, 0.06), and no void is left.
    ws = traced("merlet_M4_centroid", solver=solver)
    model = load_model(MODELS / "merlet_M4_centroid.yaml")
    assert ws.complete, ws.missing
    assert ws.n_voids == 0
    assert not membership(model, np.array([0.0]), np.array([0.0]))[0]
    (outer,) = [lp for lp in ws.loops if lp.kind == "outer"]
    xy = outer.xy
    assert winding(xy, np.zeros((1, 2)))[0] == 0
    ang = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    near = np.hypot(xy[:, 0], xy[:, 1]) < 1.2
    assert near.sum() >= 20
    assert np.ptp(ang[near]) > 1.5 * np.pi            # the loop goes round D, not past it
    assert ws.stats["shortest_chord"] < 0.06 < ws.stats["chord_length"]
    # elsewhere the default chord: the refinement is local
    seg = np.hypot(*np.diff(xy, axis=0).T)
    assert (seg > 0.5 * ws.stats["chord_length"]).sum() >= 50


def test_two_leg_L2_lobes_touch_at_one_point(traced, grid_reference):
    # Closed form: A = annulus(0; 2, 3.25) n annulus((4, 0); 2, 3.75).  The inner circles are
    # tangent at (2, 0): on the x-axis only (2, 0) is in A (|x| >= 2 and |x - 4| >= 2 with
    # 2 <= |x| <= 3.25 leave x = 2), so A minus that point is the lobe y > 0 and its mirror
    # image, and both lobes contain (2, 0) in their closure.  A is connected, one component by
    # (2.7) (and the thesis traces L2 in one run, Figure 4-7(b)); its interior has two.
    model = load_model(MODELS / "two_leg_L2.yaml")
    r1, R1, r2, R2 = TWO_LEG["two_leg_L2"]
    assert membership(model, np.array([2.0]), np.array([0.0]))[0]
    assert not membership(model, np.array([2.0 - 1e-6, 2.0 + 1e-6]), np.array([0.0, 0.0])).any()
    exact = annuli_area(r1, R1, r2, R2, 4.0)
    for solver in ("ipopt", "lfopc"):
        ws = traced("two_leg_L2", solver=solver)
        assert ws.complete, ws.missing
        assert ws.n_components == 1 and ws.n_voids == 0
        assert ws.area == pytest.approx(exact, rel=5e-3)
        # the one outer loop goes through the contact point: it crosses y = 0 only there
        xy = ws.loops[0].xy
        a, b = xy, np.roll(xy, -1, axis=0)
        cross = np.flatnonzero(np.sign(a[:, 1]) * np.sign(b[:, 1]) < 0)
        t = a[cross, 1] / (a[cross, 1] - b[cross, 1])
        x0 = a[cross, 0] + t * (b[cross, 0] - a[cross, 0])
        assert len(cross) == 2
        assert np.abs(x0 - 2.0).max() <= 1e-3 * ws.diameter
    # The grid counts the components of its cells' interior: it sees the two lobes apart (no
    # node lies on the contact point), each half of the closed-form area, mirror images.
    ref = grid_reference("two_leg_L2")
    assert ref.n_components == 2
    lobes = [lp["points"] for lp in ref.loops if lp["kind"] == "outer"]
    for p in lobes:
        assert shoelace(p) == pytest.approx(exact / 2, rel=5e-3)
    assert {int(np.sign(p[:, 1].mean())) for p in lobes} == {-1, 1}


def test_overlapping_components_are_detected(traced):
    """Components are disjoint (2.7): the real two lobes of L1 pass, and the same lobe traced
    twice as two components is caught (a result that would count its area twice)."""
    import copy

    from casws.tracing import TraceOptions, Tracer
    ws = traced("two_leg_L1")
    tr = Tracer(load_model(MODELS / "two_leg_L1.yaml"), "chord", "ipopt", TraceOptions())
    assert tr._overlapping(ws) == []
    twice = copy.deepcopy(ws)
    outer = [lp for lp in twice.loops if lp.kind == "outer"]
    outer[1].points = copy.deepcopy(outer[0].points)
    # shifted by a quarter of the lobe's width: overlapping, not identical
    width = np.ptp(outer[0].xy[:, 0])
    for p in outer[1].points:
        p.x += 0.25 * width
    assert tr._overlapping(twice) == [(outer[0].component, outer[1].component)]


def _m4_tracer(solver="ipopt"):
    return load_model(MODELS / "merlet_M4_centroid.yaml"), Tracer(load_model(MODELS / "merlet_M4_centroid.yaml"),
                                                                    "ray", solver, TraceOptions())


def test_reachable_finds_the_narrow_windows_at_the_slit_mouth():
    # At the mouth of merlet_M4_centroid's slit, l1 >= 2 and l3 >= 10 leave feasible orientation
    # windows of 1e-5 rad (exact: casws.grid.phi_intervals), far below the 120 samples' spacing.
    # The oracle must agree with the exact membership there, except within 1e-6 rad windows
    # (the end of its refinement) and 1e-9 of the boundary.
    from casws.grid import phi_intervals
    model, tr = _m4_tracer()
    pts = np.vstack([np.stack(np.meshgrid(np.linspace(x0, x1, 13), np.linspace(y0, y1, 13)), -1).reshape(-1, 2)
                     for x0, x1, y0, y1 in ((0.02, 0.06, 1.13, 1.16), (-0.035, -0.015, 1.155, 1.18))])
    exact = membership(model, pts[:, 0], pts[:, 1])
    widths = [max((b - a for a, b in phi_intervals(model, x, y)), default=0.0) for x, y in pts]
    assert 0 < min(w for w in widths if w > 0) < 1e-4 and exact.sum() >= 10 and (~exact).sum() >= 10
    for (x, y), ok, w in zip(pts, exact, widths):
        if ok and w < 1e-6:
            continue
        got, phi = tr.reachable(np.array([x, y]))
        assert got == ok, (x, y, w)
        if ok:
            assert any(a - 1e-9 <= phi + k * 2 * np.pi <= b + 1e-9 for a, b in phi_intervals(model, x, y)
                       for k in (-1, 0, 1))


@pytest.mark.parametrize("solver", ["ipopt", "lfopc"])
def test_tip_of_a_slit_wall(solver):
    # The upper wall of the slit ends in a tip where the active set (l1.min, l3.min) does not
    # change, so no bifurcation point marks it.  A chord between the wall's two sides cuts it
    # off and fails the segment check; the inserted tip is the workspace's extreme point in the
    # chord's outward normal, against dense exact membership (spacing 5e-5).
    from casws.tracing import _Pt
    model, tr = _m4_tracer(solver)
    a = _Pt(np.array([-0.02988, 1.15954]), -3.12363, ("l1.min", "l3.min"), np.zeros(2))
    b = _Pt(np.array([-0.02541, 1.17189]), 3.13752, ("l1.min", "l3.min"), np.zeros(2))
    assert tr._bad_segments(np.array([a.u, b.u, b.u + [-1.0, 1.0]]), [a.w, b.w, b.w], 0.0, idx=[0]) == [0]
    tip = tr._tip(a, b)
    assert tip is not None and membership(model, tip.u[:1], tip.u[1:], tol=1e-9)[0]
    d = b.u - a.u
    out = np.array([d[1], -d[0]]) / np.hypot(*d)
    g = tip.u + np.stack(np.meshgrid(*(2 * [np.linspace(-0.005, 0.005, 201)])), -1).reshape(-1, 2)
    inside = membership(model, g[:, 0], g[:, 1])
    assert inside.sum() > 100
    assert abs(float(((g[inside] - tip.u) @ out).max())) <= 1e-4
