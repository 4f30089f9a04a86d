"""Projection-intersection points (4.2.6): where two bifurcation paths cross in the x-y plane only.

Two neighbours on the boundary can lie on different bifurcation paths at
very different orientations, with no corner between them in x-y-phi.  The
boundary then turns at the P-I point, the crossing of the two paths'
projections, which the least squares of :func:`~casws.problems.pi_point_problem`
locates: (u, phi1, phi2) with the first path's constraints active at
(u, phi1) and the second's at (u, phi2).  The exact membership scan of each
step (:mod:`.chord`, :mod:`.ray`) already keeps the trace on the true
boundary past a P-I point; this only puts the corner itself in place.
"""

from __future__ import annotations

import math

import numpy as np

from ..problems import crossing_family, pi_point_problem
from .placement import on_boundary, snap
from ..geometry import unit
from .state import TracePoint

__all__ = ["pi_between", "pi_solve", "between", "crossing_between"]


def pi_solve(ctx, a: TracePoint, b: TracePoint):
    """The P-I point of a's and b's paths from their midpoint: (u, phi on a's path, phi on
    b's), or None (no crossing, one configuration, or not feasible)."""
    need = ctx.model.dof - 1
    if not ctx.has_w or len(a.active) < need or len(b.active) < need:
        return None
    pp = pi_point_problem(ctx.model, tuple(a.active[:need]), tuple(b.active[:need]))
    r = ctx.runner.solve(pp, pp.encode(0.5 * (a.u + b.u), [a.w, b.w]), pp.pack(), "pi_point")
    if not r.success or r.f > 1e-14:
        return None
    u = pp.decode_u(r.x)
    w1, w2 = map(float, pp.decode_w(r.x))
    if abs(math.remainder(w1 - w2, 2 * math.pi)) < 1e-3:
        return None                                   # one configuration: not a P-I point
    m = ctx.membership.margins(np.array([u[0], u[0]]), np.array([u[1], u[1]]), np.array([w1, w2]))
    scale = np.array([ctx.L if un == "length" else 1.0 for un in ctx.model.constraint_units])
    if min(float(np.min(mi / s)) for mi, s in zip(m, scale)) < -1e-7:
        return None
    return u, w1, w2


def between(ctx, u, a, b, prev, nxt) -> bool:
    """A corner found by a least squares belongs between neighbours a and b: within two
    spacings of both, and inserting it does not make the boundary turn back on itself
    (a turn of more than 120 degrees at a or at b)."""
    dab = float(np.hypot(*(b - a)))
    if max(np.hypot(*(u - a)), np.hypot(*(u - b))) > 2.0 * max(dab, ctx.chord):
        return False
    for p, q, r in ((prev, a, u), (u, b, nxt)):
        d1, d2 = q - p, r - q
        n1, n2 = float(np.hypot(*d1)), float(np.hypot(*d2))
        if n1 > 1e-12 * ctx.L and n2 > 1e-12 * ctx.L and float(np.dot(d1, d2)) < -0.5 * n1 * n2:
            return False
    return True


def pi_between(ctx, a: TracePoint, b: TracePoint, prev, nxt):
    """The P-I point between neighbours a and b as a :class:`TracePoint`, or None."""
    sol = pi_solve(ctx, a, b)
    if sol is None:
        return None
    u, w1, _ = sol
    if not between(ctx, u, a.u, b.u, prev, nxt) or not on_boundary(ctx, u):
        return None
    return TracePoint(u=u, w=w1, active=tuple(sorted(set(a.active) | set(b.active))), s1=unit(a.s1 + b.s1),
                      kind="pi")


def crossing_between(ctx, a: TracePoint, b: TracePoint, prev, nxt):
    """At a fixed orientation per point (total, inclusive, dextrous), the corner between
    neighbours at different orientations: where a's curve at a's orientation crosses b's at
    b's (the P-I point of 4.2.6 with both orientations given), moved onto the exact boundary
    (:func:`.placement.snap`: the limiting orientation of a curve varies along it, so the
    crossing at the neighbours' orientations is only near the corner), as a
    :class:`TracePoint`, or None.  Tried for every pair of one constraint of a and one of b."""
    if not (ctx.has_w and ctx.spec.fixed) or a.w is None or b.w is None or not (a.active and b.active):
        return None
    if abs(math.remainder(a.w - b.w, 2 * math.pi)) < 1e-9:
        return None
    cp = crossing_family(ctx.model)
    names = cp.meta["names"]
    best = None
    for ca_ in a.active:
        for cb in b.active:
            if ca_ not in names or cb not in names:
                continue
            w1 = np.array([1.0 if n == ca_ else 0.0 for n in names])
            w2 = np.array([1.0 if n == cb else 0.0 for n in names])
            r = ctx.runner.solve(cp, 0.5 * (a.u + b.u) / ctx.L, cp.pack(active1=w1, active2=w2, w=[a.w, b.w]),
                                 "pi_point")
            if not r.success or r.f > 1e-14:
                continue
            u = snap(ctx, np.asarray(r.x, float)[:2] * ctx.L, unit(a.s1 + b.s1), 50.0 * ctx.eps)
            if u is None or not between(ctx, u, a.u, b.u, prev, nxt) or not on_boundary(ctx, u):
                continue
            d = float(np.hypot(*(u - a.u)) + np.hypot(*(u - b.u)))
            if best is None or d < best[0]:
                best = (d, TracePoint(u=u, w=a.w, active=tuple(sorted({ca_, cb})), s1=unit(a.s1 + b.s1),
                                      kind="pi"))
    return None if best is None else best[1]
