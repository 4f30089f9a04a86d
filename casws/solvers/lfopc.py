"""LFOPC: Snyman's leap-frog dynamic trajectory method with penalty phases.

The method is that of thesis appendix B (Snyman's LFOP, (B.1)-(B.5), and its
constrained form LFOPC, (B.6)-(B.7)); the detailed step rules (step-size
limit, magnification, halving after gradient reversals, termination) follow
Snyman's published LFOP algorithm (Snyman, "The LFOPC leap-frog algorithm for
constrained optimization", Comp. Math. Appl. 40, 2000), whose numbered steps
are cited below as [S3]...[S12].  One reading had to be chosen: after a
speed drop [S12] the next midpoint is taken towards the point the rejected
step started from (the code-level reading of "x^{k+2} = (x^{k+1} + x^k)/2"
with x^k the last accepted point), so that repeated drops halve back
towards it.

How it is run
-------------
One leap-frog iteration (one gradient evaluation of the penalty function) is
written once, in :func:`_lfop_step`, against a tiny table of operations;
:func:`_lfopc_step` wraps it in the phase machine of LFOPC (phase, active
set and objective scale live in the state, so one function runs phases 0,
1 and 2 without returning to Python).  It is instantiated twice:

* symbolically in CasADi SX (``if_else`` for every branch of the interfering
  strategy, a ``done`` flag), wrapped in an MX short-circuit ``if_else`` on
  ``done`` (finished steps only copy the state), unrolled in blocks of 16 and
  iterated by ``Function.fold`` over chunks of 32 ... 2048 steps (the chunk
  is chosen from the previous solve's iteration count and re-called until
  ``done``), followed in the same call by two Gauss-Newton steps of the
  polish.  These functions are C-generated, compiled with the machine's C
  compiler (``-O1``) and cached in memory and on disk (``$CASWS_CACHE`` or
  ``~/.cache/casws``), keyed by a hash of the serialized CasADi functions:
  regime ``"compiled"`` (~0.4 us per iteration for a 3-variable, 20-row
  problem, whose step has ~1300 operations; one solve is one call).  A
  cached library is loaded at once.  Otherwise the compiler runs in the
  background, started once a problem has been solved ``COMPILE_AFTER`` (16)
  times (structures solved only a few times are never compiled); until it
  is done (about a second per problem structure, once per machine) the same
  functions run in CasADi's virtual machine, regime ``"casadi"`` (~7 us per
  iteration).  The build is queued to the run's build process
  (:func:`casws.compiled.start_build`: a fresh interpreter at idle priority,
  which rebuilds the kernel's functions from the serialized problem,
  :meth:`_Kernel.recipe`, generates the C code, runs the compiler and moves
  the library into the cache).  It is held back for the first seconds of
  the run (:mod:`casws.compiled`), so that a short run does not share the
  machine with it; a run which ends first leaves it to the build process for
  the next run, at ``-O1``.  In a longer run the first build is at ``-O0`` (~3x faster to
  compile, so that it lands soon; the tracer announces its problems with
  :meth:`LfopcSolver.prepare` before its sample search); once it is loaded,
  an ``-O1`` build follows for later runs.
  The SX step is built once per layout (n, npar, mg) around a symbolic call
  of the penalty (:func:`_step_parts`); the compiled code also gets common
  subexpression elimination (``ca.cse``, the same values).
* in numpy, one Python call per step: regime ``"python"``, the readable
  reference (tests check that all three follow the identical trajectory).

``SolveResult.info["regime"]`` says which one ran.

Scale and defaults
------------------
Snyman's defaults are for problems of unit scale: time step dt0 = 0.5,
maximum step DELTA = 1, m = 3, delta1 = 0.001, gradient tolerance 1e-5.
casws's NLP variables are already scaled to order one by the problem
builders (lengths divided by the length scale L of section 4.2.8, angles in
radians), so these defaults carry over *in NLP units*:

* ``delta`` (DELTA): ``problem.meta["lfopc_delta"]`` if set; for problem (b)
  the chord length l / L (the radius of its circle: one step cannot carry the
  point around the circle past omega = 0, 4.2.8); for the ray problem (i)/(a)
  0.1 (``RAY_DELTA``: with the objective scale below, phase 0 then accepts
  violations of at most 5e-4, so that a ray started at the radiating point
  stops at its first exit from the workspace, as IPOPT started there does,
  instead of crossing a shallow infeasible gap to a farther local maximum of
  the reach); else 1 (one unit = L in length, 1 rad in angle).  A tracer may pass its own (per solver or per
  call, ``solve(..., delta=...)``) to keep the trace in the local valley of
  the boundary (B.5).
* objective scale: f enters the penalty as ``f_scale * f`` with f_scale =
  1 / max(1, |grad f(x0)| / DELTA), probed by one gradient evaluation before
  phase 0 ("phase -1").  Phase 0 then accepts violations of at most about
  |grad f| / (2 mu0) <= DELTA / 200: without it the angle omega of problem
  (b) (gradient 1/radius) outweighs the penalty of mu0 = 1e2, and the point
  travels around the circle past 0 and back to 2 pi without end, exactly the
  cycling 4.2.8 describes.  The minimiser does not depend on the scale.
* ``eps_g`` = 1e-5 on the norm of grad P (NLP units); ``eps_x`` = 1e-13 on
  the length of an accepted step relative to 1 + |x| (stagnation in floating
  point; an absolute step test would stop early, since steps right after
  a restart are |a| dt^2 long).
* ``dt0`` = 0.5; the time step adapts (magnification by p = p + delta1 while
  steps are not limited [S5], halving after m consecutive gradient reversals
  [S6]).  Across phases the time step is carried over and reduced by
  sqrt(mu_old / mu_new) (the leap-frog stability limit scales with
  1/sqrt(curvature) and the penalty curvature with mu); across sub-problems
  of one problem the time step phase 0 ended with starts the next one
  (``warm_dt``): the next sub-problem of a trace has the same curvature.
* ``max_iter`` = 50000 per phase.  A failed run is retried once from x0 with
  dt0 and f scaled ten times further down (``retry``).

Accuracy: phase 2 and the polish
--------------------------------
A penalty solution with mu1 = 1e4 violates the constraints by
O(|grad f| / mu1), far from the 1e-8 casws needs.  Phase 2 (B.7) minimizes
the penalty of the active constraints alone; that pins the point only when
the equalities plus the active inequalities are at least as many as the
variables (``info["phase2"] == "pinned"``).  Otherwise phase 2 would let the
point slide along the active constraint set, so it keeps f (``"keep_f"``:
B.6 with the active inequalities penalised on both sides) or is skipped
(``"skipped: ..."``, the default, because x*(mu1) already minimises that
very function), as chosen by ``phase2_unpinned``.

The LFOPC point is finally polished on the active set it identified
(``polish=True``, ``info["polish"]``): Gauss-Newton on the active
constraints when they pin the point (a feasibility restoration; compiled,
in the same call as the fold), otherwise Newton on the KKT system of the
equality-constrained problem on the active set (Python, Hessian from CasADi),
started from the penalty multipliers 2 mu1 c(x*(mu1)).  The polish checks the
residual, the signs of the multipliers and the inactive constraints; it
corrects the active set when needed (never revisiting a set) and, near
bifurcation points, where x*(mu1) violates more constraints than bind at x*,
searches the subsets of the constraints met.  This brings the violation to
~1e-12 and the point to the one IPOPT finds.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import subprocess
import threading
import weakref
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np

from .base import RawResult, Solver, register
from ..compiled import cache_dir, compiler, start_build
from ..fastcall import FastCall
from ..nlp import Problem

__all__ = ["LfopcSolver", "cache_dir"]

# Termination codes of one LFOP run (state slot "status").
_RUNNING, _CONV_G, _CONV_X, _MAX_ITER, _NONFINITE = 0, 1, 2, 3, 4
_STATUS_WORD = {_RUNNING: "running", _CONV_G: "converged", _CONV_X: "converged",
                _MAX_ITER: "max_iter", _NONFINITE: "nonfinite"}

# Scalar slots of the state of one LFOP run, after x, v, a, xb, vb (5 n entries).
_SCALARS = ("dt", "pm", "s", "i", "skip", "init", "done", "k", "status")
# Scalar slots of the LFOPC phase machine, after the active masks alo, ahi.
_PSCALARS = ("phase", "pinned", "k0", "k1", "k2", "dt0end", "fscale")
# Scalar slots of the option block at the end of the parameter vector q.
_QOPTS = ("delta", "eps_g", "eps_x", "kmax", "m", "delta1", "mu0", "mu1", "keepf")
_FINISHED = 3      # phase number once LFOPC is through
# Default DELTA of the ray problem (i)/(a), NLP units (module docstring).
RAY_DELTA = 0.1
# Compiled augmented-Lagrangian polish: penalty rho (NLP units) and steps.
AL_RHO = 1e6
AL_ITER = 4


# --------------------------------------------------------------------------
# The leap-frog step, written once for CasADi SX and for numpy.
# --------------------------------------------------------------------------
class _SXOps:
    """Operations of :func:`_lfop_step` on CasADi SX (branch-free)."""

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


class _NPOps:
    """Operations of :func:`_lfop_step` on numpy floats / arrays."""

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


def _lfop_step(W, n, S, opts, neg_grad):
    """One LFOP iteration: one evaluation of a = -grad P.

    Parameters
    ----------
    W : class
        :class:`_SXOps` or :class:`_NPOps`.
    n : int
        Number of variables.
    S : list
        State ``[x, v, a, xb, vb, dt, pm, s, i, skip, init, done, k, status]``:
        x the current point (with ``skip`` set: the point to evaluate next,
        the midpoint of an interference), v its velocity, a = -grad P at the
        last evaluated point, xb / vb the previous point / velocity (the
        point a halving returns towards), dt the time step, pm Snyman's
        magnification factor p, s the count of consecutive gradient
        reversals, i the count of consecutive speed drops, init the flag of
        the first evaluation, done/k/status the termination bookkeeping.
    opts : list
        ``[delta, eps_g, eps_x, kmax, m, delta1]``.
    neg_grad : callable
        ``x -> (-grad P(x), aux)``; aux (the constraint values) is passed
        through.

    Returns
    -------
    out : list
        The next state, same layout.  Once ``done`` the state is frozen.
    aux
        The second output of ``neg_grad`` at the evaluated point.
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

    finite = W.allfinite(an, xn)
    conv = W.fmax(conv_g, conv_x)
    k1 = k + 1
    at_cap = k1 >= kmax
    stat = where(1 - finite, _NONFINITE,
                 where(conv_g, _CONV_G, where(conv_x, _CONV_X, where(at_cap, _MAX_ITER, _RUNNING))))
    done1 = stat != _RUNNING
    # A converged run ends at the evaluated point x_{k+1}.
    x_next = where(conv, xn, x_next)
    new = [x_next, v_next, an, base, v0, dt0, pm1, s1, i1, skip1, 0 * init, done1, k1, stat]
    # A non-finite gradient or a finished run freezes the state.
    frozen = W.fmax(done, 1 - finite)
    out = [where(frozen, old, nw) for old, nw in zip(S, new)]
    # keep the status / done of a non-finite step
    out[-1] = where(done, status, stat)
    out[-3] = where(done, done, done1)
    out[-2] = where(done, k, k1)
    return out, aux


# --------------------------------------------------------------------------
# The three phases of LFOPC as a state machine around the LFOP step.
# --------------------------------------------------------------------------
@dataclass
class _Layout:
    """Sizes and slots of the state S and the parameter vector q."""

    n: int       # variables
    npar: int    # problem parameters
    mg: int      # rows of the augmented constraint vector G = [g; bounded x]

    @property
    def nstate(self):
        return 5 * self.n + len(_SCALARS) + 2 * self.mg + len(_PSCALARS)

    def idx(self, name):
        """Index of a named scalar slot of the state."""
        if name in _SCALARS:
            return 5 * self.n + _SCALARS.index(name)
        return 5 * self.n + len(_SCALARS) + 2 * self.mg + _PSCALARS.index(name)

    def unpack(self, S):
        """Split S into (LFOP run state list, alo, ahi, phase scalars list)."""
        n, mg = self.n, self.mg
        run = [S[j * n:(j + 1) * n] for j in range(5)]
        run += [S[5 * n + j] for j in range(len(_SCALARS))]
        o = 5 * n + len(_SCALARS)
        alo, ahi = S[o:o + mg], S[o + mg:o + 2 * mg]
        o += 2 * mg
        ph = [S[o + j] for j in range(len(_PSCALARS))]
        return run, alo, ahi, ph

    # q = [theta, wlo, whi, weq, lo, hi, teq, opts]
    def qsl(self, name):
        """Slice of a named block of q."""
        sizes = {"theta": self.npar, "wlo": self.mg, "whi": self.mg, "weq": self.mg, "lo": self.mg,
                 "hi": self.mg, "teq": self.mg, "opts": len(_QOPTS)}
        start = 0
        for b, sz in sizes.items():
            if b == name:
                return slice(start, start + sz)
            start += sz
        raise KeyError(name)

    @property
    def nq(self):
        return self.qsl("opts").stop


def _lfopc_step(W, L: _Layout, S, q, penalty):
    """One leap-frog step of LFOPC, phases included.

    The phase (0, 1, 2, or 3 when finished) and the active set found in
    phase 1 live in the state, so that one compiled function runs the whole
    method (B.6)-(B.7) without returning to Python between phases.

    Parameters
    ----------
    W : class
        :class:`_SXOps` or :class:`_NPOps`.
    L : _Layout
    S : vector
        The state (layout :meth:`_Layout.unpack`).
    q : vector
        Problem parameters, constraint bounds and masks, options.
    penalty : callable
        ``(x, qpen) -> (-grad P(x), G(x))`` with
        ``qpen = [theta, mu, w_f, w_lo, w_hi, w_eq, lo, hi, t_eq]``.

    Returns
    -------
    vector
        The next state.
    """
    run, alo, ahi, ph = L.unpack(S)
    phase, pinned, k0, k1, k2, dt0end, fscale = ph
    theta = q[L.qsl("theta")]
    wlo, whi, weq = q[L.qsl("wlo")], q[L.qsl("whi")], q[L.qsl("weq")]
    lo, hi, teq = q[L.qsl("lo")], q[L.qsl("hi")], q[L.qsl("teq")]
    o = q[L.qsl("opts")]
    opts = [o[j] for j in range(6)]
    mu0, mu1, keepf = o[6], o[7], o[8]
    where = W.where
    in_p2 = phase == 2
    drop_f = in_p2 * pinned
    # Phase -1 only probes |grad f(x0)| for the objective scale (4.2.8).
    probe = phase == -1
    mu = where(probe, 0.0, where(phase == 0, mu0, mu1))
    act = alo + ahi
    # Phase 0 / 1 (B.6): f + mu [sum h^2 + sum beta_j g_j^2].
    # Phase 2, pinned (B.7): mu1 [sum h^2 + sum_active g^2], f dropped.
    # Phase 2 keeping f: B.6 with the active inequalities two-sided.
    w2 = weq + in_p2 * act
    t2 = teq * weq + in_p2 * (alo * lo + ahi * hi)
    one = (1 - in_p2 * act) * (1 - drop_f)
    qpen = W.cat(theta, mu, where(probe, 1.0, fscale * (1 - drop_f)), wlo * one, whi * one, w2, lo, hi, t2)
    out, G = _lfop_step(W, L.n, run, opts, lambda xx: penalty(xx, qpen))
    done_in = run[11]
    stat = out[13]
    conv = (1 - done_in) * ((stat == _CONV_G) + (stat == _CONV_X))
    # Phase 1 over: the active set is the set of violated inequalities at
    # x*(mu1) (B.6); it pins x when n_eq + n_active >= n.
    new_lo = wlo * (G < lo)
    new_hi = whi * (G > hi) * (1 - new_lo)
    new_pin = (W.sum(weq) + W.sum(new_lo) + W.sum(new_hi)) >= L.n
    has_g = W.sum(wlo) + W.sum(whi) + W.sum(weq) > 0
    nxt = where(phase == 0, where(has_g, 1, _FINISHED),
                where(phase == 1, where(W.fmax(new_pin, keepf), 2, _FINISHED), _FINISHED))
    go_on = conv * (nxt < _FINISHED)
    # Bookkeeping: iterations of each phase, dt at the end of phase 0.
    kr = out[12]
    k0n = where(phase == 0, kr, k0)
    k1n = where(phase == 1, kr, k1)
    k2n = where(phase == 2, kr, k2)
    dt0n = where(phase == 0, out[5], dt0end)
    at1 = conv * (phase == 1)
    alo_n = where(at1, new_lo, alo)
    ahi_n = where(at1, new_hi, ahi)
    pin_n = where(at1, new_pin, pinned)
    phase_n = where(conv, nxt, phase)
    # After the probe: f is scaled by 1 / max(1, |grad f(x0)| / DELTA), so
    # that |grad f| <= DELTA and the violation phase 0 accepts,
    # |grad f| / (2 mu0), is at most DELTA / 200: the penalty dominates an
    # objective whose gradient is large on the scale of the step (e.g. the
    # angle omega of problem (b) on its small circle, 4.2.8).  Then phase 0.
    an = out[2]
    gnorm = W.norm(an)
    fs_new = where(W.allfinite(an), 1.0 / W.fmax(1.0, gnorm / opts[0]), 1.0)
    fscale_n = where(probe, fs_new, fscale)
    go_on = where(probe, 1 - done_in, go_on)
    phase_n = where(probe * (1 - done_in), 0.0, phase_n)
    # A new phase restarts LFOP from the point reached (v0 = a0 dt/2 again),
    # with dt scaled by sqrt(mu_old/mu_new) (module docstring).
    x, v, a, xb, vb, dt, pm, s, i, skip, init, done, k, status = out
    dt_new = dt * where(phase == 0, W.sqrt(mu0 / mu1), 1.0)
    dt_new = where(probe, run[5], dt_new)
    restart = [x, 0 * v, a, x, 0 * vb, dt_new, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, float(_RUNNING)]
    run_n = [where(go_on, r, c) for r, c in zip(restart, out)]
    k0n = where(probe, k0, k0n)
    dt0n = where(probe, dt0end, dt0n)
    new = W.cat(*run_n, alo_n, ahi_n, phase_n, pin_n, k0n, k1n, k2n, dt0n, fscale_n)
    return where(done_in, S, new)


_STEP_PARTS: dict = {}          # (n, npar, mg) -> (pre, post), see _step_parts


def _step_parts(L: _Layout):
    """:func:`_lfopc_step` in SX around a call of the penalty, for every problem of layout L.

    ``pre(S, q) -> (x, qpen)``, the point and the parameters the penalty is
    evaluated with, and ``post(S, q, -grad P, G) -> S_next``.  The step of a
    problem is ``post(S, q, penalty(pre(S, q)))``, evaluated symbolically
    (C++, a fraction of a millisecond, and the same operations as writing
    the step out against the penalty; built once per layout, in Python,
    several ms).

    The folds call the step only while not done (a short-circuit if_else on
    done, :meth:`_Kernel._build_mx`), as the Python regime does: so the step
    is specialised to done = 0, which drops the copies of a finished state
    from it (about 10% of its operations); the values computed are the same.
    """
    key = (L.n, L.npar, L.mg)
    parts = _STEP_PARTS.get(key)
    if parts is None:
        S = ca.SX.sym("S", L.nstate)
        q = ca.SX.sym("q", L.nq)
        a, G = ca.SX.sym("a", L.n), ca.SX.sym("G", L.mg)
        j = L.idx("done")
        S0 = ca.vertcat(S[:j], ca.SX(0), S[j + 1:])
        calls = []

        def penalty(xx, qp):
            calls.append((xx, qp))
            return a, G
        out = _lfopc_step(_SXOps, L, S0, q, penalty)
        (xx, qp), = calls
        parts = _STEP_PARTS[key] = (ca.Function("lfopc_pre", [S, q], [xx, qp]),
                                  ca.Function("lfopc_post", [S, q, a, G], [out]))
    return parts


# --------------------------------------------------------------------------
# Per problem structure: penalty, step, folds, polish data.
# --------------------------------------------------------------------------
def _multipliers(A, b):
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


class _LazyFolds(dict):
    """Chunk size -> fold, each built when first asked for."""

    def __init__(self, make):
        super().__init__()
        self._make = make

    def __missing__(self, c):
        F = self[c] = self._make(c)
        return F


class _Kernel:
    """Everything LFOPC needs for one problem structure.

    Builds the penalty function (B.6) on the augmented constraint vector
    ``G = [g; x_j for every finitely bounded x_j]`` with per-row weights, so
    that one function serves phases 0, 1 and 2, the LFOPC step, its folds
    (with a short-circuit ``if_else`` on ``done``, so that finished steps
    cost almost nothing) and the polish data ``(grad f, G, jac G, hess L)``.
    """

    CHUNKS = (32, 64, 128, 256, 512, 1024, 2048)
    BLOCK = 16

    def __init__(self, problem: Problem):
        nlp = problem.nlp
        x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        n = problem.nx
        bx = [j for j in range(n) if np.isfinite(problem.lbx[j]) or np.isfinite(problem.ubx[j])]
        self.bound_rows = bx
        G = ca.vertcat(g, *[x[j] for j in bx]) if bx else g
        lo = np.concatenate([problem.lbg, problem.lbx[bx]])
        hi = np.concatenate([problem.ubg, problem.ubx[bx]])
        self.lo, self.hi = lo, hi
        self.names = tuple(problem.names) + tuple(f"x[{j}].bound" for j in bx)
        self.is_eq = lo == hi
        L = _Layout(n=n, npar=problem.npar, mg=G.numel())
        self.L = L
        # The symbolic problem, with p renamed theta: everything else is built
        # from it on first use (a kernel whose library is cached needs none of
        # the SX functions below).
        th = ca.SX.sym("theta", L.npar)
        fx = ca.substitute(f, p, th) if L.npar else f
        Gx = ca.substitute(G, p, th) if L.npar else G
        self._sym = (x, th, fx, Gx)
        self._fg = ca.Function("lfopc_fg", [x, th], [fx, Gx])
        # What a build process needs to make the same functions (:meth:`recipe`).
        self._src = ((x, p, f, g), problem.lbx, problem.ubx, problem.lbg, problem.ubg, tuple(problem.names))
        self._folds = self._polish_fn = self._kkt = self._kkt_gn = None
        self._fast = {}                # chunk -> FastCall of its fold
        self.cse = False
        self.regime = "casadi"
        self.compile_error = ""
        self.last_dt = None
        self.last_iter = None

    @cached_property
    def penalty(self):
        """``(x, qpen) -> (-grad P, G)``, the penalty function (B.6) with weights as parameters."""
        x, th, fx, Gx = self._sym
        mg = self.L.mg
        mu, wf = ca.SX.sym("mu"), ca.SX.sym("wf")
        wlo, whi, weq = ca.SX.sym("wlo", mg), ca.SX.sym("whi", mg), ca.SX.sym("weq", mg)
        qlo, qhi, teq = ca.SX.sym("lo", mg), ca.SX.sym("hi", mg), ca.SX.sym("teq", mg)
        qpen = ca.vertcat(th, mu, wf, wlo, whi, weq, qlo, qhi, teq)
        # (B.6): P = w_f f + mu [ sum_eq (G - t)^2 + sum_ineq beta-weighted
        # violation^2 ], the violation of lo <= G <= hi being max(0, lo - G)
        # and max(0, G - hi).
        vlo = ca.fmax(0, qlo - Gx)
        vhi = ca.fmax(0, Gx - qhi)
        ceq = Gx - teq
        P = wf * fx + mu * (ca.dot(weq, ceq * ceq) + ca.dot(wlo, vlo * vlo) + ca.dot(whi, vhi * vhi))
        return ca.Function("lfop_penalty", [x, qpen], [-ca.gradient(P, x), Gx])

    @cached_property
    def F(self):
        """``(x, p) -> f``."""
        x, th, fx, _ = self._sym
        return ca.Function("lfop_f", [x, th], [fx])

    @cached_property
    def step(self):
        """``(S, q) -> S``: one LFOPC step (:func:`_lfopc_step` in SX)."""
        L = self.L
        S = ca.SX.sym("S", L.nstate)
        q = ca.SX.sym("q", L.nq)
        pre, post = _step_parts(L)
        xx, qp = pre(S, q)
        a, G = self.penalty(xx, qp)
        out = post(S, q, a, G)
        if self.cse:
            # pre and post both hold the first part of the step (the point
            # x_{k+1}): common subexpression elimination merges the two copies
            # (and other identical subexpressions; the values are the same),
            # ~10% fewer operations, but it takes several ms: done for the
            # code that is compiled (:meth:`functions`), not for the VM.
            out = ca.cse(out)
        return ca.Function("lfopc_step", [S, q], [out])

    @cached_property
    def GJ(self):
        """``(x, p) -> (G, jac G dense, grad f)`` (polish pieces)."""
        x, th, fx, Gx = self._sym
        return ca.Function("lfopc_gj", [x, th], [Gx, ca.densify(ca.jacobian(Gx, x)), ca.gradient(fx, x)])

    @cached_property
    def gn_dx(self):
        """Gauss-Newton step on the active rows: ``-(J'WJ)^-1 J'W (G - t)``."""
        n, mg = self.L.n, self.L.mg
        Gs, Js = ca.SX.sym("G", mg), ca.SX.sym("J", mg, n)
        As, ts = ca.SX.sym("A", mg), ca.SX.sym("t", mg)
        JW = Js * ca.repmat(As, 1, n)                # diag(A) J
        return ca.Function("lfopc_gn_dx", [Gs, Js, As, ts],
                           [-ca.solve(ca.mtimes(JW.T, Js), ca.mtimes(JW.T, Gs - ts))])

    @cached_property
    def HL(self):
        """``(x, p, lam) -> Hessian of f + lam' G`` (dense)."""
        x, th, fx, Gx = self._sym
        lam_s = ca.SX.sym("lam", self.L.mg)
        return ca.Function("lfopc_hl", [x, th, lam_s], [ca.densify(ca.hessian(fx + ca.dot(lam_s, Gx), x)[0])])

    @cached_property
    def al_dx(self):
        """Augmented-Lagrangian Newton step ``-(H + rho J'WJ)^-1 (grad f + J' m)``, m = lam + rho c."""
        n, mg = self.L.n, self.L.mg
        Js, As = ca.SX.sym("J", mg, n), ca.SX.sym("A", mg)
        gfs, Hs, ms = ca.SX.sym("gf", n), ca.SX.sym("H", n, n), ca.SX.sym("m", mg)
        JW = Js * ca.repmat(As, 1, n)
        return ca.Function("lfopc_al_dx", [gfs, Js, Hs, As, ms],
                           [-ca.solve(Hs + AL_RHO * ca.mtimes(JW.T, Js), gfs + ca.mtimes(Js.T, ms))])

    def _build_mx(self):
        """The folds and the polish (MX), built only for the VM or for code generation."""
        L, n = self.L, self.L.n
        step, GJ, gn_dx = self.step, self.GJ, self.gn_dx
        Sm, qm = ca.MX.sym("S", L.nstate), ca.MX.sym("q", L.nq)
        # Short-circuit on done: a finished state is copied, not recomputed.
        body = ca.Function("lfopc_body", [Sm, qm],
                           [ca.if_else(Sm[L.idx("done")], Sm, step(Sm, qm), True)])
        # Gauss-Newton polish on the active set found by LFOPC (used when it
        # pins the point), evaluated right after the fold in the same call:
        # out = [S; x_polished; G; grad f; jac G (column-major)] at x_polished.
        # (MX calling two SX functions, so that the C code holds each once.)
        _, alo_m, ahi_m, _ = L.unpack(Sm)
        weq_m = qm[L.qsl("weq")]
        th_m = qm[L.qsl("theta")]
        A_m = weq_m + alo_m + ahi_m
        t_m = qm[L.qsl("teq")] * weq_m + alo_m * qm[L.qsl("lo")] + ahi_m * qm[L.qsl("hi")]
        xp = Sm[0:n]
        for _ in range(2):
            Gk, Jk, _ = GJ(xp, th_m)
            xp = xp + gn_dx(Gk, Jk, A_m, t_m)
        Gp, Jp, gfp = GJ(xp, th_m)
        # Augmented-Lagrangian Newton on the same set (for sets that do not
        # pin the point), from the penalty multipliers 2 mu1 (G - t) / f_scale:
        # AL_ITER steps of Newton on f + lam'c + rho/2 |c|^2, each followed by
        # lam <- lam + rho c.
        mu1, fs = qm[L.qsl("opts")][_QOPTS.index("mu1")], Sm[L.idx("fscale")]
        xa = Sm[0:n]
        Ga, Ja, gfa = GJ(xa, th_m)
        lam = 2 * mu1 / fs * A_m * (Ga - t_m)
        for _ in range(AL_ITER):
            mvec = lam + AL_RHO * A_m * (Ga - t_m)
            xa = xa + self.al_dx(gfa, Ja, self.HL(xa, th_m, mvec), A_m, mvec)
            Ga, Ja, gfa = GJ(xa, th_m)
            lam = lam + AL_RHO * A_m * (Ga - t_m)
        polish_fn = ca.Function("lfopc_gn", [Sm, qm], [ca.vertcat(Sm, xp, Gp, gfp, ca.vec(Jp),
                                                                   xa, Ga, gfa, ca.vec(Ja))])
        # A block of BLOCK unrolled steps acting on Z = [S; q], folded: the
        # fold has no mapped input, so q is not replicated per step.
        # A finished state skips a whole block (one copy instead of BLOCK).
        Z = ca.MX.sym("Z", L.nstate + L.nq)
        Sb, qb = Z[0:L.nstate], Z[L.nstate:]
        for _ in range(self.BLOCK):
            Sb = body(Sb, qb)
        blk_run = ca.Function("lfopc_block_run", [Z], [ca.vertcat(Sb, qb)])
        blk = ca.Function("lfopc_block", [Z], [ca.if_else(Z[L.idx("done")], Z, blk_run(Z), True)])

        def make_fold(c):
            Zc = blk.fold(c // self.BLOCK)(ca.vertcat(Sm, qm))
            return ca.Function(f"lfopc_fold_{c}", [Sm, qm], [polish_fn(Zc[0:L.nstate], qm)])
        return _LazyFolds(make_fold), polish_fn

    @property
    def folds(self):
        """Chunk size -> ``F(S, q) -> [S; polish]`` (compiled, or VM folds built on first use)."""
        if self._folds is None:
            self._folds, self._polish_fn = self._build_mx()
        return self._folds

    @property
    def polish_fn(self):
        """``F(S, q) -> [S; polish]`` without steps (compiled or VM)."""
        if self._polish_fn is None:
            self._folds, self._polish_fn = self._build_mx()
        return self._polish_fn

    def _kkt_functions(self):
        x, th, fx, Gx = self._sym
        mg = self.L.mg
        # Polish data: grad f, G, jac G and the Hessian of the Lagrangian
        # f + lam' G, one dense output vector each (one conversion per call):
        # [grad f; G; vec(jac G); vec(H)] (column-major).
        lam = ca.SX.sym("lam", mg)
        H = ca.hessian(fx + ca.dot(lam, Gx), x)[0]
        gf = ca.gradient(fx, x)
        Jd = ca.densify(ca.jacobian(Gx, x))
        self._kkt = ca.Function("lfopc_kkt", [x, th, lam], [ca.vertcat(gf, Gx, ca.vec(Jd), ca.vec(ca.densify(H)))])
        self._kkt_gn = ca.Function("lfopc_kkt_gn", [x, th], [ca.vertcat(gf, Gx, ca.vec(Jd))])

    @property
    def kkt(self):
        """``(x, p, lam) -> [grad f; G; vec J; vec H]`` (CasADi VM, built on first use)."""
        if self._kkt is None:
            self._kkt_functions()
        return self._kkt

    @property
    def kkt_gn(self):
        """``(x, p) -> [grad f; G; vec J]`` (CasADi VM, built on first use)."""
        if self._kkt_gn is None:
            self._kkt_functions()
        return self._kkt_gn

    # ------------------------------------------------------------ compile
    def function_names(self):
        """Names of the functions in a compiled kernel."""
        return [f"lfopc_fold_{c}" for c in self.CHUNKS] + ["lfopc_gn"]

    def functions(self):
        """The functions a compiled kernel contains, by name (for code generation).

        Built anew, with common subexpression elimination in the step
        (:attr:`step`); a background build calls this in the build process
        (:func:`casws.compiled.start_build`).
        """
        if not self.cse:
            self.cse = True
            self.__dict__.pop("step", None)
            self._folds = self._polish_fn = None
        fs = {self.folds[c].name(): self.folds[c] for c in self.CHUNKS}
        fs["lfopc_gn"] = self.polish_fn
        return fs

    def recipe(self):
        """``("module:function", kwargs)`` with which a build process makes :meth:`functions`
        (:func:`casws.compiled.start_build`): the problem's f and g serialized, its bounds and
        names (JSON), so that the caller constructs nothing."""
        (x, p, f, g), lbx, ubx, lbg, ubg, names = self._src
        F = ca.Function("lfopc_nlp", [x, p], [f, g])
        as_list = lambda a: [float(v) for v in np.asarray(a, float).reshape(-1)]  # noqa: E731
        return (f"{__name__}:kernel_functions",
                {"fg": F.serialize(), "lbx": as_list(lbx), "ubx": as_list(ubx), "lbg": as_list(lbg),
                 "ubg": as_list(ubg), "names": list(names)})

    def key(self, flags):
        """Hash of what the compiled code is made of.

        The problem's f and G (serialized), its layout, the source of this
        module (which builds everything else from them), the CasADi version
        and the compiler flags.
        """
        h = hashlib.sha256()
        h.update(ca.__version__.encode())
        h.update(" ".join(flags).encode())
        h.update(repr((self.CHUNKS, self.BLOCK, self.L, self.bound_rows)).encode())
        h.update(_MODULE_SOURCE)
        ser = self._fg.serialize()
        h.update(ser.encode() if isinstance(ser, str) else bytes(ser))
        return h.hexdigest()[:24]

    def use_compiled(self, lib):
        """Swap the VM functions for the ones in the shared library ``lib``."""
        fs = {name: ca.external(name, str(lib)) for name in self.function_names()}
        self._folds = {c: fs[f"lfopc_fold_{c}"] for c in self.CHUNKS}
        self._polish_fn = fs["lfopc_gn"]
        self.regime = "compiled"

    @cached_property
    def q_template(self):
        """The parameter vector q with its per-row blocks filled in (theta and options zero)."""
        L, lo, hi, is_eq = self.L, self.lo, self.hi, self.is_eq
        fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
        q = np.zeros(L.nq)
        q[L.qsl("wlo")] = ~is_eq & fin_lo
        q[L.qsl("whi")] = ~is_eq & fin_hi
        q[L.qsl("weq")] = is_eq
        q[L.qsl("lo")] = np.where(fin_lo, lo, 0.0)
        q[L.qsl("hi")] = np.where(fin_hi, hi, 0.0)
        q[L.qsl("teq")] = np.where(is_eq, lo, 0.0)
        return q

    def fast_fold(self, c):
        """:attr:`folds` ``[c]`` called on numpy arrays through its buffer (:class:`FastCall`)."""
        F = self.folds[c]
        fc = self._fast.get(c)
        if fc is None or fc.f is not F:
            fc = self._fast[c] = FastCall(F)
        return fc

    def chunk_for(self, expected):
        """The smallest chunk that covers the expected number of steps."""
        for c in self.CHUNKS:
            if c >= expected:
                return c
        return self.CHUNKS[-1]


def kernel_functions(fg, lbx, ubx, lbg, ubg, names):
    """The functions of the kernel of a problem given by :meth:`_Kernel.recipe` (in a build process)."""
    from types import SimpleNamespace
    F = ca.Function.deserialize(fg)
    x, p = ca.SX.sym("x", F.size1_in(0)), ca.SX.sym("p", F.size1_in(1))
    f, g = F(x, p)
    problem = SimpleNamespace(nlp={"x": x, "p": p, "f": f, "g": g}, nx=F.size1_in(0), npar=F.size1_in(1),
                              lbx=np.array(lbx), ubx=np.array(ubx), lbg=np.array(lbg), ubg=np.array(ubg),
                              names=tuple(names))
    return list(_Kernel(problem).functions().values())


try:  # this module's source is part of the cache key
    _MODULE_SOURCE = Path(__file__).read_bytes()
except OSError:  # pragma: no cover - no source (frozen install)
    _MODULE_SOURCE = b"lfopc"

_LIB_CACHE: dict = {}            # key -> Path of a compiled library, or a pending _Build
_LIB_LOCK = threading.Lock()
_FLAGS = ("-O1",)                # -O2 runs ~10% faster but compiles ~1.7x longer
#: The first build of a structure on a machine: gcc -O0 needs ~0.35 s of CPU
#: against ~0.9 s at -O1 for the chord kernel, so that it is ready while the
#: run that started it is still tracing; its code is ~1.6x slower than -O1's
#: (still ~2.5x faster per sub-problem than IPOPT).  Once it is loaded, the
#: -O1 build starts in the background for later runs.
_FLAGS_FIRST = ("-O0",)


_compiler = compiler


class _Build:
    """A compilation running in the background.

    gcc runs in a detached shell (its own session) that also moves the
    library into the cache and removes the build directory, so that a run
    which ends first still leaves the library for the next one.
    """

    def __init__(self, key, lib: Path, log: Path, proc, flags=_FLAGS):
        self.key, self.lib, self.log, self.proc, self.flags = key, lib, log, proc, tuple(flags)
        self.error = ""

    def poll(self, wait=False):
        """Path of the library once built, None while running, False on failure."""
        if wait:
            try:
                self.proc.wait(timeout=600)
            except subprocess.TimeoutExpired:
                self.proc.kill()            # (a queued job cannot be withdrawn: then it goes on)
        rc = self.proc.poll()
        if rc is None and wait:
            rc = -1
            self.log.write_text("casws build failed: not finished after 600 s\n")
        if rc is None:
            return None
        with _LIB_LOCK:
            if rc == 0 and self.lib.exists():
                _LIB_CACHE[self.key] = self.lib
                return self.lib
            try:
                self.error = self.log.read_text()[-2000:]
            except OSError:
                self.error = ""
            self.error = self.error or f"compiler exit status {rc}"
            if _LIB_CACHE.get(self.key) is self:
                del _LIB_CACHE[self.key]
            return False


def _lookup(kernel: _Kernel, flags=_FLAGS):
    """The compiled library of ``kernel`` if cached (Path), a running _Build, or None.

    ``CASWS_NO_COMPILE=1`` or a missing compiler: None, with the reason in
    ``kernel.compile_error``.
    """
    if os.environ.get("CASWS_NO_COMPILE"):
        kernel.compile_error = "CASWS_NO_COMPILE is set"
        return None
    if _compiler() is None:
        kernel.compile_error = "no C compiler found"
        return None
    key = kernel.key(flags)
    with _LIB_LOCK:
        cached = _LIB_CACHE.get(key)
        if cached is not None:
            return cached
        lib = cache_dir() / f"lfopc_{key}.so"
        if lib.exists():
            _LIB_CACHE[key] = lib
            return lib
    return None


def _find(kernel: _Kernel):
    """``(library, flags)`` of the best cached build (``-O1``, else ``-O0``), or a running
    build, or ``(None, None)``."""
    for flags in (_FLAGS, _FLAGS_FIRST):
        r = _lookup(kernel, flags)
        if r is not None or kernel.compile_error:
            return r, flags
    return None, None


def _start_compile(kernel: _Kernel, flags=_FLAGS, idle=True):
    """C-generate the kernel's functions and start compiling them.

    ``idle``: run the compiler at idle priority (a background build, which
    must not slow the run down).  Returns the Path of the library when it is
    cached already, a :class:`_Build` while the compiler runs, or None when compilation is
    unavailable or code generation fails (``kernel.compile_error``).
    """
    r = _lookup(kernel, flags)
    # A caller that waits (idle=False) builds here rather than wait for a queued idle build.
    if kernel.compile_error or (r is not None and (idle or not isinstance(r, _Build))):
        return r
    key = kernel.key(flags)
    with _LIB_LOCK:
        if key in _LIB_CACHE and (idle or not isinstance(_LIB_CACHE[key], _Build)):
            return _LIB_CACHE[key]
        # A quick first build still queued when the run ends is pointless: the
        # build process then makes the optimized one for later runs instead.
        at_exit = (f"lfopc_{kernel.key(_FLAGS)}", _FLAGS) if tuple(flags) != _FLAGS else None
        try:
            proc, lib, log = start_build(lambda: kernel.functions().values(), f"lfopc_{key}", flags,
                                         idle=idle, recipe=kernel.recipe(), at_exit=at_exit)
        except Exception as exc:  # compilation is an optimisation: fall back, never fail
            kernel.compile_error = f"{type(exc).__name__}: {exc}"
            return None
        build = _Build(key, lib, log, proc, flags)
        _LIB_CACHE[key] = build
        return build


def _compile_kernel(kernel: _Kernel, flags=_FLAGS) -> Path | None:
    """Compile (or find cached) and wait; the Path of the library or None."""
    r = _start_compile(kernel, flags, idle=False)     # waited for: normal priority
    if isinstance(r, _Build):
        b = r
        r = b.poll(wait=True)
        if not r:
            kernel.compile_error = b.error or "compilation failed"
            return None
    return r


# --------------------------------------------------------------------------
# The backend
# --------------------------------------------------------------------------
@register
class LfopcSolver(Solver):
    """Snyman's LFOPC (thesis appendix B) on CasADi-generated gradients.

    Parameters
    ----------
    delta : float or None
        Maximum step size DELTA (B.5) in NLP units.  None: the problem's
        ``meta["lfopc_delta"]`` if set, else 1 (Snyman's default; the NLP
        variables are of order one, section 4.2.8).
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
        or run it keeping f (see the module docstring).
    polish : bool
        Newton polish on the identified active set (module docstring).
    polish_iter : int
        Newton iterations per polish round.
    regime : {"auto", "compiled", "casadi", "python"}
        "auto": compiled when a C compiler works, else the CasADi VM;
        "compiled" raises (in the result) when compilation fails.
    warm_dt : bool
        Start a sub-problem with the time step the previous sub-problem of
        the same problem ended phase 0 with.
    background_compile : bool
        Regime "auto": compile in the background, after ``COMPILE_AFTER``
        solves of a problem, and use the CasADi VM until the library is
        ready (False: compile at once and wait).
    f_scale : "auto" or float
        Factor on f in the penalty function.  "auto": 1 / max(1,
        |grad f(x0)| / DELTA), probed by one extra gradient evaluation
        (module docstring); the solution does not depend on it.
    retry : bool
        After a failed run, one more from x0 with dt0 and f scaled ten
        times further down (``info["retry"]`` records the first run).
    active_tol, feas_tol
        See :class:`~casws.solvers.base.Solver`.

    Notes
    -----
    :meth:`solve` takes per-call overrides of the options above as keyword
    arguments, e.g. ``solver.solve(problem, x0, p, delta=0.05)``.
    """

    name = "lfopc"
    #: Solves of one problem in the VM before its compilation starts (regime "auto").
    COMPILE_AFTER = 16
    _OPTION_NAMES = ("delta", "dt0", "m", "delta1", "eps_g", "eps_x", "max_iter", "mu0", "mu1",
                     "phase2_unpinned", "polish", "polish_iter", "warm_dt", "f_scale", "retry")

    def __init__(self, delta=None, dt0=0.5, m=3, delta1=1e-3, eps_g=1e-5, eps_x=1e-13,
                 max_iter=50000, mu0=1e2, mu1=1e4, phase2_unpinned="skip", polish=True,
                 polish_iter=12, regime="auto", warm_dt=True, background_compile=True, f_scale="auto",
                 retry=True, **kw):
        super().__init__(**kw)
        self.background_compile = bool(background_compile)
        if regime not in ("auto", "compiled", "casadi", "python"):
            raise ValueError("regime must be auto, compiled, casadi or python")
        self.regime = regime
        self.opts = self._check(dict(delta=delta, dt0=float(dt0), m=int(m), delta1=float(delta1),
                                     eps_g=float(eps_g), eps_x=float(eps_x), max_iter=int(max_iter),
                                     mu0=float(mu0), mu1=float(mu1), phase2_unpinned=phase2_unpinned,
                                     polish=bool(polish), polish_iter=int(polish_iter),
                                     warm_dt=bool(warm_dt), f_scale=f_scale, retry=bool(retry)))
        self._kernels: dict = {}

    @staticmethod
    def _check(o):
        if o["phase2_unpinned"] not in ("skip", "keep_f"):
            raise ValueError("phase2_unpinned must be 'skip' or 'keep_f'")
        if o["f_scale"] != "auto" and not float(o["f_scale"]) > 0:
            raise ValueError("f_scale must be 'auto' or a positive number")
        return o

    # ------------------------------------------------------------ kernels
    def kernel(self, problem: Problem) -> _Kernel:
        """The (cached) kernel of ``problem``, compiled when the regime allows.

        A library in the cache (memory or disk) is loaded at once.  Otherwise,
        in regime "auto" with ``background_compile``, the problem runs in the
        CasADi VM, and a background build is queued once the problem has been
        solved ``COMPILE_AFTER`` times, or at once after :meth:`prepare` (a
        structure solved only a few times, such as a bifurcation least
        squares, is not worth a compiler run); the compiled functions are
        swapped in when ready.  That first build is at ``-O0``
        (:data:`_FLAGS_FIRST`), so that it is ready soon; the ``-O1`` build
        for later runs follows it.  Queued builds are held back until the run
        has gone on for a few seconds (:mod:`casws.compiled`); one still held
        back when the run ends is made at ``-O1`` directly.  Regime
        "compiled" (or ``background_compile=False``) compiles at ``-O1`` at
        once and waits.
        """
        k = self._entry(problem)
        k.solves += 1
        self._advance(k)
        return k

    def prepare(self, problems) -> None:
        """Say that ``problems`` will be solved many times (a trace's ray and chord problems).

        In regime "auto" their builds are queued now instead of after
        ``COMPILE_AFTER`` solves: the first one (at ``-O0``,
        :data:`_FLAGS_FIRST`) starts when the build delay is over (a few
        seconds into the run, :mod:`casws.compiled`), or is made at ``-O1``
        for the next run if this one ends first.  Costs one queued job per
        structure; does nothing when the library is cached.
        """
        for problem in problems:
            k = self._entry(problem)
            k.prepared = True
            self._advance(k)

    def _entry(self, problem: Problem) -> _Kernel:
        entry = self._kernels.get(id(problem))
        if entry is not None and entry[0]() is problem:
            return entry[1]
        k = _Kernel(problem)
        k.pending, k.solves, k.prepared = None, 0, False
        if self.regime in ("auto", "compiled"):
            r, flags = _find(k)
            # Regime "compiled" or no background builds: the -O1 library, now (a quick -O0
            # one, or one still queued by another solver in this process, does not do).
            if ((self.regime == "compiled" or not self.background_compile) and not k.compile_error
                    and (not isinstance(r, Path) or tuple(flags) != _FLAGS)):
                r, flags = _compile_kernel(k), _FLAGS
            self._take(k, r, flags)
        self._kernels[id(problem)] = (weakref.ref(problem), k)
        return k

    def _advance(self, k: _Kernel) -> None:
        """Start the background build when due; swap in a finished one."""
        if (k.pending is None and k.regime != "compiled" and not k.compile_error and self.regime == "auto"
                and self.background_compile and (k.prepared or k.solves >= self.COMPILE_AFTER)):
            self._take(k, _start_compile(k, _FLAGS_FIRST), _FLAGS_FIRST)
        if k.pending is not None:
            b = k.pending
            r = b.poll()
            if r is False:
                k.pending = None
                if k.regime != "compiled":     # a failed -O1 rebuild keeps the -O0 code
                    k.compile_error = b.error or "compilation failed"
            elif r is not None:
                k.pending = None
                self._take(k, r, b.flags)

    def _take(self, k: _Kernel, r, flags) -> None:
        """Use a lookup's or build's outcome: a running build becomes pending, a library is loaded.

        A first (``-O0``) library also starts the ``-O1`` build, at idle
        priority, for later runs (swapped in here too if it finishes in time).
        """
        if isinstance(r, _Build):
            k.pending = r
        elif r is not None:
            self._load(k, r)
            if (k.regime == "compiled" and tuple(flags) == _FLAGS_FIRST and self.regime == "auto"
                    and self.background_compile):
                self._take(k, _start_compile(k, _FLAGS), _FLAGS)

    @staticmethod
    def _load(k, lib):
        try:
            k.use_compiled(lib)
        except Exception as exc:  # a stale or foreign library: stay in the VM
            k.compile_error = f"{type(exc).__name__}: {exc}"

    def solve(self, problem: Problem, x0, p=None, **overrides):
        """Solve ``problem`` from ``x0``; keyword arguments override options for this call."""
        unknown = set(overrides) - set(self._OPTION_NAMES)
        if unknown:
            raise TypeError(f"unknown LFOPC option(s) {sorted(unknown)}; known: {', '.join(self._OPTION_NAMES)}")
        self._call_opts = self._check({**self.opts, **overrides})
        try:
            return super().solve(problem, x0, p)
        finally:
            self._call_opts = None

    @staticmethod
    def _default_delta(problem: Problem, p) -> float:
        """DELTA when none is given (module docstring, "Scale and defaults").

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

    # ------------------------------------------------------------ one run
    def _run(self, k: _Kernel, x0, q, dt, regime, expected, fscale):
        """Run LFOPC (phases 0-2) from x0; return the final state (numpy)."""
        L = k.L
        n = L.n
        S = np.zeros(L.nstate)
        S[0:n] = x0
        S[3 * n:4 * n] = x0
        S[L.idx("dt")] = dt
        S[L.idx("pm")] = 1.0
        S[L.idx("init")] = 1.0
        # f_scale "auto": phase -1 probes grad f(x0) first.
        S[L.idx("phase")] = -1.0 if fscale == "auto" else 0.0
        S[L.idx("fscale")] = 1.0 if fscale == "auto" else float(fscale)
        idone = L.idx("done")
        ns = L.nstate
        if regime == "python":
            def pen(xx, qp):
                a, G = k.penalty(xx, qp)
                return np.asarray(a).reshape(-1), np.asarray(G).reshape(-1)
            while not S[idone]:
                S = np.asarray(_lfopc_step(_NPOps, L, S, q, pen), float)
            out = np.asarray(k.polish_fn(S, q)).reshape(-1)
            return out[:ns], out[ns:]
        F = k.fast_fold(k.chunk_for(expected))
        while True:
            out = F(S, q)[0]
            if out[idone]:
                break
            # Not done yet: go on in the largest chunk; in the VM, where a call
            # costs little next to its steps, in chunks of 512 (a fold of 2048
            # steps takes ~10 ms to build).
            F = k.fast_fold(k.CHUNKS[-1] if k.regime == "compiled" else 512)
            S = out[0:ns]
        return out[:ns], out[ns:]

    # ------------------------------------------------------------ solve
    def _solve(self, problem: Problem, x0: np.ndarray, p: np.ndarray) -> RawResult:
        o = getattr(self, "_call_opts", None) or self.opts
        k = self.kernel(problem)
        if self.regime == "compiled" and k.regime != "compiled":
            raise RuntimeError(f"LFOPC compilation failed: {k.compile_error}")
        regime = "python" if self.regime == "python" else k.regime
        L = k.L
        delta = self._default_delta(problem, p) if o["delta"] is None else float(o["delta"])
        q = k.q_template.copy()
        q[L.qsl("theta")] = p
        q[L.qsl("opts")] = [delta, o["eps_g"], o["eps_x"], o["max_iter"], o["m"], o["delta1"],
                            o["mu0"], o["mu1"], 1.0 if o["phase2_unpinned"] == "keep_f" else 0.0]
        dt = k.last_dt if (o["warm_dt"] and k.last_dt) else o["dt0"]
        raw = self._attempt(k, x0, p, q, dt, o["f_scale"], o, regime, delta)
        if not raw.converged and o["retry"] and raw.status != "nonfinite":
            # One retry from x0 with Snyman's initial time step and f scaled a
            # further 10 times down (a stronger penalty, 4.2.8): the first
            # trajectory may have settled in an infeasible minimum of the
            # penalty function, or may have been started with a warm time
            # step that does not suit this sub-problem.
            fs = float(raw.info.get("f_scale", 1.0))
            raw2 = self._attempt(k, x0, p, q, o["dt0"], 0.1 * fs, o, regime, delta)
            raw2.iterations += raw.iterations
            raw2.n_f += raw.n_f
            raw2.n_grad += raw.n_grad
            raw2.info["retry"] = {"first_status": raw.status, "first_message": raw.message,
                                  "first_iterations": raw.iterations}
            raw = raw2
        return raw

    def _attempt(self, k, x0, p, q, dt, f_scale, o, regime, delta) -> RawResult:
        """One LFOPC run (phases 0-2) and its polish."""
        L = k.L
        lo, hi, is_eq = k.lo, k.hi, k.is_eq
        expected = 1.3 * k.last_iter if k.last_iter else 512
        S, pol = self._run(k, np.asarray(x0, float), q, dt, regime, expected, f_scale)

        run, alo, ahi, ph = L.unpack(S)
        x = run[0].copy()
        phase, pinned, k0, k1, k2, dt0end, fscale = ph
        code = int(run[13])
        iters = int(k0 + k1 + k2)
        k.last_iter = iters
        if o["warm_dt"] and phase >= 1 and dt0end > 0:
            k.last_dt = float(dt0end)
        alo, ahi = alo > 0.5, ahi > 0.5
        has_g = L.mg > 0
        ran = (True, has_g and (phase >= 1), has_g and (phase == 2 or (phase == _FINISHED and (
            bool(pinned) or o["phase2_unpinned"] == "keep_f"))))
        phases = [{"phase": j, "mu": o["mu0"] if j == 0 else o["mu1"], "iterations": int(kj)}
                  for j, kj in enumerate((k0, k1, k2)) if ran[j]]
        info = {"regime": regime, "delta": delta, "f_scale": float(fscale), "phases": phases}
        if regime != "compiled" and k.compile_error:
            info["compile_error"] = k.compile_error
        n_eval = iters + (1 if f_scale == "auto" else 0)     # + the probe of grad f
        if phase < _FINISHED:
            word = _STATUS_WORD[code]
            info["phase2"] = "not reached" if phase < 2 else "failed"
            return RawResult(x=x, converged=False, status=word,
                             message=f"LFOP phase {int(phase)} stopped: {word} after "
                                     f"{int((k0, k1, k2)[int(phase)])} iterations",
                             iterations=iters, n_f=n_eval, n_grad=n_eval, info=info)
        n_pin = int(is_eq.sum() + alo.sum() + ahi.sum())
        info["active_lfopc"] = tuple(nm for nm, a in zip(k.names, alo | ahi) if a)
        info["pinned"] = bool(pinned)
        if not has_g:
            info["phase2"] = "skipped (unconstrained)"
        elif pinned:
            info["phase2"] = "pinned"
        elif o["phase2_unpinned"] == "keep_f":
            info["phase2"] = "keep_f"
        else:
            info["phase2"] = (f"skipped: {n_pin} equalities + active inequalities < {L.n} variables; "
                              "x*(mu1) already minimises f + the penalty of the active set")
        if not o["polish"]:
            info["polish"] = None
            return RawResult(x=x, converged=True, status="converged", message="LFOPC without polish",
                             iterations=iters, n_f=n_eval, n_grad=n_eval, info=info)
        # The compiled call already polished on this active set: Gauss-Newton
        # (first half of pol) when it pins the point, augmented-Lagrangian
        # Newton (second half) otherwise.  Checked here; if the check fails,
        # the Python polish takes over.
        n, mg = L.n, L.mg
        half = pol[:len(pol) // 2] if pinned else pol[len(pol) // 2:]
        xg = half[:n]
        G, gf = half[n:n + mg], half[n + mg:2 * n + mg]
        J = half[2 * n + mg:].reshape(n, mg).T      # ca.vec is column-major
        ok, rec = self._verify(k, x, xg, G, gf, J, alo, ahi, stationarity=not pinned)
        if ok:
            rec["method"] = "compiled " + ("Gauss-Newton" if pinned else "augmented-Lagrangian Newton")
            x, pinfo, nev = xg, {"rounds": [rec], "message": "converged"}, 0
        if not ok:
            mu_f = (o["mu1"] if has_g else o["mu0"]) / max(float(fscale), 1e-300)
            x, ok, pinfo, nev = self._polish(k, x, p, alo, ahi, mu_f, o)
        info["polish"] = pinfo
        n_eval += nev
        return RawResult(x=x, converged=ok, status="converged" if ok else "polish_failed",
                         message=pinfo.get("message", ""), iterations=iters, n_f=n_eval, n_grad=n_eval,
                         info=info)

    # ------------------------------------------------------------ polish
    def _verify(self, k: _Kernel, x_lf, x, G, gf, J, act_lo, act_hi, radius=1e-2, stationarity=False):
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
        c = G[idx] - tgt[idx]
        cmax = float(np.max(np.abs(c), initial=0.0))
        lam_a = _multipliers(J[idx].T, -gf)
        stat = float(np.linalg.norm(gf + J[idx].T @ lam_a))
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
        lam_full = np.zeros(k.L.mg)
        lam_full[idx] = lam_a
        tol_l = 1e-7 * max(1.0, float(np.linalg.norm(gf)))
        wrong = (act_hi & (lam_full < -tol_l)) | (act_lo & (lam_full > tol_l))
        ftol = 0.1 * self.feas_tol
        viol = ~is_eq & ~A & ((G < lo - ftol) | (G > hi + ftol))
        if wrong.any() or viol.any():
            rec["failed"] = "multiplier sign or inactive constraint"
            return False, rec
        rec["newton_converged"] = True
        return True, rec

    def _polish(self, k: _Kernel, x_lf, p, act_lo, act_hi, mu, o):
        """Newton polish of the LFOPC point on its active set.

        1. Newton on the active set LFOPC identified (Gauss-Newton when it
           pins the point, KKT-Newton otherwise).
        2. If the result violates an inactive constraint or has a wrongly
           signed multiplier: add / drop constraints and redo, never
           revisiting a set.
        3. If that fails too (typically near a bifurcation point, where
           x*(mu1) violates more constraints than bind at x*): every subset of
           the constraints met so far, largest first; the valid point with
           the lowest f wins.

        Returns ``(x, ok, info, n_evaluations)``.
        """
        lo, hi, is_eq = k.lo, k.hi, k.is_eq
        n, mg = k.L.n, k.L.mg
        self._nev = 0
        pd = ca.DM(p)
        gf0, G0, J0, _ = self._kkt_eval(k, x_lf, pd)
        # Penalty multipliers (B.6): d/dG of mu * violation^2 = 2 mu violation,
        # signed as multipliers of G in the Lagrangian f + lam' G.
        lam_pen = np.where(act_hi, 2 * mu * (G0 - hi), 0.0) - np.where(act_lo, 2 * mu * (lo - G0), 0.0)
        lam_pen = np.where(is_eq, 2 * mu * (G0 - lo), lam_pen)
        viol0 = float(np.max(np.abs(G0 - np.clip(G0, lo, hi)), initial=0.0))
        radius = max(1e-2, 50.0 * viol0)
        rounds, seen = [], set()
        side = np.where(act_hi, 1, np.where(act_lo, -1, 0))     # +1 upper, -1 lower bound active
        met = side.copy()                                        # every constraint met so far
        for rnd in range(6):
            key = tuple(side)
            if key in seen:
                break
            seen.add(key)
            x, rec, chk = self._newton_on(k, x_lf, pd, side, lam_pen, radius, o, (gf0, G0, J0))
            rec["round"] = rnd
            rounds.append(rec)
            if chk is None:
                break
            ok, wrong, viol_side = chk
            if ok:
                return x, True, {"rounds": rounds, "message": "converged"}, self._nev
            if wrong.any():
                j = int(np.argmax(wrong))
                side = side.copy()
                side[j] = 0
                rec["dropped"] = k.names[j]
            else:
                side = np.where(viol_side != 0, viol_side, side)
                met = np.where(viol_side != 0, viol_side, met)
                rec["added"] = tuple(k.names[j] for j in np.flatnonzero(viol_side))
        # Subset search over the constraints met so far.
        cand = [j for j in np.flatnonzero(met) if not is_eq[j]]
        n_free = n - int(is_eq.sum())
        best = None
        tried = 0
        for size in range(min(len(cand), max(n_free, 0)), -1, -1):
            for sub in itertools.combinations(cand, size):
                s = np.zeros(mg, dtype=int)
                s[list(sub)] = met[list(sub)]
                if tuple(s) in seen:
                    continue
                seen.add(tuple(s))
                tried += 1
                x, rec, chk = self._newton_on(k, x_lf, pd, s, lam_pen, radius, o, (gf0, G0, J0))
                if chk is not None and chk[0]:
                    fx = float(k.F(x, pd))
                    self._nev += 1
                    if best is None or fx < best[0] - 1e-12:
                        best = (fx, x, rec)
            if best is not None:
                break
        if best is not None:
            best[2]["round"] = "subset"
            rounds.append(best[2])
            return best[1], True, {"rounds": rounds, "subsets_tried": tried, "message": "converged"}, self._nev
        return x_lf, False, {"rounds": rounds, "subsets_tried": tried,
                             "message": "polish did not converge on any active set"}, self._nev

    def _kkt_eval(self, k, x, pd, lam=None):
        n, mg = k.L.n, k.L.mg
        out = (k.kkt_gn(ca.DM(x), pd) if lam is None else k.kkt(ca.DM(x), pd, ca.DM(lam))).full().reshape(-1)
        self._nev += 1
        gf, G = out[:n], out[n:n + mg]
        J = out[n + mg:n + mg + mg * n].reshape(n, mg).T
        H = out[n + mg + mg * n:].reshape(n, n).T if lam is not None else None
        return gf, G, J, H

    def _newton_on(self, k, x_lf, pd, side, lam_pen, radius, o, first):
        """Newton from x_lf on the set {equalities} + {side != 0}.

        Returns ``(x, record, check)``; check is None when Newton failed,
        else ``(valid, wrong_sign_mask, violated_side)`` from the
        multipliers and the other constraints at x.
        """
        lo, hi, is_eq = k.lo, k.hi, k.is_eq
        n, mg = k.L.n, k.L.mg
        A = is_eq | (side != 0)
        idx = np.flatnonzero(A)
        tgt = np.where(side > 0, hi, lo)
        pinned = len(idx) >= n
        x = x_lf.copy()
        lam = np.where(A, lam_pen, 0.0)
        gf, G, J = first
        conv = False
        it = 0
        for it in range(1, o["polish_iter"] + 1):
            if not pinned:
                gf, G, J, H = self._kkt_eval(k, x, pd, lam)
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
            if not np.all(np.isfinite(x)) or np.linalg.norm(x - x_lf) > radius:
                break
            if np.linalg.norm(dx) <= 1e-13 * (1 + np.linalg.norm(x)):
                conv = True
                break
            if pinned:
                gf, G, J, _ = self._kkt_eval(k, x, pd)
        rec = {"iterations": it, "pinned": bool(pinned),
               "active": tuple(k.names[j] for j in idx if not is_eq[j]),
               "step": float(np.linalg.norm(x - x_lf))}
        if not np.all(np.isfinite(x)) or np.linalg.norm(x - x_lf) > radius:
            rec["failed"] = "diverged"
            return x, rec, None
        gf, G, J, _ = self._kkt_eval(k, x, pd)
        c = G[idx] - tgt[idx]
        cmax = float(np.max(np.abs(c), initial=0.0))
        lam_a = _multipliers(J[idx].T, -gf)
        stat = float(np.linalg.norm(gf + J[idx].T @ lam_a))
        rec.update(residual=cmax, stationarity=stat)
        scale_g = 1.0 + float(np.linalg.norm(gf))
        if cmax > 1e-12 or (not pinned and stat > 1e-8 * scale_g):
            rec["failed"] = "residual"
            return x, rec, None
        rec["newton_converged"] = True
        # Multiplier signs: the multiplier of G_j must be >= 0 at an upper
        # bound and <= 0 at a lower bound; a wrong sign means that the
        # constraint does not bind.
        lam_full = np.zeros(mg)
        lam_full[idx] = lam_a
        tol_l = 1e-7 * scale_g
        wrong = ((side > 0) & (lam_full < -tol_l)) | ((side < 0) & (lam_full > tol_l))
        ftol = 0.1 * self.feas_tol
        viol_side = np.where(~A & ~is_eq & (G > hi + ftol), 1, np.where(~A & ~is_eq & (G < lo - ftol), -1, 0))
        valid = not wrong.any() and not viol_side.any()
        return x, rec, (valid, wrong, viol_side)
