"""The driver: classify, trace the loops, repair, join pockets, number the components, assemble."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from .checks import crossings, lattice_mismatches, segments_off_band
from .chord import ChordFollower
from .classify import classify
from .components import components, near_contacts, stray_voids
from .context import build, build_plane
from .loops import trace_loops, unexplained_verdict
from .options import GUARANTEE_CELLS, METHODS, StopTrace, TraceOptions
from .pockets import open_messages
from .ray import RayFollower
from .refine import collapse_spikes, densify
from .repair import merge_slits, repair
from .thin import follow_thin
from .widths import FRACTION, kappa_widths

__all__ = ["trace", "trace_plane", "build", "default_chord", "GUARANTEE_CELLS"]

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
    """Trace a workspace class of a planar model (see :func:`casws.tracing.trace_workspace`)."""
    options = options or TraceOptions()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    t0 = time.perf_counter()
    return _trace(build(model, method, solver, workspace, phi, phi_range, options), t0)


def trace_plane(plane, method="chord", solver="lfopc", options: TraceOptions | None = None):
    """Trace a plane (:mod:`.planar`'s protocol: a planar class, or a spatial slice or
    orientation plane, :func:`casws.spatial.slice_plane`)."""
    options = options or TraceOptions()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    t0 = time.perf_counter()
    return _trace(build_plane(plane, method, solver, options), t0)


def _trace(ctx, t0):
    """Classify the context's plane, trace its loops, check and assemble (module docstring)."""
    ctx.runner.t0 = t0
    options = ctx.options
    proof = ctx.plane.empty_proof()
    if proof is not None:
        return _result(ctx, [], t0, empty=proof)
    try:
        box = ctx.plane.bbox()
    except ValueError as exc:
        return _result(ctx, [], t0, empty=str(exc))
    cls = classify(ctx.membership, box, resolution=options.resolution, budget=options.budget)
    chord = default_chord(ctx, cls)
    # points are placed on the membership from here on: its slack within 1e-8 D (PlanarPlane.tightened)
    plane = ctx.plane.tightened(float(cls.diameter))
    ctx = replace(ctx, plane=plane, classification=cls, chord=chord,
                  widths=kappa_widths(cls, plane.membership, chord / FRACTION))
    ctx.progress(f"classified: {len(cls.status)} cells, {cls.evaluations} membership tests, h = {cls.h:.4g}")
    if cls.empty:
        return _result(ctx, [], t0, empty="every cell of the legs' reach is certified outside")
    follower = FOLLOWERS[ctx.method]()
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
    ws = _result(ctx, loops, t0, contacts=contacts, stopped=stopped)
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


def _result(ctx, loops, t0, empty=None, contacts=(), stopped=None):
    """The :class:`~casws.result.Workspace` of a trace: its points' fields from the plane
    (``point_records``), the plane's metadata."""
    from ..result import BoundaryPoint, Loop, Workspace
    plane = ctx.plane
    out = []
    for lp in loops:
        recs = plane.point_records(lp.xy, [p.w for p in lp.points])
        pts = [BoundaryPoint(x=float(p.u[0]), y=float(p.u[1]), phi=rec["phi"], legs=rec["legs"],
                             active=list(p.active), bifurcation=p.bif, label=p.label if p.bif else None, pi_point=p.pi)
               for p, rec in zip(lp.points, recs)]
        out.append(Loop(component=int(lp.component), kind=lp.kind, closed=bool(lp.closed), points=pts))
    cls = ctx.classification
    missing = ctx.log.unique()
    model = plane.source_model
    ws = Workspace(model=model.name, method=ctx.method, solver=ctx.runner.name, loops=out, workspace=plane.workspace,
                   orientation=plane.orientation_record, base=plane.markers, manipulator=model,
                   radiating_points=[tuple(map(float, lp.origin)) for lp in loops if lp.origin is not None],
                   options={"chord_length": ctx.chord, "resolution": ctx.options.resolution},
                   slice=plane.slice_record, coords=tuple(plane.coords), units=tuple(plane.units))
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
