"""The driver: classify, seed, walk every loop, check, refine, assemble."""

from __future__ import annotations

import math
import time

import numpy as np

from ..result import dist_to_polyline, segment_distances, shoelace
from ..grid import default_bbox
from ..membership import Membership
from ..workspaces import check_spec, inclusive_model, orientation_record
from .bifurcation import insert_bifurcations
from .checks import winding_of
from .chord import ChordFollower
from .classify import classify
from .context import ClassSpec, Problems, TraceContext
from .options import METHODS, StopTrace, TraceOptions
from .ray import RayFollower
from .runner import Runner
from .seeds import crossing_groups, seed_point
from .state import TraceLog, TraceLoop
from .walk import walk

__all__ = ["trace"]

FOLLOWERS = {"chord": ChordFollower, "ray": RayFollower}


def build(model, method, solver, workspace, phi, phi_range, options: TraceOptions):
    workspace, phi, phi_range = check_spec(workspace, phi, phi_range)
    if not model.has_w:
        workspace, phi, phi_range = "maximal", None, None
    nlp_model = model
    if workspace == "inclusive" and inclusive_model(model, phi_range) is not None:
        # the maximal workspace of the model with its orientation limits narrowed to the range
        nlp_model = inclusive_model(model, phi_range)
        membership = Membership(nlp_model, "maximal")
    else:
        membership = Membership(model, workspace, phi, phi_range)
    fixed = workspace in ("constant", "total", "dextrous") and model.has_w
    spec = ClassSpec(workspace, phi, phi_range, fixed)
    runner = Runner(solver, options)
    l = float(options.chord_length) if options.chord_length else model.length_scale / 20.0   # (4.2.4)
    return TraceContext(model=nlp_model, spec=spec, membership=membership, problems=Problems.of(nlp_model, fixed),
                        runner=runner, options=options, method=method, chord=l, log=TraceLog())


class _Crossings:
    """The classification's crossings and which of them the traced loops explain."""

    def __init__(self, cls):
        ins, outs = cls.crossings()
        self.ins, self.outs = ins, outs
        self.mid = 0.5 * (ins + outs)
        self.h = cls.h
        self.groups = crossing_groups(self.mid, cls.h)
        self.failed = np.zeros(len(self.mid), bool)      # seeds that gave nothing: not tried again

    def near(self, xy, closed=True, sel=None):
        """Mask of the crossings (or of those in ``sel``) within 1.5 h of the polyline."""
        mid = self.mid if sel is None else self.mid[sel]
        if len(xy) < 2 or len(mid) == 0:
            return np.zeros(len(mid), bool)
        return dist_to_polyline(mid, xy, closed=closed) <= 1.5 * self.h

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


def trace_loops(ctx, follower):
    """Seed and walk loops until every crossing of the classification lies near a traced loop.

    Each loop is walked from a seed on one crossing, its corners inserted, and the
    stretches next to crossings of its own that it leaves unexplained re-traced with a
    shorter chord; crossings left far from every loop seed the next loop.
    """
    cls = ctx.classification
    cr = _Crossings(cls)
    loops = []
    for _ in range(ctx.options.max_loops):
        un = cr.unexplained(loops)
        if not un.any():
            break
        k = int(np.flatnonzero(un)[0])
        loop = _trace_one(ctx, follower, cr, k, loops)
        if loop is None:
            cr.failed[k] = True
            continue
        loops.append(loop)
        ctx.progress(f"loop {len(loops)} ({loop.kind}): {len(loop.points)} points, l = {loop.chord:.4g}, "
                     f"{int(cr.unexplained(loops).sum())} crossings left")
    un = cr.unexplained(loops)
    if un.any():
        k = int(np.flatnonzero(un)[0])
        ctx.log.add(f"{int(un.sum())} boundary crossings of the classification lie on no traced loop, the first "
                    f"near ({cr.mid[k][0]:.6g}, {cr.mid[k][1]:.6g})")
    return loops


def _trace_one(ctx, follower, cr, k, loops):
    """The loop through crossing k, or None (no loop, or one already traced)."""
    from dataclasses import replace
    g = cr.groups == cr.groups[k]
    ext = np.ptp(cr.mid[g], axis=0) if g.sum() > 1 else np.zeros(2)
    size = float(np.hypot(*ext)) + cr.h
    l = min(ctx.chord, max(size / 8.0, cr.h))          # a loop smaller than the chord: a shorter one
    steps = min(ctx.options.k_max, int(4 * g.sum() * cr.h / l) + 50)
    lctx = replace(ctx, chord=l)
    seed = seed_point(lctx, cr.ins[k], cr.outs[k])

    def known(u):
        return any(len(lp.xy) >= 2 and dist_to_polyline(u[None], lp.xy, closed=lp.closed)[0] <= 1.5 * cr.h
                   for lp in loops)

    res = walk(lctx, follower, seed, steps, known=known if loops else None)
    if res.reason == "known":
        return None                                     # a loop already traced
    if len(res.points) < 3:
        ctx.log.add(f"no loop could be traced from the boundary near ({cr.mid[k][0]:.6g}, {cr.mid[k][1]:.6g}): "
                    f"{res.reason}")
        return None
    pts = insert_bifurcations(lctx, res.points, closed=res.closed) if len(res.points) >= 3 else res.points
    loop = TraceLoop(points=pts, closed=res.closed, chord=l)
    if _duplicate(loop, loops, cr.h):
        return None
    if not res.closed:
        ctx.log.add(res.reason)
        return loop
    loop.points = _refine_loop(lctx, follower, cr, loop.points, loops)
    loop.kind = "outer" if shoelace(loop.xy) > 0 else "void"
    return loop


def _duplicate(loop, loops, h):
    """Most of the loop's points lie on a loop already traced."""
    xy = loop.xy
    for lp in loops:
        if np.mean(dist_to_polyline(xy, lp.xy, closed=lp.closed) <= 1.5 * h) > 0.8:
            return True
    return False


def _refine_loop(ctx, follower, cr, pts, loops, rounds=2):
    """Re-trace the stretches of a closed loop next to the crossings it leaves unexplained."""
    from .refine import retrace
    for _ in range(rounds):
        xy = np.array([p.u for p in pts])
        un = np.flatnonzero(cr.unexplained(loops + [TraceLoop(pts, True, ctx.chord)]))
        if len(un) == 0 or len(xy) < 3:
            return pts
        # the crossings this loop is responsible for: within two of its chords
        a, b = xy, np.roll(xy, -1, axis=0)
        d = segment_distances(cr.mid[un], a, b)
        j = d.argmin(axis=1)
        own = d[np.arange(len(un)), j] <= 2.0 * ctx.chord
        if not own.any():
            return pts
        segs = sorted(set(j[own].tolist()))
        # contiguous runs of segments, re-traced from the last (indices stay valid)
        runs, start = [], segs[0]
        for s0, s1 in zip(segs, segs[1:] + [None]):
            if s1 is None or s1 > s0 + 2:
                runs.append((start, s0 + 1))
                start = s1
        changed = False
        for i0, i1 in reversed(runs):
            sel = un[own & (j >= i0) & (j < i1)]

            def left(cand, sel=sel):
                return int((~cr.near(np.array([p.u for p in cand]), True, sel)).sum())

            new = retrace(ctx, follower, pts, i0, i1, left)
            if new is not None:
                rotated = new[0] is not pts[0]
                pts, changed = new, True
                if rotated:                  # the other runs' indices moved: found again next round
                    break
        if not changed:
            return pts
    return pts


def _runs(segs, n):
    """Contiguous runs (i0, i1) of segment indices (i1 exclusive: the stretch pts[i0] -> pts[i1]),
    gaps of one segment bridged."""
    segs = sorted(set(int(x) % n for x in segs))
    runs, start = [], segs[0]
    for s0, s1 in zip(segs, segs[1:] + [None]):
        if s1 is None or s1 > s0 + 2:
            runs.append((start, s0 + 1))
            start = s1
    return runs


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
    from dataclasses import replace
    from .checks import crossings, lattice_mismatches, segments_off_band
    from .refine import retrace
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
            lctx = replace(ctx, chord=lp.chord)
            for i0, i1 in reversed(_runs(segs, len(lp.points))):
                def score(cand, i=i, lp=lp):
                    trial = loops[:i] + [TraceLoop(cand, True, lp.chord, lp.kind)] + loops[i + 1:]
                    return _badness(ctx, trial, i, tol)
                new = retrace(lctx, follower, lp.points, i0, i1, score)
                if new is not None:
                    rotated = new[0] is not lp.points[0]
                    lp.points = new
                    changed = True
                    if rotated:
                        break
        if not changed:
            break
    return loops, far


def _badness(ctx, loops, i, tol):
    """What the checks find wrong with loop i among ``loops``: lattice mismatches near it,
    segments off the band, crossings it takes part in."""
    from .checks import crossings, lattice_mismatches, segments_off_band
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


def components(ctx, loops):
    """Component numbers: each outer loop one, voids that of the smallest outer loop around
    them; outer loops that touch (closer than the resolution) are one component, and the
    contact points are returned."""
    outer = [i for i, lp in enumerate(loops) if lp.kind == "outer"]
    parent = {i: i for i in outer}

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    contacts = []
    h = ctx.classification.h
    for a_i, a in enumerate(outer):
        for b in outer[a_i + 1:]:
            xa, xb = loops[a].xy, loops[b].xy
            d = dist_to_polyline(xa, xb, closed=True)
            k = int(np.argmin(d))
            if d[k] <= 2.0 * h:
                parent[find(b)] = find(a)
                contacts.append([float(xa[k][0]), float(xa[k][1])])
    roots = sorted({find(i) for i in outer}, key=lambda r: -abs(shoelace(loops[r].xy)))
    num = {r: c for c, r in enumerate(roots)}
    from matplotlib.path import Path as MPath
    for i, lp in enumerate(loops):
        if lp.kind == "outer":
            lp.component = num[find(i)]
        else:
            probe = lp.xy[0]
            around = [j for j in outer if MPath(loops[j].xy).contains_point(probe)]
            best = min(around, key=lambda j: abs(shoelace(loops[j].xy)), default=None)
            lp.component = num[find(best)] if best is not None else -1
    return contacts


def trace(model, method="chord", solver="lfopc", workspace="maximal", phi=None, phi_range=None,
          options: TraceOptions | None = None):
    """Trace a workspace class of a model (see :func:`casws.tracing.trace_workspace`)."""
    from dataclasses import replace
    options = options or TraceOptions()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    t0 = time.perf_counter()
    ctx = build(model, method, solver, workspace, phi, phi_range, options)
    ctx.runner.t0 = t0
    spec = ctx.spec
    orient = orientation_record(spec.workspace, spec.phi, spec.phi_range)
    if ctx.membership.quantifier == "none":
        return _result(ctx, model, [], orient, t0, empty="the class's orientations lie outside the orientation "
                                                           "limits (2.3)")
    try:
        box = default_bbox(model)
    except ValueError:
        return _result(ctx, model, [], orient, t0, empty="the legs' reaches do not intersect")
    cls = classify(ctx.membership, box, resolution=options.resolution, budget=options.budget)
    ctx = replace(ctx, classification=cls)
    ctx.progress(f"classified: {len(cls.status)} cells, {cls.evaluations} membership tests, h = {cls.h:.4g}")
    if cls.empty:
        return _result(ctx, model, [], orient, t0, empty="every cell of the legs' reach is certified outside")
    follower = FOLLOWERS[method]()
    loops, far, stopped = [], [], None
    try:
        loops = trace_loops(ctx, follower)
        loops, far = repair(ctx, follower, loops)
    except StopTrace as exc:
        stopped = exc
        ctx.log.add(str(exc))
    for p in far:
        ctx.log.add(f"a {'component' if ctx.membership.member(p[0:1], p[1:2])[0] else 'void'} near "
                    f"({p[0]:.6g}, {p[1]:.6g}) is not traced")
    if not stopped:
        from .checks import crossings, lattice_mismatches, segments_off_band
        bad = lattice_mismatches(cls, ctx.membership, loops, cls.h)
        if len(bad) and not far:
            ctx.log.add(f"{len(bad)} points of the classification lie on the wrong side of the traced "
                        f"boundary, the first at ({bad[0][0]:.6g}, {bad[0][1]:.6g})")
        off = sum(len(segments_off_band(cls, lp, cls.h)) for lp in loops)
        if off:
            ctx.log.add(f"{off} boundary segments leave the boundary by more than the resolution")
        cr = crossings(loops)
        if cr:
            i, a, _, _ = cr[0]
            p = loops[i].xy[a]
            ctx.log.add(f"{len(cr)} pairs of boundary segments cross, the first near ({p[0]:.6g}, {p[1]:.6g})")
    contacts = components(ctx, loops)
    return _result(ctx, model, loops, orient, t0, contacts=contacts, stopped=stopped)


def _result(ctx, model, loops, orient, t0, empty=None, contacts=(), stopped=None):
    """The :class:`~casws.result.Workspace` of a trace."""
    from ..result import BoundaryPoint, Loop, Workspace
    out = []
    for lp in loops:
        xy = lp.xy
        phis = np.array([0.0 if p.w is None else p.w for p in lp.points])
        legs = _leg_lengths(model, xy, phis) if len(xy) else np.zeros((0, len(model.legs)))
        pts = [BoundaryPoint(x=float(p.u[0]), y=float(p.u[1]), phi=None if p.w is None else float(p.w),
                             legs=[float(v) for v in legs[k]], active=list(p.active), bifurcation=p.bif,
                             label=p.label if p.bif else None, pi_point=p.pi)
               for k, p in enumerate(lp.points)]
        out.append(Loop(component=int(lp.component), kind=lp.kind, closed=bool(lp.closed), points=pts))
    cls = ctx.classification
    missing = ctx.log.unique()
    ws = Workspace(model=model.name, method=ctx.method, solver=ctx.runner.name, loops=out, workspace=ctx.spec.workspace,
                   orientation=orient, base=dict(model.base),
                   options={"chord_length": ctx.chord, "ray_step": ctx.options.ray_step,
                            "resolution": ctx.options.resolution})
    ws.complete = not missing and all(lp.closed for lp in out) and stopped is None
    ws.missing = missing
    stats = {"subproblems": ctx.runner.n_sub, "failed": ctx.runner.n_fail, "seconds": time.perf_counter() - t0,
             "chord_length": ctx.chord, "shortest_chord": min([lp.chord for lp in loops], default=ctx.chord),
             "length_scale": ctx.L, "failures": ctx.runner.failures[:20]}
    if cls is not None:
        stats.update({"cells": int(len(cls.status)), "membership_tests": int(cls.evaluations),
                      "resolution": {"cell": cls.h, "guarantee": GUARANTEE_CELLS * cls.h,
                                     "diameter": cls.diameter, "resolved": bool(cls.resolved)}})
    if contacts:
        stats["contacts"] = [list(c) for c in contacts]
    if empty:
        stats["empty"] = empty
    if stopped is not None:
        stats["stopped"] = stopped.reason
    ws.stats = stats
    return ws


#: A component or void that contains a disc of this many classification cells across is traced.
GUARANTEE_CELLS = 6


def _leg_lengths(model, xy, phi):
    """Leg lengths (n, legs) at the poses, (4.15)/(3.6)."""
    c, s = np.cos(phi), np.sin(phi)
    out = []
    for leg in model.legs:
        (px, py), (bx, by) = leg.platform_xy, leg.base_xy
        out.append(np.hypot(xy[:, 0] + c * px - s * py - bx, xy[:, 1] + s * px + c * py - by))
    return np.column_stack(out)
