"""Seeds: a first point on each loop, from the classification's crossings, by problem (i).

A crossing is a pair of neighbouring lattice points, one a member, the other
not (:meth:`.classify.Classification.crossings`); the boundary passes between
them.  Problem (i) on the ray from the member along the pair places the
boundary point there exactly (4.2.3), and the ray's direction points out of
the workspace, a valid reference vector s1 for the chord method (step (ii) of
4.2.9).
"""

from __future__ import annotations

import numpy as np

from .placement import bisect_point, bisect_ray, place
from ..geometry import unit

__all__ = ["seed_point", "crossing_groups"]


def seed_point(ctx, inside, outside):
    """The boundary point between lattice points ``inside`` (a member) and ``outside``."""
    s = unit(outside - inside)
    d = float(np.hypot(*(outside - inside)))
    mem = ctx.membership
    t_in, t_out = bisect_ray(mem, inside, s, 0.0, d, 12)     # to the resolution / 2^12 before problem (i)

    def path(t):
        return inside[None, :] + np.asarray(t, float)[:, None] * s[None, :]

    u_in = inside + t_in * s
    prob = ctx.problems.ray

    def on_ray(u):
        t = float(np.dot(u - inside, s))
        slack = (t_out - t_in) + ctx.eps          # the bracket, and the solver's tolerance
        return t_in - slack <= t <= t_out + slack

    pt = place(ctx, prob, "seed", u_in, inside + t_out * s, {"u0": inside, "s": s}, lambda u: s, on_ray)
    if pt is None:
        pt = bisect_point(ctx, path, t_out, t_in, lambda u: s)
    return pt


def crossing_groups(mid, h):
    """Connected groups of crossing midpoints (points within 1.5 h of each other, in the same
    or a neighbouring cell of side h): about one group per boundary loop, loops closer than the
    resolution together.  Returns a label per point, the groups numbered in the order of their
    first point."""
    n = len(mid)
    if n == 0:
        return np.full(0, -1)
    key = np.floor(mid / h).astype(np.int64)
    key -= key.min(axis=0) - 1                     # >= 1, so that the neighbours' keys are >= 0
    width = int(key[:, 1].max()) + 2
    flat = key[:, 0] * width + key[:, 1]
    order = np.argsort(flat, kind="stable")
    sflat = flat[order]
    first, second = [], []
    for da in (-1, 0, 1):
        for db in (-1, 0, 1):
            nb = flat + da * width + db
            lo, hi = np.searchsorted(sflat, nb, side="left"), np.searchsorted(sflat, nb, side="right")
            cnt = hi - lo
            i = np.repeat(np.arange(n), cnt)
            first.append(i)
            second.append(order[np.repeat(lo, cnt) + np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)])
    i, j = np.concatenate(first), np.concatenate(second)
    d = mid[j] - mid[i]
    near = np.hypot(d[:, 0], d[:, 1]) <= 1.5 * h
    i, j = i[near], j[near]
    # connected components: hook every root onto the smaller root of its neighbours, then jump
    root = np.arange(n)
    while True:
        ri, rj = root[i], root[j]
        if np.array_equal(ri, rj):
            break
        np.minimum.at(root, ri, rj)
        np.minimum.at(root, rj, ri)
        while True:
            nxt = root[root]
            if np.array_equal(nxt, root):
                break
            root = nxt
    # each group's root is its first point: number the groups in that order
    _, lab = np.unique(root, return_inverse=True)
    return lab.reshape(-1)
