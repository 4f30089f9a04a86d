"""One solver interface and one result type for every backend.

The pattern is roboticstoolbox-python's IK solvers: an abstract base holds
what every backend shares (timing, margins, active set, the feasibility
verdict, turning exceptions into failed results) and each backend implements
one method, :meth:`Solver._solve`.  A tracer reads only :class:`SolveResult`;
it never asks which solver produced it.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ..nlp import Problem

__all__ = ["SolveResult", "Solver", "RawResult", "register", "get_solver", "available_solvers"]


@dataclass
class SolveResult:
    """What every backend returns for one sub-problem.

    Attributes
    ----------
    x : numpy.ndarray
        The final point, in the problem's (scaled) NLP variables.
    f : float
        Objective at x.
    margins : dict
        Named signed constraint margins at x, >= 0 when satisfied, in NLP
        units (multiply by ``problem.gscale`` for the constraint's own unit).
    active : tuple of str
        Names of the inequalities with margin <= ``active_tol``.
    active_tol : float
        Tolerance used for the active set (NLP units).
    max_violation : float
        Largest violation of any constraint or bound at x (0 when feasible).
    success : bool
        True only when the backend converged *and* x is feasible within
        ``feas_tol``.
    status : str
        Short machine-readable reason: ``"converged"``, ``"max_iter"``,
        ``"infeasible"``, ``"error"``, or the backend's own word.
    message : str
        Human-readable detail.
    iterations, n_f, n_grad : int
        Iterations, function and gradient evaluations.
    seconds : float
        Wall time of the solve.
    solver : str
        Backend name.
    info : dict
        Backend-specific extras (phases, regime, ...).
    """

    x: np.ndarray
    f: float
    margins: dict
    active: tuple
    active_tol: float
    max_violation: float
    success: bool
    status: str
    message: str = ""
    iterations: int = 0
    n_f: int = 0
    n_grad: int = 0
    seconds: float = 0.0
    solver: str = ""
    info: dict = field(default_factory=dict)


@dataclass
class RawResult:
    """What a backend's :meth:`Solver._solve` hands back to the base class."""

    x: np.ndarray
    converged: bool
    status: str
    message: str = ""
    iterations: int = 0
    n_f: int = 0
    n_grad: int = 0
    info: dict = field(default_factory=dict)


class Solver(ABC):
    """Base class of the backends.

    Parameters
    ----------
    active_tol : float
        An inequality with margin at most this (NLP units) is active.
    feas_tol : float
        A result violating any constraint by more than this is not a success.
    """

    name = "base"

    def __init__(self, active_tol: float = 1e-6, feas_tol: float = 1e-7, **options):
        self.active_tol = float(active_tol)
        self.feas_tol = float(feas_tol)
        self.options = options

    @abstractmethod
    def _solve(self, problem: Problem, x0: np.ndarray, p: np.ndarray, options) -> RawResult:
        """Solve one instance with the call's ``options`` (:meth:`call_options`); may raise, the
        base turns that into a failed result."""

    def call_options(self, overrides: dict):
        """The options of one :meth:`solve` call, from its keyword arguments (validated: raises
        ``TypeError`` or ``ValueError``).  The default: a backend without per-call options."""
        if overrides:
            raise TypeError(f"{self.name} takes no per-call options, got {sorted(overrides)}")
        return None

    def prepare(self, problems) -> None:
        """Hint that ``problems`` will be solved many times.

        A backend may build what it needs for them now (LFOPC starts its
        compilation in the background); the default does nothing.
        """

    def solve(self, problem: Problem, x0, p=None, **overrides) -> SolveResult:
        """Solve ``problem`` from ``x0`` with parameters ``p`` (default: the problem's
        :meth:`~casws.nlp.Problem.default_p`); keyword arguments override the backend's
        options for this call (:meth:`call_options`).

        Never raises for a numerical failure: a failed solve is a result
        with ``success=False`` and its reason.
        """
        options = self.call_options(overrides)
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        p = problem.default_p() if p is None else np.asarray(p, dtype=float).reshape(-1)
        if x0.size != problem.nx or p.size != problem.npar:
            raise ValueError(f"{problem.kind}: x0 has {x0.size} entries (need {problem.nx}), "
                             f"p has {p.size} (need {problem.npar})")
        t0 = time.perf_counter()
        try:
            raw = self._solve(problem, x0, p, options)
        except Exception as exc:  # a backend crash is a failed sub-problem, not a dead trace
            raw = RawResult(x=x0.copy(), converged=False, status="error", message=f"{type(exc).__name__}: {exc}")
        seconds = time.perf_counter() - t0
        return self.finish(problem, raw, p, seconds)

    def finish(self, problem: Problem, raw: RawResult, p, seconds: float) -> SolveResult:
        """Turn a backend's raw result into a :class:`SolveResult` (shared verdict)."""
        x = np.asarray(raw.x, dtype=float).reshape(-1)
        if not np.all(np.isfinite(x)):
            return SolveResult(x=x, f=float("nan"), margins={}, active=(), active_tol=self.active_tol,
                               max_violation=float("inf"), success=False, status="error",
                               message=raw.message or "non-finite point", iterations=raw.iterations,
                               n_f=raw.n_f, n_grad=raw.n_grad, seconds=seconds, solver=self.name,
                               info=raw.info)
        f, g = problem.evaluate(x, p)
        m = problem.margins_of(g)
        bound_v = np.concatenate([problem.lbx - x, x - problem.ubx])
        viol = float(max(0.0, -m.min(initial=np.inf), bound_v.max(initial=-np.inf)))
        ineq = ~problem.is_equality
        active = tuple(n for n, mi, q in zip(problem.names, m, ineq) if q and mi <= self.active_tol)
        status, message, success = raw.status, raw.message, bool(raw.converged)
        if success and viol > self.feas_tol:
            success, status = False, "infeasible"
            message = (message + "; " if message else "") + f"largest violation {viol:.3g} > {self.feas_tol:.3g}"
        if not np.isfinite(f):
            success, status = False, "error"
        return SolveResult(x=x, f=f, margins=dict(zip(problem.names, m)), active=active,
                           active_tol=self.active_tol, max_violation=viol, success=success,
                           status=status, message=message, iterations=raw.iterations, n_f=raw.n_f,
                           n_grad=raw.n_grad, seconds=seconds, solver=self.name, info=raw.info)


_REGISTRY: dict = {}


def register(cls):
    """Class decorator: make a backend available to :func:`get_solver` by ``cls.name``."""
    _REGISTRY[cls.name] = cls
    return cls


def available_solvers() -> tuple:
    """Names of the registered backends."""
    return tuple(_REGISTRY)


def get_solver(name: str, **options) -> Solver:
    """Return a backend by name, e.g. ``get_solver("lfopc")`` or ``get_solver("ipopt", tol=1e-10)``.

    Raises
    ------
    ValueError
        For an unknown name, listing the known ones.
    """
    if isinstance(name, Solver):
        return name
    try:
        cls = _REGISTRY[name]
    except (KeyError, TypeError):
        known = ", ".join(_REGISTRY)
        raise ValueError(f"unknown solver {name!r}; known: {known}") from None
    return cls(**options)
