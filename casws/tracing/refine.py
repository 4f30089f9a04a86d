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

from ..geometry import rotate, shoelace, unit
from .bifurcation import insert_bifurcations
from .walk import walk

__all__ = ["retrace", "runs", "densify"]


def retrace(ctx, follower, loop, i0, i1, score) -> bool:
    """Re-trace the stretch pts[i0] -> pts[i1] of a closed loop (indices modulo its length,
    i0 < i1) with chords l/2, l/4, ... (``refine_halvings`` at most, not below half the
    resolution), l the loop's chord.  The loop takes the new stretch (its points may then
    start elsewhere: a stretch through the start is rotated first) and its ``shortest``
    chord; returns whether it changed.

    Parameters
    ----------
    score : callable (points of a whole loop) -> int
        What is wrong with a loop near the stretch (the checks' count); an attempt is
        kept when it lowers it.

    """
    pts = loop.points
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
    l = loop.chord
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
            best = (left, cand, l)
        if left == 0:
            break
    if best is None or best[0] >= old:
        return False
    loop.points = best[1]
    loop.shortest = min(loop.shortest, best[2])
    return True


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


#: The area budget of :func:`densify`: a loop's chords may leave out this fraction of its area
#: (the area between a chord and its arc is about 2/3 of its sagitta times its length).
AREA_BUDGET = 1e-3


def densify(ctx, follower_kind, loop, rounds=6):
    """Points inserted where a segment strays from the boundary: the boundary point on the
    perpendicular bisector of each segment is found by the exact membership, and where it lies
    farther from the segment than the loop's tolerance it is placed by problem (i) on that
    line (2.2.3) and inserted; repeated for the new segments.

    The tolerance is half a classification cell, or less on a loop whose area is small for its
    length: 1.5 :data:`AREA_BUDGET` times area / perimeter, so that the chords lose at most
    about that fraction of the area.  Returns how many points were inserted.
    """
    from .placement import bisect_point, place
    h = ctx.classification.h
    mem = ctx.membership
    added = 0
    for _ in range(rounds):
        xy = loop.xy
        n = len(xy)
        if n < 3 or not loop.closed:
            return added
        b = np.roll(xy, -1, axis=0)
        d = b - xy
        ln = np.hypot(d[:, 0], d[:, 1])
        area = abs(shoelace(xy))
        tol = max(1e-9 * ctx.L, min(0.5 * h, 1.5 * AREA_BUDGET * area / max(float(ln.sum()), 1e-300)))
        sel = np.flatnonzero(ln > 4.0 * tol)
        if len(sel) == 0:
            return added
        mid = 0.5 * (xy[sel] + b[sel])
        nrm = np.column_stack([-d[sel, 1], d[sel, 0]]) / ln[sel, None]         # left: into the workspace
        q, inside = _boundary_on_normals(mem, mid, nrm, 0.5 * ln[sel])
        dev = np.hypot(*(q - mid).T)
        far = np.flatnonzero(inside & (dev > tol))
        if len(far) == 0:
            return added
        new = {}
        for k in far:
            i = int(sel[k])
            t_in, t_out, s, u0 = _normal_bracket(mem, mid[k], nrm[k], 0.5 * ln[i])
            if s is None:
                continue

            def path(t, u0=u0, s=s):
                return u0[None, :] + np.asarray(t, float)[:, None] * s[None, :]

            a_pt = loop.points[i]

            def s1_new(u, a_pt=a_pt):
                return rotate(unit(u - a_pt.u), -0.5 * np.pi)

            def on_ray(u, u0=u0, s=s, t_in=t_in, t_out=t_out):
                t = float(np.dot(u - u0, s))
                slack = (t_out - t_in) + 1e-7 * ctx.L
                return t_in - slack <= t <= t_out + slack

            u_in, u_out = path(np.array([t_in]))[0], path(np.array([t_out]))[0]
            pt = place(ctx, ctx.problems.ray, "ray", u_in, u_out, {"u0": u0, "s": s}, s1_new, on_ray, a_pt.w)
            if pt is None:
                pt = bisect_point(ctx, path, t_out, t_in, s1_new)
            new[i] = pt
        if not new:
            return added
        pts = []
        for i, p in enumerate(loop.points):
            pts.append(p)
            if i in new:
                pts.append(new[i])
        loop.points = pts
        added += len(new)
    return added


def _boundary_on_normals(mem, mid, nrm, reach, samples=17, bisections=24):
    """Per segment, the boundary point nearest its middle on the normal line within ``reach``
    (exact membership: the sign change nearest the middle, bisected), and whether one exists."""
    t = np.linspace(-1.0, 1.0, samples)
    P = mid[:, None, :] + (t[None, :, None] * reach[:, None, None]) * nrm[:, None, :]
    m = mem.member(P[..., 0].ravel(), P[..., 1].ravel()).reshape(len(mid), samples)
    change = m[:, 1:] != m[:, :-1]
    c = samples // 2                                    # the middle sample (t = 0)
    dist = np.abs(np.arange(samples - 1) + 0.5 - c)
    cost = np.where(change, dist[None, :], np.inf)
    j = np.argmin(cost, axis=1)
    ok = np.isfinite(cost[np.arange(len(mid)), j])
    lo, hi = t[j], t[j + 1]
    mlo = m[np.arange(len(mid)), j]
    for _ in range(bisections):
        tm = 0.5 * (lo + hi)
        pm = mid + (tm * reach)[:, None] * nrm
        v = mem.member(pm[:, 0], pm[:, 1])
        same = v == mlo
        lo, hi = np.where(same, tm, lo), np.where(same, hi, tm)
    tm = 0.5 * (lo + hi)
    return mid + (tm * reach)[:, None] * nrm, ok


def _normal_bracket(mem, mid, nrm, reach):
    """The ray of problem (i) for the boundary point on a segment's normal: from a member on the
    line towards the boundary crossing nearest the middle; returns (t_in, t_out, direction,
    origin) of the exact bracket along it, or Nones."""
    t = np.linspace(-1.0, 1.0, 33) * reach
    P = mid[None, :] + t[:, None] * nrm[None, :]
    m = mem.member(P[:, 0], P[:, 1])
    change = np.flatnonzero(m[1:] != m[:-1])
    if len(change) == 0:
        return None, None, None, None
    j = int(change[np.argmin(np.abs(change + 0.5 - 16))])
    a, b = (P[j], P[j + 1]) if m[j] else (P[j + 1], P[j])          # a: the member end
    s = unit(b - a)
    u0 = a - (b - a)                                               # a little inside, on the line
    if not mem.member(u0[0:1], u0[1:2])[0]:
        u0 = a
    ta, tb = float(np.dot(a - u0, s)), float(np.dot(b - u0, s))
    for _ in range(12):
        tm = 0.5 * (ta + tb)
        pm = u0 + tm * s
        if mem.member(pm[0:1], pm[1:2])[0]:
            ta = tm
        else:
            tb = tm
    return ta, tb, s, u0
