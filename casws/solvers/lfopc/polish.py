"""The Newton polish of an LFOPC point on its active set, and the check of a polished point.

A penalty solution with mu1 = 1e4 violates the constraints by
O(|grad f| / mu1).  The compiled call already polished the point on the
active set LFOPC identified (Gauss-Newton when the set pins the point,
augmented-Lagrangian Newton otherwise: :mod:`.kernel`); :func:`verify`
checks that point (residual, distance, multiplier signs, the inactive
constraints).  When the check fails, :func:`polish` takes over in Python:
Newton on the KKT system of the equality-constrained problem on the active
set (Gauss-Newton when it pins the point), started from the penalty
multipliers 2 mu1 c(x*(mu1)); it corrects the active set when needed (never
revisiting a set) and, near bifurcation points, where x*(mu1) violates more
constraints than bind at x*, searches the subsets of the constraints met.
This brings the violation to ~1e-12 and the point to the one IPOPT finds.
"""

from __future__ import annotations

import itertools
import weakref
from dataclasses import dataclass

import numpy as np

from ...fastcall import FastCall
from .kernel import AL_ITER

#: Active sets the subset search of :func:`polish` tries at most.  The subsets of m constraints
#: met with n free variables number C(m, n) + C(m, n - 1) + ...: a few hundred for the tracer's
#: sub-problems, but millions for an NLP with hundreds of constraints (a prescribed workspace),
#: whose polish then ran for hours.  Past the cap the polish fails, which the result reports.
MAX_SUBSETS = 400

__all__ = ["multipliers", "verify", "compiled_polish", "polish"]


def multipliers(A, b):
    """Least-squares ``lam`` of ``A lam = b`` (A: n x k): a solve when A is square and well
    conditioned, else ``lstsq`` (its SVD costs several times the solve of the common square case).

    Well conditioned: Hadamard's ratio |det A| / prod |a_j| above 1e-6 and the smallest column
    norm above 1e-6 of the largest, which bound cond(A) by ~1e12 (far from the ~1e15 beyond
    which lstsq's cut-off would drop a singular value, so both give the same lam).
    """
    if A.shape[1] == 0:
        return np.zeros(0)
    if A.shape[0] == A.shape[1]:
        cn = np.sqrt(np.einsum("ij,ij->j", A, A))
        big = cn.max()
        if big > 0 and cn.min() > 1e-6 * big and abs(np.linalg.det(A)) > 1e-6 * np.prod(cn):
            return np.linalg.solve(A, b)
    return np.linalg.lstsq(A, b, rcond=None)[0]


def _kkt_residuals(G, gf, J, idx, tgt):
    """``(max |c_A|, lam_A, |grad f + J_A' lam_A|)`` at a point (least-squares multipliers)."""
    c = G[idx] - tgt[idx]
    cmax = float(np.max(np.abs(c), initial=0.0))
    lam_a = multipliers(J[idx].T, -gf)
    stat = float(np.linalg.norm(gf + J[idx].T @ lam_a))
    return cmax, lam_a, stat


def _wrong_signs(mg, idx, lam_a, upper, lower, tol):
    """Rows whose multiplier has the wrong sign: that of G_j must be >= 0 at an upper bound and
    <= 0 at a lower bound; a wrong sign means that the constraint does not bind."""
    lam_full = np.zeros(mg)
    lam_full[idx] = lam_a
    return (upper & (lam_full < -tol)) | (lower & (lam_full > tol))


def _violated_side(k, G, A, ftol):
    """+1 / -1 for the inactive inequality rows above / below their bounds by more than ftol."""
    lo, hi, is_eq = k.lo, k.hi, k.is_eq
    return np.where(~A & ~is_eq & (G > hi + ftol), 1, np.where(~A & ~is_eq & (G < lo - ftol), -1, 0))


def compiled_polish(L, pol, pinned):
    """``(x, G, grad f, jac G)`` of the compiled polish block: its Gauss-Newton half when the
    active set pins the point, else its augmented-Lagrangian half (:mod:`.kernel`)."""
    n, mg = L.n, L.mg
    half = pol[:len(pol) // 2] if pinned else pol[len(pol) // 2:]
    J = half[2 * n + mg:].reshape(n, mg).T      # ca.vec is column-major
    return half[:n], half[n:n + mg], half[n + mg:2 * n + mg], J


def verify(k, x_lf, x, G, gf, J, act_lo, act_hi, feas_tol, radius=1e-2, stationarity=False):
    """Check a polished point: residual, distance, multiplier signs, inactive rows.

    Returns ``(ok, record)``; the record names what failed.
    """
    lo, hi, is_eq = k.lo, k.hi, k.is_eq
    A = is_eq | act_lo | act_hi
    idx = np.flatnonzero(A)
    if not (np.isfinite(x).all() and np.isfinite(G).all() and np.isfinite(gf).all() and np.isfinite(J).all()):
        # e.g. a singular KKT system where the active set leaves a direction free
        # (redundant orientation, chapter 5): let the caller fall back
        return False, {"failed": "non-finite polish", "pinned": len(idx) >= k.L.n}
    tgt = np.where(act_lo, lo, np.where(act_hi, hi, lo))
    cmax, lam_a, stat = _kkt_residuals(G, gf, J, idx, tgt)
    step = float(np.linalg.norm(x - x_lf))
    rec = {"iterations": 2 if len(idx) >= k.L.n else AL_ITER, "pinned": len(idx) >= k.L.n,
           "active": tuple(k.names[j] for j in idx if not is_eq[j]),
           "step": step, "stationarity": stat, "residual": cmax}
    if not (cmax <= 1e-12 and step <= radius):             # x and G are finite (checked above)
        rec["failed"] = "residual or step"
        return False, rec
    if stationarity and not stat <= 1e-8 * (1.0 + float(np.linalg.norm(gf))):
        rec["failed"] = "stationarity"
        return False, rec
    wrong = _wrong_signs(k.L.mg, idx, lam_a, act_hi, act_lo, 1e-7 * max(1.0, float(np.linalg.norm(gf))))
    if wrong.any() or _violated_side(k, G, A, 0.1 * feas_tol).any():
        rec["failed"] = "multiplier sign or inactive constraint"
        return False, rec
    rec["newton_converged"] = True
    return True, rec


_FAST: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _fast(k):
    """The kernel's ``kkt`` and ``kkt_gn`` called on numpy arrays through their buffers
    (:class:`~casws.fastcall.FastCall`): the polish calls them a few times per sub-problem, and
    a call with DM arguments costs more than the evaluation."""
    if k not in _FAST:
        _FAST[k] = (FastCall(k.kkt), FastCall(k.kkt_gn))
    return _FAST[k]


@dataclass
class _Polish:
    """What one Python polish works with; ``nev`` counts its evaluations."""

    k: object              # the Kernel
    x_lf: np.ndarray       # the LFOPC point
    p: np.ndarray          # the problem parameters
    lam_pen: np.ndarray    # penalty multipliers at x_lf
    radius: float          # farthest a polished point may be from x_lf
    polish_iter: int
    feas_tol: float
    first: tuple = ()      # (grad f, G, jac G) at x_lf
    nev: int = 0

    def kkt(self, x, lam=None):
        """``(grad f, G, jac G, Hessian of the Lagrangian or None)`` at x."""
        k = self.k
        n, mg = k.L.n, k.L.mg
        kkt, kkt_gn = _fast(k)
        out = kkt_gn(x, self.p)[0] if lam is None else kkt(x, self.p, lam)[0]
        self.nev += 1
        gf, G = out[:n], out[n:n + mg]
        J = out[n + mg:n + mg + mg * n].reshape(n, mg).T
        H = out[n + mg + mg * n:].reshape(n, n).T if lam is not None else None
        return gf, G, J, H


def polish(k, x_lf, p, act_lo, act_hi, mu, polish_iter, feas_tol, beta=None):
    """Newton polish of the LFOPC point ``x_lf`` on its active set (module docstring).

    1. Newton on the active set LFOPC identified (Gauss-Newton when it pins
       the point, KKT-Newton otherwise).
    2. If the result violates an inactive constraint or has a wrongly signed
       multiplier: add / drop constraints and redo, never revisiting a set.
    3. If that fails too: the subsets of the constraints met so far,
       largest first, at most :data:`MAX_SUBSETS`; the valid point with the
       lowest f wins.

    ``mu``: the penalty parameter over the objective scale, ``beta`` the row
    weights of the solve (:func:`.phases.row_weights`).  Returns ``(x,
    ok, info, n_evaluations)``.
    """
    lo, hi, is_eq = k.lo, k.hi, k.is_eq
    ctx = _Polish(k, x_lf, np.asarray(p, float).reshape(-1), np.zeros(0), 0.0, polish_iter, feas_tol)
    gf0, G0, J0, _ = ctx.kkt(x_lf)
    ctx.first = (gf0, G0, J0)
    # Penalty multipliers (B.6): d/dG of mu * violation^2 = 2 mu violation,
    # signed as multipliers of G in the Lagrangian f + lam' G.
    mu = mu * (1.0 if beta is None else np.asarray(beta, float))
    lam_pen = np.where(act_hi, 2 * mu * (G0 - hi), 0.0) - np.where(act_lo, 2 * mu * (lo - G0), 0.0)
    ctx.lam_pen = np.where(is_eq, 2 * mu * (G0 - lo), lam_pen)
    viol0 = float(np.max(np.abs(G0 - np.clip(G0, lo, hi)), initial=0.0))
    ctx.radius = max(1e-2, 50.0 * viol0)
    side = np.where(act_hi, 1, np.where(act_lo, -1, 0))     # +1 upper, -1 lower bound active
    x, rounds, seen, met = _correct_active_set(ctx, side)
    if x is not None:
        return x, True, {"rounds": rounds, "message": "converged"}, ctx.nev
    best, tried = _subset_search(ctx, met, seen)
    if best is not None:
        best[2]["round"] = "subset"
        rounds.append(best[2])
        return best[1], True, {"rounds": rounds, "subsets_tried": tried, "message": "converged"}, ctx.nev
    why = f"polish stopped after {tried} active sets (at most {MAX_SUBSETS})" if tried >= MAX_SUBSETS \
        else "polish did not converge on any active set"
    return x_lf, False, {"rounds": rounds, "subsets_tried": tried, "message": why}, ctx.nev


def _correct_active_set(ctx: _Polish, side):
    """Steps 1-2 of :func:`polish`: ``(x or None, rounds, sets seen, constraints met)``."""
    k = ctx.k
    rounds, seen = [], set()
    met = side.copy()                                        # every constraint met so far
    for rnd in range(6):
        key = tuple(side)
        if key in seen:
            break
        seen.add(key)
        x, rec, chk = _newton_on(ctx, side)
        rec["round"] = rnd
        rounds.append(rec)
        if chk is None:
            break
        ok, wrong, viol_side = chk
        if ok:
            return x, rounds, seen, met
        if wrong.any():
            j = int(np.argmax(wrong))
            side = side.copy()
            side[j] = 0
            rec["dropped"] = k.names[j]
        else:
            side = np.where(viol_side != 0, viol_side, side)
            met = np.where(viol_side != 0, viol_side, met)
            rec["added"] = tuple(k.names[j] for j in np.flatnonzero(viol_side))
    return None, rounds, seen, met


def _subset_search(ctx: _Polish, met, seen):
    """Step 3 of :func:`polish`: ``(best (f, x, record) or None, subsets tried)``."""
    k = ctx.k
    is_eq = k.is_eq
    cand = [j for j in np.flatnonzero(met) if not is_eq[j]]
    n_free = k.L.n - int(is_eq.sum())
    best = None
    tried = 0
    for size in range(min(len(cand), max(n_free, 0)), -1, -1):
        for sub in itertools.combinations(cand, size):
            s = np.zeros(k.L.mg, dtype=int)
            s[list(sub)] = met[list(sub)]
            if tuple(s) in seen:
                continue
            if tried >= MAX_SUBSETS:
                return best, tried
            seen.add(tuple(s))
            tried += 1
            x, rec, chk = _newton_on(ctx, s)
            if chk is not None and chk[0]:
                fx = float(k.F(x, ctx.p))
                ctx.nev += 1
                if best is None or fx < best[0] - 1e-12:
                    best = (fx, x, rec)
        if best is not None:
            break
    return best, tried


def _newton_on(ctx: _Polish, side):
    """Newton from x_lf on the set {equalities} + {side != 0}.

    Returns ``(x, record, check)``; check is None when Newton failed, else
    ``(valid, wrong_sign_mask, violated_side)`` from the multipliers and the
    other constraints at x.
    """
    k = ctx.k
    lo, hi, is_eq = k.lo, k.hi, k.is_eq
    A = is_eq | (side != 0)
    idx = np.flatnonzero(A)
    tgt = np.where(side > 0, hi, lo)
    pinned = len(idx) >= k.L.n
    x, it = _newton_steps(ctx, A, idx, tgt, pinned)
    rec = {"iterations": it, "pinned": bool(pinned),
           "active": tuple(k.names[j] for j in idx if not is_eq[j]),
           "step": float(np.linalg.norm(x - ctx.x_lf))}
    if not np.all(np.isfinite(x)) or np.linalg.norm(x - ctx.x_lf) > ctx.radius:
        rec["failed"] = "diverged"
        return x, rec, None
    gf, G, J, _ = ctx.kkt(x)
    cmax, lam_a, stat = _kkt_residuals(G, gf, J, idx, tgt)
    rec.update(residual=cmax, stationarity=stat)
    scale_g = 1.0 + float(np.linalg.norm(gf))
    if cmax > 1e-12 or (not pinned and stat > 1e-8 * scale_g):
        rec["failed"] = "residual"
        return x, rec, None
    rec["newton_converged"] = True
    wrong = _wrong_signs(k.L.mg, idx, lam_a, side > 0, side < 0, 1e-7 * scale_g)
    viol_side = _violated_side(k, G, A, 0.1 * ctx.feas_tol)
    valid = not wrong.any() and not viol_side.any()
    return x, rec, (valid, wrong, viol_side)


def _newton_steps(ctx: _Polish, A, idx, tgt, pinned):
    """At most ``polish_iter`` Newton steps from x_lf on the rows ``idx``; ``(x, steps)``."""
    n = ctx.k.L.n
    x = ctx.x_lf.copy()
    lam = np.where(A, ctx.lam_pen, 0.0)
    gf, G, J = ctx.first
    it = 0
    for it in range(1, ctx.polish_iter + 1):
        if not pinned:
            gf, G, J, H = ctx.kkt(x, lam)
        c = G[idx] - tgt[idx]
        JA = J[idx]
        if pinned:
            # Gauss-Newton on c_A(x) = 0: a feasibility restoration on
            # the active set that pins the point.
            dx = -np.linalg.lstsq(JA, c, rcond=None)[0]
        else:
            # Newton on the KKT system of min f s.t. c_A = 0:
            # [H J'; J 0] [dx; dlam] = -[grad f + J' lam; c].
            na = len(idx)
            K = np.zeros((n + na, n + na))
            K[:n, :n] = H
            K[:n, n:] = JA.T
            K[n:, :n] = JA
            sol = np.linalg.lstsq(K, -np.concatenate([gf + JA.T @ lam[idx], c]), rcond=None)[0]
            dx = sol[:n]
            lam[idx] += sol[n:]
        x = x + dx
        if not np.all(np.isfinite(x)) or np.linalg.norm(x - ctx.x_lf) > ctx.radius:
            break
        if np.linalg.norm(dx) <= 1e-13 * (1 + np.linalg.norm(x)):
            break
        if pinned:
            gf, G, J, _ = ctx.kkt(x)
    return x, it
