"""The NLPs of spatial planes (casws.spatial.problems), solved by LFOPC and IPOPT.

Closed forms: at z = 800 and R = I the Nategh-Agheli slice is the intersection of the discs
of radius rho = sqrt(1100^2 - 800^2) about c_i = (b_i - p_i)_xy (l_min = 604.87 < 800 never
binds), so a ray from u0 along s leaves it at ``min_i t_i``, t_i the positive root of
``|u0 + t s - c_i| = rho``; a chord of length l from a point of arc k, measured from the
outward normal s1, ends at ``ub + l R(pi/2 + asin(l / 2 rho)) s1``; the nearest member to an
outside point beyond arc k is its projection onto circle k; the corner of l3.max and l4.max
is the intersection of their circles, on y = 0 by symmetry.  In the orientation plane, a
platform joint at the working point above its base joint with a platform cone of half-angle
alpha about the platform's z axis is feasible where ``cos(roll) cos(pitch) >= cos(alpha)``.

Where no closed form exists (cones, interference), both backends solve the same
sub-problems and must agree: the same active set, points within 1e-6 of the plane's
diameter, and both on the exact boundary by the membership (member with slack +1e-6 D,
not with -1e-6 D).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from casws import problems as planar_problems
from casws.model import load_model, model_from_dict
from casws.spatial.plane import orientation_plane, slice_plane
from casws.spatial.problems import plane_problems

MODELS = Path(__file__).resolve().parents[1] / "models"
AGREE = 1e-6          # of the plane's diameter: the measure for boundary points
RHO = math.sqrt(1100.0 ** 2 - 800.0 ** 2)


def load(stem):
    return load_model(MODELS / f"{stem}.yaml")


@pytest.fixture(params=["lfopc", "ipopt"])
def solver(request):
    """Each backend in turn (the session's, tests/conftest.py)."""
    return request.getfixturevalue(request.param)


@pytest.fixture(scope="module")
def base_slice():
    return slice_plane(load("nategh_agheli_hexapod"), 800.0)


def centres(model):
    return np.array([[b[0] - p[0], b[1] - p[1]] for b, p in ((l.base_xyz, l.platform_xyz) for l in model.legs)])


def ray_exit(model, u0, s):
    """(t, leg index) of the first exit of the ray from the discs (module docstring)."""
    q = np.asarray(u0) - centres(model)
    b = q @ s
    t = -b + np.sqrt(b * b - (np.sum(q * q, axis=1) - RHO ** 2))
    return float(t.min()), int(t.argmin())


def diameter(plane):
    box = plane.bbox()
    return math.hypot(box[1] - box[0], box[3] - box[2])


def unit(a):
    return np.array([math.cos(a), math.sin(a)])


def solve(solver, problem, start, **values):
    r = solver.solve(problem, problem.encode(start), problem.pack(**values))
    assert r.success, (solver.name, problem.kind, r.status, r.message)
    return r


def on_boundary(plane, u, tol):
    return bool(plane.member(u[0], u[1], tol)) and not bool(plane.member(u[0], u[1], -tol))


# ------------------------------------------------------------------ layout
def test_parameters_and_rows_follow_the_planar_problems(base_slice):
    """The p layout starts as casws.problems' (u0, s, sense, phi_sign / ub, s1, l, direction,
    phi_sign), then fixed (4) and design; the last rows are ray.line, ray.forward / chord.circle,
    scaled by L; the design default is the model's numbers, the fixed default the plane's."""
    haug = load("haug_standard")
    pr = base_slice.problems
    for mine, theirs in ((pr.ray, planar_problems.ray_problem(haug)), (pr.chord, planar_problems.chord_problem(haug))):
        common = [k for k in theirs.pindex if k != "design"]
        assert list(mine.pindex)[:len(common)] == common
        assert all(mine.pindex[k] == theirs.pindex[k] for k in common)
        n = theirs.pindex["design"].start
        assert mine.pindex["fixed"] == slice(n, n + 4)
        assert mine.pdefault["fixed"] == pytest.approx([800.0, 0, 0, 0])
        assert mine.pdefault["design"] == pytest.approx(base_slice.model.geometry.vector())
    assert pr.ray.names[-2:] == ("ray.line", "ray.forward") and pr.chord.names[-1] == "chord.circle"
    L = base_slice.model.length_scale
    assert pr.ray.scale == L and pr.ray.gscale[-1] == L and pr.ray.gscale[0] == L        # l1.min: a length
    assert pr.ray.is_equality[-2] and not pr.ray.is_equality[-1]


def test_one_structure_one_graph():
    """Two slices of one model share their NLP graphs (the fixed values and the pairs' scales
    are parameters); an interference pair is one row ``clear<i>_<j>`` whose gscale undoes its
    scale; with ``interference="plane"`` it is a separating plane (n, c) in x and five rows,
    ``.n`` an equality, the plane started halfway between the closest points."""
    m = load("nategh_agheli_interference")
    a = plane_problems(m, "slice", (700, 0, 0, 0), ((0, 1),), (20.0,))
    b = plane_problems(m, "slice", (650, 0.1, 0, 0), ((0, 1),), (30.0,))
    assert a.ray.nlp is b.ray.nlp and a.ray.pdefault["fixed"][0] == 700 and b.ray.pdefault["fixed"][0] == 650
    assert a.ray.nx == 2 and [n for n in a.ray.names if n.startswith("clear")] == ["clear1_2"]
    k = a.ray.names.index("clear1_2")
    assert a.ray.gscale[k] == pytest.approx(m.length_scale / 20) and b.ray.gscale[k] == pytest.approx(m.length_scale / 30)
    assert a.ray.pdefault["clear_scale"] == pytest.approx([20.0])
    u = np.array([30.0, -20.0])
    _, g = a.ray.evaluate(a.ray.encode(u), a.ray.default_p())
    exact = m.margins_at(*u, 700, 0, 0, 0)["clear1_2"]
    assert g[k] * a.ray.gscale[k] == pytest.approx(exact, abs=1e-9 * m.length_scale)
    c = plane_problems(m, "slice", (700, 0, 0, 0), ((0, 1),), interference="plane")
    assert c.ray.nx == 2 + 4 and c.ray.index["sep"] == slice(2, 6)
    rows = [n for n in c.ray.names if n.startswith("clear")]
    assert rows == ["clear1_2.b1", "clear1_2.p1", "clear1_2.b2", "clear1_2.p2", "clear1_2.n"]
    assert c.ray.is_equality[c.ray.names.index("clear1_2.n")]
    x0 = c.ray.encode(u)
    _, g = c.ray.evaluate(x0, c.ray.default_p())
    contacts = np.array([g[c.ray.names.index(n)] for n in rows[:4]]) * m.length_scale
    assert contacts.min() == pytest.approx(exact / 2, abs=1e-9 * m.length_scale)      # half the clearance
    assert g[c.ray.names.index("clear1_2.n")] == pytest.approx(0.0, abs=1e-15)        # |n| = 1


def test_separating_planes_place_the_same_points_with_ipopt(ipopt):
    """The alternative formulation (separating planes, module docstring): IPOPT's rays end
    where the distance formulation's do, to 1e-8 of the diameter, on the same constraint."""
    plane = slice_plane(load("nategh_agheli_interference"), 650.0)
    alt = plane_problems(plane.model, "slice", plane.fixed_values, plane.pairs, interference="plane")
    D = diameter(plane)
    for a in (0.2, 1.4, 2.6, 3.8, 5.0):
        r1 = solve(ipopt, plane.problems.ray, [0.0, 0.0], u0=[0.0, 0.0], s=unit(a))
        r2 = solve(ipopt, alt.ray, [0.0, 0.0], u0=[0.0, 0.0], s=unit(a))
        assert np.hypot(*(plane.problems.ray.decode_u(r1.x) - alt.ray.decode_u(r2.x))) <= 1e-8 * D
        assert plane.active_of(r1.active) == plane.active_of(r2.active)


# ---------------------------------------------------------- closed forms
def test_ray_exits_where_the_discs_say(base_slice, solver):
    model, ray = base_slice.model, base_slice.problems.ray
    u0 = np.array([20.0, -10.0])
    for a in np.radians([17, 71, 133, 200, 251, 318]):
        s = unit(a)
        r = solve(solver, ray, u0, u0=u0, s=s)
        t, k = ray_exit(model, u0, s)
        assert ray.decode_u(r.x) == pytest.approx(u0 + t * s, abs=AGREE * diameter(base_slice))
        assert base_slice.active_of(r.active) == (f"l{k + 1}.max",)


def test_chord_steps_along_the_arc(base_slice, solver):
    model, chord = base_slice.model, base_slice.problems.chord
    c = centres(model)
    for a in np.radians([17, 133, 251]):
        t, k = ray_exit(model, np.zeros(2), unit(a))
        ub = t * unit(a)
        s1 = (ub - c[k]) / RHO                               # the outward normal of arc k
        l = 20.0
        turn = math.pi / 2 + math.asin(l / (2 * RHO))
        rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
        expected = ub + l * rot @ s1
        assert all(np.hypot(*(expected - c[j])) < RHO - 1 for j in range(6) if j != k)   # still arc k
        r = solve(solver, chord, ub - l * s1, ub=ub, s1=s1, l=l)          # started inwards, on the circle
        u = chord.decode_u(r.x)
        assert u == pytest.approx(expected, abs=AGREE * diameter(base_slice))
        assert np.hypot(*(u - ub)) == pytest.approx(l, abs=1e-9 * model.length_scale)
        assert base_slice.active_of(r.active) == (f"l{k + 1}.max",)


def test_nearest_member_is_the_projection(base_slice, solver):
    model, near = base_slice.model, base_slice.problems.nearest
    c = centres(model)
    t, k = ray_exit(model, np.zeros(2), unit(math.radians(133)))
    target = 1.3 * t * unit(math.radians(133))
    expected = c[k] + RHO * (target - c[k]) / np.hypot(*(target - c[k]))
    r = solve(solver, near, target, ut=target)
    assert near.decode_u(r.x) == pytest.approx(expected, abs=AGREE * diameter(base_slice))


def test_bifurcation_least_squares_finds_the_corner(base_slice, solver):
    """The corner of l3.max and l4.max: x = c3x + sqrt(rho^2 - c3y^2), y = 0."""
    model, fam = base_slice.model, base_slice.problems.bifurcation
    names = fam.meta["names"]
    w = np.array([1.0 if n in ("l3.max", "l4.max") else 0.0 for n in names])
    r = solve(solver, fam, [590.0, 12.0], active=w)
    c3 = centres(model)[2]
    expected = [c3[0] + math.sqrt(RHO ** 2 - c3[1] ** 2), 0.0]
    assert fam.decode_u(r.x) == pytest.approx(expected, abs=AGREE * diameter(base_slice))
    assert r.f == pytest.approx(0.0, abs=1e-16)


def tilt_plane(alpha, yaw):
    data = {"name": "tilt", "base": {f"B{k}": [0, 0, 0] for k in range(3)},
            "platform": {f"P{k}": [0, 0, 0] for k in range(3)},
            "legs": [{"name": f"l{k + 1}", "base": f"B{k}", "platform": f"P{k}", "min": 1, "max": 2} for k in range(3)],
            "joint_limits": [{"leg": "l1", "at": "platform", "axis": [0, 0, 1], "max": alpha}]}
    return orientation_plane(model_from_dict(data, "tilt"), (0.0, 0.0, 1.5), yaw)


def test_orientation_ray_on_a_tilt_cone(solver):
    """The ray from (0, 0) along (cos a, sin a) leaves cos(roll) cos(pitch) >= cos(0.6) at the
    root t of cos(t cos a) cos(t sin a) = cos(0.6) (bisection, to 1e-15)."""
    plane = tilt_plane(0.6, 0.4)
    ray = plane.problems.ray
    assert plane.scale == 1.0 and ray.scale == 1.0          # angles: A = min(1, L / lever arm) = 1
    for a in (0.3, 1.9, 4.0):
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if math.cos(mid * math.cos(a)) * math.cos(mid * math.sin(a)) > math.cos(0.6) else (lo, mid)
        r = solve(solver, ray, [0.0, 0.0], u0=[0.0, 0.0], s=unit(a))
        assert ray.decode_u(r.x) == pytest.approx(lo * unit(a), abs=1e-9)
        assert plane.active_of(r.active) == ("cone1.platform",)


# ------------------------------------------------- both backends, no closed form
PLANES = {
    "cones-slice-650": lambda: slice_plane(load("nategh_agheli_cones"), 650.0),
    "cones-orientation": lambda: orientation_plane(load("nategh_agheli_cones"), (0.0, 0.0, 800.0), 0.1),
    "interference-slice-650": lambda: slice_plane(load("nategh_agheli_interference"), 650.0),
    "interference-slice-tilted": lambda: slice_plane(load("nategh_agheli_interference"), 700.0, (0.05, 0.0, 0.2)),
    "interference-orientation": lambda: orientation_plane(load("nategh_agheli_interference"), (0.0, 0.0, 800.0)),
}


@pytest.mark.parametrize("case", list(PLANES))
def test_backends_agree_on_rays_and_chords(case, lfopc, ipopt):
    """Rays from the home point in 5 directions, then a chord of L/20 (a tenth of a radian for
    an orientation plane) from each end: both backends succeed with the same active set, points
    within 1e-6 D, on the exact boundary."""
    plane = PLANES[case]()
    D = diameter(plane)
    ray, chord = plane.problems.ray, plane.problems.chord
    step = 0.05 * plane.scale
    families = set()
    for a in np.linspace(0.2, 2 * math.pi + 0.2, 5, endpoint=False):
        s = unit(a)
        ends = []
        for solver in (lfopc, ipopt):
            r = solve(solver, ray, [0.0, 0.0], u0=[0.0, 0.0], s=s)
            u = ray.decode_u(r.x)
            assert on_boundary(plane, u, AGREE * D), (solver.name, a, u)
            ends.append((u, plane.active_of(r.active)))
        (u1, a1), (u2, a2) = ends
        assert a1 == a2 and len(a1) >= 1 and np.hypot(*(u1 - u2)) <= AGREE * D, (a, a1, a2, u1, u2)
        families |= {re.match(r"[a-z]+", n).group() for n in a1}
        steps = []
        for solver in (lfopc, ipopt):
            r = solve(solver, chord, u1 - step * s, ub=u1, s1=s, l=step)
            u = chord.decode_u(r.x)
            assert on_boundary(plane, u, AGREE * D) and np.hypot(*(u - u1)) == pytest.approx(step, rel=1e-9)
            steps.append((u, plane.active_of(r.active)))
        assert steps[0][1] == steps[1][1] and np.hypot(*(steps[0][0] - steps[1][0])) <= AGREE * D
    assert families & {"cone", "clear"}, f"{case}: the design's constraint must bound the plane ({families})"


def test_interference_boundary_is_the_exact_distance(lfopc, ipopt):
    """On the interference slice z = 650 the rays end where the exact segment distance of the
    active pair equals D (the membership's margin clear<i>_<j> within 1e-6 D of 0), whatever the
    pair's row scale."""
    plane = PLANES["interference-slice-650"]()
    D, ray = diameter(plane), plane.problems.ray
    names = plane.constraint_names
    seen = 0
    for a in (0.2, 1.4, 2.6, 3.8, 5.0):
        for solver in (lfopc, ipopt):
            r = solve(solver, ray, [0.0, 0.0], u0=[0.0, 0.0], s=unit(a))
            u = ray.decode_u(r.x)
            for name in plane.active_of(r.active):
                m = float(plane.margins(u[0], u[1])[names.index(name)])
                assert abs(m) <= AGREE * D, (name, m)
                seen += name.startswith("clear")
    assert seen >= 4
