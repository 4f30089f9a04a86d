"""The projected final phase of LFOPC on a black-box objective: a feasible leap-frog trajectory.

The penalty phases (B.6) end at x*(mu), the minimum of the penalty function, which lies outside
the feasible set by about |lambda| / (2 mu) along each active constraint's normal; when the
objective is expensive (a workspace trace per gradient) they also crawl along the stiff valley
of the penalty, and their stopping rule (|grad P| <= eps_g) is on the penalty, not on
first-order optimality.  This phase replaces phase 2 for :func:`.blackbox.minimize`:

* every point it evaluates is **feasible**: the trial point of a leap-frog step is projected
  onto the feasible set (:func:`project`: minimum-norm Gauss-Newton steps onto the violated
  rows of G, which are held at their bounds; exact for linear rows, such as a stroke budget,
  a bound, min < max);
* the acceleration is the negative **projected gradient** of f (:func:`kkt`: the
  gradient minus its part in the cone of the active constraints' normals, multipliers by
  non-negative least squares), and the velocity after a step is the displacement the
  projection allowed (an inelastic stop at the boundary);
* Snyman's rules as in LFOP (B.5): the step limit DELTA, the magnification of dt while steps
  are not limited, the midpoint and the quartered velocity after a speed drop (v <- 0 after
  more than m in a row), dt halved after m gradient reversals; one rule is added, because
  every gradient costs a trace: a velocity that still points uphill at the midpoint (against
  the force there) is set to zero, instead of carrying the point back over the minimum it has
  just overshot (which took Snyman's rule m more evaluations per overshoot);
* it stops when the projected gradient is below ``tol`` (per variable: **a KKT point**), or at
  the evaluation cap, or after too many failed evaluations in a row (each backs the step off
  halfway towards the last evaluated point).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["project", "violation", "active_rows", "ProjectedResult", "projected_phase", "kkt"]


def violation(G, lo, hi) -> float:
    """The largest violation of lo <= G <= hi (0 when feasible)."""
    return float(max(0.0, np.max(lo - G, initial=0.0), np.max(G - hi, initial=0.0)))


def active_rows(G, lo, hi, rel=1e-8):
    """The rows of G at a bound: within ``rel`` of it, relative to the bound's size (at least 1)."""
    scale = np.maximum(1.0, np.maximum(np.where(np.isfinite(lo), np.abs(lo), 0), np.where(np.isfinite(hi),
                                                                                           np.abs(hi), 0)))
    return (np.isfinite(lo) & (G - lo <= rel * scale)) | (np.isfinite(hi) & (hi - G <= rel * scale))


def project(Gf, x, lo, hi, iters=20, tol=1e-12):
    """A feasible point near x: minimum-norm Gauss-Newton steps that move every row of G violated
    so far onto its bound (and hold it there), until no row is violated by more than ``tol``.

    Parameters
    ----------
    Gf : callable
        ``x -> (G, jac G)``.
    x : numpy.ndarray
    lo, hi : numpy.ndarray
        The bounds of G.
    iters : int
        Gauss-Newton steps at most.
    tol : float
        The violation accepted.

    Returns
    -------
    x : numpy.ndarray
        The projected point (x itself when it is feasible).
    violation : float
        The largest violation left there.
    """
    x = np.asarray(x, float).copy()
    held = np.zeros(len(lo), bool)
    for _ in range(iters):
        G, J = Gf(x)
        bad = (G < lo - tol) | (G > hi + tol)
        if not bad.any():
            return x, violation(G, lo, hi)
        held |= bad
        tgt = np.clip(G, lo, hi)
        # a held row inside its bounds stays where the projection put it: at the nearer bound
        near = np.where(np.abs(G - lo) <= np.abs(G - hi), lo, hi)
        tgt = np.where(bad, tgt, np.where(np.isfinite(near), near, G))
        x = x - np.linalg.lstsq(J[held], (G - tgt)[held], rcond=None)[0]
    G, _ = Gf(x)
    return x, violation(G, lo, hi)


@dataclass
class ProjectedResult:
    """The outcome of :func:`projected_phase`.

    Attributes
    ----------
    x : numpy.ndarray
        The last feasible point evaluated (the KKT point when converged).
    status : str
        ``converged``, ``max_evaluations``, ``evaluation_failed`` or ``infeasible`` (no feasible
        point could be reached from the start).
    iterations, backoffs : int
        Leap-frog steps, and steps backed off from failed evaluations.
    residual : numpy.ndarray or None
        The projected gradient at x.
    dt : float
        The time step at the end.
    """

    x: np.ndarray
    status: str
    iterations: int
    backoffs: int
    residual: np.ndarray | None
    dt: float


class _Walk:
    """The evaluated points of the phase: gradient, projected gradient and convergence at each."""

    def __init__(self, grad_f, Gf, lo, hi, tol, act_tol):
        self.grad_f, self.Gf, self.lo, self.hi, self.act_tol, self.kkt = grad_f, Gf, lo, hi, act_tol, kkt
        self.tol = np.asarray(tol, float)

    def at(self, x):
        """``-projected gradient`` at x and whether it is a KKT point (raises as ``grad_f``)."""
        g = self.grad_f(x)
        G, J = self.Gf(x)
        r = self.kkt(g, G, J, self.lo, self.hi, tol=self.act_tol)["residual"]
        return -r, bool(np.all(np.abs(r) <= self.tol))


def projected_phase(grad_f, Gf, x0, lo, hi, tol, delta=0.1, dt=0.5, m=3, delta1=1e-3, max_iter=1000,
                    max_backoff=8, act_tol=1e-8, failed=Exception, exhausted=StopIteration) -> ProjectedResult:
    """LFOP on the feasible set from x0 (module docstring).

    Parameters
    ----------
    grad_f : callable
        ``x -> grad f`` (cached by the caller); raises ``failed`` where f cannot be evaluated
        and ``exhausted`` at the evaluation cap.
    Gf : callable
        ``x -> (G, jac G)``.
    x0 : numpy.ndarray
        The start (projected first).
    lo, hi : numpy.ndarray
        The bounds of G.
    tol : float or numpy.ndarray
        The projected gradient, per variable, of a KKT point.
    delta, dt, m, delta1 : float
        Snyman's step limit, time step, counts and magnification increment.
    max_iter, max_backoff : int
        Steps at most; failed evaluations in a row at most.
    act_tol : float
        A row within this of its bound is active (:func:`kkt`).
    failed, exhausted : type
        The exceptions of ``grad_f``.

    Returns
    -------
    ProjectedResult
    """
    W = _Walk(grad_f, Gf, lo, hi, tol, act_tol)
    x, viol = project(Gf, x0, lo, hi)
    if viol > 1e-9:
        return ProjectedResult(x, "infeasible", 0, 0, None, dt)
    state = {"backoffs": 0, "streak": 0}
    try:
        a, done = W.at(x)
    except exhausted:
        return ProjectedResult(x, "max_evaluations", 0, 0, None, dt)
    except failed:
        return ProjectedResult(x, "evaluation_failed", 0, 0, None, dt)
    if done:
        return ProjectedResult(x, "converged", 0, 0, -a, dt)
    return _leapfrog(W, x, a, dt, delta, m, delta1, max_iter, max_backoff, failed, exhausted, state)


def _leapfrog(W, x, a, dt, delta, m, delta1, max_iter, max_backoff, failed, exhausted, state):
    """The steps of :func:`projected_phase` from the evaluated feasible point x."""
    v = a * dt / 2
    pm, s, i, k = 1.0, 0, 0, 0
    status = "max_iter"
    try:
        while k < max_iter:
            k += 1
            nv = float(np.linalg.norm(v))
            if nv * dt >= delta:                        # (B.5) the step limit
                v = v * (delta / (nv * dt))
            else:                                       # magnification
                pm += delta1
                dt *= pm
            xn, _ = project(W.Gf, x + v * dt, W.lo, W.hi)
            xn, an, done = _evaluate_backing_off(W, x, xn, max_backoff, failed, state)
            v_eff = (xn - x) / dt
            vn = v_eff + an * dt
            if done:
                return ProjectedResult(xn, "converged", k, state["backoffs"], -an, dt)
            if float(an @ a) <= 0:                      # gradient reversal
                s, pm = s + 1, 1.0
                if s >= m:
                    dt, s = dt / 2, 0
            else:
                s = 0
            if np.linalg.norm(vn) > np.linalg.norm(v_eff):
                x, v, a, i = xn, vn, an, 0
                continue
            # speed drop: to the midpoint, the velocity quartered (v <- 0 after more than m drops)
            i += 1
            xm, _ = project(W.Gf, (xn + x) / 2, W.lo, W.hi)
            am, done = W.at(xm)
            if done:
                return ProjectedResult(xm, "converged", k, state["backoffs"], -am, dt)
            v = (vn + v_eff) / 4 if i <= m else 0 * vn
            if float(v @ am) < 0:                       # still uphill at the midpoint: from rest
                v = 0 * v
            x, a = xm, am
    except exhausted:
        status = "max_evaluations"
    except failed:
        status = "evaluation_failed"
    return ProjectedResult(x, status, k, state["backoffs"], -a, dt)


def _evaluate_backing_off(W, x, xn, max_backoff, failed, state):
    """Evaluate at xn; a failed evaluation moves xn halfway back towards x (projected), up to
    ``max_backoff`` times in a row, and then re-raises.  Returns ``(xn, a, done)`` of the point
    evaluated."""
    while True:
        try:
            an, done = W.at(xn)
            state["streak"] = 0
            return xn, an, done
        except failed:
            state["streak"] += 1
            state["backoffs"] += 1
            if state["streak"] > max_backoff:
                raise
            xn, _ = project(W.Gf, (xn + x) / 2, W.lo, W.hi)


def kkt(grad, G, J, lo, hi, tol=1e-8):
    """The KKT residual of min f s.t. lo <= G <= hi at a point: the gradient projected on the
    cone of the active constraints' normals.

    Multipliers by non-negative least squares on the active rows (|G - bound| <= tol times the
    bound's scale): grad f = sum_lower lambda grad G - sum_upper lambda grad G, lambda >= 0
    (equalities free).

    Returns
    -------
    dict
        ``residual`` (the projected gradient, an array), ``norm`` (its largest entry),
        ``active`` (row indices) and ``multipliers`` (signed: + lower, - upper).
    """
    grad = np.asarray(grad, float).reshape(-1)
    scale = np.maximum(1.0, np.maximum(np.where(np.isfinite(lo), np.abs(lo), 0), np.where(np.isfinite(hi),
                                                                                           np.abs(hi), 0)))
    at_lo = np.isfinite(lo) & (G - lo <= tol * scale)
    at_hi = np.isfinite(hi) & (hi - G <= tol * scale)
    rows = np.flatnonzero(at_lo | at_hi)
    eq = (lo == hi)[rows]
    sign = np.where(at_lo[rows] & ~eq, 1.0, np.where(eq, 1.0, -1.0))
    A = (J[rows] * sign[:, None]).T                   # columns: +grad G (lower), -grad G (upper)
    lam = _nnls(A, grad, free=eq)
    res = grad - A @ lam
    return {"residual": res, "norm": float(np.max(np.abs(res), initial=0.0)), "active": rows,
            "multipliers": lam * sign}


def _nnls(A, b, free, iters=200):
    """min |A lam - b| with lam >= 0 where not ``free`` (projected Gauss-Seidel on the normal
    equations; the active sets here have a few columns)."""
    k = A.shape[1]
    lam = np.zeros(k)
    if k == 0:
        return lam
    H, c = A.T @ A, A.T @ b
    for _ in range(iters):
        old = lam.copy()
        for j in range(k):
            if H[j, j] <= 0:
                continue
            lam[j] += (c[j] - H[j] @ lam) / H[j, j]
            if not free[j]:
                lam[j] = max(lam[j], 0.0)
        if np.max(np.abs(lam - old)) <= 1e-14 * (1 + np.max(np.abs(lam))):
            break
    return lam
