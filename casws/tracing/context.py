"""The frozen context a trace passes to every step: model, class, membership, problems, runner."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import numpy as np

from ..membership import Membership
from ..problems import bifurcation_family, chord_problem, nearest_problem, ray_problem
from .options import TraceOptions
from .runner import Runner
from .state import TraceLog, TracePoint

__all__ = ["ClassSpec", "Problems", "TraceContext", "build"]


@dataclass(frozen=True)
class ClassSpec:
    """A workspace class as the tracer sees it.

    ``fixed``: the sub-problems are solved at a fixed orientation, a parameter
    (PHI for the constant class, the worst orientation of the range at each
    point for the total and dextrous classes); otherwise phi is a variable.
    """

    workspace: str = "maximal"
    phi: float | None = None
    phi_range: tuple | None = None
    fixed: bool = False


@dataclass(frozen=True)
class Problems:
    """The NLPs of a trace, each built once (:mod:`casws.problems`)."""

    chord: object
    ray: object
    nearest: object
    bifurcation: object

    @staticmethod
    def of(model, fixed):
        return Problems(chord=chord_problem(model, fixed_w=fixed), ray=ray_problem(model, fixed_w=fixed),
                        nearest=nearest_problem(model, fixed_w=fixed),
                        bifurcation=bifurcation_family(model, fixed_w=fixed))


@dataclass(frozen=True)
class TraceContext:
    """Everything a step of the trace reads; a local re-trace passes
    ``dataclasses.replace(ctx, chord=l / 2)`` instead of changing state.

    Attributes
    ----------
    model : Manipulator
        The model whose sub-problems are solved (the inclusive class: its
        orientation limits narrowed to the range).
    spec : ClassSpec
    membership : Membership
        Exact membership in the class.
    problems : Problems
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

    model: object
    spec: ClassSpec
    membership: Membership
    problems: Problems
    runner: Runner
    options: TraceOptions
    method: str
    chord: float
    log: TraceLog = field(default_factory=TraceLog)
    classification: object = None
    widths: object = None

    # ------------------------------------------------------------- sizes
    @property
    def L(self) -> float:
        """The length scale of section 4.2.8."""
        return self.model.length_scale

    @property
    def has_w(self) -> bool:
        return self.model.has_w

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
        names = self.model.constraint_names
        return TracePoint(u=np.asarray(u, float), w=w, active=tuple(n for n in r.active if n in names),
                          s1=np.asarray(s1, float), kind=kind)

    def active_at(self, u, w, tol=1e-6) -> tuple:
        """The constraints whose scaled margin at (u, phi) is within ``tol`` (for points that
        no sub-problem placed)."""
        ms = self.membership.margins(u[0], u[1], 0.0 if w is None else w)
        scale = [self.L if un == "length" else 1.0 for un in self.model.constraint_units]
        out = tuple(n for n, m, s in zip(self.model.constraint_names, ms, scale) if abs(float(m)) / s <= tol)
        if self.spec.fixed:
            out = tuple(n for n in out if not n.startswith("phi."))
        return out


def build(model, method, solver, workspace, phi, phi_range, options: TraceOptions) -> TraceContext:
    """The context of a trace of a class of a model (its membership, problems and runner)."""
    from ..workspaces import check_spec, inclusive_model
    # (a model without an orientation coordinate has one configuration per working point: its
    # membership in every class is the maximal one's, class_window)
    workspace, phi, phi_range = check_spec(workspace, phi, phi_range)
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
