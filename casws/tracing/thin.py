"""Parts of the workspace narrower than a step's scan, followed with a chord of a fraction of a cell.

A step scans its circle (or ray) about once per classification cell, so a part
of the workspace narrower than a cell can lie between two samples: the walk
steps across it.  Three shapes of design show it: the tip of a thin crescent,
cut off where it is a cell wide; a thin wall between a pocket of the outside
and the outside itself, which the outer loop crosses twice, so that a void is
taken for a pocket; a neck stepped over.  The classification's lattice sees
such a part (its centres are members), and its crossings along it are left
unexplained next to a traced loop.

Three things show such a part: a run of those crossings; a pair of segments
that cross (a walk that jumped a neck of the outside and came back); a point
where the loop turns back the way it came (a tip the walk turned round at).
From each, the walk is started again from the point before the jump, with a
chord of half a cell (then a quarter), until it passes a point of the loop
again (:func:`.walk.walk` with ``until``); at the end of a tip narrower than
that chord it goes on from the tip's other side (:func:`_across`).  The fine
walk replaces the stretch it short-cuts.  If that stretch held points, it
is a loop of its own (the void behind the wall), closed by a second fine walk
from its last point to its first.  The change is kept when the crossings left
unexplained, the lattice contradictions and the crossing segments, counted
together, go down (at a tip: when the fine walk reaches half a cell beyond the
old loop, and nothing gets worse); otherwise the loops stay as they were and
what is not followed stays a limitation of the result
(:func:`.loops.unexplained_verdict`).  The fine walks of a trace solve at most
as many sub-problems as the trace before them, within :data:`BUDGET`, and none
when a loop is missing (the trace is incomplete whatever they find).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry import dist_to_polyline, rotate, segment_distances, shoelace, unit
from .bifurcation import insert_bifurcations
from .checks import crossings, lattice_mismatches
from .loops import below_guarantee, near_unexplained
from .options import GUARANTEE_CELLS
from .placement import place_on_ray
from .scan import first_switch
from .seeds import crossing_groups
from .state import TraceLoop
from .walk import walk

__all__ = ["follow_thin"]

#: Chords of the fine walks, in classification cells (tried in order).
FINE_CHORDS = (0.5, 0.25)
#: Fewest crossings in a run worth following, most runs followed in one trace, most start
#: points tried per run, and most steps of one fine walk.
MIN_RUN, MOST_RUNS, STARTS, MOST_STEPS = 3, 6, 2, 400
#: Most sub-problems all the fine walks of one trace may solve: as many as the trace before them,
#: and at least the first, at most the second of these.
BUDGET = (200, 600)


def follow_thin(ctx, follower, loops, cr):
    """Walk again, with fine chords, where a part narrower than the scan shows: runs of
    crossings left unexplained next to a closed loop, pairs of crossing segments, tips (see the
    module's notes).  Returns the loops (a new list when some changed)."""
    h = ctx.classification.h
    start = ctx.runner.n_sub
    stop = start + min(max(BUDGET[0], start), BUDGET[1])
    _, far = near_unexplained(cr, loops)
    if len(far) and not below_guarantee(cr, far).all():
        return loops                                # a loop not traced: incomplete whatever is followed
    tried, seen = set(), {}
    for _ in range(MOST_RUNS):
        runs = _runs(cr, near_unexplained(cr, loops)[0], h, tried)
        if not runs or ctx.runner.n_sub > stop:
            break
        run = runs[0]
        tried.add(int(run[0]))
        extent = float(np.hypot(*np.ptp(cr.mid[run], axis=0))) + 4.0 * h
        loops = _try(ctx, follower, loops, cr, _starts(cr, loops, run), extent, stop, seen,
                     f"{len(run)} crossings near ({cr.mid[run[0]][0]:.6g}, {cr.mid[run[0]][1]:.6g})")[0]
    loops = _follow_crossings(ctx, follower, loops, cr, stop, seen)
    loops = _follow_tips(ctx, follower, loops, cr, stop, seen)
    if ctx.runner.n_sub > stop:
        ctx.progress(f"the fine walks stopped at their budget of {stop - start} sub-problems")
    return loops


def _try(ctx, follower, loops, cr, starts, extent, stop, seen, what, split=True, beyond=False):
    """The first fine walk from ``starts`` ((loop, point) pairs), with each of
    :data:`FINE_CHORDS` in turn (the next only after a walk the checks did not prefer), that
    the checks find less wrong (:func:`_score`; with ``beyond``, no more wrong and reaching half
    a cell beyond the old loop).  A point and chord in ``seen`` (walked from before: ``{key:
    None}`` when no walk came of it) are not walked again.  Returns the loops and whether they
    changed."""
    h = ctx.classification.h
    best = _score(ctx, cr, loops)
    for li, i in starts:
        for f in FINE_CHORDS:
            if ctx.runner.n_sub > stop:
                return loops, False
            key = (id(loops[li].points[i]), f)
            if key in seen:                     # walked from before: no walk (None) or not preferred
                if seen[key] is None:
                    break
                continue
            cand = _attempt(ctx, follower, loops, li, i, f * h, extent, stop, split)
            seen[key] = None if cand is None else True
            if cand is None:
                break                           # no walk: a finer chord is not tried from here
            score = _score(ctx, cr, cand)
            if score < best or (beyond and score == best and _beyond(cand[li], loops[li], 0.5 * h)):
                ctx.progress(f"followed {what} with a chord of {f:g} cells")
                return cand, True
    return loops, False


def _follow_crossings(ctx, follower, loops, cr, stop, seen):
    """Segments that cross (a walk that jumped a neck of the outside narrower than its scan, and
    came back): the loop walked again from the first point of either segment of the first
    crossing pair."""
    tried = set()
    for _ in range(MOST_RUNS):
        pairs = crossings(loops)
        if not pairs or ctx.runner.n_sub > stop:
            break
        i, a, j, b = pairs[0]
        starts = [(li, k) for li, k in ((i, a), (j, b))
                  if loops[li].closed and (li, tuple(np.round(loops[li].points[k].u, 12))) not in tried]
        tried |= {(li, tuple(np.round(loops[li].points[k].u, 12))) for li, k in starts}
        p = loops[i].points[a].u
        loops, changed = _try(ctx, follower, loops, cr, starts, 4.0 * loops[i].chord, stop, seen,
                              f"crossing segments near ({p[0]:.6g}, {p[1]:.6g})")
        if not changed:
            break
    return loops


def _follow_tips(ctx, follower, loops, cr, stop, seen):
    """The tips that a walk turned round at (:func:`_tips`) walked again; a fine walk is kept
    where it goes on farther than half a cell beyond the loop it replaces, and the checks find
    no more wrong than before."""
    h = ctx.classification.h
    li = 0
    while li < len(loops):
        lp = loops[li]
        for k in reversed(_tips(lp, h) if lp.closed else []):  # from the last: the others' indices stay
            if lp.points[k].kind == "fine" or lp.points[(k + 1) % len(lp.points)].kind == "fine":
                continue                                # walked with a fine chord already
            if ctx.runner.n_sub > stop:
                return loops
            p = lp.points[k].u
            loops, changed = _try(ctx, follower, loops, cr, [(li, k)], 4.0 * lp.chord, stop, seen,
                                  f"a tip near ({p[0]:.6g}, {p[1]:.6g})", split=False, beyond=True)
            lp = loops[li]
        li += 1
    return loops


def _tips(loop, h) -> list:
    """Where a walk turned round at a tip narrower than the resolution (or jumped a wedge of the
    outside that narrow), as the indices of the points to walk again from: a point k at which
    the loop turns back the way it came (from k - 1), or a step k -> k+1 shorter than two cells
    between neighbours that point back the way they came (from k).  Corners located exactly
    (bifurcation and P-I points) are not tips."""
    pts = loop.points
    n = len(pts)
    if n < 5:
        return []
    xy = loop.xy
    d = np.roll(xy, -1, axis=0) - xy                     # d[k]: the step k -> k+1
    ln = np.hypot(d[:, 0], d[:, 1])

    def back(u, v, lu, lv):                              # the steps u and v point opposite ways
        return (lu * lv > 0.0) & (np.einsum("ij,ij->i", u, v) < -0.8 * lu * lv)

    exact = np.array([p.bif or p.pi for p in pts])
    prev, nxt = np.roll(np.arange(n), 1), np.roll(np.arange(n), -1)      # k - 1, k + 1
    # (a tip whose sides were walked with chords of a cell or less is as fine as these walks)
    apex = ~exact & (np.maximum(ln[prev], ln) > h) & back(d[prev], d, ln[prev], ln)
    jump = (~(exact | exact[nxt]) & (ln < 2.0 * h) & (np.maximum(ln[prev], ln[nxt]) > h)
            & back(d[prev], d[nxt], ln[prev], ln[nxt]))
    return sorted(set(prev[apex].tolist()) | set(np.flatnonzero(jump).tolist()))


def _beyond(new, old, tol) -> bool:
    """Whether a point of the loop ``new`` lies farther than ``tol`` from the loop ``old``."""
    return bool(np.max(dist_to_polyline(new.xy, old.xy, closed=True, cap=tol)) > tol)


def _runs(cr, idx, h, tried):
    """The connected runs (:func:`.seeds.crossing_groups`) of the crossings ``idx``, largest
    first, less those with fewer than :data:`MIN_RUN` crossings or tried before."""
    if len(idx) < MIN_RUN:
        return []
    lab = crossing_groups(cr.mid[idx], h)
    out = [idx[lab == g] for g in np.unique(lab)]
    out = [r for r in out if len(r) >= MIN_RUN and not tried.intersection(map(int, r))]
    return sorted(out, key=len, reverse=True)


def _starts(cr, loops, run):
    """(loop, point) pairs to walk from: the first points of the closed loops' segments nearest
    to the run's crossings, the most often nearest first (:data:`STARTS` of them)."""
    best = np.full(len(run), np.inf)
    key = np.full((len(run), 2), -1)                     # (loop, segment) nearest each crossing
    for li, lp in enumerate(loops):
        if not lp.closed or len(lp.points) < 3:
            continue
        xy = lp.xy
        d = segment_distances(cr.mid[run], xy, np.roll(xy, -1, axis=0))
        j = d.argmin(axis=1)
        dj = d[np.arange(len(run)), j]
        closer = dj < best
        best[closer], key[closer, 0], key[closer, 1] = dj[closer], li, j[closer]
    key = key[key[:, 0] >= 0]
    if len(key) == 0:
        return []
    pairs, first, count = np.unique(key, axis=0, return_index=True, return_counts=True)
    order = sorted(range(len(pairs)), key=lambda r: (-count[r], first[r]))      # ties: first met
    return [(int(pairs[r, 0]), int(pairs[r, 1])) for r in order[:STARTS]]


def _attempt(ctx, follower, loops, li, i, l, extent, stop, split=True):
    """Loop ``li`` walked again from its point i with chord l until the walk passes another of
    its points; the stretch it short-cuts, if it held points, closed into a loop of its own by a
    second walk (only with ``split``; else such a walk fails).  Each walk takes at most the
    sub-problems left before ``stop``.  Returns the new list of loops, or None."""
    lp = loops[li]
    pts = lp.points
    n = len(pts)
    xy = lp.xy
    fctx = replace(ctx, chord=l)
    steps = int(min(ctx.options.k_max, MOST_STEPS, 3.0 * extent / l + 40, max(20, stop - ctx.runner.n_sub)))
    hit = {}

    direct = float(np.hypot(*(xy[(i + 1) % n] - xy[i])))

    def until(a, b):
        # a point of the loop on the step a -> b; the point after the start only if the walk
        # did not come to it the direct way, along the stretch before a jump walked again
        hit["path"] = hit.get("path", 2.0 * l) + float(np.hypot(*(b - a)))
        d = segment_distances(xy, a, b)[:, 0]
        d[i] = np.inf
        k = int(np.argmin(d))
        if d[k] > 0.5 * l or (k == (i + 1) % n and hit["path"] <= 1.5 * direct + 2.0 * l):
            return False
        hit["k"] = k
        return True

    mark = ctx.log.checkpoint()
    res = walk(fctx, follower, pts[i], steps, until=until)
    walked = res.points
    if res.reason == "tip":                         # round the tip's end: on from its other side
        other = _across(fctx, walked)
        res = walk(fctx, follower, other, steps, until=until) if other is not None else res
        walked = walked + res.points
    if res.reason != "until":
        ctx.log.rollback(mark)
        return None
    k = hit["k"]
    m = (k - i) % n
    walked = _cut(walked, pts[k].u, l)
    fine = _fine(insert_bifurcations(fctx, walked + [pts[k]], closed=False)[1:-1])
    a_pts = [pts[i]] + fine + [pts[(k + t) % n] for t in range(n - m)]
    rest = [pts[(i + t) % n] for t in range(1, m)]
    if len(rest) >= 2 and not split:
        ctx.log.rollback(mark)
        return None
    out = [TraceLoop(a_pts, True, lp.chord, _kind(a_pts), origin=lp.origin, shortest=min(lp.shortest, l))]
    if len(rest) >= 2:
        back = walk(fctx, follower, rest[-1], steps, end=rest[0].u)
        if not back.closed:
            ctx.log.rollback(mark)
            return None
        closing = _fine(insert_bifurcations(fctx, back.points + [rest[0]], closed=False)[1:-1])
        b_pts = rest + closing
        out.append(TraceLoop(b_pts, True, lp.chord, _kind(b_pts), shortest=min(lp.shortest, l)))
    ctx.log.rollback(mark)                          # the attempt is judged by its score, not its log
    if any(len(o.points) < 3 or shoelace(o.xy) == 0.0 for o in out):
        return None
    # a sliver traced on the part before (at the end of a tip) that the fine walk now runs along
    h = ctx.classification.h
    before = [o for o in loops[:li] if not _covered(o, out, h)]
    after = [o for o in loops[li + 1:] if not _covered(o, out, h)]
    return before + out[:1] + after + out[1:]


def _fine(points) -> list:
    """The points of a fine walk, marked as such (``kind`` "fine"; the corners keep theirs)."""
    return [p if p.bif or p.pi else replace(p, kind="fine") for p in points]


def _cut(walked, u, l):
    """The walk up to the step (two chords from its start or more) that passes nearest the point
    u where it rejoins the loop, of the first steps within half a chord of it: a walk that went
    on past u before the test stopped it would turn back there."""
    xy = np.array([p.u for p in walked])
    far = np.flatnonzero(np.hypot(*(xy - xy[0]).T) > 2.0 * l)
    first = int(far[0]) if len(far) else 1
    d = segment_distances(u, xy[:-1], xy[1:])[0]
    for j in range(max(first - 1, 0), len(d)):
        if d[j] <= 0.5 * l:
            while j + 1 < len(d) and d[j + 1] < d[j]:      # the nearest of the steps that pass it
                j += 1
            return walked[:j + 1]
    return walked[:-1]


def _across(ctx, walked):
    """A boundary point on the other side of the tip whose end the walk ``walked`` reached (its
    last point): across the tip, along the walk's left normal, from the last of its points two
    chords or more before the end; None if the tip is not wide enough there to be crossed."""
    l = ctx.chord
    xy = np.array([p.u for p in walked])
    far = np.flatnonzero(np.hypot(*(xy[1:-1] - xy[-1]).T) >= 2.0 * l) + 1
    if len(far) == 0:
        return None
    j = int(far[-1])
    x = xy[j]
    nrm = rotate(unit(xy[j + 1] - xy[j - 1]), 0.5 * np.pi)          # into the workspace

    def path(t):
        return x[None, :] + np.asarray(t, float)[:, None] * nrm[None, :]

    def member(p):
        return ctx.membership.member(p[:, 0], p[:, 1])

    t0 = 1e-3 * l
    if not member(path(np.array([t0])))[0]:
        return None
    br = first_switch(member, path, t0, 4.0 * l, 64, False)
    if br is None:
        return None
    u0 = path(np.array([br[0]]))[0]
    return place_on_ray(ctx, u0, nrm, 0.0, br[1] - br[0], lambda u: nrm, walked[j].w)


def _covered(loop, new, h) -> bool:
    """A loop smaller than the guarantee whose points all lie within two cells of the new loops."""
    xy = loop.xy
    if abs(shoelace(xy)) >= (GUARANTEE_CELLS * h) ** 2:
        return False
    d = np.min([dist_to_polyline(xy, o.xy, closed=True, cap=2.0 * h) for o in new], axis=0)
    return bool(np.all(d <= 2.0 * h))


def _kind(points) -> str:
    return "outer" if shoelace(np.array([p.u for p in points])) > 0 else "void"


def _score(ctx, cr, loops) -> int:
    """What is wrong with the loops: crossings unexplained, lattice points contradicted, pairs
    of crossing segments (each pair counting as much as a run of crossings)."""
    cls = ctx.classification
    n = int(cr.unexplained(loops).sum())
    n += len(lattice_mismatches(cls, ctx.membership, loops, cls.h))
    return n + 10 * len(crossings(loops))
