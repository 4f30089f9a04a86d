"""One iteration of Snyman's LFOP, (B.1)-(B.5), written once for CasADi SX and for numpy.

:func:`lfop_step` runs against a tiny table of operations: :class:`SXOps`
(branch-free, ``if_else`` for every branch of the interfering strategy:
the step that is C-generated and compiled, or run in CasADi's VM) or
:class:`NPOps` (plain floats: the readable Python reference, regime
``"python"``).  Both instances follow the identical trajectory.  The
numbered steps [S3]...[S12] are those of Snyman's published algorithm (see
the package docstring).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["RUNNING", "CONV_G", "CONV_X", "MAX_ITER", "NONFINITE", "STATUS_WORD", "SCALARS", "SXOps", "NPOps",
           "lfop_step"]

# Termination codes of one LFOP run (state slot "status").
RUNNING, CONV_G, CONV_X, MAX_ITER, NONFINITE = 0, 1, 2, 3, 4
STATUS_WORD = {RUNNING: "running", CONV_G: "converged", CONV_X: "converged",
               MAX_ITER: "max_iter", NONFINITE: "nonfinite"}

# Scalar slots of the state of one LFOP run, after x, v, a, xb, vb (5 n entries).
SCALARS = ("dt", "pm", "s", "i", "skip", "init", "done", "k", "status")


class SXOps:
    """Operations of :func:`lfop_step` on CasADi SX (branch-free)."""

    @staticmethod
    def where(c, a, b):
        return ca.if_else(c, a, b)

    norm = staticmethod(ca.norm_2)
    dot = staticmethod(ca.dot)
    fmax = staticmethod(ca.fmax)
    sqrt = staticmethod(ca.sqrt)
    sum = staticmethod(ca.sum1)
    cat = staticmethod(ca.vertcat)

    @staticmethod
    def allfinite(*vecs):
        # |z| < inf is false for inf and NaN alike.
        return ca.mmin(ca.vertcat(*[ca.fabs(z) < ca.inf for z in vecs]))


class NPOps:
    """Operations of :func:`lfop_step` on numpy floats / arrays."""

    @staticmethod
    def where(c, a, b):
        return a if c else b

    @staticmethod
    def norm(z):
        return float(np.sqrt(np.dot(z, z)))

    @staticmethod
    def dot(a, b):
        return float(np.dot(a, b))

    fmax = staticmethod(max)
    sqrt = staticmethod(np.sqrt)

    @staticmethod
    def sum(z):
        return float(np.sum(z))

    @staticmethod
    def cat(*parts):
        return np.concatenate([np.atleast_1d(np.asarray(z, float)) for z in parts])

    @staticmethod
    def allfinite(*vecs):
        return all(np.all(np.isfinite(z)) for z in vecs)


def lfop_step(W, n, S, opts, neg_grad):
    """One LFOP iteration: one evaluation of a = -grad P.

    ``W``: :class:`SXOps` or :class:`NPOps`; ``n``: number of variables;
    ``S``: the state ``[x, v, a, xb, vb, dt, pm, s, i, skip, init, done, k,
    status]`` (x the current point, or with ``skip`` set the midpoint of an
    interference to evaluate next; v its velocity; a = -grad P at the last
    evaluated point; xb / vb the point / velocity a halving returns towards;
    dt the time step; pm Snyman's magnification p; s / i the counts of
    consecutive gradient reversals / speed drops; init the flag of the first
    evaluation; done, k, status the termination bookkeeping); ``opts``:
    ``[delta, eps_g, eps_x, kmax, m, delta1]``; ``neg_grad``: ``x -> (-grad
    P(x), aux)``.  Returns the next state (frozen once ``done``) and the aux
    of the evaluated point.
    """
    x, v, a, xb, vb, dt, pm, s, i, skip, init, done, k, status = S
    delta, eps_g, eps_x, kmax, m, d1 = opts
    where = W.where
    regular = (1 - skip) * (1 - init)          # a normal step [S3]-[S7]

    # [S3]-[S4] step-size control (B.5): ||dx|| = ||v|| dt <= DELTA; a
    # limited step skips the magnification [S5] and goes to [S6].
    nv = W.norm(v)
    limited = regular * (nv * dt >= delta)
    v_l = where(limited, v * (delta / W.fmax(nv * dt, 1e-300)), v)
    # [S5] magnification while steps are not limited: p = p + delta1, dt = p dt.
    grow = regular * (1 - limited)
    pm0 = where(grow, pm + d1, pm)
    dt_m = where(grow, pm0 * dt, dt)
    # [S6] after m consecutive gradient reversals: halve dt, go back to the
    # midpoint of the last step and quarter the summed velocity.
    rev = regular * (s >= m)
    dt0 = where(rev, dt_m / 2, dt_m)
    s0 = where(rev, 0, s)
    x0 = where(rev, (x + xb) / 2, x)
    v0 = where(rev, (v_l + vb) / 4, v_l)
    v0 = where(init, 0 * v, v0)
    # [S7] (B.4) x_{k+1} = x_k + v_k dt; an interference point or the first
    # point is evaluated where it is.
    xn = where(regular, x0 + v0 * dt0, x)
    base = where(skip, xb, x0)                 # the point the step started from

    # [S8] (B.1), (B.4): a_{k+1} = -grad P(x_{k+1}), v_{k+1} = v_k + a_{k+1} dt,
    # and v_0 = a_0 dt / 2 on the first evaluation.
    an, aux = neg_grad(xn)
    vn = v0 + an * where(init, dt0 / 2, dt0)

    # [S9] gradient reversal bookkeeping: a_{k+1}.a_k <= 0 counts, resets p.
    reversal = (1 - init) * (W.dot(an, a) <= 0)
    s1 = where(reversal, s0 + 1, 0)
    pm1 = where(reversal, 1.0, pm0)

    # [S10] termination on the gradient norm, and on the length of an
    # accepted regular step.
    conv_g = W.norm(an) <= eps_g
    nvn = W.norm(vn)
    speeds_up = W.fmax(init, nvn > W.norm(v0))
    conv_x = regular * speeds_up * (W.norm(xn - base) <= eps_x * (1 + W.norm(base)))

    # [S11] ||v_{k+1}|| > ||v_k||: continue from x_{k+1}.
    # [S12] (B.5) else: x <- (x_{k+1} + x_k)/2, v <- (v_{k+1} + v_k)/4, and
    # after more than m consecutive drops v <- 0; the gradient at the midpoint
    # is evaluated next (skip = 1).  Repeated halvings approach the point the
    # rejected step started from.
    i1 = where(speeds_up, 0, i + 1)
    x_next = where(speeds_up, xn, (xn + base) / 2)
    v_next = where(speeds_up, vn, where(i1 <= m, (vn + v0) / 4, 0 * vn))
    skip1 = 1 - speeds_up

    return _terminate(W, S, [x_next, v_next, an, base, v0, dt0, pm1, s1, i1, skip1], xn, an, conv_g,
                      conv_x, kmax), aux


def _terminate(W, S, head, xn, an, conv_g, conv_x, kmax):
    """[S10] the status of the step and the next state, ``head + [init, done, k, status]``: a
    converged run ends at the evaluated point ``xn``; a non-finite gradient or a finished run
    freezes the state."""
    where = W.where
    init, done, k, status = S[10], S[11], S[12], S[13]
    finite = W.allfinite(an, xn)
    conv = W.fmax(conv_g, conv_x)
    k1 = k + 1
    at_cap = k1 >= kmax
    stat = where(1 - finite, NONFINITE,
                 where(conv_g, CONV_G, where(conv_x, CONV_X, where(at_cap, MAX_ITER, RUNNING))))
    done1 = stat != RUNNING
    x_next = where(conv, xn, head[0])
    new = [x_next] + head[1:] + [0 * init, done1, k1, stat]
    frozen = W.fmax(done, 1 - finite)
    out = [where(frozen, old, nw) for old, nw in zip(S, new)]
    # keep the status / done of a non-finite step
    out[-1] = where(done, status, stat)
    out[-3] = where(done, done, done1)
    out[-2] = where(done, k, k1)
    return out
