"""Repairs after the loops are traced: the checks' findings re-traced, pockets of the outside joined.

:func:`repair` runs the checks of :mod:`.checks` (the lattice, the band, the
crossings of segments) and re-traces, with a shorter chord, the stretches they
point at, for a few rounds.  :func:`merge_slits` finds voids that are pockets
of the outside, reached through a slit that a chord cut across, and re-traces
the outer loop into the slit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry import dist_to_polyline, segment_distances
from .checks import crossings, lattice_mismatches, segments_off_band
from .refine import retrace, retrace_runs, runs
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



def merge_slits(ctx, follower, loops):
    """Voids that are pockets of the outside: joined to it through a slit that the outer loop
    cuts across.  The stretch of the outer loop next to such a void is re-traced with a shorter
    chord until it runs round the void, which is then dropped.  Where the slit is narrower than
    the resolution the void is dropped all the same (the grid of the resolution sees no void
    there) and the result says so in its limitations.  Returns the loops and the limitations."""
    h = ctx.classification.h
    notes = []
    for v in [lp for lp in loops if lp.kind == "void"]:
        best = None
        for o in loops:
            if o is v or o.kind != "outer" or not o.closed:
                continue
            d = dist_to_polyline(v.xy, o.xy, closed=True)
            k = int(np.argmin(d))
            if best is None or d[k] < best[0]:
                best = (float(d[k]), k, o)
        if best is None or best[0] > 2.0 * max(best[2].chord, 2.0 * h):
            continue
        dist, k, o = best
        p = v.xy[k]
        oxy = o.xy
        j = int(np.nanargmin(segment_distances(p[None], oxy, np.roll(oxy, -1, axis=0))[0]))
        q = _closest_on_segment(p, oxy[j], oxy[(j + 1) % len(oxy)])
        t = np.linspace(0.0, 1.0, max(3, int(np.ceil(dist / (0.25 * h)))) + 1)[1:-1]
        line = p[None, :] + t[:, None] * (q - p)[None, :]
        if ctx.membership.member(line[:, 0], line[:, 1]).any():
            continue                               # workspace between them: a true void
        vxy = v.xy

        def score(cand):
            cxy = np.array([pt.u for pt in cand])
            return int((dist_to_polyline(vxy, cxy, closed=True) > 2.0 * h).sum())

        d_seg = segment_distances(vxy, o.xy, np.roll(o.xy, -1, axis=0)).min(axis=0)
        segs = np.flatnonzero(d_seg <= max(2.0 * o.chord, dist + 2.0 * h))
        trial = TraceLoop(list(o.points), True, o.chord, o.kind)
        if len(segs):
            i0, i1 = runs(segs, len(o.points))[0]
            retrace(replace(ctx, chord=o.chord), follower, trial, i0, i1, score)
        if score(trial.points) == 0:
            o.points, o.shortest = trial.points, min(o.shortest, trial.shortest)
        else:
            notes.append(f"a pocket of the outside near ({p[0]:.6g}, {p[1]:.6g}) joins it through a slit "
                         f"narrower than the resolution; it is taken as part of the outside")
        loops = [lp for lp in loops if lp is not v]
    return loops, notes



def _closest_on_segment(p, a, b):
    d = b - a
    t = min(1.0, max(0.0, float(np.dot(p - a, d)) / max(float(np.dot(d, d)), 1e-300)))
    return a + t * d
