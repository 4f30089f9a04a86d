"""Loops from the classification's crossings: seed, walk, insert the corners, refine.

Each loop is walked from a seed on a crossing that no traced loop explains
(:mod:`.seeds`), its corners inserted (step (vi) of 4.2.9, :mod:`.bifurcation`),
and the stretches next to crossings of its own that it leaves unexplained are
re-traced with a shorter chord (:mod:`.refine`).  A walk that runs onto a loop
already traced stops after three points (its seed lay on that loop), so no
loop is walked twice.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry import dist_to_polyline, segment_distances, shoelace
from .bifurcation import insert_bifurcations
from .checks import winding_of
from .options import GUARANTEE_CELLS, StopTrace
from .widths import FRACTION
from .refine import retrace_runs
from .seeds import crossing_groups, seed_point
from .state import TraceLoop
from .walk import walk

__all__ = ["Crossings", "trace_loops", "near_unexplained", "below_guarantee", "unexplained_verdict"]


class Crossings:
    """The classification's crossings and which of them the traced loops explain."""

    def __init__(self, cls, widths=None):
        ins, outs = cls.crossings()
        self.ins, self.outs = ins, outs
        self.mid = 0.5 * (ins + outs)
        self.h = cls.h
        self.groups = crossing_groups(self.mid, cls.h)
        self.failed = np.zeros(len(self.mid), bool)      # seeds that gave nothing: not tried again
        # where the boundary faces itself (:mod:`.widths`), in the crossings' order; inf: nowhere
        self.width = np.full(len(self.mid), np.inf) if widths is None else widths.of_crossings()

    def near(self, xy, closed=True, sel=None):
        """Mask of the crossings (or of those in ``sel``) within 1.5 h of the polyline."""
        mid = self.mid if sel is None else self.mid[sel]
        if len(xy) < 2 or len(mid) == 0:
            return np.zeros(len(mid), bool)
        return dist_to_polyline(mid, xy, closed=closed, cap=1.5 * self.h) <= 1.5 * self.h

    def unexplained(self, loops):
        """Mask of the crossings that no traced loop explains: near none (within 1.5 h), and
        not separated by the traced boundary (its member end inside the traced region, the
        other end outside)."""
        ok = self.failed.copy()
        closed = [lp for lp in loops if lp.closed and len(lp.points) >= 3]
        if closed:
            left = np.flatnonzero(~ok)
            ok[left] = (winding_of(closed, self.ins[left]) == 1) & (winding_of(closed, self.outs[left]) == 0)
        for lp in loops:
            left = np.flatnonzero(~ok)
            if len(left) == 0:
                break
            ok[left] |= self.near(lp.xy, lp.closed, left)
        return ~ok



def trace_loops(ctx, follower, loops):
    """Seed and walk loops until every crossing of the classification lies near a traced loop.

    Each loop is walked from a seed on one crossing, its corners inserted, and the
    stretches next to crossings of its own that it leaves unexplained re-traced with a
    shorter chord; crossings left far from every loop seed the next loop.  The loops are
    appended to ``loops`` as they are traced, so that a trace stopped on the way
    (:class:`.options.StopTrace`) keeps them.  Returns the loops and the crossings.
    """
    cls = ctx.classification
    cr = Crossings(cls, getattr(ctx, "widths", None))
    mark = ctx.log.checkpoint()
    for _ in range(ctx.options.max_loops):
        un = cr.unexplained(loops)
        if not un.any():
            break
        k = int(np.flatnonzero(un)[0])
        try:
            loop = _trace_one(ctx, follower, cr, k, loops)
        except StopTrace as exc:
            part = getattr(exc, "points", None)
            if part and len(part) >= 2:            # the loop being walked, open
                loops.append(TraceLoop(part, False, ctx.chord, origin=cr.ins[k].copy()))
            exc.crossings = cr
            raise
        if loop is None:
            cr.failed[k] = True
            continue
        if loop.closed:
            # an open loop (a walk that stopped short) that the new closed loop covers is a part of it
            loops[:] = [lp for lp in loops if lp.closed or not _duplicate(lp, [loop], cr.h)]
        loops.append(loop)
        ctx.progress(f"loop {len(loops)} ({loop.kind}): {len(loop.points)} points, l = {loop.chord:.4g}, "
                     f"{int(cr.unexplained(loops).sum())} crossings left")
    # a seed that gave no loop is missing only if its crossing is still unexplained at the end
    # (the driver decides, after the repairs: :func:`unexplained_verdict`)
    cr.failed[:] = False
    ctx.log.rollback(mark)
    return loops, cr


def near_unexplained(cr, loops):
    """The crossings no traced loop explains, as (indices within two chords of the nearest
    loop, indices farther)."""
    un = np.flatnonzero(cr.unexplained(loops))
    d = np.full(len(un), np.inf)
    reach = np.zeros(len(un))
    for lp in loops:
        if len(lp.xy) >= 2:
            dl = dist_to_polyline(cr.mid[un], lp.xy, closed=lp.closed)
            closer = dl < d
            d[closer], reach[closer] = dl[closer], 2.0 * lp.chord
    return un[d <= reach], un[d > reach]


def unexplained_verdict(ctx, cr, loops):
    """What the crossings no traced loop explains mean, as (missing, limitations) messages.

    Far from every loop (more than two chords) they are a loop not traced: missing.  Near a
    loop they are a part of the boundary it does not follow; the lattice check decides
    whether that part is resolved (a contradiction wider than the resolution makes the
    result incomplete on its own), so here it is a feature narrower than the resolution: a
    limitation of the result.
    """
    near, far = near_unexplained(cr, loops)
    if len(near) + len(far) == 0:
        return [], []
    missing, notes = [], []
    small = below_guarantee(cr, far)
    if small.any():
        p = cr.mid[far[small][0]]
        notes.append(f"{int(small.sum())} boundary crossings of the classification, on features smaller than the "
                     f"guarantee ({GUARANTEE_CELLS} h across) away from every traced loop, are not traced (the "
                     f"first near ({p[0]:.6g}, {p[1]:.6g}))")
        far = far[~small]
    if len(far):
        p = cr.mid[far[0]]
        missing.append(f"{len(far)} boundary crossings of the classification lie on no traced loop, the first near "
                       f"({p[0]:.6g}, {p[1]:.6g})")
    if len(near):
        p = cr.mid[near[0]]
        notes.append(f"{len(near)} boundary crossings of the classification lie by a traced loop on a part of the "
                     f"boundary narrower than the resolution, which it does not follow (the first near "
                     f"({p[0]:.6g}, {p[1]:.6g}))")
    return missing, notes



def below_guarantee(cr, idx) -> np.ndarray:
    """Mask of the crossings ``idx`` whose whole group (:func:`.seeds.crossing_groups`: a
    connected run of the classification's boundary) is among ``idx`` and spans less than the
    guarantee: the boundary of a feature too small to contain a disc of ``GUARANTEE_CELLS``
    cells (one that large has a boundary wider than that; the lattice check stands behind
    this, since such a feature holds a lattice point that would be on the wrong side)."""
    out = np.zeros(len(idx), bool)
    for g in np.unique(cr.groups[idx]):
        mine = cr.groups[idx] == g
        if mine.sum() != (cr.groups == g).sum():
            continue                                    # part of its run is explained: not a whole feature
        pts = cr.mid[idx[mine]]
        span = float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0))))
        if span + 2.0 * cr.h < GUARANTEE_CELLS * cr.h:
            out |= mine
    return out


def _trace_one(ctx, follower, cr, k, loops):
    """The loop through crossing k, or None (no loop, or one already traced)."""
    g = cr.groups == cr.groups[k]
    ext = np.ptp(cr.mid[g], axis=0) if g.sum() > 1 else np.zeros(2)
    size = float(np.hypot(*ext)) + cr.h
    l = min(ctx.chord, max(size / 8.0, cr.h))          # a loop smaller than the chord: a shorter one
    # where the boundary faces itself closer than that the steps are shorter (:mod:`.widths`)
    least = max(cr.h, min(l, FRACTION * float(cr.width[g].min())))
    steps = min(ctx.options.k_max, int(4 * g.sum() * cr.h / least) + 50)
    lctx = replace(ctx, chord=l)
    seed = seed_point(lctx, cr.ins[k], cr.outs[k])

    def known(u):
        return any(len(lp.xy) >= 2 and dist_to_polyline(u[None], lp.xy, closed=lp.closed)[0] <= 1.5 * cr.h
                   for lp in loops)

    res = walk(lctx, follower, seed, steps, known=known if loops else None)
    if not res.closed and res.reason.startswith("did not close") and steps < ctx.options.k_max:
        res, l, lctx = _walk_longer(ctx, follower, cr, k, l, steps, known if loops else None) or (res, l, lctx)
    if res.reason == "known":
        return None                                     # a loop already traced
    if len(res.points) < 3:
        ctx.log.add(f"no loop could be traced from the boundary near ({cr.mid[k][0]:.6g}, {cr.mid[k][1]:.6g}): "
                    f"{res.reason}")
        return None
    pts = insert_bifurcations(lctx, res.points, closed=res.closed) if len(res.points) >= 3 else res.points
    loop = TraceLoop(points=pts, closed=res.closed, chord=l, origin=cr.ins[k].copy())
    loop.shortest = min(loop.shortest, res.shortest)
    if _duplicate(loop, loops, cr.h):
        return None
    if not res.closed:
        ctx.log.add(res.reason)
        return loop
    _refine_loop(lctx, follower, cr, loop, loops)
    loop.kind = "outer" if shoelace(loop.xy) > 0 else "void"
    return loop



def _walk_longer(ctx, follower, cr, k, l, steps, known):
    """A walk from crossing k that ran out of the budget of its run of crossings, again with the
    budget of the whole classification's boundary: the run was a fragment of a larger loop (a
    tail thinner than the cells splits its run), which the walk left it along.  First with the
    trace's chord (when the run's was shorter), then with the run's.  ``(result, chord,
    context)`` of the first walk that closes or meets a traced loop, or None."""
    for lw in dict.fromkeys((ctx.chord, l) if l < ctx.chord else (l,)):
        least = max(cr.h, min(lw, FRACTION * float(cr.width.min())))
        budget = min(ctx.options.k_max, int(4 * len(cr.mid) * cr.h / least) + 50)
        if lw == l and budget <= steps:
            continue
        wctx = replace(ctx, chord=lw)
        res = walk(wctx, follower, seed_point(wctx, cr.ins[k], cr.outs[k]), budget, known=known)
        if res.closed or res.reason == "known":
            return res, lw, wctx
    return None


def _duplicate(loop, loops, h):
    """Most of the loop's points lie on a loop already traced."""
    xy = loop.xy
    for lp in loops:
        if np.mean(dist_to_polyline(xy, lp.xy, closed=lp.closed, cap=1.5 * h) <= 1.5 * h) > 0.8:
            return True
    return False



def _refine_loop(ctx, follower, cr, loop, loops):
    """Re-trace the stretches of a closed loop next to the crossings it leaves unexplained; each
    round halves the chord of the runs that still leave some (``refine_halvings`` rounds)."""
    for _ in range(ctx.options.refine_halvings):
        xy = loop.xy
        un = np.flatnonzero(cr.unexplained(loops + [loop]))
        if len(un) == 0 or len(xy) < 3:
            return
        # the crossings this loop is responsible for: within two of its chords, in a group of
        # crossings (a boundary loop, at the resolution) that the loop meets
        touched = np.unique(cr.groups[cr.near(xy, True)])
        a, b = xy, np.roll(xy, -1, axis=0)
        d = segment_distances(cr.mid[un], a, b)
        j = d.argmin(axis=1)
        own = (d[np.arange(len(un)), j] <= 2.0 * ctx.chord) & np.isin(cr.groups[un], touched)
        if not own.any():
            return
        def score_of(i0, i1, j=j, un=un, own=own):
            sel = un[own & (j >= i0) & (j < i1)]
            return lambda cand: int((~cr.near(np.array([p.u for p in cand]), True, sel)).sum())

        if not retrace_runs(ctx, follower, loop, j[own], score_of):
            return
