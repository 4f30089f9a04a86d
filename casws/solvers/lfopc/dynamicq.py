"""Successive quadratic approximations of a black-box objective, each minimized by LFOPC.

Where one evaluation of f is a whole workspace trace, what counts is the number of evaluations,
not the work between them.  LFOP's leap-frog trajectory uses none of the curvature that the
evaluations made so far reveal: its steps are set by the time step and the velocity, so that
where f is flat it accelerates over many steps, and about a minimum it overshoots, stops at a
midpoint and starts again, a trace each time (47 traces for haug_standard's area against
IPOPT's 19, the last 22 of them for its last 5e-5; scripts/BENCHMARKS.md, 2026-12-25).  This is
Snyman and Hay's remedy, the Dynamic-Q method (Comp. Math. Appl. 44, 2002): at the point x_k a
quadratic model

    f_k(x) = f(x_k) + g_k' (x - x_k) + 1/2 (x - x_k)' B_k (x - x_k)

is minimized by LFOPC (:class:`~.solver.LfopcSolver`, with its polish) subject to the *exact*
constraints (cheap CasADi rows, so none is approximated) and a move limit
|x - x_k|_inf <= Delta_k, and only its minimizer is traced.  Dynamic-Q's spherical curvature
(B = a I) becomes the damped BFGS update (Powell) of B from the gradients, the quasi-Newton
information IPOPT's limited-memory Hessian uses as well, so that curvatures that differ from
one direction to another are seen.  The model is handed to LFOPC in the coordinates where it is
spherical again (w = R d / gamma with B = R'R), the case leap-frog dynamics handle best.
B_0 = |g_0| I / Delta_0: the first step is a steepest-descent step of length Delta_0; at the
first step with a positive curvature s'y / s's along it, B is rescaled to that curvature.

The move limit is that of a trust region, with the ratio rho of the decrease to the model's
prediction taken from the *gradients* alone: -(g_k + g_{k+1})' s / 2, the change of f along the
step s by the trapezoidal rule (exact for a quadratic).  The traced area is a discretized
function: its boundary points are chosen anew for every design, and the area jumps by a few
1e-5 between neighbouring designs, while its exact gradient does not (the gradient-only
optimization of Snyman and Wilke for such problems); a ratio of values made steps of 1e-4 look
like ascents there and stalled the run.  rho > 3/4 at the limit doubles it (up to the whole
box), rho < 1/4 halves it, rho > 1e-4 accepts the point, and every evaluation updates B.  A
failed evaluation (an incomplete trace, an invalid model) halves the move limit, at most
``max_backoff`` times in a row.  The run stops at a KKT point (the projected gradient,
:func:`.projected.kkt`, within ``kkt_tol`` per variable), at the evaluation cap, or when the
move limit is below 1e-9.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...nlp import Problem
from .blackbox import BlackboxResult, Evaluations, setup
from .projected import active_rows, kkt, project, violation
from .solver import LfopcSolver

__all__ = ["minimize_q", "damped_bfgs"]

#: Trust-region constants: accept above ETA, shrink below LOW, grow above HIGH at the limit.
ETA, LOW, HIGH = 1e-4, 0.25, 0.75
#: The smallest move limit before the run stops (``stalled``), in the units of x.
MIN_DELTA = 1e-9


def damped_bfgs(B, s, y):
    """The BFGS update of B by the step s and the gradient change y, damped (Powell) so that B stays
    positive definite where f is not convex along s; B unchanged for a step of no length."""
    Bs = B @ s
    sBs = float(s @ Bs)
    if sBs <= 1e-300:
        return B
    sy = float(s @ y)
    if sy < 0.2 * sBs:
        theta = 0.8 * sBs / (sBs - sy)
        y = theta * y + (1.0 - theta) * Bs
        sy = float(s @ y)
    return B - np.outer(Bs, Bs) / sBs + np.outer(y, y) / sy


def _model_problem(g, n, lbg, ubg, names, lbx, ubx):
    """The quadratic model's NLP in the coordinates where it is spherical (module docstring).

    With B = R'R (Cholesky) and gamma = |R^-T g_k|, the step is d = M w with M = gamma R^-1 and
    the model, divided by gamma^2, is q' w + |w|^2 / 2 with q = R^-T g_k / gamma, a unit vector:
    the unconstrained minimizer is w = -q, at distance 1.  Parameters ``[x_k; q; vec M; Delta]``;
    rows the exact constraints and the finite bounds of x at x_k + M w, and the move limit
    (M w)_j / Delta in [-1, 1]."""
    w = ca.SX.sym("w", n)
    p = ca.SX.sym("p", 2 * n + n * n + 1)
    xk, q, M, dl = p[:n], p[n:2 * n], ca.reshape(p[2 * n:2 * n + n * n], n, n), p[-1]
    d = ca.mtimes(M, w)
    x = xk + d
    f = ca.dot(q, w) + 0.5 * ca.dot(w, w)
    bx = [j for j in range(n) if np.isfinite(lbx[j]) or np.isfinite(ubx[j])]
    rows = ca.vertcat(g(x) if g is not None else ca.SX(0, 1), *[x[j] for j in bx], d / dl)
    return Problem(kind="dynamic_q", nlp={"x": w, "p": p, "f": f, "g": rows},
                   lbg=np.concatenate([np.asarray(lbg, float).reshape(-1), lbx[bx], -np.ones(n)]),
                   ubg=np.concatenate([np.asarray(ubg, float).reshape(-1), ubx[bx], np.ones(n)]),
                   names=tuple(names) + tuple(f"x[{j}].bound" for j in bx) + tuple(f"move[{j}]" for j in range(n)),
                   meta={"lfopc_delta": 0.5})


def _model_step(solver, problem, Gf, lo, hi, x, gr, B, dl):
    """The minimizer x_k + d of the model (feasible), its predicted decrease, and LFOPC's status."""
    n = len(x)
    R = np.linalg.cholesky(B).T                  # B = R'R
    q = np.linalg.solve(R.T, gr)
    gamma = max(float(np.linalg.norm(q)), 1e-300)
    M = gamma * np.linalg.inv(R)
    r = solver.solve(problem, np.zeros(n), np.concatenate([x, q / gamma, M.reshape(-1, order="F"), [dl]]))
    xt = x + M @ r.x
    if not (r.success and r.max_violation <= 1e-10):
        xt, _ = project(Gf, xt, lo, hi)          # LFOPC's point, made feasible
    s = xt - x
    return xt, -(float(gr @ s) + 0.5 * float(s @ B @ s)), r.status


class _Run:
    """The state of :func:`minimize_q`: the point, its gradient, B, the move limit, the log."""

    def __init__(self, ev, Gf, lo, hi, problem, x, start, delta, tol, act_tol):
        self.ev, self.Gf, self.lo, self.hi, self.problem = ev, Gf, lo, hi, problem
        self.solver = LfopcSolver(regime="casadi")   # a model costs microseconds a step: nothing to compile
        self.x, (self.f, self.gr) = x, start
        n = len(x)
        self.B, self.dl, self.first = np.eye(n) * (max(float(np.linalg.norm(self.gr)), 1e-12) / delta), delta, True
        self.tol, self.act_tol, self.log, self.streak, self.backoffs = tol, act_tol, [], 0, 0

    def converged(self) -> bool:
        G, J = self.Gf(self.x)
        return bool(np.all(np.abs(kkt(self.gr, G, J, self.lo, self.hi, tol=self.act_tol)["residual"]) <= self.tol))

    def iterate(self, max_backoff):
        """One model minimized and its minimizer evaluated; ``evaluation_failed`` after too many
        failures in a row, else None (raises StopIteration at the evaluation cap)."""
        xt, pred, sub = _model_step(self.solver, self.problem, self.Gf, self.lo, self.hi, self.x, self.gr, self.B,
                                    self.dl)
        out = self.ev(xt)
        step = float(np.max(np.abs(xt - self.x)))
        if out is None:
            self.streak, self.backoffs, self.dl = self.streak + 1, self.backoffs + 1, 0.5 * max(step, MIN_DELTA)
            self.log.append({"delta": self.dl, "rho": None, "accepted": False, "model": sub, "value_change": None})
            return "evaluation_failed" if self.streak > max_backoff else None
        self.streak = 0
        s, y = xt - self.x, out[1] - self.gr
        if self.first and float(s @ y) > 0:
            # B_0 rescaled to the curvature along the first step that shows a positive one, s'y / s's;
            # y'y / s'y (Nocedal and Wright's scaling of the inverse) is the largest curvature of the
            # pair and made the steps a few times too short (21 traces against 12 on merlet_M1)
            self.B, self.first = np.eye(len(s)) * float(s @ y) / float(s @ s), False
        self.B = damped_bfgs(self.B, s, y)
        # the decrease by the gradients alone, -(g_k + g_t)'s / 2 (exact for a quadratic): a traced
        # area jumps where the trace's points are chosen anew (2e-5 of the area on
        # merlet_M3_centroid about its optimum), its gradient does not
        rho = -0.5 * float((self.gr + out[1]) @ s) / pred if pred > 0 else -np.inf
        if rho < LOW:
            self.dl = 0.5 * max(step, MIN_DELTA)
        elif rho > HIGH and step >= 0.9 * self.dl:
            self.dl = min(2.0 * self.dl, 1.0)
        self.log.append({"delta": self.dl, "rho": float(rho), "accepted": bool(rho > ETA), "model": sub,
                         "value_change": self.f - out[0]})
        if rho > ETA:
            self.x, self.f, self.gr = xt, out[0], out[1]
        return None


def minimize_q(fun, x0, g=None, lbg=(), ubg=(), names=(), lbx=None, ubx=None, kkt_tol=1e-5, max_evaluations=200,
               delta=0.1, max_backoff=8, act_tol=1e-8) -> BlackboxResult:
    """Minimize f(x) subject to lbg <= g(x) <= ubg and lbx <= x <= ubx (module docstring).

    Parameters
    ----------
    fun : callable
        ``x -> (f, grad f)``, or None where f cannot be evaluated.
    x0 : array_like
        The start (projected onto the feasible set first); f must be evaluable there.
    g : callable, optional
        ``x (SX) -> g (SX)``.
    lbg, ubg, names, lbx, ubx
        As for :func:`.blackbox.minimize`.
    kkt_tol : float or array_like
        The projected gradient of a KKT point, per variable, in the units of f.
    max_evaluations : int
    delta : float
        The first move limit (|x - x_k|_inf).
    max_backoff : int
        Failed evaluations in a row at most.
    act_tol : float
        A row within this of its bound is active in the KKT test.

    Returns
    -------
    BlackboxResult
        ``iterations``: the models minimized; ``info["dynamic_q"]``: per model the move limit
        after it, rho, whether its minimizer was accepted, LFOPC's status on the model and the
        change of f (which the acceptance does not use).
    """
    x0, Gf, lo, hi, allnames = setup(x0, g, lbg, ubg, names, lbx, ubx)
    n = x0.size
    lbx = np.full(n, -np.inf) if lbx is None else np.asarray(lbx, float).reshape(-1)
    ubx = np.full(n, np.inf) if ubx is None else np.asarray(ubx, float).reshape(-1)
    ev, x = Evaluations(fun, max_evaluations), project(Gf, x0, lo, hi)[0]
    try:
        start = ev(x)
    except StopIteration:
        start = None
    if start is None:
        return _result(x, "evaluation_failed", "f cannot be evaluated at the start", ev, 0, Gf, lo, hi, allnames, [])
    run = _Run(ev, Gf, lo, hi, _model_problem(g, n, lbg, ubg, names, lbx, ubx), x, start, float(delta),
               np.asarray(kkt_tol, float), act_tol)
    status = None
    try:
        while status is None:
            if run.converged():
                status = "converged"
            elif run.dl < MIN_DELTA:
                status = "stalled"
            else:
                status = run.iterate(max_backoff)
    except StopIteration:
        status = "max_evaluations"
    messages = {"converged": "projected gradient below the tolerance", "stalled": "the move limit fell below 1e-9",
                "max_evaluations": "stopped at the evaluation cap before the projected gradient met its tolerance",
                "evaluation_failed": f"{max_backoff} consecutive failed evaluations"}
    return _result(run.x, status, messages[status], ev, run.backoffs, Gf, lo, hi, allnames, run.log)


def _result(x, status, message, ev, backoffs, Gf, lo, hi, names, log) -> BlackboxResult:
    """The :class:`~.blackbox.BlackboxResult` at x: the rows active there, the violation, the log."""
    G, _ = Gf(x)
    active = active_rows(G, lo, hi)
    viol = violation(G, lo, hi)
    return BlackboxResult(x, status == "converged" and viol <= 1e-9, status, message, ev.evaluations, ev.failures,
                          backoffs, len(log), tuple(nm for nm, a in zip(names, active) if a), viol,
                          {"method": "dynamic-q", "dynamic_q": log})
