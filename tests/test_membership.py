"""casws.membership: exact membership of every class, and its slack certificates."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from casws.fastcall import FastCall
from casws.grid import annuli_area, default_bbox
from casws.membership import Membership, class_window
from casws.model import load_model, model_from_dict

MODELS = Path(__file__).resolve().parents[1] / "models"

#: A model with every kind of limit: asymmetric and one-sided joint limits at the platform and
#: at the base, and orientation limits.
MIXED = {
    "name": "mixed-limits",
    "base": {"C": [-1, 0], "D": [1, 0], "E": [2, 0]},
    "platform": {"A": [-1, 0], "B": [1, 0]},
    "legs": [{"name": "l1", "base": "C", "platform": "A", "min": "sqrt(2)", "max": 2},
             {"name": "l2", "base": "D", "platform": "A", "min": "sqrt(2)", "max": 2},
             {"name": "l3", "base": "E", "platform": "B", "min": 1, "max": "sqrt(3)"}],
    "joint_limits": [{"leg": "l1", "at": "platform", "min": "-100deg", "max": "30deg"},
                     {"leg": "l3", "at": "base", "max": "40deg"},
                     {"leg": "l2", "at": "base", "min": "-150deg"}],
    "orientation": ["-90deg", "120deg"],
}


def _models():
    return [model_from_dict(MIXED)] + [load_model(MODELS / f"{n}.yaml")
                                       for n in ("haug_standard", "merlet_M3_centroid", "merlet_M4_C")]


def _brute(model, X, Y, quantifier, window, k=20001, chunks=8):
    """Membership by dense sampling of phi with the model's own margins (the CasADi graph).

    The margins at the ``k`` orientations are evaluated ``chunks`` interleaved subsets at a time
    (every ``chunks``-th sample), through one mapped Function called by :class:`FastCall` (the
    ordinary call's numpy conversion cost more than the evaluation); the sampling stops once the
    answer is known (a feasible orientation for "some", an infeasible one for "every"), so the
    result is that of all ``k`` samples."""
    f = model.functions["margins"]
    lo, hi = window
    phis = np.linspace(lo, hi, k) if quantifier != "fixed" else np.array([lo])
    parts = [phis[j::chunks] for j in range(min(chunks, len(phis)))]
    calls = {}
    out = np.zeros(len(X), bool)
    for i, (x, y) in enumerate(zip(X, Y)):
        for part in parts:
            n = len(part)
            if n not in calls:
                calls[n] = (FastCall(f.map(n)), f.size1_out(0))
            call, rows = calls[n]
            m = call(np.tile([x, y], n), part)[0].reshape(rows, n, order="F").min(axis=0)
            ok = (m >= -1e-9).all() if quantifier == "every" else (m >= -1e-9).any()
            out[i] = ok
            if ok != (quantifier == "every"):
                break
    return out


@pytest.mark.parametrize("workspace,phi,rng", [("maximal", None, None), ("constant", 0.3, None),
                                               ("inclusive", None, (-0.5, 0.2)), ("total", None, (-0.2, 0.1))])
def test_membership_matches_dense_phi_sampling(workspace, phi, rng):
    """Away from the boundary (where a dense phi sampling is exact too), the roots-and-midpoints
    test agrees with the margins of the model's CasADi graph sampled at 20001 orientations
    (80 random points per model)."""
    gen = np.random.default_rng(3)
    for model in _models()[:2]:
        mem = Membership(model, workspace, phi, rng)
        b = default_bbox(model)
        X, Y = gen.uniform(b[0], b[1], 80), gen.uniform(b[2], b[3], 80)
        exact = mem.member(X, Y)
        # keep the points that are not within 1e-3 of the boundary (both slack tests agree)
        sure = mem.member(X, Y, slack=1e-3) == mem.member(X, Y, slack=-1e-3)
        q, window = class_window(model, workspace, phi, rng)
        brute = _brute(model, X[sure], Y[sure], q, window)
        assert np.array_equal(exact[sure], brute)
        assert sure.sum() > 50


def test_two_leg_membership_is_the_intersection_of_annuli():
    """Two legs from A = (0, 0) and B = (4, 0) with the platform joints at P: a closed form."""
    m = load_model(MODELS / "two_leg_L1.yaml")
    (a, b), (c, d) = ((leg.min, leg.max) for leg in m.legs)
    gen = np.random.default_rng(0)
    X, Y = gen.uniform(-3, 7, 20000), gen.uniform(-5, 5, 20000)
    r1, r2 = np.hypot(X, Y), np.hypot(X - 4, Y)
    truth = (r1 >= a) & (r1 <= b) & (r2 >= c) & (r2 <= d)
    assert np.array_equal(Membership(m).member(X, Y), truth)
    # the widened test is the intersection of the annuli widened by the slack, exactly
    s = 0.05
    wide = (r1 >= a - s) & (r1 <= b + s) & (r2 >= c - s) & (r2 <= d + s)
    assert np.array_equal(Membership(m).member(X, Y, slack=s), wide)
    assert annuli_area(a, b, c, d, 4.0) > 0


@pytest.mark.parametrize("workspace,phi,rng", [("maximal", None, None), ("constant", 0.3, None),
                                               ("inclusive", None, (-0.5, 0.2)), ("total", None, (-0.2, 0.1))])
def test_slack_certificates(workspace, phi, rng):
    """A centre that fails the test widened by r has no member within r; one that passes the test
    narrowed by r has only members within r (300 points of the disc each)."""
    assert check_certificates(_models(), workspace, phi, rng, np.random.default_rng(1), 400, (20, 200)) > 500


def check_certificates(models, workspace, phi, rng, gen, n, fractions) -> int:
    """Assert the slack certificates on ``n`` random centres of each model's reach box, for disc radii
    of the box's size over ``fractions``: a centre whose widened test (slack r) fails has no member in
    the disc of radius r about it, one whose narrowed test passes has no non-member there (300 points
    of each disc).  Returns how many centres either test decided."""
    checked = 0
    for model in models:
        mem = Membership(model, workspace, phi, rng)
        b = default_bbox(model)
        D = max(b[1] - b[0], b[3] - b[2])
        C = np.column_stack([gen.uniform(b[0], b[1], n), gen.uniform(b[2], b[3], n)])
        ang, rad = gen.uniform(0, 2 * np.pi, 300), np.sqrt(gen.uniform(0, 1, 300))
        for r in (D / f for f in fractions):
            disc = r * rad[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
            out = ~mem.member(C[:, 0], C[:, 1], slack=r)
            inn = mem.member(C[:, 0], C[:, 1], slack=-r)
            ks = np.flatnonzero(out | inn)
            P = C[ks, None, :] + disc[None]                   # the disc about each of those centres
            got = mem.member(P[..., 0], P[..., 1])            # (centres, 300): one call for all discs
            bad_out = ks[out[ks] & got.any(axis=1)]
            bad_inn = ks[inn[ks] & ~got.all(axis=1)]
            assert bad_out.size == 0, (model.name, r, C[bad_out])
            assert bad_inn.size == 0, (model.name, r, C[bad_inn])
            checked += ks.size
    return checked


def test_one_sided_limit_is_an_arc_up_to_the_cut():
    """zeta3 <= 40deg with no minimum: the arc (-180deg, 40deg]; the widened test reaches past the
    branch cut at +-180deg by asin(r / l3_min), both ways."""
    m = model_from_dict(MIXED)
    mem = Membership(m)
    lim = mem.limits(0.1)
    k = list(lim.arc_leg).index(2)
    assert lim.arc_lo[k] == pytest.approx(-math.pi - math.asin(0.1 / 1.0), abs=1e-8)
    assert lim.arc_lo[k] + lim.arc_w[k] == pytest.approx(math.radians(40) + math.asin(0.1), abs=1e-8)


def test_worst_phi_of_the_total_class():
    """The worst orientation of a range is where the smallest margin is least: checked against a
    dense sampling of the range."""
    m = load_model(MODELS / "merlet_M3_centroid.yaml")
    mem = Membership(m, "total", phi_range=(-0.9, -0.6))
    gen = np.random.default_rng(2)
    pts = np.column_stack([gen.uniform(5, 15, 40), gen.uniform(0, 10, 40)])
    phi, val = mem.worst_phi(pts[:, 0], pts[:, 1])
    grid = np.linspace(-0.9, -0.6, 30001)
    dense = np.array([mem.min_margin(x, y, grid).min() for x, y in pts])
    assert np.all(val <= dense + 1e-9)
    assert np.allclose(val, dense, atol=1e-7)
    assert np.all((phi >= -0.9 - 1e-12) & (phi <= -0.6 + 1e-12))


def test_slack_scales_with_a_small_design():
    """The slack TOL is relative to the design's size (membership.tolerance_scale), not to 1: a
    two-leg design of millimetres given in metres (legs 1-1.5e-3) has a point 1e-8 of l1.max
    beyond its outer circle out and one 1e-8 inside in, as the same design in millimetres does,
    where a slack of 1e-9 m would take both in."""
    from casws.membership import tolerance_scale
    from casws.model import model_from_dict

    def two_leg(k):
        return model_from_dict({
            "name": "two-leg-mm" if k < 1 else "two-leg", "base": {"A": [0.0, 0.0], "B": [1.0 * k, 0.0]}, "platform": {"P": [0.0, 0.0]},
            "legs": [{"name": "l1", "base": "A", "platform": "P", "min": 1.0 * k, "max": 1.5 * k},
                     {"name": "l2", "base": "B", "platform": "P", "min": 1.0 * k, "max": 1.5 * k}]})
    for k in (1.0, 1e-3):
        m = two_leg(k)
        assert tolerance_scale(m) == pytest.approx(1.0 if k == 1.0 else 1.5e-3)
        mem = Membership(m)
        th = math.radians(55.0)                         # |P - B| in (k, 1.5 k): cos th in (1/3, 3/4)
        r = 1.5 * k * np.array([1.0 + 1e-8, 1.0 - 1e-8])
        x, y = r * math.cos(th), r * math.sin(th)
        assert 1.0 * k < math.hypot(x[0] - k, y[0]) < 1.5 * k
        assert mem.member(x, y).tolist() == [False, True]
