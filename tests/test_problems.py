"""The NLP builders (casws.problems) evaluated where the answer is known by hand.

The two-leg manipulator L1 (Table 2-1: 2.25 <= l1 <= 3.25, 2.25 <= l2 <= 3.75,
base B = (4, 0)) has closed forms for everything: its radiating point (2.12)
is where l1 = 2.75 and l2 = 3, a ray from there meets the circle |P| = 3.25
at a distance given by a quadratic, and the bifurcation points (2.20) are
intersections of two circles.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from casws.model import load_model
from casws.problems import (bifurcation_problem, chord_problem, decode, encode, nearest_problem,
                            radiating_problem, ray_problem)
from casws.solvers import get_solver

MODELS = Path(__file__).resolve().parents[1] / "models"

EXACT = 1e-12        # closed-form values, a few float operations
FD_STEP = 1e-6
FD_TOL = 1e-7        # central differences: error ~ h^2 + eps/h ~ 1e-10


@pytest.fixture(scope="module")
def two():
    return load_model(MODELS / "two_leg_L1.yaml")


@pytest.fixture(scope="module")
def haug():
    return load_model(MODELS / "haug_standard.yaml")


# ----------------------------------------------------------- hand geometry
XB = 4.0
L1 = 1.25            # length scale of two_leg_L1: mean(3.25 - 2.25, 3.75 - 2.25)


def circles(r1, r2):
    """Upper intersection of |P| = r1 and |P - (4, 0)| = r2."""
    x = (r1 ** 2 - r2 ** 2 + XB ** 2) / (2 * XB)
    return np.array([x, math.sqrt(r1 ** 2 - x ** 2)])


U0 = circles(2.75, 3.0)          # v = v_bar = (2.75, 3.0): the radiating point of (2.12)


def unit(deg):
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


def ray_circle(u0, s, radius=3.25):
    """Distance t >= 0 along unit s from u0 to the circle |u| = radius: |u0 + t s| = radius."""
    b = float(u0 @ s)
    return -b + math.sqrt(b * b - float(u0 @ u0) + radius ** 2)


# rays of two_leg_L1 from U0 that leave the workspace through l1.max (checked below)
RAYS = [(0.0, 1.0), (1.0, 0.0), tuple(unit(100.0)), tuple(unit(60.0)), tuple(unit(20.0))]


def named(problem, g):
    return dict(zip(problem.names, g))


def test_length_scale(two, haug):
    assert two.length_scale == pytest.approx(L1, rel=EXACT)
    assert haug.length_scale == pytest.approx((2 * (2 - math.sqrt(2)) + math.sqrt(3) - 1) / 3, rel=EXACT)


def test_orientation_scale(two, haug, model_writer):
    """W = L / (largest distance of a platform joint from P), within [1, 16]: Haug's platform
    (joints at distance 1, L = 0.634) keeps phi in radians; shrunk to joints at 0.05 it is
    L / 0.05 = 12.7; at 1e-3, 16; the two-leg manipulator has no phi.  Encoding divides phi
    by W and decoding multiplies, in the problems and the module functions alike."""
    from casws.problems import orientation_scale
    assert orientation_scale(two) == 1.0 and orientation_scale(haug) == 1.0
    text = (MODELS / "haug_standard.yaml").read_text()
    assert text.count("platform: {A: [-1, 0], B: [1, 0]}") == 1
    for r, want in ((0.05, haug.length_scale / 0.05), (1e-3, 16.0)):
        m = load_model(model_writer.text(text.replace("platform: {A: [-1, 0], B: [1, 0]}",
                                                      f"platform: {{A: [-{r}, 0], B: [{r}, 0]}}")))
        assert m.length_scale == pytest.approx(haug.length_scale, rel=EXACT)
        assert orientation_scale(m) == pytest.approx(want, rel=EXACT)
        prob = ray_problem(m)
        x = prob.encode([0.1, 1.2], [0.3])
        assert x[2] == pytest.approx(0.3 / want, rel=EXACT) and prob.decode_w(x)[0] == pytest.approx(0.3, rel=EXACT)
        assert np.allclose(encode(m, [0.1, 1.2], 0.3), x, rtol=EXACT, atol=0)
        assert decode(m, x)[1] == pytest.approx(0.3, rel=EXACT)
        # the graphs take phi = W x[2]: the margins at x are those at (u, 0.3)
        g = prob.evaluate(x, prob.pack(u0=(0.0, 0.0), s=(1.0, 0.0)))[1]
        mine = np.asarray(m.functions["margins"]([0.1, 1.2], [0.3]), float).reshape(-1)
        unit = np.array([m.length_scale if k == "length" else 1.0 for k in m.constraint_units])
        assert np.allclose(g[:len(mine)] * unit, mine, rtol=1e-12, atol=1e-12)


# ================================================================ ray (i)/(a)
@pytest.mark.parametrize("s", RAYS, ids=[f"s=({a:.3f},{b:.3f})" for a, b in RAYS])
def test_ray_at_circle_point(two, s):
    """At u = u0 + t s on |u| = 3.25: line 0, forward = t / L, l1.max margin 0, f = -t / L."""
    s = np.array(s)
    t = ray_circle(U0, s)
    uc = U0 + t * s
    assert np.linalg.norm(uc) == pytest.approx(3.25, rel=EXACT)
    prob = ray_problem(two)
    p = prob.pack(u0=U0, s=s)
    f, g = prob.evaluate(encode(two, uc), p)
    g = named(prob, g)
    assert set(g) == {"l1.min", "l1.max", "l2.min", "l2.max", "ray.line", "ray.forward"}
    assert g["ray.line"] == pytest.approx(0.0, abs=EXACT)
    assert g["ray.forward"] == pytest.approx(t / L1, rel=EXACT)
    assert g["l1.max"] == pytest.approx(0.0, abs=EXACT)
    assert g["l1.min"] == pytest.approx((3.25 - 2.25) / L1, rel=EXACT)   # scaled margins (4.2.8)
    l2 = math.hypot(uc[0] - XB, uc[1])
    assert g["l2.min"] == pytest.approx((l2 - 2.25) / L1, rel=EXACT)
    assert g["l2.max"] == pytest.approx((3.75 - l2) / L1, rel=EXACT)
    assert f == pytest.approx(-t / L1, rel=EXACT)
    # the circle is where this ray leaves the workspace: feasible on [0, t], not beyond
    for tau in np.linspace(0.0, t, 41):
        _, gg = prob.evaluate(encode(two, U0 + tau * s), p)
        assert prob.margins_of(gg)[:4].min() >= -1e-12
    _, gg = prob.evaluate(encode(two, U0 + (t + 1e-3) * s), p)
    assert named(prob, gg)["l1.max"] < 0


def test_ray_line_and_forward_off_the_ray(two):
    """cross(u - u0, s)/L and (u - u0).s/L: a point 0.3 to the left of an axis-aligned ray."""
    prob = ray_problem(two)
    p = prob.pack(u0=U0, s=(0.0, 1.0))
    f, g = prob.evaluate(encode(two, U0 + np.array([-0.3, 0.5])), p)
    g = named(prob, g)
    assert g["ray.line"] == pytest.approx(-0.3 / L1, rel=EXACT)    # (dx * s_y - dy * s_x) / L
    assert g["ray.forward"] == pytest.approx(0.5 / L1, rel=EXACT)
    assert f == pytest.approx(-0.5 / L1, rel=EXACT)
    # behind the radiating point the forward condition is violated
    assert prob.margins(encode(two, U0 - np.array([0.0, 0.2])), p)["ray.forward"] == pytest.approx(-0.2 / L1)
    eq = dict(zip(prob.names, prob.is_equality))
    assert eq["ray.line"] and not eq["ray.forward"] and not eq["l1.max"]


@pytest.mark.parametrize("s", [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)])
def test_ray_axis_aligned_is_finite(two, haug, s):
    """The line condition is a cross product, so rays along the axes give finite f, g and derivatives
    (the thesis's (x - x0)/s_x + (y - y0)/s_y would divide by zero)."""
    for model, x in ((two, encode(two, (1.0, 2.0))), (haug, encode(haug, (0.5, 1.2), 0.3))):
        prob = ray_problem(model)
        p = prob.pack(u0=(0.2, 1.0), s=s)
        f, grad, g, jac = (np.asarray(t, float) for t in prob.fg_grad(x, p))
        assert np.all(np.isfinite(f)) and np.all(np.isfinite(grad))
        assert np.all(np.isfinite(g)) and np.all(np.isfinite(jac))


def test_ray_sense_and_phi_sign(two, haug):
    """sense = -1 is the minimizing form for voids (2.2.7): f = +reach/L.  phi_sign adds
    -phi_sign * phi_weight * phi (5.8): maximize ||u - u0|| +/- phi."""
    s = np.array([0.0, 1.0])
    t = ray_circle(U0, s)
    prob = ray_problem(two)
    x = encode(two, U0 + t * s)
    assert prob.evaluate(x, prob.pack(u0=U0, s=s, sense=-1))[0] == pytest.approx(t / L1, rel=EXACT)
    # no orientation: phi_sign changes nothing
    assert prob.evaluate(x, prob.pack(u0=U0, s=s, phi_sign=1))[0] == pytest.approx(-t / L1, rel=EXACT)

    L = haug.length_scale
    u0, u, phi = np.array([1.0, 1.0]), np.array([1.0, 1.6]), 0.3
    reach = 0.6 / L
    x = encode(haug, u, phi)
    for weight in (1.0, 2.0):
        prob = ray_problem(haug, phi_weight=weight)
        for sense in (1, -1):
            for sign in (0, 1, -1):
                f, _ = prob.evaluate(x, prob.pack(u0=u0, s=s, sense=sense, phi_sign=sign))
                assert f == pytest.approx(-sense * reach - sign * weight * phi, rel=EXACT, abs=EXACT)
    d = ray_problem(haug).pdefault
    assert {k: v for k, v in d.items() if k != "design"} == {"sense": 1.0, "phi_sign": 0.0}


@pytest.mark.parametrize("s", RAYS, ids=[f"s=({a:.3f},{b:.3f})" for a, b in RAYS])
def test_ray_ipopt_finds_circle_intersection(two, s):
    """IPOPT on the ray problem of two_leg_L1 from the radiating point lands on the closed-form
    intersection of the ray with |u| = 3.25 to 1e-7 (physical units), with l1.max active."""
    s = np.array(s)
    expected = U0 + ray_circle(U0, s) * s
    prob = ray_problem(two)
    res = get_solver("ipopt").solve(prob, encode(two, U0), prob.pack(u0=U0, s=s))
    assert res.success, res.message
    u, phi = decode(two, res.x)
    assert phi is None
    assert np.abs(u - expected).max() < 1e-7
    assert "l1.max" in res.active and "l2.max" not in res.active


# ================================================================ chord (b)
@pytest.mark.parametrize("theta_deg, omega_ccw, omega_cw", [
    (90.0, math.pi / 2, 3 * math.pi / 2),
    (-90.0, 3 * math.pi / 2, math.pi / 2),
    (45.0, math.pi / 4, 2 * math.pi - math.pi / 4),
    (180.0, math.pi, math.pi),
    (135.0, 3 * math.pi / 4, 5 * math.pi / 4),
    (-1.0, 2 * math.pi - math.radians(1.0), math.radians(1.0)),
    (1.0, math.radians(1.0), 2 * math.pi - math.radians(1.0)),
])
@pytest.mark.parametrize("s1_deg", [0.0, 30.0, -140.0])
def test_chord_omega(two, haug, s1_deg, theta_deg, omega_ccw, omega_cw):
    """omega (4.9): angle from s1 to s2 = u - u_b in the right-hand sense, in [0, 2 pi);
    direction = -1 measures it in the left-hand sense (4.12).  The point is at angle
    theta from s1 on the circle of radius l about u_b, so the circle equality is 0."""
    ub = circles(3.25, 3.0)
    l = 0.2
    s1 = unit(s1_deg)
    u = ub + l * unit(s1_deg + theta_deg)
    for model in (two, haug):
        L = model.length_scale
        prob = chord_problem(model)
        x = encode(model, u, 0.1)
        for direction, omega in ((1, omega_ccw), (-1, omega_cw)):
            f, g = prob.evaluate(x, prob.pack(ub=ub, s1=s1, l=l, direction=direction))
            assert f == pytest.approx(omega, abs=1e-12)
            assert named(prob, g)["chord.circle"] == pytest.approx(0.0, abs=EXACT)
        # default direction is counter-clockwise
        assert prob.evaluate(x, prob.pack(ub=ub, s1=s1, l=l))[0] == pytest.approx(omega_ccw, abs=1e-12)
        assert prob.names[-1] == "chord.circle" and prob.is_equality[-1]
        assert prob.gscale[-1] == pytest.approx(L)


def test_chord_omega_branch_cut_at_s1(two):
    """omega jumps from 2 pi to 0 across s1 itself: at theta = 0 exactly omega is 0 (or 2 pi when
    rounding puts s2 a hair clockwise of s1); for s1 = (1, 0) the cross product is exactly 0."""
    ub, l = circles(3.25, 3.0), 0.2
    prob = chord_problem(two)
    f, _ = prob.evaluate(encode(two, ub + (l, 0.0)), prob.pack(ub=ub, s1=(1.0, 0.0), l=l))
    assert f == 0.0
    for s1_deg in (30.0, -140.0, 77.0):
        f, _ = prob.evaluate(encode(two, ub + l * unit(s1_deg)), prob.pack(ub=ub, s1=unit(s1_deg), l=l))
        assert min(f, 2 * math.pi - f) == pytest.approx(0.0, abs=1e-12)
        assert 0.0 <= f <= 2 * math.pi      # -1e-17 + 2 pi rounds to 2 pi: the closed end is reachable


def test_chord_circle_off_the_circle_and_weights(two, haug):
    """chord.circle = (|u - u_b|^2 - l^2) / (2 l L); omega_weight scales omega; phi_sign adds
    -phi_sign * phi_weight * phi (5.9)."""
    ub, l = np.array([1.0, 2.0]), 0.25
    prob = chord_problem(two)
    for r in (0.1, 0.25, 0.4):
        _, g = prob.evaluate(encode(two, ub + r * unit(70.0)), prob.pack(ub=ub, s1=(1, 0), l=l))
        assert named(prob, g)["chord.circle"] == pytest.approx((r * r - l * l) / (2 * l * L1), rel=EXACT, abs=EXACT)
    x = encode(haug, ub + l * unit(90.0), 0.4)
    for ow, pw in ((1.0, 1.0), (2.0, 0.5)):
        prob = chord_problem(haug, phi_weight=pw, omega_weight=ow)
        for sign in (0, 1, -1):
            f, _ = prob.evaluate(x, prob.pack(ub=ub, s1=(1, 0), l=l, phi_sign=sign))
            assert f == pytest.approx(ow * math.pi / 2 - sign * pw * 0.4, rel=EXACT)


# ============================================================ radiating (2.12)
def test_radiating_two_leg(two):
    """||v(u) - v_bar||^2 / L^2 is zero where l1 = 2.75 and l2 = 3 (both mirror images)
    and the sum of squared scaled residuals elsewhere."""
    prob = radiating_problem(two)
    assert prob.nx == 2 and prob.ng == 0 and set(prob.pindex) == {"design"}
    for u in (U0, U0 * np.array([1, -1])):
        f, _ = prob.evaluate(u / L1, prob.pack())
        assert f == pytest.approx(0.0, abs=1e-24)
    u = np.array([1.0, 2.0])
    expected = ((math.hypot(1, 2) - 2.75) / L1) ** 2 + ((math.hypot(3, 2) - 3.0) / L1) ** 2
    assert prob.evaluate(u / L1, prob.pack())[0] == pytest.approx(expected, rel=EXACT)


def test_radiating_haug_and_w_bar(haug, model_writer):
    """haug_standard: w_bar = 0 (phi unlimited).  With orientation [0, 60deg] the default
    parameter is w_bar = 30deg (2.11)."""
    L = haug.length_scale
    prob = radiating_problem(haug)
    assert prob.nx == 2 and prob.pack()[prob.pindex["w"]].tolist() == [0.0]
    vbar = [(math.sqrt(2) + 2) / 2, (math.sqrt(2) + 2) / 2, (1 + math.sqrt(3)) / 2]
    x, y = 1.0, 1.4
    for phi in (0.0, 0.3):
        c, s = math.cos(phi), math.sin(phi)
        v = [math.hypot(x - c + 1, y - s), math.hypot(x - c - 1, y - s), math.hypot(x + c - 2, y + s)]
        expected = sum(((a - b) / L) ** 2 for a, b in zip(v, vbar))
        assert prob.evaluate(np.array([x, y]) / L, prob.pack(w=phi))[0] == pytest.approx(expected, rel=EXACT)
    path = model_writer.variant("orientation: [-90deg, 90deg]", "orientation: [0deg, 60deg]")
    m = load_model(path)
    rp = radiating_problem(m)
    assert rp.pack()[rp.pindex["w"]].tolist() == pytest.approx([math.pi / 6], rel=EXACT)


# ========================================================== bifurcation (2.20), (3.22), (3.23)
def test_bifurcation_haug_111(haug):
    """(3.22) at the (111) point (1, sqrt 3, 0), active l1.max, l2.max, l3.max: zero; elsewhere the
    sum of the squared scaled margins (angles in radians, lengths / L)."""
    L = haug.length_scale
    prob = bifurcation_problem(haug, ("l1.max", "l2.max", "l3.max"))
    assert prob.ng == 0 and set(prob.pindex) == {"design"}
    assert prob.evaluate(encode(haug, (1.0, math.sqrt(3)), 0.0), prob.pack())[0] == pytest.approx(0.0, abs=1e-24)
    x, y, phi = 0.9, 1.6, 0.1
    c, s = math.cos(phi), math.sin(phi)
    v = [math.hypot(x - c + 1, y - s), math.hypot(x - c - 1, y - s), math.hypot(x + c - 2, y + s)]
    expected = ((2 - v[0]) / L) ** 2 + ((2 - v[1]) / L) ** 2 + ((math.sqrt(3) - v[2]) / L) ** 2
    assert prob.evaluate(encode(haug, (x, y), phi), prob.pack())[0] == pytest.approx(expected, rel=EXACT)
    # an angle constraint enters unscaled: xi3 = 0 at the (111) point, so xi3.max's margin is pi/2
    prob = bifurcation_problem(haug, ("l1.max", "xi3.max"))
    assert prob.evaluate(encode(haug, (1.0, math.sqrt(3)), 0.0), prob.pack())[0] == pytest.approx((math.pi / 2) ** 2, rel=1e-12)
    # the active set may come as a list or a set (e.g. from a solver's active names)
    for active in (["l1.max", "l2.max", "l3.max"], {"l3.max", "l1.max", "l2.max"}, ("l1.max", "l2.max", "l3.max", "l1.max")):
        f, _ = bifurcation_problem(haug, active).evaluate(encode(haug, (x, y), phi), prob.pack())
        assert f == pytest.approx(expected, rel=EXACT)
    assert bifurcation_problem(haug, ["l1.max", "l2.max"]) is bifurcation_problem(haug, ("l1.max", "l2.max"))
    with pytest.raises(KeyError):
        bifurcation_problem(haug, ("l9.max",))
    with pytest.raises(KeyError):
        bifurcation_problem(haug, ("l1.max", "l2.max"), collinear="l7")


@pytest.mark.parametrize("active, r1, r2", [
    (("l1.max", "l2.max"), 3.25, 3.75),
    (("l1.min", "l2.max"), 2.25, 3.75),
    (("l1.max", "l2.min"), 3.25, 2.25),
    (("l2.min", "l1.min"), 2.25, 2.25),
])
def test_bifurcation_two_leg_annulus_intersection(two, active, r1, r2):
    """(2.20) is zero at the intersection of the two annulus circles named by the active set,
    (x, +-y) with x = (r1^2 - r2^2 + 16)/8."""
    prob = bifurcation_problem(two, active)
    u = circles(r1, r2)
    for point in (u, u * np.array([1, -1])):
        assert prob.evaluate(point / L1, prob.pack())[0] == pytest.approx(0.0, abs=1e-24)
    # off the point: ((|u| - r1)/L)^2 + ((|u - B| - r2)/L)^2
    q = u + np.array([0.05, -0.1])
    expected = ((np.linalg.norm(q) - r1) / L1) ** 2 + ((math.hypot(q[0] - XB, q[1]) - r2) / L1) ** 2
    assert prob.evaluate(q / L1, prob.pack())[0] == pytest.approx(expected, rel=1e-12)


def collinear_leg3_pose():
    """A haug_standard pose with leg 3 collinear with P, l3 = sqrt 3 (l3.max), l1 = 2 (l1.max).

    Collinear: B = E + s d, P = B - d, A = P - d for the platform direction d = (cos phi, sin phi),
    so l3 = |s|; take s = -sqrt 3.  Then A = E + k d with k = s - 2 and
    l1^2 = |A - C|^2 = 9 + 6 k cos phi + k^2 = 4 gives cos phi = (-5 - k^2) / (6 k);
    take phi < 0 so that P is above the base.
    """
    s = -math.sqrt(3)
    k = s - 2
    phi = -math.acos((-5 - k * k) / (6 * k))
    d = np.array([math.cos(phi), math.sin(phi)])
    P = np.array([2.0, 0.0]) + (s - 1) * d
    return P, phi


def test_collinear_pose_by_hand(haug):
    P, phi = collinear_leg3_pose()
    assert P[1] > 0
    assert haug.legs_at(P[0], P[1], phi)[[0, 2]] == pytest.approx([2.0, math.sqrt(3)], rel=EXACT)
    ab = np.asarray(haug.functions["collinearity"](P, [phi]), float).reshape(-1)
    assert ab[2] == pytest.approx(0.0, abs=EXACT)
    # leg 3 collinear with the platform is the (A.7) singularity
    assert haug.det_a_at(P[0], P[1], phi) == pytest.approx(0.0, abs=EXACT)


def test_collinearity_measure_is_a7_factor(haug):
    """For leg 3, a . b with a = B - E and b perpendicular to P - B equals
    -(2 sin phi - x sin phi + y cos phi), minus the (A.7) factor of det A."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        x, y, phi = rng.uniform(-2, 2), rng.uniform(0, 2), rng.uniform(-2, 2)
        ab = np.asarray(haug.functions["collinearity"]([x, y], [phi]), float).reshape(-1)
        c, s = math.cos(phi), math.sin(phi)
        assert ab[2] == pytest.approx(-(2 * s - x * s + y * c), rel=1e-12, abs=1e-12)


def test_bifurcation_collinear_323(haug):
    """(3.23): two active constraints plus (a_3 . b_3 / L^2)^2, zero at the hand-made pose."""
    L = haug.length_scale
    P, phi = collinear_leg3_pose()
    prob = bifurcation_problem(haug, ("l1.max", "l3.max"), collinear="l3")
    assert prob.evaluate(encode(haug, P, phi), prob.pack())[0] == pytest.approx(0.0, abs=1e-24)
    # without the collinearity term the same active set is also zero there; with another leg it is not
    assert bifurcation_problem(haug, ("l1.max", "l3.max")).evaluate(encode(haug, P, phi), prob.pack())[0] == \
        pytest.approx(0.0, abs=1e-24)
    f2 = bifurcation_problem(haug, ("l1.max", "l3.max"), collinear="l2").evaluate(encode(haug, P, phi), prob.pack())[0]
    assert f2 > 1e-3
    # off the pose: the squared margins plus the squared collinearity term
    x, y, ph = P[0] + 0.05, P[1] - 0.03, phi + 0.02
    c, s = math.cos(ph), math.sin(ph)
    l1 = math.hypot(x - c + 1, y - s)
    l3 = math.hypot(x + c - 2, y + s)
    ab3 = -(2 * s - x * s + y * c)
    expected = ((2 - l1) / L) ** 2 + ((math.sqrt(3) - l3) / L) ** 2 + (ab3 / L ** 2) ** 2
    assert prob.evaluate(encode(haug, (x, y), ph), prob.pack())[0] == pytest.approx(expected, rel=1e-12)


# ================================================================ nearest
def test_nearest_problem(two, haug):
    prob = nearest_problem(two)
    f, g = prob.evaluate(encode(two, (1.0, 2.0)), prob.pack(ut=(1.3, 1.6)))
    assert f == pytest.approx((0.3 ** 2 + 0.4 ** 2) / L1 ** 2, rel=EXACT)
    assert named(prob, g)["l1.max"] == pytest.approx((3.25 - math.sqrt(5)) / L1, rel=EXACT)
    prob = nearest_problem(haug)
    assert prob.names == haug.constraint_names
    _, g = prob.evaluate(encode(haug, (1.0, math.sqrt(3)), 0.0), prob.pack(ut=(0, 0)))
    g = named(prob, g)
    assert g["xi1.min"] == pytest.approx(math.pi / 3, abs=EXACT)                       # angles unscaled
    assert g["l1.min"] == pytest.approx((2 - math.sqrt(2)) / haug.length_scale, rel=EXACT)   # lengths / L
    assert prob.gscale.tolist() == [haug.length_scale] * 6 + [1.0] * 12


# ====================================================== derivatives vs differences
def central(fun, x, h=FD_STEP):
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((np.atleast_1d(fun(x + e)) - np.atleast_1d(fun(x - e))) / (2 * h))
    return np.column_stack(cols)


def fd_cases():
    two = load_model(MODELS / "two_leg_L1.yaml")
    haug = load_model(MODELS / "haug_standard.yaml")
    m2 = load_model(MODELS / "merlet_M2_C.yaml")
    P, phi = collinear_leg3_pose()
    cases = []
    for model, x in ((two, encode(two, (1.0, 2.0))), (haug, encode(haug, (0.5, 1.3), 0.3)),
                     (m2, encode(m2, (7.0, 14.0), 0.5))):
        for pb in (ray_problem, chord_problem, nearest_problem, radiating_problem):
            prob = pb(model)
            p = {"ray": dict(u0=(0.3, 0.8), s=unit(70.0), phi_sign=1),
                 "chord": dict(ub=(0.2, 0.9), s1=unit(10.0), l=0.3, direction=-1, phi_sign=-1),
                 "nearest": dict(ut=(1.0, 1.0)), "radiating": {}}[prob.kind]
            cases.append((f"{model.name}-{prob.kind}", prob, x[: prob.nx], prob.pack(**p)))
    cases.append(("haug-bifurcation", bifurcation_problem(haug, ("l1.max", "l2.max", "xi3.min")),
                  encode(haug, (0.9, 1.5), 0.2), None))
    cases.append(("haug-bifurcation-323", bifurcation_problem(haug, ("l1.max", "l3.max"), "l3"),
                  encode(haug, P + 0.1, phi + 0.1), None))
    cases.append(("two-bifurcation", bifurcation_problem(two, ("l1.max", "l2.min")), encode(two, (1.0, 2.0)),
                  None))
    return [(n, prob, x, prob.pack() if p is None else p) for n, prob, x, p in cases]


FD_CASES = fd_cases()


@pytest.mark.parametrize("name, prob, x, p", FD_CASES, ids=[c[0] for c in FD_CASES])
def test_problem_derivatives_against_finite_differences(name, prob, x, p):
    """grad f and jac g by CasADi AD (what a solver uses) against central differences of f and g."""
    f, grad, g, jac = (np.asarray(t, float) for t in prob.fg_grad(x, p))
    gfd = central(lambda t: prob.evaluate(t, p)[0], x)
    assert np.abs(grad.reshape(-1) - gfd.reshape(-1)).max() <= FD_TOL * max(1.0, np.abs(gfd).max())
    if prob.ng:
        jfd = central(lambda t: prob.evaluate(t, p)[1], x)
        assert np.abs(jac.reshape(jfd.shape) - jfd).max() <= FD_TOL * max(1.0, np.abs(jfd).max())


def test_bifurcation_family_is_each_bifurcation_problem(haug, two):
    """The one-problem family with the weights of an active set is (3.22)/(3.23) exactly."""
    from casws.problems import bifurcation_family, bifurcation_weights
    rng = np.random.default_rng(3)
    for model, cases in ((haug, [(("l1.max", "l2.max", "l3.max"), None), (("l1.max", "xi3.max"), None),
                                 (("l1.max", "l3.max"), "l3"), (("l2.min",), "l1")]),
                         (two, [((two.constraint_names[0], two.constraint_names[2]), None)])):
        fam = bifurcation_family(model)
        assert bifurcation_family(model) is fam
        for active, col in cases:
            one = bifurcation_problem(model, active, col)
            p = fam.pack(**bifurcation_weights(model, active, col))
            for _ in range(5):
                x = rng.normal(size=fam.nx)
                f1, f2 = one.evaluate(x, one.pack())[0], fam.evaluate(x, p)[0]
                assert abs(f1 - f2) <= 1e-13 * max(1.0, abs(f1))
    with pytest.raises(KeyError):
        bifurcation_weights(haug, ("l9.max",))
    with pytest.raises(KeyError):
        bifurcation_weights(haug, ("l1.max",), collinear="l7")


# ========================================================== the parameter ``design``
def _design_models():
    here = Path(__file__).resolve().parent / "designs"
    return [load_model(here / f"rd1-{k}-legs.yaml") for k in ("016", "036", "044", "072")]


def test_design_parameter_is_the_models_numbers():
    """Every problem of one design, evaluated with another design's ``design`` vector, is that
    other design's problem (same f and g to rounding), and designs of one structure (legs from
    base joints to platform joints, in any order and under any names) share one graph, so one
    compiled kernel."""
    from casws.problems import chord_problem, design_vector, nearest_problem, ray_problem
    from casws.solvers.lfopc.kernel import Kernel
    from casws.solvers.lfopc.library import FINAL, KernelLibrary
    models = _design_models()
    rng = np.random.default_rng(11)
    for build, extra in ((lambda m: chord_problem(m), dict(ub=(0.2, 0.9), s1=(0.6, 0.8), l=0.3)),
                         (lambda m: ray_problem(m), dict(u0=(0.3, 0.8), s=(0.8, -0.6))),
                         (lambda m: nearest_problem(m, fixed_w=True), dict(ut=(1.0, 1.0), w=0.2))):
        a = build(models[0])
        for m in models[1:]:
            b = build(m)
            assert a.fg.serialize() == b.fg.serialize()
            pb = b.pack(**extra)
            assert np.array_equal(pb[b.pindex["design"]], design_vector(m))
            for _ in range(4):
                x = rng.normal(size=a.nx)
                fa, ga = a.evaluate(x, pb)
                fb, gb = b.evaluate(x, pb)
                assert fa == pytest.approx(fb, rel=1e-12, abs=1e-12)
                assert np.allclose(ga, gb, rtol=1e-12, atol=1e-12)
                # and the margins are those of m's own graphs of numbers (an independent path)
                u, w = decode(m, x) if a.nx == 3 else (decode(m, np.append(x, 0.0))[0], 0.2)
                mine = np.asarray(m.functions["margins"](u, [w]), float).reshape(-1)
                nm = len(mine)
                unit = np.array([m.length_scale if k == "length" else 1.0 for k in m.constraint_units])
                assert np.allclose(ga[:nm] * unit, mine,
                                   rtol=1e-10, atol=1e-10 * m.length_scale)
    names = {KernelLibrary(Kernel(chord_problem(m))).name(FINAL) for m in models}
    assert len(names) == 1
    # another structure (a joint limit) is another graph
    joints = load_model(Path(__file__).resolve().parent / "designs" / "rd1-045-joints.yaml")
    assert KernelLibrary(Kernel(chord_problem(joints))).name(FINAL) not in names
