"""Local re-traces: a stretch of a loop walked again with a shorter chord (4.2.4).

The thesis warns that too long a chord misses whole sections of the boundary.
A stretch between two traced points whose segments leave crossings of the
classification unexplained (a slit or a pocket jumped, a tip cut off) is
walked again from its first point to its last with the chord halved, then
halved again, each attempt with ``dataclasses.replace(ctx, chord=...)``; the
first that explains the crossings is spliced in.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..geometry import rotate, shoelace, unit
from .bifurcation import insert_bifurcations
from .walk import walk

__all__ = ["retrace", "retrace_runs", "runs", "densify", "collapse_spikes"]


def retrace(ctx, follower, loop, i0, i1, score, extra=0.0) -> bool:
    """Re-trace the stretch pts[i0] -> pts[i1] of a closed loop (indices modulo its length,
    i0 < i1) with chords l/2, l/4, ... (``refine_halvings`` at most, not below half the
    resolution), l the chord the stretch was walked with, until one lowers the score.  The loop takes the new stretch (its points may then
    start elsewhere: a stretch through the start is rotated first) and its ``shortest``
    chord; returns whether it changed.

    Parameters
    ----------
    score : callable (points of a whole loop) -> int
        What is wrong with a loop near the stretch (the checks' count); an attempt is
        kept when it lowers it.
    extra : float
        Length the walk may run beyond three times the stretch's: the boundary of a pocket
        behind a slit that the stretch cuts across (:func:`.repair.merge_slits`).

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
    sign = np.sign(shoelace(np.array([p.u for p in pts])))
    # the walk may be longer than the stretch it replaces (a tip the chords cut off), but
    # not by much: three times its length, or the walk has gone the wrong way
    xy = np.array([p.u for p in pts[i0:i1 + 1]] + ([pts[0].u] if i1 >= n else []))
    stretch = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
    stretch = max(stretch, float(np.hypot(*(b.u - a.u))), ctx.h)
    # halve the chord the stretch was walked with (a stretch re-traced before is finer than the
    # loop's chord): a run that still fails after one re-trace is re-traced again, locally
    seg = stretch / max(1, len(xy) - 1)
    l = min(loop.chord, 1.5 * seg)
    for _ in range(ctx.options.refine_halvings):
        l *= 0.5
        if l < 0.5 * ctx.h:
            break
        lctx = replace(ctx, chord=l)
        mark = ctx.log.checkpoint()
        steps = int(min(ctx.options.k_max, (3.0 * stretch + extra) / l + 20))
        res = walk(lctx, follower, a, steps, end=b.u)
        ctx.log.rollback(mark)                     # a failed attempt is not a result: the checks decide
        if not res.closed:
            continue
        cand = splice(insert_bifurcations(lctx, res.points + [b], closed=False)[1:-1])
        if len(cand) < 3 or np.sign(shoelace(np.array([p.u for p in cand]))) != sign:
            continue                               # the loop collapsed or turned inside out: the
                                                   # checks, which skip such loops, would find it clean
        left = score(cand)
        if best is None or left < best[0]:
            best = (left, cand, min(l, res.shortest))
        if left < old:
            break                                  # the first chord that helps: what is left of the
                                                   # stretch is re-traced on its own (the callers' rounds)
    if best is None or best[0] >= old:
        return False
    loop.points = best[1]
    loop.shortest = min(loop.shortest, best[2])
    return True


def retrace_runs(ctx, follower, loop, segs, score_of) -> bool:
    """:func:`retrace` each run of the segments ``segs`` of a closed loop (:func:`runs`), from
    the last, so that the other runs' indices stay valid; ``score_of(i0, i1)`` gives the score
    of one run.  A re-trace that rotates the loop ends the pass (the indices moved).
    Returns whether the loop changed."""
    changed = False
    for i0, i1 in reversed(runs(segs, len(loop.points))):
        first = loop.points[0]
        if retrace(ctx, follower, loop, i0, i1, score_of(i0, i1)):
            changed = True
            if loop.points[0] is not first:
                break
    return changed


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
    from .placement import place_on_ray
    h = ctx.classification.h
    added = 0
    refused = set()                                    # points whose next segment keeps its deviation
    for _ in range(rounds):
        xy = loop.xy
        if len(xy) < 3 or not loop.closed:
            return added
        b = np.roll(xy, -1, axis=0)
        d = b - xy
        ln = np.hypot(d[:, 0], d[:, 1])
        area = abs(shoelace(xy))
        tol = max(1e-9 * ctx.L, min(0.5 * h, 1.5 * AREA_BUDGET * area / max(float(ln.sum()), 1e-300)))
        sel = np.flatnonzero(ln > 4.0 * tol)
        sel = sel[[id(loop.points[i]) not in refused for i in sel]] if refused else sel
        if len(sel) == 0:
            return added
        mid = 0.5 * (xy[sel] + b[sel])
        nrm = np.column_stack([-d[sel, 1], d[sel, 0]]) / ln[sel, None]         # left: into the workspace
        # brackets to an eighth of the tolerance: the deviation is then known to a sixteenth of
        # it, and problem (i) starts that near the boundary
        br = _normal_brackets(ctx.membership, mid, nrm, 0.5 * ln[sel], width=0.125 * tol)
        far = np.flatnonzero(br.ok & (br.deviation > tol))
        new = {}
        for k in far:
            i = int(sel[k])
            a_pt = loop.points[i]

            def s1_new(u, a_pt=a_pt):
                return rotate(unit(u - a_pt.u), -0.5 * np.pi)

            pt = place_on_ray(ctx, br.origin[k], br.direction[k], float(br.t_in[k]), float(br.t_out[k]), s1_new,
                              a_pt.w)
            new[i] = pt
        if not new:
            return added
        pts, kept = _without_crossings(loop, new)
        refused |= {id(loop.points[i]) for i in new if i not in kept}      # not tried again
        loop.points = pts
        added += len(kept)
        if not kept:
            return added
    return added


def _without_crossings(loop, new):
    """The points of ``loop`` with ``new[i]`` inserted after point i, less the inserted points
    whose segments cross the loop: across the mouth of a slit narrower than the segment, the
    boundary point on a segment's bisector can lie on the slit's other wall.  Returns the
    points and the insertions kept (``{i: point}``)."""
    from .checks import crossings
    from .state import TraceLoop
    keep = dict(new)
    while True:
        pts, at = [], set()
        for i, p in enumerate(loop.points):
            pts.append(p)
            if i in keep:
                at.add(len(pts))
                pts.append(keep[i])
        bad = {q for _, a, _, b in crossings([TraceLoop(pts, True, loop.chord)]) for s in (a, b)
               for q in (s, (s + 1) % len(pts)) if q in at}
        if not bad:
            return pts, keep
        owner = {q: i for q, i in zip(sorted(at), sorted(keep))}
        for q in bad:
            keep.pop(owner[q])


@dataclass(frozen=True)
class NormalBrackets:
    """Per segment, the boundary crossing nearest its middle on its normal line, bracketed by
    the exact membership: ``origin`` (a member on the line), the unit ``direction`` from it
    across the boundary, the bracket [``t_in``, ``t_out``] along it (member, non-member),
    the ``deviation`` of the crossing from the middle, and whether one was found (``ok``)."""

    origin: np.ndarray
    direction: np.ndarray
    t_in: np.ndarray
    t_out: np.ndarray
    deviation: np.ndarray
    ok: np.ndarray


def _normal_brackets(mem, mid, nrm, reach, samples=17, bisections=24, finer=(129, 1025), width=0.0) -> NormalBrackets:
    """The :class:`NormalBrackets` of segments with middles ``mid`` and unit normals ``nrm``
    within ``reach`` of the middle: the sign change of the membership nearest the middle
    among ``samples`` samples, bisected (all segments at once) ``bisections`` times, or fewer
    once every bracket is narrower than ``width`` (a length).  A normal
    with no change is scanned again with the ``finer`` numbers of samples: near a tip the part
    its line crosses can be narrower than the spacing of the first scan (a long chord that cuts
    off the tip of a lens, whose deviation would otherwise never be seen)."""
    ok, lo, hi, mlo = _nearest_change(mem, mid, nrm, reach, samples)
    for k in finer:
        again = np.flatnonzero(~ok)
        if len(again) == 0:
            break
        ok2, lo2, hi2, m2 = _nearest_change(mem, mid[again], nrm[again], reach[again], k)
        ok[again], lo[again], hi[again], mlo[again] = ok2, lo2, hi2, m2
    t_member = np.where(mlo, lo, hi)                    # the member sample: the ray's origin
    for _ in range(bisections):
        if float(np.max(np.abs(hi - lo) * reach, initial=0.0)) < width:
            break
        tm = 0.5 * (lo + hi)
        pm = mid + (tm * reach)[:, None] * nrm
        same = mem.member(pm[:, 0], pm[:, 1]) == mlo
        lo, hi = np.where(same, tm, lo), np.where(same, hi, tm)
    t_a, t_b = np.where(mlo, lo, hi), np.where(mlo, hi, lo)     # member, non-member ends
    sign = np.where(t_b >= t_a, 1.0, -1.0)
    origin = mid + (t_member * reach)[:, None] * nrm
    dev = np.abs(0.5 * (lo + hi)) * reach
    return NormalBrackets(origin=origin, direction=sign[:, None] * nrm, t_in=np.abs(t_a - t_member) * reach,
                          t_out=np.abs(t_b - t_member) * reach, deviation=dev, ok=ok)


def _nearest_change(mem, mid, nrm, reach, samples):
    """Per normal, whether the membership changes among ``samples`` samples over
    ``[-reach, reach]``, and the change nearest the middle: ``(ok, t_lo, t_hi, member at t_lo)``."""
    n = len(mid)
    t = np.linspace(-1.0, 1.0, samples)
    P = mid[:, None, :] + (t[None, :, None] * reach[:, None, None]) * nrm[:, None, :]
    m = mem.member(P[..., 0].ravel(), P[..., 1].ravel()).reshape(n, samples)
    change = m[:, 1:] != m[:, :-1]
    c = samples // 2                                    # the middle sample (t = 0)
    cost = np.where(change, np.abs(np.arange(samples - 1) + 0.5 - c)[None, :], np.inf)
    j = np.argmin(cost, axis=1)
    rows = np.arange(n)
    return np.isfinite(cost[rows, j]), t[j], t[j + 1], m[rows, j]


def collapse_spikes(loop, tol) -> list:
    """Drop the spikes of a closed loop: stretches that run out and back along the same points
    (a point whose neighbours are within ``tol`` of each other is the tip of one; it and the
    returning neighbour go, until none is left).  A spike has no width: the boundary it stands
    for is narrower than any chord.  Returns the tips dropped."""
    pts = list(loop.points)
    tips = []
    i = 0
    while len(pts) > 3 and i < len(pts):
        n = len(pts)
        a, b = pts[(i - 1) % n].u, pts[(i + 1) % n].u
        if float(np.hypot(*(a - b))) <= tol:
            tips.append(pts[i].u.copy())
            for j in sorted({i, (i + 1) % n}, reverse=True):
                del pts[j]
            i = max(i - 2, 0)
        else:
            i += 1
    loop.points = pts
    return tips
