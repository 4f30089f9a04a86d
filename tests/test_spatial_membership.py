"""Exact membership of the spatial planes (casws.spatial.membership) against an independent
exact grid written here, closed-form areas, and the slack certificates.

The reference (:func:`reference_margins`) shares no code with casws.spatial: R by matrix
products, leg lengths by ``numpy.linalg.norm``, cone angles by ``arccos``, and the distance of
two segments by golden-section search over s of the (convex) distance from the point s of one
segment to the other segment, clamped projection, to 1e-12 of the legs' length.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from casws.model import load_model, model_from_dict
from casws.spatial.membership import OrientationMembership, SliceMembership
from spatial_reference import NEAR, reference, reference_margins

MODELS = Path(__file__).resolve().parents[1] / "models"
RNG = np.random.default_rng(20261224)


def load(stem):
    return load_model(MODELS / f"{stem}.yaml")


def plane_poses(mem, X, Y):
    return np.stack([np.ravel(c) for c in mem.poses(np.ravel(X), np.ravel(Y))], axis=1)


CASES = {
    "slice-800": ("nategh_agheli_hexapod", "slice", 800.0, (0.0, 0.0, 0.0)),
    "slice-650-tilted": ("nategh_agheli_hexapod", "slice", 650.0, (0.1, -0.05, 0.2)),
    "orientation-1000": ("nategh_agheli_hexapod", "orientation", (0.0, 0.0, 1000.0), 0.0),
    "orientation-off": ("nategh_agheli_hexapod", "orientation", (100.0, -50.0, 950.0), 0.3),
    "cones-slice-650": ("nategh_agheli_cones", "slice", 650.0, (0.0, 0.0, 0.0)),
    "cones-orientation": ("nategh_agheli_cones", "orientation", (0.0, 0.0, 800.0), 0.1),
    "interference-slice-650": ("nategh_agheli_interference", "slice", 650.0, (0.0, 0.0, 0.0)),
    "interference-slice-yaw": ("nategh_agheli_interference", "slice", 700.0, (0.0, 0.0, 0.3)),
    "interference-orientation": ("nategh_agheli_interference", "orientation", (0.0, 0.0, 800.0), 0.0),
}


def membership(case):
    stem, kind, a, b = CASES[case]
    model = load(stem)
    return model, (SliceMembership(model, a, b) if kind == "slice" else OrientationMembership(model, a, b))


def plane_reference(model, mem, X, Y):
    """The reference's (member, smallest margin) of the plane's points: in an orientation
    plane, on the plane's window of the torus (beyond it lie the set's copies 2 pi away, which
    are no members of the plane)."""
    ok, low = reference(model, plane_poses(mem, X, Y))
    if isinstance(mem, OrientationMembership):
        r0, r1, p0, p1 = mem.outer_box()
        ok = ok & (X >= r0) & (X <= r1) & (Y >= p0) & (Y <= p1)
    return ok, low


def grow(box, k):
    cx, cy, wx, wy = (box[0] + box[1]) / 2, (box[2] + box[3]) / 2, (box[1] - box[0]) / 2, (box[3] - box[2]) / 2
    return (cx - k * wx, cx + k * wx, cy - k * wy, cy + k * wy)


# ------------------------------------------------------------------ agreement
@pytest.mark.parametrize("case", list(CASES))
def test_membership_agrees_with_the_reference_on_random_points(case):
    """4000 uniform points in 1.2 x the default box: the same verdict as the reference wherever
    the reference's smallest margin is farther than NEAR from 0 (in an orientation plane, the
    reference on the plane's window of the torus: beyond it lie the set's copies 2 pi away,
    which are no members of the plane); the margins agree to 1e-9 L."""
    model, mem = membership(case)
    box = grow(mem.default_bbox(), 1.2)
    X, Y = RNG.uniform(box[0], box[1], 4000), RNG.uniform(box[2], box[3], 4000)
    ok, low = plane_reference(model, mem, X, Y)
    got = mem.member(X, Y)
    clear = np.abs(low) > NEAR
    assert clear.mean() > 0.99
    assert 0.02 < ok.mean() < 0.95, "the points must see both sides of the boundary"
    assert np.array_equal(got[clear], ok[clear]), f"{np.sum(got[clear] != ok[clear])} points disagree"
    L = model.length_scale
    for name, unit, m, r in zip(model.constraint_names, model.constraint_units, mem.margins(X, Y),
                                reference_margins(model, plane_poses(mem, X, Y))):
        tol = 1e-9 * L if unit == "length" else 1e-9
        assert np.max(np.abs(m - r)) <= tol, name


@pytest.mark.parametrize("case", ["slice-800", "cones-slice-650", "interference-slice-650", "interference-orientation",
                                  "cones-orientation"])
def test_member_area_equals_the_reference_grid(case):
    """A 300 x 300 grid of cell centres over the default box: the member areas of the membership
    and of the reference differ by at most the cells the reference cannot decide (none here)."""
    model, mem = membership(case)
    box = mem.default_bbox()
    n = 300
    hx, hy = (box[1] - box[0]) / n, (box[3] - box[2]) / n
    X, Y = np.meshgrid(box[0] + hx * (np.arange(n) + 0.5), box[2] + hy * (np.arange(n) + 0.5), indexing="ij")
    ok, low = reference(model, plane_poses(mem, X, Y))
    got = mem.member(X, Y).ravel()
    undecided = np.abs(low) <= NEAR
    assert np.sum(got != ok) <= np.sum(undecided)
    area_ref, area = ok.sum() * hx * hy, got.sum() * hx * hy
    assert abs(area - area_ref) <= undecided.sum() * hx * hy
    assert area > 0.02 * (box[1] - box[0]) * (box[3] - box[2])


@pytest.mark.parametrize("case", list(CASES))
def test_default_bbox_contains_every_member(case):
    """Members of a 200 x 200 grid over 1.6 x the box (the domain, for an orientation plane) all
    lie in the default box."""
    model, mem = membership(case)
    box = mem.default_bbox()
    big = grow(box, 1.6)
    if isinstance(mem, OrientationMembership):
        big = mem.outer_box()
    X, Y = np.meshgrid(np.linspace(big[0], big[1], 200), np.linspace(big[2], big[3], 200), indexing="ij")
    ok, _ = reference(model, plane_poses(mem, X, Y))
    x, y = X.ravel()[ok], Y.ravel()[ok]
    assert ok.any()
    assert x.min() >= box[0] and x.max() <= box[1] and y.min() >= box[2] and y.max() <= box[3]


# ---------------------------------------------------------------- closed forms
def concentric(cone=None):
    """Three legs from the origin to the working point: |P| in [1, 2] (and P within ``cone`` of z)."""
    data = {"name": "concentric", "base": {f"B{k}": [0, 0, 0] for k in range(3)},
            "platform": {f"P{k}": [0, 0, 0] for k in range(3)},
            "legs": [{"name": f"l{k + 1}", "base": f"B{k}", "platform": f"P{k}", "min": 1, "max": 2} for k in range(3)]}
    if cone is not None:
        data["joint_limits"] = [{"leg": "l1", "at": "base", "axis": [0, 0, 1], "max": cone}]
    return model_from_dict(data, "concentric")


@pytest.mark.parametrize("z, cone", [(0.5, None), (0.9, None), (0.5, 1.2), (1.2, 0.7)])
def test_slice_area_of_an_annulus(z, cone):
    """The slice z = Z of |P| in [1, 2] is the annulus sqrt(1 - Z^2) <= rho <= sqrt(4 - Z^2) (no
    hole for Z >= 1), cut by a base cone about z of half-angle a to rho <= Z tan a: area
    pi (R_out^2 - R_in^2), by a 600 x 600 grid to 0.5 %."""
    model = concentric(cone)
    mem = SliceMembership(model, z)
    r_in = math.sqrt(max(0.0, 1 - z * z))
    r_out = math.sqrt(4 - z * z) if cone is None else min(math.sqrt(4 - z * z), z * math.tan(cone))
    exact = math.pi * (r_out ** 2 - r_in ** 2)
    box = mem.default_bbox()
    assert box[1] >= r_out and box[0] <= -r_out
    n = 600
    hx, hy = (box[1] - box[0]) / n, (box[3] - box[2]) / n
    X, Y = np.meshgrid(box[0] + hx * (np.arange(n) + 0.5), box[2] + hy * (np.arange(n) + 0.5), indexing="ij")
    area = mem.member(X, Y).sum() * hx * hy
    assert area == pytest.approx(exact, rel=5e-3)


def tilt_model(alpha):
    """A platform joint at the working point over a base joint at the origin (the leg stays
    vertical at P = (0, 0, 1.5)) with a platform cone of half-angle alpha about the platform's z."""
    data = {"name": "tilt", "base": {f"B{k}": [0, 0, 0] for k in range(3)},
            "platform": {f"P{k}": [0, 0, 0] for k in range(3)},
            "legs": [{"name": f"l{k + 1}", "base": f"B{k}", "platform": f"P{k}", "min": 1, "max": 2} for k in range(3)],
            "joint_limits": [{"leg": "l1", "at": "platform", "axis": [0, 0, 1], "max": alpha}]}
    return model_from_dict(data, "tilt")


@pytest.mark.parametrize("alpha, yaw", [(0.5, 0.0), (1.0, 0.7)])
def test_orientation_area_of_a_tilt_cone(alpha, yaw):
    """R e_z has z-component cos(pitch) cos(roll) (whatever the yaw), so the plane is
    cos(roll) cos(pitch) >= cos(alpha): on the torus, a disc about (0, 0) of area
    int_{-alpha}^{alpha} 2 acos(cos alpha / cos r) dr (Gauss-Legendre, 200 nodes) and its copy
    about (pi, pi) (the same rotations with yaw + pi), both in the window; by a 600 x 600 grid to
    0.5 %."""
    mem = OrientationMembership(tilt_model(alpha), (0.0, 0.0, 1.5), yaw)
    t, w = np.polynomial.legendre.leggauss(200)
    r = alpha * t
    exact = float(np.sum(w * alpha * 2 * np.arccos(np.clip(math.cos(alpha) / np.cos(r), -1, 1))))
    box = mem.default_bbox()
    n = 600
    hx, hy = (box[1] - box[0]) / n, (box[3] - box[2]) / n
    X, Y = np.meshgrid(box[0] + hx * (np.arange(n) + 0.5), box[2] + hy * (np.arange(n) + 0.5), indexing="ij")
    assert mem.member(X, Y).sum() * hx * hy == pytest.approx(2 * exact, rel=5e-3)
    assert box[1] >= alpha and box[0] <= -alpha and box[3] >= alpha and box[2] <= -alpha


# ------------------------------------------------------------------- the slack
@pytest.mark.parametrize("case", list(CASES))
def test_slack_certificates(case):
    """For 2000 random points x and radii r (1e-3 to 3e-2 of the box's diagonal): where
    member(x, slack=r) fails, no point of 64 within r of x (12 on the circle) is a member; where
    member(x, slack=-r) holds, every such point is.  Some points must change verdict with the
    slack (a test that can fail)."""
    model, mem = membership(case)
    box = grow(mem.default_bbox(), 1.1)
    size = math.hypot(box[1] - box[0], box[3] - box[2])
    n, k = 2000, 64
    X, Y = RNG.uniform(box[0], box[1], n), RNG.uniform(box[2], box[3], n)
    r = size * np.array([1e-3, 3e-3, 1e-2, 3e-2])[RNG.integers(0, 4, n)]
    widened, narrowed = np.zeros(n, bool), np.zeros(n, bool)
    for level in np.unique(r):
        sel = r == level
        widened[sel], narrowed[sel] = mem.member(X[sel], Y[sel], slack=level), mem.member(X[sel], Y[sel], slack=-level)
    plain = mem.member(X, Y)
    assert np.all(widened >= plain) and np.all(narrowed <= plain)
    ang = np.concatenate([np.linspace(0, 2 * np.pi, 12, endpoint=False), RNG.uniform(0, 2 * np.pi, k - 12)])
    rad = np.concatenate([np.ones(12), np.sqrt(RNG.uniform(0, 1, k - 12))])
    for sel, want in ((~widened, False), (narrowed, True)):
        idx = np.flatnonzero(sel)
        PX = X[idx, None] + r[idx, None] * rad * np.cos(ang)
        PY = Y[idx, None] + r[idx, None] * rad * np.sin(ang)
        ok, _ = plane_reference(model, mem, PX.ravel(), PY.ravel())
        ok = ok.reshape(PX.shape)
        assert (ok == want).all(), f"{case}: {np.sum((ok != want).any(axis=1))} certificates broken"
    assert np.sum(widened != plain) + np.sum(narrowed != plain) >= 20


@pytest.mark.parametrize("case", ["slice-650-tilted", "orientation-off", "interference-orientation",
                                  "cones-orientation"])
def test_lipschitz_constants(case):
    """Over 3000 random steps of length r in the plane, each leg length changes by at most rho_i
    (r in a slice, r |p_i| in the orientation plane), each pair's distance by at most its
    pair reach, each cone angle by at most asin(rho_i / min |d_i|) (+ r at the platform in
    the orientation plane): the bounds of the module docstring, checked by the reference."""
    model, mem = membership(case)
    box = mem.default_bbox()
    n, r = 3000, 1e-2 * math.hypot(box[1] - box[0], box[3] - box[2])
    X, Y = RNG.uniform(box[0], box[1], n), RNG.uniform(box[2], box[3], n)
    a = RNG.uniform(0, 2 * np.pi, n)
    m0 = reference_margins(model, plane_poses(mem, X, Y))
    m1 = reference_margins(model, plane_poses(mem, X + r * np.cos(a), Y + r * np.sin(a)))
    names = model.constraint_names
    rho, pair, turn = mem.joint_reach(r), mem.pair_reach(r), mem.axis_turn(r)
    lengths = [np.minimum(m0[2 * i] + leg.min, m1[2 * i] + leg.min) for i, leg in enumerate(model.legs)]
    for k, name in enumerate(names):
        dm = np.abs(m1[k] - m0[k])
        if name.startswith("l"):
            bound = rho[int(name[1]) - 1]
        elif name.startswith("clear"):
            bound = pair[model.pairs.index(tuple(int(c) - 1 for c in name[5:].split("_")))]
        elif name.startswith("cone"):
            c = model.cones[[cc.name for cc in model.cones].index(name)]
            bound = np.arcsin(np.minimum(1, rho[c.leg_index] / lengths[c.leg_index])) + (turn if c.at == "platform" else 0)
        else:
            bound = r
        assert np.all(dm <= bound * (1 + 1e-9) + 1e-12), (name, float(np.max(dm - bound)))
        assert np.max(dm) >= 0.2 * np.max(bound), (name, "the bound should be approached")
