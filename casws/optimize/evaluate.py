"""One workspace evaluation of a design: its trace, area and exact area gradient, recorded.

:class:`Evaluator` traces the design at theta with the public :func:`casws.trace_workspace`
and computes :meth:`Workspace.area_gradient`.  A design whose model is invalid (min >= max, an
inconsistent triangle), whose trace raises or comes back incomplete, is a failed evaluation:
recorded with its reason, never hidden, and never given an area.  Each evaluation starts from
the previous design's radiating point when that point is reachable in the new design (exact
membership, :func:`casws.grid.class_membership`): a warm start that skips the least squares
(2.12) and keeps the traces of neighbouring designs alike.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError

__all__ = ["Evaluation", "Evaluator"]


@dataclass
class Evaluation:
    """One workspace evaluation.

    Attributes
    ----------
    index : int
        Its number in the run (0: the starting design).
    theta : numpy.ndarray
    status : str
        ``ok``, ``invalid`` (the model), ``failed`` (the trace raised), ``incomplete``, ``gradient``
        (the gradient could not be computed).
    message : str
    area : float or None
    gradient : numpy.ndarray or None
        dA/dtheta.
    seconds : float
        Trace and gradient, wall time.
    complete : bool
    workspace : Workspace or None
    """

    index: int
    theta: np.ndarray
    status: str
    message: str = ""
    area: float | None = None
    gradient: np.ndarray | None = None
    seconds: float = 0.0
    complete: bool = False
    workspace: object = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def record(self, keys) -> dict:
        """The JSON entry of ``optimize.json``."""
        return {"index": self.index, "theta": dict(zip(keys, map(float, self.theta))), "status": self.status,
                "message": self.message, "area": self.area,
                "gradient": None if self.gradient is None else dict(zip(keys, map(float, self.gradient))),
                "trace_seconds": self.seconds, "complete": self.complete}


class Evaluator:
    """Workspace evaluations of the designs of a spec, cached by theta.

    Parameters
    ----------
    spec : casws.optimize.spec.Spec
    method, solver : str
        Of the traces (``chord``/``ray``, ``lfopc``/``ipopt``).
    workspace, phi, phi_range
        The class (:func:`casws.trace_workspace`).
    progress : bool or callable
        One line per evaluation (stderr, or to the callable).
    options : dict
        Further trace options.
    """

    def __init__(self, spec, method="chord", solver="lfopc", workspace="maximal", phi=None, phi_range=None,
                 progress=False, **options):
        self.spec = spec
        self.method, self.solver = method, solver
        self.cls = {"workspace": workspace, "phi": phi, "phi_range": phi_range}
        self.options = options
        self.say = progress if callable(progress) else (
            (lambda line: print(line, file=sys.stderr, flush=True)) if progress else (lambda line: None))
        self.history: list = []
        self._cache: dict = {}
        self._start = None

    def __call__(self, theta) -> Evaluation:
        theta = np.asarray(theta, float).reshape(-1)
        key = theta.tobytes()
        if key not in self._cache:
            ev = self._evaluate(theta)
            self._cache[key] = ev
            self.history.append(ev)
            self.say(self._line(ev))
        return self._cache[key]

    @property
    def count(self) -> int:
        return len(self.history)

    def _evaluate(self, theta) -> Evaluation:
        from .. import trace_workspace
        from ..gradient import GradientError
        ev = Evaluation(index=len(self.history), theta=theta.copy(), status="ok")
        t0 = time.perf_counter()
        try:
            design = self.spec.design.at(theta, source=f"{self.spec.design.source} (design {ev.index})")
        except ModelError as exc:
            ev.status, ev.message = "invalid", f"invalid model: {exc.keypath}: {exc.what}"
            return ev
        opts = dict(self.options)
        try:
            ws = trace_workspace(design.model, self.method, self.solver, **{k: v for k, v in self.cls.items()
                                                                             if v is not None}, **opts)
        except Exception as exc:        # a design's failure is a recorded evaluation, never the run's
            ev.status, ev.message = "failed", f"trace failed: {type(exc).__name__}: {exc}"
            ev.seconds = time.perf_counter() - t0
            return ev
        ev.workspace, ev.complete, ev.area = ws, bool(ws.complete), float(ws.area)
        if not ws.complete:
            ev.status, ev.message = "incomplete", "incomplete trace: " + "; ".join(ws.missing)
            ev.area = None                # an incomplete area must never look like one
        else:
            try:
                ev.gradient = ws.area_gradient(design, details=True).vector
            except GradientError as exc:
                ev.status, ev.message = "gradient", f"no gradient: {exc}"
        ev.seconds = time.perf_counter() - t0
        return ev

    def _line(self, ev) -> str:
        keys = self.spec.keys
        vals = ", ".join(f"{k}={t:.6g}" for k, t in zip(keys, ev.theta))
        if ev.ok:
            what = f"area {ev.area:.6g}"
            if self.history and self.history[0].ok and ev.index:
                what += f" ({100 * (ev.area / self.history[0].area - 1):+.2f}%)"
        else:
            what = ev.status.upper() + ": " + " ".join(ev.message.split())[:160]
        return f"[casws optimize {ev.index}] {what}  {vals}  ({ev.seconds:.1f} s)"
