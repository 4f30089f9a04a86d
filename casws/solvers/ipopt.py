"""IPOPT through ``casadi.nlpsol``, the cross-checking backend.

The solver object for a problem is built once (keyed by the problem) and
reused for every sub-problem of a trace; only x0 and p change.
"""

from __future__ import annotations

import weakref

import numpy as np
import casadi as ca

from .base import RawResult, Solver, register
from ..nlp import Problem

__all__ = ["IpoptSolver"]

# IPOPT return statuses that mean a usable optimum.
_GOOD = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}


@register
class IpoptSolver(Solver):
    """IPOPT via ``casadi.nlpsol``, quiet and warm-started.

    Parameters
    ----------
    tol : float
        IPOPT's ``tol`` (scaled NLP error), default 1e-10: boundary points
        must agree with LFOPC to 1e-6 of the workspace size.
    max_iter : int
        IPOPT's ``max_iter``.
    warm_multipliers : bool
        Reuse the multipliers of the previous solve of the same problem and
        switch on ``warm_start_init_point`` (the previous solution is the
        start point of the next sub-problem in a trace, so its multipliers
        are good guesses too).
    ipopt_options : dict
        Further ``ipopt.*`` options, passed through.
    """

    name = "ipopt"

    def __init__(self, tol: float = 1e-10, max_iter: int = 500, warm_multipliers: bool = True,
                 ipopt_options: dict | None = None, **kw):
        super().__init__(**kw)
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.warm_multipliers = bool(warm_multipliers)
        self.ipopt_options = dict(ipopt_options or {})
        self._cache: dict = {}

    def _options(self, warm: bool) -> dict:
        opts = {
            "print_time": False,
            "error_on_fail": False,
            "ipopt.print_level": 0,          # no iteration output
            "ipopt.sb": "yes",               # no banner
            "ipopt.tol": self.tol,
            "ipopt.acceptable_tol": max(self.tol, 1e-8),
            # IPOPT's default constr_viol_tol (1e-4, unscaled) would accept
            # points that casws's feasibility verdict (1e-7) rejects.
            "ipopt.constr_viol_tol": self.tol,
            "ipopt.max_iter": self.max_iter,
            "ipopt.mu_strategy": "adaptive",
        }
        if warm:
            opts.update({"ipopt.warm_start_init_point": "yes",
                         "ipopt.warm_start_bound_push": 1e-9,
                         "ipopt.warm_start_mult_bound_push": 1e-9,
                         "ipopt.mu_init": 1e-6})
        opts.update({k if k.startswith("ipopt.") else "ipopt." + k: v for k, v in self.ipopt_options.items()})
        return opts

    def _entry(self, problem: Problem):
        key = id(problem)
        entry = self._cache.get(key)
        if entry is None or entry["problem"]() is not problem:
            # weakly: a strong reference kept every problem the solver ever saw (and its nlpsol)
            for k in [k for k, e in self._cache.items() if e["problem"]() is None]:
                del self._cache[k]
            entry = {"problem": weakref.ref(problem),
                     "cold": ca.nlpsol(f"ipopt_{problem.kind}", "ipopt", problem.nlp, self._options(False)),
                     "warm": None, "lam_x": None, "lam_g": None}
            if self.warm_multipliers:
                entry["warm"] = ca.nlpsol(f"ipopt_{problem.kind}_warm", "ipopt", problem.nlp, self._options(True))
            self._cache[key] = entry
        return entry

    def _solve(self, problem: Problem, x0: np.ndarray, p: np.ndarray, options=None) -> RawResult:
        e = self._entry(problem)
        args = dict(x0=x0, p=p, lbg=problem.lbg, ubg=problem.ubg, lbx=problem.lbx, ubx=problem.ubx)
        use_warm = self.warm_multipliers and e["lam_g"] is not None
        solver = e["warm"] if use_warm else e["cold"]
        if use_warm:
            args.update(lam_x0=e["lam_x"], lam_g0=e["lam_g"])
        sol = solver(**args)
        st = solver.stats()
        status = st.get("return_status", "unknown")
        ok = bool(st.get("success", False)) and status in _GOOD
        if not ok and use_warm:
            # Stale multipliers can mislead IPOPT; one cold retry before failing.
            sol = e["cold"](**{k: v for k, v in args.items() if not k.startswith("lam")})
            st2 = e["cold"].stats()
            st2["iter_count"] = st2.get("iter_count", 0) + st.get("iter_count", 0)
            st, solver = st2, e["cold"]
            status = st.get("return_status", "unknown")
            ok = bool(st.get("success", False)) and status in _GOOD
        x = np.asarray(sol["x"], dtype=float).reshape(-1)
        if ok:
            e["lam_x"] = np.asarray(sol["lam_x"]).reshape(-1)
            e["lam_g"] = np.asarray(sol["lam_g"]).reshape(-1)
        else:
            e["lam_x"] = e["lam_g"] = None
        nf = int(st.get("n_call_nlp_f", 0))
        ng = int(st.get("n_call_nlp_grad_f", 0)) + int(st.get("n_call_nlp_jac_g", 0))
        return RawResult(x=x, converged=ok, status="converged" if ok else status, message=status,
                         iterations=int(st.get("iter_count", 0)), n_f=nf, n_grad=ng,
                         info={"return_status": status})
