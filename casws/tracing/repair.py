"""Repairs after the loops are traced: the checks' findings re-traced, pockets of the outside joined.

:func:`repair` runs the checks of :mod:`.checks` (the lattice, the band, the
crossings of segments) and re-traces, with a shorter chord, the stretches they
point at, for a few rounds.  :func:`merge_slits` takes the voids that a
certified path of non-member cells joins to the outside (:mod:`.pockets`) and
re-traces the outer loop into the slit that joins them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry import dist_to_polyline, perimeter, segment_distances
from .checks import crossings, lattice_mismatches, segments_off_band
from .pockets import open_voids
from .refine import retrace, retrace_runs
from .state import TraceLoop

__all__ = ["repair", "merge_slits", "nearest_segment"]


def nearest_segment(loops, p):
    """(loop index, segment index, distance) of the traced segment nearest point p."""
    best = (None, None, np.inf)
    for i, lp in enumerate(loops):
        xy = lp.xy
        if len(xy) < 2:
            continue
        b = np.roll(xy, -1, axis=0)
        d = segment_distances(np.asarray(p, float)[None], xy, b)[0]
        j = int(np.argmin(d))
        if d[j] < best[2]:
            best = (i, j, float(d[j]))
    return best



def repair(ctx, follower, loops, rounds=4):
    """Rounds of the checks of :mod:`.checks`; each round re-traces the stretches they point
    at with a shorter chord.  Returns the loops and what still fails, as messages."""
    cls = ctx.classification
    tol = cls.h
    far = []
    for _ in range(rounds):
        todo = {}
        far = []
        for p in lattice_mismatches(cls, ctx.membership, loops, tol):
            i, j, d = nearest_segment(loops, p)
            if i is not None and d <= 2.0 * loops[i].chord:
                todo.setdefault(i, set()).add(j)
            else:
                far.append(p)
        for i, lp in enumerate(loops):
            for j in segments_off_band(cls, lp, tol):
                todo.setdefault(i, set()).add(j)
        for i, a, j, b in crossings(loops):
            todo.setdefault(i, set()).add(a)
            todo.setdefault(j, set()).add(b)
        todo = {i: v for i, v in todo.items() if loops[i].closed}
        if not todo:
            break
        changed = False
        for i, segs in todo.items():
            lp = loops[i]

            def score_of(i0, i1, i=i, lp=lp):
                def score(cand):
                    trial = loops[:i] + [TraceLoop(cand, True, lp.chord, lp.kind)] + loops[i + 1:]
                    return _badness(ctx, trial, i, tol)
                return score

            changed |= retrace_runs(replace(ctx, chord=lp.chord), follower, lp, sorted(segs), score_of)
        if not changed:
            break
    return loops, far



def _badness(ctx, loops, i, tol):
    """What the checks find wrong with loop i among ``loops``: lattice mismatches near it,
    segments off the band, crossings it takes part in."""
    cls = ctx.classification
    xy = loops[i].xy
    bad = lattice_mismatches(cls, ctx.membership, loops, tol)
    n = 0
    if len(bad):
        d = dist_to_polyline(bad, xy, closed=True)
        n += int((d <= 4.0 * loops[i].chord).sum())
    n += len(segments_off_band(cls, loops[i], tol))
    n += sum(1 for c in crossings(loops) if c[0] == i or c[2] == i)
    return n



def merge_slits(ctx, follower, loops, rounds=3):
    """Voids that are pockets of the outside (:func:`.pockets.open_voids`): joined to it through a
    slit that the outer loop and the void's loop both cut across, as a certified path of
    non-members shows.  The stretch of the outer loop whose chord the path crosses is re-traced
    with shorter chords, its walk allowed the length of the void's loop besides, and where it
    then runs round the void the void is dropped.  A pocket the outer loop cannot be made to
    enter stays: the driver's final check (:func:`.pockets.open_messages`) makes the trace
    incomplete.  Returns the loops."""
    for _ in range(rounds):
        changed, drop = set(), set()
        for op in [op for op in open_voids(ctx, loops) if op.certified]:
            hit = [(i, j) for i, j in op.crossed if loops[i].kind == "outer" and loops[i].closed]
            # one re-trace per outer loop a round: the others' segment indices are stale after it
            if hit and hit[0][0] not in changed and _enter(ctx, follower, loops, op.void, *hit[0]):
                changed.add(hit[0][0])
                drop.add(op.void)
        if not drop:
            break
        loops = [lp for k, lp in enumerate(loops) if k not in drop]
    return loops



def _enter(ctx, follower, loops, void, i, j):
    """Re-trace the outer loop i about its segment j (the chord across the mouth of the pocket
    traced as void ``void``) until it passes within two cells of every point of the void, a
    simple polygon; returns whether it does (the loop is changed only then)."""
    h = ctx.classification.h
    o, vxy = loops[i], loops[void].xy

    def score(cand):
        # the void's points the loop leaves out, and, worse than leaving them all, a loop that
        # crosses itself (a walk that jumped the slit's mouth on the way out and went round again)
        cxy = np.array([pt.u for pt in cand])
        far = int((dist_to_polyline(vxy, cxy, closed=True, cap=2.0 * h) > 2.0 * h).sum())
        return far + (len(vxy) + 1) * len(crossings([replace(o, points=cand)]))

    length = perimeter(vxy)
    trial = replace(o, points=list(o.points))
    i0 = (j - 1) % len(o.points)                 # a segment either side: room to turn into the slit
    retrace(replace(ctx, chord=o.chord), follower, trial, i0, i0 + 3, score, extra=1.5 * length)
    if score(trial.points) > 0:
        return False
    o.points, o.shortest = trial.points, min(o.shortest, trial.shortest)
    return True
