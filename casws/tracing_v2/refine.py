"""Local re-traces: a stretch of a loop walked again with a shorter chord (4.2.4).

The thesis warns that too long a chord misses whole sections of the boundary.
A stretch between two traced points whose segments leave crossings of the
classification unexplained (a slit or a pocket jumped, a tip cut off) is
walked again from its first point to its last with the chord halved, then
halved again, each attempt with ``dataclasses.replace(ctx, chord=...)``; the
first that explains the crossings is spliced in.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .bifurcation import insert_bifurcations
from .walk import walk

__all__ = ["retrace", "runs"]


def retrace(ctx, follower, pts, i0, i1, score):
    """Re-trace the stretch pts[i0] -> pts[i1] of a closed loop (indices modulo its length,
    i0 < i1) with chords l/2, l/4, ... (``refine_halvings`` at most, not below half the
    resolution).

    Parameters
    ----------
    score : callable (points of a whole loop) -> int
        What is wrong with a loop near the stretch (the checks' count); an attempt is
        kept when it lowers it.

    Returns
    -------
    list of TracePoint or None
        The loop with the new stretch (it may start elsewhere than ``pts``: a stretch
        through the start is rotated first), or None when no attempt improves on it.
    """
    n = len(pts)
    if i1 >= n:                                    # rotate so that the stretch does not wrap
        pts = pts[i0 % n:] + pts[:i0 % n]
        i0, i1 = 0, i1 - i0
    a, b = pts[i0], pts[i1 % n]

    def splice(sub):
        return pts[:i0 + 1] + sub + pts[i1:] if i1 < n else pts[:i0 + 1] + sub

    old = score(pts)
    best = None
    span = float(np.hypot(*(b.u - a.u)))
    l = ctx.chord
    for _ in range(ctx.options.refine_halvings):
        l *= 0.5
        if l < 0.5 * ctx.h:
            break
        lctx = replace(ctx, chord=l)
        mark = ctx.log.checkpoint()
        steps = int(min(ctx.options.k_max, 40 * max(span, ctx.chord) / l + 20))
        res = walk(lctx, follower, a, steps, end=b.u)
        ctx.log.rollback(mark)                     # a failed attempt is not a result: the checks decide
        if not res.closed:
            continue
        cand = splice(insert_bifurcations(lctx, res.points + [b], closed=False)[1:-1])
        left = score(cand)
        if best is None or left < best[0]:
            best = (left, cand)
        if left == 0:
            break
    if best is None or best[0] >= old:
        return None
    return best[1]


def runs(segs, n):
    """Contiguous runs (i0, i1) of segment indices (i1 exclusive: the stretch pts[i0] -> pts[i1]),
    gaps of one segment bridged."""
    segs = sorted(set(int(x) % n for x in segs))
    runs, start = [], segs[0]
    for s0, s1 in zip(segs, segs[1:] + [None]):
        if s1 is None or s1 > s0 + 2:
            runs.append((start, s0 + 1))
            start = s1
    return runs
