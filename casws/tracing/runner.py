"""Solving the sub-problems: one place that calls the backend, counts, records and stops."""

from __future__ import annotations

import time

import numpy as np

from ..solvers import get_solver
from .options import StopTrace

__all__ = ["Runner"]


#: LFOPC's iteration cap per phase in a trace: a sub-problem it has not solved by then is placed
#: by exact bisection instead (:mod:`.placement`), at a fraction of the cost of the solver's own
#: cap (50,000).  With phi in its scaled unit (:func:`casws.problems.orientation_scale`), of the
#: 21,626 LFOPC runs of traces of 34 random designs by both methods (seed 1222) none that ran
#: past 5,000 steps in a phase converged, and 772 ran to the former cap of 20,000.
LFOPC_MAX_ITER = 5000


class Runner:
    """Solve sub-problems with one backend, and keep the counts a result reports.

    Every solve checks the time limit and the cancel flag of the options first
    and raises :class:`StopTrace` when either says stop, so that a trace never
    runs past its limit by more than one sub-problem.
    """

    def __init__(self, solver, options, t0=None):
        opts = dict(options.solver_options)
        if solver == "lfopc":
            opts.setdefault("max_iter", LFOPC_MAX_ITER)
        self.solver = get_solver(solver, **opts)
        self.options = options
        self.t0 = time.perf_counter() if t0 is None else t0
        self.n_sub = 0
        self.n_fail = 0
        self.failures = []

    @property
    def name(self) -> str:
        return self.solver.name

    def check_stop(self) -> None:
        """Raise :class:`StopTrace` if the time limit has passed or the trace was cancelled."""
        o = self.options
        if o.cancel is not None and o.cancel.is_set():
            raise StopTrace("interrupted", "stopped: interrupted")
        if o.time_limit is not None and time.perf_counter() - self.t0 > o.time_limit:
            raise StopTrace("time_limit", f"stopped: time limit of {o.time_limit:g} s reached")

    def solve(self, problem, x0, p, kind=None, overrides=None):
        """One sub-problem; the :class:`~casws.solvers.SolveResult` (a failure is counted, never raised)."""
        self.check_stop()
        solver = self.solver
        r = solver.solve(problem, x0, p, **overrides) if overrides else solver.solve(problem, x0, p)
        if overrides:
            r.info["options"] = dict(overrides)      # so that a replay (crosscheck) solves the same problem
        if self.options.record is not None:
            self.options.record.append((kind or problem.kind, problem, np.array(x0, float), np.array(p, float), r))
        self.n_sub += 1
        if not r.success:
            self.n_fail += 1
            if len(self.failures) < 50:
                self.failures.append({"kind": kind or problem.kind, "status": r.status, "message": r.message[:200]})
        return r

    def seconds(self) -> float:
        return time.perf_counter() - self.t0
