"""The options of LFOPC, one validated frozen dataclass (defaults: Snyman's, package docstring)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

__all__ = ["LfopcOptions", "PER_CALL", "RAY_DELTA", "default_delta"]

# Default DELTA of the ray problem (i)/(a), NLP units (package docstring).
RAY_DELTA = 0.1

#: The options :meth:`LfopcSolver.solve <casws.solvers.lfopc.LfopcSolver.solve>` takes per call.
PER_CALL = ("delta", "dt0", "m", "delta1", "eps_g", "eps_x", "max_iter", "mu0", "mu1", "phase2_unpinned",
            "polish", "polish_iter", "warm_dt", "f_scale", "retry")


@dataclass(frozen=True)
class LfopcOptions:
    """Options of :class:`~casws.solvers.lfopc.LfopcSolver`.

    Attributes
    ----------
    delta : float or None
        Maximum step size DELTA (B.5) in NLP units.  None: the problem's
        ``meta["lfopc_delta"]`` if set, for problem (b) the chord radius
        l / L, for the ray problem :data:`RAY_DELTA`, else 1 (Snyman's
        default; the NLP variables are of order one, section 4.2.8).
    dt0 : float
        Initial time step (Snyman: 0.5).
    m : int
        Consecutive speed drops before v <- 0, and consecutive gradient
        reversals before dt is halved (Snyman: 3).
    delta1 : float
        Time-step magnification increment (Snyman: 0.001).
    eps_g : float
        Termination on ||grad P|| (Snyman: 1e-5), NLP units.
    eps_x : float
        Termination on the length of an accepted step, relative to
        ``1 + ||x||`` (stagnation in floating point).
    max_iter : int
        Iteration cap of each LFOP phase.
    mu0, mu1 : float
        Penalty parameters of phases 0 and 1 (B.6): 1e2 and 1e4.
    phase2_unpinned : {"skip", "keep_f"}
        Phase 2 when the active constraints do not pin the point: skip it,
        or run it keeping f (:mod:`.phases`).
    polish : bool
        Newton polish on the identified active set (:mod:`.polish`).
    polish_iter : int
        Newton iterations per polish round.
    warm_dt : bool
        Start a sub-problem with the time step the previous sub-problem of
        the same problem ended phase 0 with.
    f_scale : "auto" or float
        Factor on f in the penalty function.  "auto": 1 / max(1,
        |grad f(x0)| / DELTA), probed by one extra gradient evaluation; the
        solution does not depend on it.
    retry : bool
        After a failed run, one more from x0 with dt0 and f scaled ten
        times further down (``info["retry"]`` records the first run).
    regime : {"auto", "compiled", "casadi", "python"}
        "auto": compiled when a C compiler works, else the CasADi VM;
        "compiled" fails (in the result) when compilation fails.  Not per call.
    background_compile : bool
        Regime "auto": compile in the background and use the CasADi VM
        until the library is ready (False: compile at once and wait).  Not
        per call.

    Raises
    ------
    ValueError
        For a value out of range, naming the option.
    """

    delta: float | None = None
    dt0: float = 0.5
    m: int = 3
    delta1: float = 1e-3
    eps_g: float = 1e-5
    eps_x: float = 1e-13
    max_iter: int = 50000
    mu0: float = 1e2
    mu1: float = 1e4
    phase2_unpinned: str = "skip"
    polish: bool = True
    polish_iter: int = 12
    warm_dt: bool = True
    f_scale: object = "auto"
    retry: bool = True
    regime: str = "auto"
    background_compile: bool = True

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ("dt0", "delta1", "eps_g", "eps_x", "mu0", "mu1"):
            set_(self, name, float(getattr(self, name)))
        for name in ("m", "max_iter", "polish_iter"):
            set_(self, name, int(getattr(self, name)))
        for name in ("polish", "warm_dt", "retry", "background_compile"):
            set_(self, name, bool(getattr(self, name)))
        if self.delta is not None:
            set_(self, "delta", float(self.delta))
        if self.f_scale != "auto":
            set_(self, "f_scale", float(self.f_scale))
        self._check()

    def _check(self):
        if self.phase2_unpinned not in ("skip", "keep_f"):
            raise ValueError("phase2_unpinned must be 'skip' or 'keep_f'")
        if self.f_scale != "auto" and not self.f_scale > 0:
            raise ValueError("f_scale must be 'auto' or a positive number")
        if self.regime not in ("auto", "compiled", "casadi", "python"):
            raise ValueError("regime must be auto, compiled, casadi or python")
        if self.delta is not None and not (self.delta > 0 and math.isfinite(self.delta)):
            raise ValueError(f"delta must be None or a positive number, not {self.delta}")
        for name in ("dt0", "mu0", "mu1"):
            if not (getattr(self, name) > 0 and math.isfinite(getattr(self, name))):
                raise ValueError(f"{name} must be a positive number, not {getattr(self, name)}")
        for name in ("delta1", "eps_g", "eps_x"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be a number >= 0, not {getattr(self, name)}")
        for name in ("m", "max_iter", "polish_iter"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be an integer >= 1, not {getattr(self, name)}")

    @classmethod
    def names(cls) -> tuple:
        """Every option's name."""
        return tuple(f.name for f in fields(cls))

    def with_options(self, known=None, **values) -> "LfopcOptions":
        """A copy with ``values`` changed, validated; a name not in ``known`` (default: every
        option) raises ``TypeError`` listing the known ones."""
        known = self.names() if known is None else tuple(known)
        unknown = set(values) - set(known)
        if unknown:
            raise TypeError(f"unknown LFOPC option(s) {sorted(unknown)}; known: {', '.join(known)}")
        return replace(self, **values) if values else self

    def for_call(self, **overrides) -> "LfopcOptions":
        """The options of one :meth:`solve` call: these with ``overrides`` (names of :data:`PER_CALL`)."""
        return self.with_options(PER_CALL, **overrides)

    def __getitem__(self, name):
        """``opts["eps_g"]``: an option by name (read-only)."""
        if name not in self.names():
            raise KeyError(name)
        return getattr(self, name)


def default_delta(problem, p) -> float:
    """DELTA when none is given (package docstring, "Scale and defaults").

    ``problem.meta["lfopc_delta"]`` if set; for problem (b) (a parameter
    ``l``, the chord length) l / L, the radius of its circle in NLP units,
    so that one step cannot carry the point around the circle past
    omega = 0 (4.2.8); for the ray problem :data:`RAY_DELTA`; else 1.
    """
    meta = problem.meta if isinstance(problem.meta, dict) else {}
    if "lfopc_delta" in meta:
        return float(meta["lfopc_delta"])
    sl = problem.pindex.get("l") if problem.kind == "chord" else None
    if sl is not None:
        chord = float(np.asarray(p, float)[sl][0])
        if chord > 0 and problem.scale > 0:
            return chord / problem.scale
    if problem.kind == "ray":
        return RAY_DELTA
    return 1.0
