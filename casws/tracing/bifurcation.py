"""Bifurcation points (2.2.6, 3.3, step (vi) of 4.2.9): the corners where the active set changes.

Between neighbours with different active sets the least squares (3.22)
(dof active constraints) or (3.23) (one fewer, and a leg collinear with the
working point) locates the corner, which is inserted in order and labelled
(X1X2X3) as in 4.2.5.  Where no corner exists in x-y-phi, the two paths may
cross only in the x-y plane, at two orientations: a P-I point (4.2.6,
:mod:`.pi_points`).
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from ..labels import bifurcation_label
from .pi_points import between, crossing_between, pi_between
from .placement import on_boundary
from ..geometry import unit
from .state import TracePoint

__all__ = ["insert_bifurcations", "label"]


def label(model, active) -> str:
    """The (X1X2X3) label of 4.2.5: 0 at a minimum length, 1 at a maximum, - otherwise; the
    other active constraints follow by name (``(1-0)+kappa.min``)."""
    return bifurcation_label(model.legs, active)


def insert_bifurcations(ctx, pts, closed=True) -> list:
    """Step (vi) of 4.2.9: the corners between neighbours with different active sets, inserted in
    order.  With ``closed`` False, ``pts`` is an open chain (its ends are not neighbours)."""
    out = [pts[0]]
    n = len(pts)
    for i in range(1, n + 1 if closed else n):
        a, b = pts[i - 1], pts[i % n]
        prev = pts[i - 2].u if closed or i >= 2 else a.u
        nxt = pts[(i + 1) % n].u if closed or i + 1 < n else b.u
        if not (a.pi or b.pi or a.bif or b.bif or set(a.active) == set(b.active) or not (a.active and b.active)):
            corner = _corner(ctx, a, b, prev, nxt)
            if corner is None and ctx.has_w:
                corner = (crossing_between if ctx.spec.fixed else pi_between)(ctx, a, b, prev, nxt)
            if corner is not None:
                out.append(corner)
        if i < n:
            out.append(b)
    return out


def _candidates(ctx, a, b):
    """(constraint names, collinear leg, envelope constraint) of every least squares to try
    between a and b."""
    dof = 2 + ctx.plane.n_free
    union = tuple(sorted(set(a.active) | set(b.active)))
    if len(union) >= dof:
        return [(c, None, None) for c in combinations(union, dof)]
    if len(union) == dof - 1 and dof == 3:
        # (3.23): two active constraints and the envelope condition of the one that is alone on
        # one side of the corner: for a leg's limit, the leg collinear with P; for another
        # constraint (a joint limit, kappa), dg/dphi = 0.
        lone = [x[0] for x in (a.active, b.active) if len(x) == 1]
        legs = [leg.name for leg in ctx.model.legs]
        out = []
        for c in dict.fromkeys(lone + list(union)):
            leg = c.split(".")[0]
            out.append((union, leg, None) if leg in legs else (union, None, c))
        return out
    return []


def _corner(ctx, a: TracePoint, b: TracePoint, prev, nxt):
    """The bifurcation point between neighbours a and b, or None."""
    bp = ctx.problems.bifurcation
    names = bp.meta.get("names", ctx.model.constraint_names)
    best = None
    for act, col, env in _candidates(ctx, a, b):
        if any(n not in names for n in act):
            continue
        # the mean orientation on the circle (a and b may lie either side of +-pi)
        wm = None if a.w is None else a.w + 0.5 * math.remainder(b.w - a.w, 2 * math.pi)
        weights = ctx.plane.bifurcation_weights(act, col, env, names)
        r = ctx.runner.solve(bp, ctx.x_of(bp, 0.5 * (a.u + b.u), wm), ctx.pack(bp, wm, **weights), "bifurcation")
        if not r.success or r.f > 1e-14:
            continue
        pt = ctx.point_of(bp, r, unit(a.s1 + b.s1), w_fixed=wm, kind="bifurcation")
        if not on_boundary(ctx, pt.u):
            continue
        if not between(ctx, pt.u, a.u, b.u, prev, nxt):
            continue
        d = float(np.hypot(*(pt.u - a.u)) + np.hypot(*(pt.u - b.u)))
        if best is None or d < best[0]:
            best = (d, TracePoint(u=pt.u, w=pt.w, active=tuple(act), s1=pt.s1, kind="bifurcation",
                                  label=ctx.plane.label(act)))
    return None if best is None else best[1]
