"""Seeds: a first point on each loop, from the classification's crossings, by problem (i).

A crossing is a pair of neighbouring lattice points, one a member, the other
not (:meth:`.classify.Classification.crossings`); the boundary passes between
them.  Problem (i) on the ray from the member along the pair places the
boundary point there exactly (4.2.3), and the ray's direction points out of
the workspace, a valid reference vector s1 for the chord method (step (ii) of
4.2.9).
"""

from __future__ import annotations

import math

import numpy as np

from .placement import bisect_point, place
from ..geometry import unit

__all__ = ["seed_point", "crossing_groups"]


def seed_point(ctx, inside, outside):
    """The boundary point between lattice points ``inside`` (a member) and ``outside``."""
    s = unit(outside - inside)
    d = float(np.hypot(*(outside - inside)))
    mem = ctx.membership
    t_in, t_out = 0.0, d
    for _ in range(12):                   # to the resolution / 2^12 before problem (i)
        tm = 0.5 * (t_in + t_out)
        p = inside + tm * s
        if mem.member(p[0:1], p[1:2])[0]:
            t_in = tm
        else:
            t_out = tm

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
    """Connected groups of crossing midpoints (points within 1.5 h of each other): about one
    group per boundary loop, loops closer than the resolution together.  Returns a label
    per point."""
    n = len(mid)
    lab = np.full(n, -1)
    if n == 0:
        return lab
    key = np.floor(mid / h).astype(np.int64)
    cells = {}
    for i, (a, b) in enumerate(map(tuple, key)):
        cells.setdefault((a, b), []).append(i)
    g = 0
    for i in range(n):
        if lab[i] >= 0:
            continue
        lab[i] = g
        stack = [i]
        while stack:
            j = stack.pop()
            a, b = key[j]
            for da in (-1, 0, 1):
                for db in (-1, 0, 1):
                    for k in cells.get((a + da, b + db), ()):
                        if lab[k] < 0 and math.hypot(*(mid[k] - mid[j])) <= 1.5 * h:
                            lab[k] = g
                            stack.append(k)
        g += 1
    return lab
