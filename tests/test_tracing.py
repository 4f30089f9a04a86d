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
from casws.geometry import dist_to_polyline as _dist_to_polyline
from casws.result import Workspace, shoelace, winding

from conftest import MODELS

TWO_LEG = {"two_leg_L1": (2.25, 3.25, 2.25, 3.75), "two_leg_L2": (2.0, 3.25, 2.0, 3.75),
           "two_leg_L3": (1.75, 3.25, 1.75, 3.75)}


def _closed_form_boundary_distance(xy, r1, R1, r2, R2):
    """Distance of points to the boundary of annulus(0; r1, R1) n annulus((4,0); r2, R2)."""
    d1 = np.hypot(xy[:, 0], xy[:, 1])
    d2 = np.hypot(xy[:, 0] - 4.0, xy[:, 1])
    return np.min(np.abs(np.column_stack([d1 - r1, d1 - R1, d2 - r2, d2 - R2])), axis=1)


#: Each two-leg model by the chord method with both solvers, and by the ray method with one solver
#: each (both solvers on two_leg_L2, whose lobes touch at a point). The whole model x method x
#: solver matrix against the exact grid is scripts/compare_reference.py's; tests/test_report.py
#: traces two_leg_L1 and two_leg_L3 by every method and solver against the closed-form area.
TWO_LEG_RUNS = [(stem, "chord", solver) for stem in sorted(TWO_LEG) for solver in ("ipopt", "lfopc")] + [
    ("two_leg_L1", "ray", "lfopc"), ("two_leg_L2", "ray", "ipopt"), ("two_leg_L2", "ray", "lfopc"),
    ("two_leg_L3", "ray", "ipopt")]


@pytest.mark.parametrize("stem, method, solver", TWO_LEG_RUNS)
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


#: Representative models by the chord method, four per solver, the hardest by both; the whole
#: model x method x solver matrix is scripts/compare_reference.py's (with the same checks or
#: stricter ones: every point within 1e-6 D of a non-member, Hausdorff distance both ways).
CHORD_RUNS = [("merlet_M4_centroid", "ipopt"), ("merlet_M4_centroid", "lfopc"), ("merlet_M2_C", "lfopc"),
              ("haug_nonconvex", "ipopt"), ("merlet_M3_centroid", "ipopt"), ("merlet_M3_C_fig5-2", "ipopt"),
              ("haug_standard", "lfopc"), ("merlet_M1_centroid", "lfopc")]


@pytest.mark.parametrize("stem, solver", CHORD_RUNS)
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
    for lp in b.loops:
        d = np.min([_dist_to_polyline(lp.xy, q.xy) for q in a.loops], axis=0)
        assert d.max() <= 1e-3 * diam


#: The ray method on the models with type (ii) non-convexity, and on haug_nonconvex, two per
#: solver (merlet_M3_C by both); the rest of the matrix is scripts/compare_reference.py's.
RAY_RUNS = [("merlet_M3_C", "ipopt"), ("merlet_M3_C", "lfopc"), ("merlet_M3_C_fig5-2", "lfopc"),
            ("haug_nonconvex", "ipopt")]


@pytest.mark.parametrize("stem, solver", RAY_RUNS)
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


@pytest.mark.parametrize("solver", ["ipopt", "lfopc"])
def test_merlet_M4_slit_retraced_locally(traced, solver):
    # The disc about D = (0, 0) is part of the outer boundary, reached through the slit: the
    # outer loop runs round it (D, not reachable, is outside the loop: winding 0), with chords
    # halved only there (the slit is 0.06 wide, the default chord 0.17), and no void is left.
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
    assert ws.stats["shortest_chord"] <= 0.5 * ws.stats["chord_length"] and 0.06 < ws.stats["chord_length"]
    # elsewhere the default chord: the refinement is local
    seg = np.hypot(*np.diff(xy, axis=0).T)
    assert (seg > 0.5 * ws.stats["chord_length"]).sum() >= 50


def test_two_leg_L2_lobes_touch_at_one_point(traced, grid_reference):
    # Closed form: A = annulus(0; 2, 3.25) n annulus((4, 0); 2, 3.75).  The inner circles are
    # tangent at (2, 0): on the x-axis only (2, 0) is in A (|x| >= 2 and |x - 4| >= 2 with
    # 2 <= |x| <= 3.25 leave x = 2), so A minus that point is the lobe y > 0 and its mirror
    # image, and both lobes contain (2, 0) in their closure.  A is connected, one component by
    # (2.7) (the thesis traces L2 in one run, Figure 4-7(b)); its interior has two.  The lobes
    # are cusps meeting tip to tip.  The fine walks (casws.tracing.thin) follow both tips to
    # within a few cells of (2, 0); the two outer loops then come within the resolution of each
    # other, and the result is one component with the contact named in its limitations.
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
        lobes = [lp for lp in ws.loops if lp.kind == "outer"]
        assert sorted(int(np.sign(lp.xy[:, 1].mean())) for lp in lobes) == [-1, 1]
        for lp in lobes:
            assert shoelace(lp.xy) == pytest.approx(exact / 2, rel=5e-3)
            # each tip reaches (2, 0) to 0.01 (it was cut 0.1 away before the fine walks)
            assert np.min(np.hypot(lp.xy[:, 0] - 2.0, lp.xy[:, 1])) < 0.01
        ((x, y),) = ws.stats["contacts"]
        assert math.hypot(x - 2.0, y) <= 0.01
        (note,) = ws.limitations
        assert "within the resolution" in note and "(2.7)" in note
    # The grid counts the components of its cells' interior: it sees the two lobes apart (no
    # node lies on the contact point), each half of the closed-form area, mirror images.
    ref = grid_reference("two_leg_L2")
    assert ref.n_components == 2
    lobes = [lp["points"] for lp in ref.loops if lp["kind"] == "outer"]
    for p in lobes:
        assert shoelace(p) == pytest.approx(exact / 2, rel=5e-3)
    assert {int(np.sign(p[:, 1].mean())) for p in lobes} == {-1, 1}


def test_normal_scan_finds_a_part_narrower_than_its_spacing():
    """refine._normal_brackets: the part of the workspace a segment's normal crosses is a strip
    0.1 wide at 0.25 < t < 0.35 of a line scanned over [-2, 2], narrower than the first scan's
    spacing (0.25 for 17 samples): the finer scans find it, and the bisection puts the nearest
    change at t = 0.25 to 1e-6 (the strip's near side: the segment's deviation)."""
    from types import SimpleNamespace

    from casws.tracing.refine import _normal_brackets

    def member(x, y):
        y = np.asarray(y, float)
        return (y > 0.25) & (y < 0.35)

    mem = SimpleNamespace(member=member)
    mid = np.array([[0.0, 0.0], [5.0, 0.0]])
    nrm = np.array([[0.0, 1.0], [0.0, 1.0]])
    coarse = _normal_brackets(mem, mid, nrm, np.array([2.0, 2.0]), finer=())
    assert not coarse.ok.any()
    br = _normal_brackets(mem, mid, nrm, np.array([2.0, 2.0]))
    assert br.ok.all()
    assert br.deviation == pytest.approx([0.25, 0.25], abs=1e-6)
    assert np.all(br.direction[:, 1] == -1.0)          # from the member end out: towards t = 0.25


def test_snap_puts_a_point_on_the_exact_boundary():
    """placement.snap on the unit disc: from 1e-7 outside and from 1e-2 inside, along the normal,
    onto the circle to 1e-12; None when the segment of ``reach`` has no change."""
    from types import SimpleNamespace

    from casws.tracing.placement import snap

    def member(x, y):
        return np.hypot(np.asarray(x, float), np.asarray(y, float)) <= 1.0

    ctx = SimpleNamespace(membership=SimpleNamespace(member=member))
    s = np.array([math.cos(0.3), math.sin(0.3)])
    for r0, reach in ((1.0 + 1e-7, 1e-5), (0.99, 0.02)):
        u = snap(ctx, r0 * s, s, reach)
        assert abs(np.hypot(*u) - 1.0) < 1e-12 and member(u[0:1], u[1:2])[0]
    assert snap(ctx, 0.5 * s, s, 0.1) is None


def test_retrace_keeps_no_collapsed_loop(monkeypatch):
    """refine.retrace on a square of 16 points whose whole stretch is re-traced: a walk that
    closes at once would leave one point, which the checks (they skip loops of fewer than three
    points) score as clean; one that turns the loop inside out scores clean too. Neither is taken,
    and a walk that keeps the square's orientation is."""
    from dataclasses import dataclass
    from types import SimpleNamespace

    from casws.tracing import refine
    from casws.tracing.state import TraceLoop, TracePoint
    from casws.tracing.walk import WalkResult

    t = np.linspace(0.0, 1.0, 4, endpoint=False)
    sq = np.vstack([np.column_stack([t, 0 * t]), np.column_stack([1 + 0 * t, t]),
                    np.column_stack([1 - t, 1 + 0 * t]), np.column_stack([0 * t, 1 - t])])
    pts = [TracePoint(u=u, w=None, active=(), s1=np.zeros(2)) for u in sq]
    log = SimpleNamespace(checkpoint=lambda: 0, rollback=lambda mark: None)

    @dataclass(frozen=True)
    class Ctx:                                   # the fields of TraceContext that retrace reads
        options: object
        log: object
        h: float = 1e-3
        chord: float = 0.1

    ctx = Ctx(SimpleNamespace(refine_halvings=3, k_max=100), log)

    orig = {id(p) for p in pts}

    def score(cand):
        # what the checks see: nothing in a loop of fewer than three points or turned inside
        # out, else one count for each original point (the re-traced ones are new objects)
        xy = np.array([p.u for p in cand])
        return 0 if len(xy) < 3 or shoelace(xy) < 0 else sum(id(p) in orig for p in cand)

    def copies(seq):
        return [TracePoint(u=p.u.copy(), w=None, active=(), s1=np.zeros(2)) for p in seq]

    for walked, taken in (([], False), (copies(reversed(pts[1:-1])), False), (copies(pts[1:-1]), True)):
        monkeypatch.setattr(refine, "walk", lambda c, f, a, n, end=None, w=walked:
                            WalkResult(points=[a] + list(w), closed=True))
        loop = TraceLoop(list(pts), True, 0.1)
        assert refine.retrace(ctx, None, loop, 0, len(pts) - 1, score) is taken
        assert len(loop.points) == len(pts) and shoelace(loop.xy) == pytest.approx(1.0)
        assert score(loop.points) == (2 if taken else len(pts))


def test_walk_to_an_end_stops_after_one_round():
    """walk with ``end``: a follower that steps round the unit circle by chords of 0.1 and an end
    point off the circle, at (3, 0). The walk stops when it is back at its start (one round, about
    2 pi / 0.1 = 63 steps), not after its budget of 1000; the result is not closed and says why."""
    from dataclasses import dataclass

    from casws.tracing.state import TracePoint
    from casws.tracing.walk import walk

    @dataclass(frozen=True)
    class Ctx:
        chord: float = 0.1
        h: float = 0.01

    class Circle:
        def start(self, ctx, p):
            return None

        def step(self, ctx, cur, state):
            t = math.atan2(cur.u[1], cur.u[0]) + 2.0 * math.asin(0.5 * ctx.chord)
            return TracePoint(u=np.array([math.cos(t), math.sin(t)]), w=None, active=(), s1=np.zeros(2)), state

    start = TracePoint(u=np.array([1.0, 0.0]), w=None, active=(), s1=np.zeros(2))
    res = walk(Ctx(), Circle(), start, 1000, end=np.array([3.0, 0.0]))
    assert not res.closed and res.reason.startswith("went round a loop")
    assert 2 * math.pi / 0.1 - 2 <= len(res.points) <= 2 * math.pi / 0.1 + 2
    near = walk(Ctx(), Circle(), start, 1000, end=np.array([-1.0, 0.0]))     # on the circle: reached
    assert near.closed and abs(len(near.points) - math.pi / 0.1) <= 2


def test_normal_brackets_stop_at_the_width_asked_for():
    """refine._normal_brackets with ``width``: the boundary y = 0.3 of the half plane y < 0.3 on
    normals of reach 2 from (0, 0) and (5, 0): the bracket [t_in, t_out] holds the crossing and
    (from the member sample ``origin``) is narrower than the width (1e-3), the deviation within
    half of it of 0.3, with fewer
    membership calls than the full 24 bisections (which give it to 1e-6)."""
    from types import SimpleNamespace

    from casws.tracing.refine import _normal_brackets

    calls = []

    def member(x, y):
        calls.append(1)
        return np.asarray(y, float) < 0.3

    mem = SimpleNamespace(member=member)
    mid = np.array([[0.0, 0.0], [5.0, 0.0]])
    nrm = np.array([[0.0, 1.0], [0.0, 1.0]])
    full = _normal_brackets(mem, mid, nrm, np.array([2.0, 2.0]))
    n_full = len(calls)
    calls.clear()
    br = _normal_brackets(mem, mid, nrm, np.array([2.0, 2.0]), width=1e-3)
    assert full.deviation == pytest.approx([0.3, 0.3], abs=1e-6)
    assert br.deviation == pytest.approx([0.3, 0.3], abs=0.5e-3)
    y_in, y_out = br.origin[:, 1] + br.t_in * br.direction[:, 1], br.origin[:, 1] + br.t_out * br.direction[:, 1]
    assert np.all(br.t_out - br.t_in < 1e-3) and np.all(y_in < 0.3) and np.all(y_out >= 0.3)
    assert len(calls) < n_full - 10


def test_first_switch_brackets_the_first_change_and_can_require_the_start():
    """scan.first_switch on the segment x in [0, 1] of the line y = 0 through the member interval
    [0.2, 0.6] and the member interval [0.8, 0.9]: the first exit (want False) after a member is
    bracketed at 0.6 to the refined spacing (1/16/64), by one batch or by portions alike; with
    ``from_start`` a start outside gives None, while without it the first exit after the first
    member is still found."""
    from casws.tracing.scan import first_switch

    def member(p):
        x = p[:, 0]
        return ((x >= 0.2) & (x <= 0.6)) | ((x >= 0.8) & (x <= 0.9))

    def path_from(x0):
        return lambda t: np.column_stack([x0 + np.asarray(t, float), np.zeros(np.size(t))])

    for portions in ((0.35, 1.0), (1.0,)):
        ta, tb = first_switch(member, path_from(0.3), 0.0, 0.7, 16, False, portions=portions, from_start=True)
        assert 0.3 + ta <= 0.6 < 0.3 + tb and tb - ta == pytest.approx(0.7 / 16 / 64)
    assert first_switch(member, path_from(0.0), 0.0, 1.0, 16, False, from_start=True) is None
    ta, tb = first_switch(member, path_from(0.0), 0.0, 1.0, 16, False)
    assert ta <= 0.6 < tb


def test_first_switch_with_a_guess_skips_the_refinement_call():
    """A guess of where the switch is (the ray step's q): the one pass samples the window of 16
    points about it at the refined spacing, so that an exit within the window is bracketed to
    that spacing by one call; a guess that misses (the exit is not in its window) costs the
    refinement's call as before, with the same bracket; a guess does not hide an earlier exit."""
    from casws.tracing.scan import first_switch

    def counted(calls):
        def member(p):
            calls.append(len(p))
            x = p[:, 0]
            return ((x >= 0.2) & (x <= 0.6)) | ((x >= 0.8) & (x <= 0.9))
        return member

    def path_from(x0):
        return lambda t: np.column_stack([x0 + np.asarray(t, float), np.zeros(np.size(t))])

    fine = 0.7 / 16 / 64
    for guess, n_calls in ((0.3, 1), (0.3 + 3 * fine, 1), (0.1, 2)):
        calls = []
        ta, tb = first_switch(counted(calls), path_from(0.3), 0.0, 0.7, 16, False, portions=(1.0,),
                              from_start=True, guess=guess)
        assert 0.3 + ta <= 0.6 < 0.3 + tb and tb - ta <= fine * (1 + 1e-9)
        assert len(calls) == n_calls
    # the exit at 0.6 comes before a guess at the second interval's end (0.9)
    calls = []
    ta, tb = first_switch(counted(calls), path_from(0.0), 0.0, 1.0, 16, False, guess=0.9, portions=(1.0,))
    assert ta <= 0.6 < tb and tb - ta <= 1.0 / 16 / 64 * (1 + 1e-9)
