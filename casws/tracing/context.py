"""The frozen context a trace passes to every step: the plane, the runner, the options, the state."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import numpy as np

from .options import TraceOptions
from .planar import ClassSpec, Problems, planar_plane
from .runner import Runner
from .state import TraceLog, TracePoint

__all__ = ["ClassSpec", "Problems", "TraceContext", "build", "build_plane"]


@dataclass(frozen=True)
class TraceContext:
    """Everything a step of the trace reads; a local re-trace passes
    ``dataclasses.replace(ctx, chord=l / 2)`` instead of changing state.

    Attributes
    ----------
    plane : PlanarPlane or casws.spatial.Plane
        What is traced (:mod:`.planar`'s protocol): its membership, problems, scale; ``model``,
        ``spec``, ``membership`` and ``problems`` are its.
    runner : Runner
    options : TraceOptions
    method : str
    chord : float
        The chord length l of this (part of the) trace.
    log : TraceLog
        What is missing.
    classification : Classification or None
    widths : casws.tracing.widths.Widths or None
        Where the boundary faces itself closer than a chord (the steps there are shorter).
    """

    plane: object
    runner: Runner
    options: TraceOptions
    method: str
    chord: float
    log: TraceLog = field(default_factory=TraceLog)
    classification: object = None
    widths: object = None

    # ------------------------------------------------- the plane's parts
    @property
    def model(self):
        """The model whose sub-problems are solved."""
        return self.plane.model

    @property
    def spec(self) -> ClassSpec:
        return self.plane.spec

    @property
    def membership(self):
        """Exact membership in the plane (``member(X, Y, slack)``)."""
        return self.plane.membership

    @property
    def problems(self):
        return self.plane.problems

    # ------------------------------------------------------------- sizes
    @property
    def L(self) -> float:
        """The unit of the traced coordinates: the length scale of section 4.2.8 (the plane's
        ``scale``; an angle scale for orientations)."""
        return self.plane.scale

    @property
    def has_w(self) -> bool:
        """A hidden coordinate (phi) that the NLPs solve for or take per point."""
        return self.plane.has_w

    @property
    def eps(self) -> float:
        """The accuracy a placed point is held to: 1e-7 of the larger of L and the diameter of
        the classification's box (a design whose length scale is small beside its workspace
        has boundary points that the solver places to about 1e-7 L only where the boundary
        is an envelope over phi, which converges to second order)."""
        d = 0.0 if self.classification is None else float(self.classification.diameter)
        return 1e-7 * max(self.L, d)

    @property
    def h(self) -> float:
        """The classification's finest cell (the resolution)."""
        return self.classification.h

    # -------------------------------------------------------- messages
    def progress(self, msg: str) -> None:
        if self.options.progress:
            print(f"[casws {self.runner.seconds():6.2f}s] {msg}", file=sys.stderr, flush=True)

    # ------------------------------------------------------ orientations
    def phi_at(self, pts) -> np.ndarray:
        """The orientation a trace records at working points: a feasible one with the
        largest margin (maximal, inclusive), PHI (constant), the worst of the range
        (total, dextrous); NaN for non-members, zeros without an orientation."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        if not self.has_w:
            return np.zeros(len(pts))
        if self.membership.quantifier == "every":
            return self.membership.worst_phi(pts[:, 0], pts[:, 1])[0]
        return self.membership.best_phi(pts[:, 0], pts[:, 1])

    # --------------------------------------------------------- problems
    def pack(self, problem, w, **values):
        """The parameters of a problem; at a fixed orientation, ``w`` too."""
        if self.spec.fixed and self.has_w:
            values["w"] = 0.0 if w is None or not math.isfinite(w) else float(w)
        return problem.pack(**values)

    def x_of(self, problem, u, w):
        """The decision vector at (u, phi) (phi dropped at a fixed orientation)."""
        if w is None or not self.has_w or self.spec.fixed:
            return problem.encode(u)
        return problem.encode(u, [w])

    def point_of(self, problem, r, s1, w_fixed=None, kind="chord") -> TracePoint:
        """The :class:`TracePoint` of a solution ``r`` of ``problem``."""
        u = problem.decode_u(r.x)
        if not self.has_w:
            w = None
        elif self.spec.fixed:
            w = float(w_fixed)
        else:
            w = float(problem.decode_w(r.x)[0])
            if self.model.orientation is None:
                w = math.remainder(w, 2 * math.pi)        # unlimited phi is periodic (2.3)
        return TracePoint(u=np.asarray(u, float), w=w, active=self.plane.active_of(r.active),
                          s1=np.asarray(s1, float), kind=kind)

    def active_at(self, u, w, tol=1e-6) -> tuple:
        """The constraints whose scaled margin at (u, phi) is within ``tol`` (for points that
        no sub-problem placed)."""
        return self.plane.active_at(u, w, tol)


def build(model, method, solver, workspace, phi, phi_range, options: TraceOptions) -> TraceContext:
    """The context of a trace of a class of a planar model (its plane, :func:`.planar.planar_plane`)."""
    return build_plane(planar_plane(model, workspace, phi, phi_range), method, solver, options)


def build_plane(plane, method, solver, options: TraceOptions) -> TraceContext:
    """The context of a trace of a plane: its runner and the chord length (the option, else the
    plane's scale / 20, (4.2.4))."""
    l = float(options.chord_length) if options.chord_length else plane.scale / 20.0
    return TraceContext(plane=plane, runner=Runner(solver, options), options=options, method=method, chord=l,
                        log=TraceLog())
