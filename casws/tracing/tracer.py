"""The driver: classify, trace the loops, repair, join pockets, number the components, assemble."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..grid import default_bbox
from ..workspaces import dextrous_empty, orientation_record
from .checks import crossings, lattice_mismatches, segments_off_band
from .chord import ChordFollower
from .classify import classify
from .components import components, near_contacts, stray_voids
from .context import build
from .loops import trace_loops, unexplained_verdict
from .options import GUARANTEE_CELLS, METHODS, StopTrace, TraceOptions
from .pockets import open_messages
from .ray import RayFollower
from .refine import collapse_spikes, densify
from .repair import merge_slits, repair
from .thin import follow_thin
from .widths import FRACTION, kappa_widths

__all__ = ["trace", "build", "default_chord", "GUARANTEE_CELLS"]

FOLLOWERS = {"chord": ChordFollower, "ray": RayFollower}

#: Most chords the default chord length gives the whole boundary (its length estimated from the
#: classification's crossings).
MAX_CHORDS = 400




def default_chord(ctx, cls):
    """The chord length l: the option if given; else one twentieth of the mean actuator range
    (4.2.4), or longer where that would give the whole boundary more than :data:`MAX_CHORDS`
    chords (a workspace large for its actuator ranges), its length estimated as the crossings
    times the cell (pi / 4 of a walk along the cells' edges)."""
    if ctx.options.chord_length:
        return float(ctx.options.chord_length)
    ins, _ = cls.crossings()
    perimeter = 0.25 * math.pi * len(ins) * cls.h
    return max(ctx.L / 20.0, perimeter / MAX_CHORDS)



def trace(model, method="chord", solver="lfopc", workspace="maximal", phi=None, phi_range=None,
          options: TraceOptions | None = None):
    """Trace a workspace class of a model (see :func:`casws.tracing.trace_workspace`)."""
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
    proof = dextrous_empty(model) if spec.workspace == "dextrous" else None
    if proof is not None:
        return _result(ctx, model, [], orient, t0, empty=proof)
    try:
        box = default_bbox(model)
    except ValueError:
        return _result(ctx, model, [], orient, t0, empty="the legs' reaches do not intersect")
    cls = classify(ctx.membership, box, resolution=options.resolution, budget=options.budget)
    chord = default_chord(ctx, cls)
    ctx = replace(ctx, classification=cls, chord=chord, widths=kappa_widths(cls, ctx.membership, chord / FRACTION))
    ctx.progress(f"classified: {len(cls.status)} cells, {cls.evaluations} membership tests, h = {cls.h:.4g}")
    if cls.empty:
        return _result(ctx, model, [], orient, t0, empty="every cell of the legs' reach is certified outside")
    follower = FOLLOWERS[method]()
    loops, far, stopped, limitations, cr = [], [], None, [], None
    try:
        loops, cr = trace_loops(ctx, follower, loops)
        loops, far = repair(ctx, follower, loops)
        loops = merge_slits(ctx, follower, loops)
        loops = follow_thin(ctx, follower, loops, cr)
        for lp in loops:
            densify(replace(ctx, chord=lp.chord), follower.name, lp)
            tips = collapse_spikes(lp, 10.0 * ctx.eps) if lp.closed else []
            if tips:
                limitations.append(f"{len(tips)} points of a spike of no width (a loop that ran out and back along "
                                   f"the same points) dropped, the first at ({tips[0][0]:.6g}, {tips[0][1]:.6g})")
        gone, thin = unexplained_verdict(ctx, cr, loops)
        for msg in gone:
            ctx.log.add(msg)
        limitations += thin
    except StopTrace as exc:
        stopped = exc
        ctx.log.items.insert(0, str(exc))
        cr = getattr(exc, "crossings", cr)
        if cr is not None:                           # what the loops so far leave out
            ctx.log.items[1:1] = unexplained_verdict(ctx, cr, [lp for lp in loops if lp.closed])[0]
    if len(far):
        far = np.asarray(far)
        mem = ctx.membership.member(far[:, 0], far[:, 1])
        for want, what in ((True, "component"), (False, "void")):
            sel = far[mem == want]
            if len(sel):
                ctx.log.add(f"{len(sel)} points of the classification show a {what} not traced, the first near "
                            f"({sel[0][0]:.6g}, {sel[0][1]:.6g})")
    if not stopped:
        limitations += _final_checks(ctx, cls, loops, len(far))
    contacts = components(ctx, loops)
    limitations += [f"two outer loops come within the resolution of each other at ({c[0]:.6g}, {c[1]:.6g}): one "
                    f"component by (2.7), touching there at a point or by a neck narrower than the resolution"
                    for c in contacts]
    loops, thin, stray = stray_voids(ctx.classification.h, loops)
    limitations += thin
    for msg in stray:
        ctx.log.add(msg)
    if cr is not None and not stopped:
        limitations += near_contacts(cr, loops)
    ws = _result(ctx, model, loops, orient, t0, contacts=contacts, stopped=stopped)
    ws.limitations = list(dict.fromkeys(limitations))
    return ws



def _final_checks(ctx, cls, loops, n_far):
    """The checks of the traced loops (the lattice, the band, closure, pockets, crossings): what
    fails goes to ``ctx.log`` (missing); returns the limitations (undecided pockets)."""
    bad = lattice_mismatches(cls, ctx.membership, loops, cls.h)
    if len(bad) and n_far == 0:
        ctx.log.add(f"{len(bad)} points of the classification lie on the wrong side of the traced "
                    f"boundary, the first at ({bad[0][0]:.6g}, {bad[0][1]:.6g})")
    off = sum(len(segments_off_band(cls, lp, cls.h)) for lp in loops)
    if off:
        ctx.log.add(f"{off} boundary segments leave the boundary by more than the resolution")
    flat = [lp for lp in loops if lp.closed and len(lp.points) < 3]
    if flat:
        p = flat[0].xy[0] if len(flat[0].xy) else (np.nan, np.nan)
        ctx.log.add(f"{len(flat)} closed loops have fewer than three points, the first at ({p[0]:.6g}, {p[1]:.6g})")
    open_ = [lp for lp in loops if not lp.closed]
    if open_:
        p = open_[0].xy[0]
        ctx.log.add(f"{len(open_)} loops did not close within their step budget (K_max = {ctx.options.k_max}), "
                    f"the first from near ({p[0]:.6g}, {p[1]:.6g})")
    pocket, undecided = open_messages(ctx, loops)
    for msg in pocket:
        ctx.log.add(msg)
    pairs = crossings(loops)
    if pairs:
        i, a, _, _ = pairs[0]
        p = loops[i].xy[a]
        ctx.log.add(f"{len(pairs)} pairs of boundary segments cross, the first near ({p[0]:.6g}, {p[1]:.6g})")
    return undecided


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
                   orientation=orient, base=dict(model.base), manipulator=model,
                   radiating_points=[tuple(map(float, lp.origin)) for lp in loops if lp.origin is not None],
                   options={"chord_length": ctx.chord, "resolution": ctx.options.resolution})
    ws.complete = not missing and all(lp.closed for lp in out) and stopped is None
    ws.missing = missing
    stats = {"subproblems": ctx.runner.n_sub, "failed": ctx.runner.n_fail, "seconds": time.perf_counter() - t0,
             "chord_length": ctx.chord, "shortest_chord": min([lp.shortest for lp in loops], default=ctx.chord),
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



def _leg_lengths(model, xy, phi):
    """Leg lengths (n, legs) at the poses, (4.15)/(3.6)."""
    c, s = np.cos(phi), np.sin(phi)
    out = []
    for leg in model.legs:
        (px, py), (bx, by) = leg.platform_xy, leg.base_xy
        out.append(np.hypot(xy[:, 0] + c * px - s * py - bx, xy[:, 1] + s * px + c * py - by))
    return np.column_stack(out)
