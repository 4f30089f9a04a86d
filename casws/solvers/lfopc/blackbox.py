"""LFOPC on an objective that is not a CasADi graph: f and grad f from a Python callable.

The objective of a design problem is the area of a traced workspace and its exact gradient
(:mod:`casws.gradient`): one evaluation is a whole trace.  :func:`minimize` runs the phases of
LFOPC (B.6)-(B.7) and the leap-frog step (B.1)-(B.5) exactly as for the CasADi problems
(:func:`.phases.lfopc_step` on numpy, :class:`.step.NPOps`); the constraints are a CasADi
Function of x (cheap), only f and its gradient come from the callable.  LFOP uses gradients
alone, never values of f.

* **Evaluations** are cached by x: a new phase restarts LFOP at the point reached, where the
  gradient is known already.
* **A failed evaluation** (the callable returns None: a design whose trace is incomplete, or
  whose model is invalid) makes the step back off: the point moves halfway back towards the
  last point whose gradient is known, the velocity is set to zero, and the next step evaluates
  there (the interfering strategy (B.5) applied to a step into a region where f is not
  defined); at most ``max_backoff`` times in a row.  Every failure is counted.
* **The end**: the point of the last phase, pushed onto its active constraints by Gauss-Newton
  (a feasibility restoration: f's Hessian is not available), and the KKT residual there
  (:func:`kkt`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .options import LfopcOptions
from .phases import Layout, Outcome, initial_state, lfopc_step, phase_report
from .projected import active_rows, kkt, projected_phase, violation
from .step import NPOps

__all__ = ["BlackboxResult", "Evaluations", "minimize", "kkt"]


class _Failed(Exception):
    """The callable could not evaluate f at x."""

    def __init__(self, x):
        super().__init__("evaluation failed")
        self.x = x


@dataclass
class BlackboxResult:
    """The outcome of :func:`minimize`.

    Attributes
    ----------
    x : numpy.ndarray
        The final point (feasibility-restored on the active set when that succeeded).
    success : bool
        LFOPC went through its phases and the final point is feasible within ``feas_tol``.
    status, message : str
    evaluations : int
        Calls of the objective (each a workspace trace), failed ones included.
    failures, backoffs : int
        Failed evaluations, and the steps that backed off because of them.
    iterations : int
        LFOP steps of all phases.
    active : tuple of str
        The constraints LFOPC found active (phase 1).
    max_violation : float
        At x, in the units of G.
    info : dict
        The phases that ran (:func:`.phases.phase_report`), DELTA, the objective scale.
    """

    x: np.ndarray
    success: bool
    status: str
    message: str
    evaluations: int
    failures: int
    backoffs: int
    iterations: int
    active: tuple
    max_violation: float
    info: dict = field(default_factory=dict)


def _template(L: Layout, lo, hi, o, delta):
    """The parameter vector q: per-row weights and bounds of G (an equality where lo == hi), and
    the options ``o`` with DELTA ``delta``."""
    eq = lo == hi
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    blocks = {"wlo": ~eq & fin_lo, "whi": ~eq & fin_hi, "weq": eq, "lo": np.where(fin_lo, lo, 0.0),
              "hi": np.where(fin_hi, hi, 0.0), "teq": np.where(eq, lo, 0.0), "beta": np.ones(len(lo))}
    q = np.zeros(L.nq)
    for name, val in blocks.items():
        q[L.qsl(name)] = val
    q[L.qsl("opts")] = [delta, o.eps_g, o.eps_x, o.max_iter, o.m, o.delta1, o.mu0, o.mu1,
                        1.0 if o.phase2_unpinned == "keep_f" else 0.0]
    return q


def _constraints(g, n, lbg, ubg, lbx, ubx):
    """``(G(x) -> (G, jac G), lo, hi, names)`` of the augmented rows G = [g; finitely bounded x_j]."""
    x = ca.SX.sym("x", n)
    gx = g(x) if g is not None else ca.SX(0, 1)
    bx = [j for j in range(n) if np.isfinite(lbx[j]) or np.isfinite(ubx[j])]
    G = ca.vertcat(gx, *[x[j] for j in bx])
    F = ca.Function("blackbox_G", [x], [G, ca.densify(ca.jacobian(G, x))], ["x"], ["G", "jac_G"])
    lo = np.concatenate([np.asarray(lbg, float).reshape(-1), lbx[bx]])
    hi = np.concatenate([np.asarray(ubg, float).reshape(-1), ubx[bx]])

    def evaluate(xx):
        Gv, Jv = F(xx)
        return np.asarray(Gv, float).reshape(-1), np.asarray(Jv, float).reshape(len(lo), n)
    return evaluate, lo, hi, bx


def setup(x0, g, lbg, ubg, names, lbx, ubx):
    """``(x0, Gf, lo, hi, names)`` of a black-box problem: x0 as a vector, the augmented rows
    G = [g; finitely bounded x_j] (:func:`_constraints`), their bounds and names."""
    x0 = np.asarray(x0, float).reshape(-1)
    n = x0.size
    lbx = np.full(n, -np.inf) if lbx is None else np.asarray(lbx, float).reshape(-1)
    ubx = np.full(n, np.inf) if ubx is None else np.asarray(ubx, float).reshape(-1)
    Gf, lo, hi, bx = _constraints(g, n, lbg, ubg, lbx, ubx)
    return x0, Gf, lo, hi, tuple(names) + tuple(f"x[{j}].bound" for j in bx)


def _restore(Gf, x, rows, lo, hi, iters=8):
    """Gauss-Newton (minimum-norm steps) onto the rows ``rows`` of G at their bounds, or x unchanged."""
    if not len(rows):
        return x
    for _ in range(iters):
        G, J = Gf(x)
        tgt = np.where(G[rows] < lo[rows], lo[rows], np.where(G[rows] > hi[rows], hi[rows], G[rows]))
        r = G[rows] - tgt
        if np.max(np.abs(r)) <= 1e-13 * (1 + np.max(np.abs(tgt))):
            break
        x = x - np.linalg.lstsq(J[rows], r, rcond=None)[0]
    return x


def minimize(fun, x0, g=None, lbg=(), ubg=(), names=(), lbx=None, ubx=None, options=None, max_evaluations=200,
             max_backoff=8, feas_tol=1e-9, callback=None, final="restore", kkt_tol=1e-5,
             penalty_phases=True) -> BlackboxResult:
    """Minimize f(x) subject to lbg <= g(x) <= ubg and lbx <= x <= ubx by LFOPC.

    Parameters
    ----------
    fun : callable
        ``x -> (f, grad f)`` (a float and an array), or None when f cannot be evaluated at x.
    x0 : array_like
        The start; f must be evaluable there.
    g : callable, optional
        ``x (SX) -> g (SX)``: the constraints as a CasADi expression of x.
    lbg, ubg : array_like
        Their bounds (lbg == ubg: an equality).
    names : sequence of str
        The constraints' names (for ``active``).
    lbx, ubx : array_like, optional
        Simple bounds (penalised like the constraints, as LFOPC does).
    options : LfopcOptions or dict, optional
        DELTA, dt0, eps_g, mu0, mu1, max_iter (per phase), ... (:class:`.options.LfopcOptions`;
        DELTA defaults to 1, one unit of x).
    max_evaluations : int
        Calls of ``fun`` at most; the run then stops (status ``max_evaluations``).
    max_backoff : int
        Consecutive failed evaluations at most; the run then stops (status ``evaluation_failed``).
    feas_tol : float
        Largest violation of a successful final point.
    callback : callable, optional
        ``callback(x, phase)`` after every step of the penalty phases.
    final : {"restore", "project"}
        ``restore``: the last penalty phase's point pushed onto its active set by Gauss-Newton;
        ``project``: the projected phase (:mod:`.projected`) from there, feasible points only,
        until the projected gradient is below ``kkt_tol`` (its status is the run's).
    kkt_tol : float or array_like
        The projected gradient of a KKT point, per variable, in the units of f.
    penalty_phases : bool
        Phases 0 and 1 (B.6) first; ``final="project"`` and False: the projected phase at x0.

    Returns
    -------
    BlackboxResult
    """
    o = options if isinstance(options, LfopcOptions) else LfopcOptions(**(options or {}))
    x0, Gf, lo, hi, names = setup(x0, g, lbg, ubg, names, lbx, ubx)
    n = x0.size
    L = Layout(n=n, npar=0, mg=len(lo))
    delta = 1.0 if o.delta is None else o.delta
    q = _template(L, lo, hi, o, delta)
    grad_f, S = _Gradients(fun, max_evaluations), initial_state(L, x0, o.dt0, o.f_scale)
    try:
        g0 = grad_f(x0)
    except _Failed:
        return BlackboxResult(x0, False, "evaluation_failed", "f cannot be evaluated at the start", 1, 1, 0, 0,
                              (), float("nan"))
    skip = final == "project" and not penalty_phases
    if skip:                                # the projected phase from x0, with the objective scale (4.2.8)
        S[L.idx("done")], S[L.idx("phase")] = 1.0, 0.0
        S[L.idx("fscale")] = 1.0 / max(1.0, np.linalg.norm(g0) / delta) if o.f_scale == "auto" else o.f_scale
        status, message, backoffs = "", "", 0
    else:
        S, status, message, backoffs = _iterate(L, S, q, _penalty(L, Gf, grad_f), max_backoff, max_evaluations,
                                                callback)
    out = Outcome.from_state(L, S)
    info = {"delta": delta, **phase_report(out, o, L.mg > 0, names, lo == hi),
            **({"phases": [], "phase2": "replaced by the projected phase (no penalty phases)"} if skip else {})}
    x, active, finished = out.x, out.alo | out.ahi, out.finished
    if final == "project":
        x, status, message, finished, active, extra = _project(grad_f, Gf, x, lo, hi, out.fscale, kkt_tol, o,
                                                                delta, max_backoff)
        backoffs += extra["backoffs"]
        info["projected"] = extra
    elif out.finished:
        x = _restore(Gf, x, np.flatnonzero((lo == hi) | out.alo | out.ahi), lo, hi)
        status, message = "converged", info.get("phase2", "")
    elif not status:
        status, message = out.stopped()
    viol = violation(Gf(x)[0], lo, hi)
    return BlackboxResult(x, finished and viol <= feas_tol, status, message, grad_f.evaluations, grad_f.failures,
                          backoffs, out.iterations + info.get("projected", {}).get("iterations", 0),
                          tuple(nm for nm, a in zip(names, active) if a), viol, info)


def _project(grad_f, Gf, x, lo, hi, fscale, kkt_tol, o, delta, max_backoff):
    """The projected phase (:mod:`.projected`) from x, the point the penalty phases reached (or
    stopped at: the evaluation cap leaves the phase nothing to evaluate).

    Returns
    -------
    x, status, message, finished, active, record
        The end point, the run's status and message, whether it is a KKT point, the rows active
        there, and the phase's record (``info["projected"]``).
    """
    P = projected_phase(lambda xx: fscale * grad_f(xx), Gf, x, lo, hi, fscale * np.asarray(kkt_tol, float),
                        delta=delta, dt=o.dt0, m=o.m, delta1=o.delta1, max_iter=o.max_iter,
                        max_backoff=max_backoff, failed=_Failed, exhausted=StopIteration)
    active = active_rows(Gf(P.x)[0], lo, hi)
    res = None if P.residual is None else float(np.max(np.abs(P.residual)) / fscale)
    messages = {"converged": f"projected gradient {res:.3g} below the tolerance" if res is not None else "",
                "max_evaluations": "stopped at the evaluation cap before the projected gradient met its tolerance",
                "evaluation_failed": f"{max_backoff} consecutive failed evaluations in the projected phase",
                "infeasible": "no feasible point found by projecting the penalty phases' point",
                "max_iter": "the projected phase reached max_iter steps"}
    record = {"status": P.status, "iterations": P.iterations, "backoffs": P.backoffs, "residual": res,
              "dt": P.dt}
    return P.x, P.status, messages[P.status], P.status == "converged", active, record


class Evaluations:
    """``fun`` cached by x: ``(f, grad f)`` or None where it failed, with the count of its calls
    (``evaluations``) and of those that failed (``failures``).  A call raises
    :class:`StopIteration` when an x not in the cache would be the ``max_evaluations + 1``-th
    evaluation."""

    def __init__(self, fun, max_evaluations):
        self.fun, self.max_evaluations = fun, max_evaluations
        self.cache, self.evaluations, self.failures = {}, 0, 0

    def __call__(self, x):
        key = x.tobytes()
        if key not in self.cache:
            if self.evaluations >= self.max_evaluations:
                raise StopIteration
            self.evaluations += 1
            out = self.fun(x.copy())
            self.cache[key] = None if out is None else (float(out[0]), np.asarray(out[1], float).reshape(-1))
            self.failures += out is None
        return self.cache[key]


class _Gradients(Evaluations):
    """grad f of :class:`Evaluations`; raises :class:`_Failed` where ``fun`` returned None."""

    def __call__(self, x):
        out = super().__call__(x)
        if out is None:
            raise _Failed(x.copy())
        return out[1]


def _penalty(L: Layout, Gf, grad_f):
    """The penalty function of :func:`.phases.lfopc_step`: ``(x, qp) -> (-grad P, G)`` of (B.6),
    G and its Jacobian from ``Gf``, grad f from ``grad_f`` (only where its weight is not zero)."""
    def penalty(x, qp):
        # (B.6): P = w_f f + mu [sum_eq (G - t)^2 + sum w_lo max(0, lo - G)^2 + sum w_hi max(0, G - hi)^2]
        mu, wf = qp[0], qp[1]
        m = L.mg
        wlo, whi, weq, qlo, qhi, teq = (qp[2 + j * m:2 + (j + 1) * m] for j in range(6))
        G, J = Gf(x)
        r = weq * (G - teq) - wlo * np.maximum(0.0, qlo - G) + whi * np.maximum(0.0, G - qhi)
        gP = 2.0 * mu * (J.T @ r)
        if wf != 0.0:
            gP = gP + wf * grad_f(x)
        return -gP, G
    return penalty


def _iterate(L: Layout, S, q, penalty, max_backoff, max_evaluations, callback):
    """LFOPC's steps from the state S until its phases are done, backing off from failed
    evaluations (module docstring).

    Returns
    -------
    S : numpy.ndarray
        The last state.
    status, message : str
        ``evaluation_failed`` (more than ``max_backoff`` failures in a row) or ``max_evaluations``
        when the run stopped early, else empty.
    backoffs : int
        The steps that backed off.
    """
    n = L.n
    idone, status, message, streak, backoffs = L.idx("done"), "", "", 0, 0
    ix, iskip, iv, ixb = slice(0, n), L.idx("skip"), slice(n, 2 * n), slice(3 * n, 4 * n)
    while not S[idone]:
        try:
            S = np.asarray(lfopc_step(NPOps, L, S, q, penalty), float)
            streak = 0
        except _Failed as exc:
            streak += 1
            if streak > max_backoff:
                status, message = "evaluation_failed", f"{max_backoff} consecutive failed evaluations"
                break
            # back off halfway towards the last point whose gradient is known
            base = S[ixb] if S[iskip] else S[ix]
            S = S.copy()
            S[ix], S[ixb], S[iv], S[iskip] = 0.5 * (exc.x + base), base, 0.0, 1.0
            backoffs += 1
        except StopIteration:
            status, message = "max_evaluations", f"stopped after {max_evaluations} evaluations"
            break
        if callback is not None:
            callback(S[ix].copy(), float(S[L.idx("phase")]))
    return S, status, message, backoffs
