"""The phases of LFOPC, (B.6)-(B.7), as a state machine around the LFOP step.

The phase (-1 the probe of the objective scale, 0, 1, 2, or 3 once
finished), the active set found at the end of phase 1 and the objective
scale live in the state S, so that one function, :func:`lfopc_step`, runs
the whole method without returning to Python between phases (the package
docstring says how it is compiled).  Each step evaluates the penalty
function of its phase:

* phase -1: only -grad f(x0), for the objective scale (4.2.8);
* phases 0 and 1 (B.6): f_scale f + mu [sum h^2 + sum beta_j g_j^2], mu = mu0, then mu1;
* phase 2 when the equalities and the active inequalities pin the point
  (B.7): mu1 [sum h^2 + sum_active g^2], f dropped;
* phase 2 otherwise (``keep_f``): (B.6) with the active inequalities
  penalised on both sides; or no phase 2 (``skip``, the default).

:class:`Outcome` reads a finished state, and :func:`phase_report` says which
phases ran and which case of phase 2 applied (``SolveResult.info``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import casadi as ca
import numpy as np

from .step import CONV_G, CONV_X, RUNNING, SCALARS, STATUS_WORD, NPOps, SXOps, lfop_step

__all__ = ["PSCALARS", "QOPTS", "FINISHED", "Layout", "lfopc_step", "step_parts", "row_weights", "parameters",
           "initial_state", "run_phases", "Outcome", "phase_report"]

# Scalar slots of the LFOPC phase machine, after the active masks alo, ahi.
PSCALARS = ("phase", "pinned", "k0", "k1", "k2", "dt0end", "fscale")
# Scalar slots of the option block at the end of the parameter vector q.
QOPTS = ("delta", "eps_g", "eps_x", "kmax", "m", "delta1", "mu0", "mu1", "keepf")
FINISHED = 3      # phase number once LFOPC is through


@dataclass(frozen=True)
class Layout:
    """Sizes and slots of the state S and the parameter vector q."""

    n: int       # variables
    npar: int    # problem parameters
    mg: int      # rows of the augmented constraint vector G = [g; bounded x]

    @property
    def nstate(self):
        return 5 * self.n + len(SCALARS) + 2 * self.mg + len(PSCALARS)

    def idx(self, name):
        """Index of a named scalar slot of the state."""
        if name in SCALARS:
            return 5 * self.n + SCALARS.index(name)
        return 5 * self.n + len(SCALARS) + 2 * self.mg + PSCALARS.index(name)

    def unpack(self, S):
        """Split S into (LFOP run state list, alo, ahi, phase scalars list)."""
        n, mg = self.n, self.mg
        run = [S[j * n:(j + 1) * n] for j in range(5)]
        run += [S[5 * n + j] for j in range(len(SCALARS))]
        o = 5 * n + len(SCALARS)
        alo, ahi = S[o:o + mg], S[o + mg:o + 2 * mg]
        o += 2 * mg
        ph = [S[o + j] for j in range(len(PSCALARS))]
        return run, alo, ahi, ph

    # q = [theta, wlo, whi, weq, lo, hi, teq, beta, opts]
    def qsl(self, name):
        """Slice of a named block of q."""
        sizes = {"theta": self.npar, "wlo": self.mg, "whi": self.mg, "weq": self.mg, "lo": self.mg,
                 "hi": self.mg, "teq": self.mg, "beta": self.mg, "opts": len(QOPTS)}
        start = 0
        for b, sz in sizes.items():
            if b == name:
                return slice(start, start + sz)
            start += sz
        raise KeyError(name)

    @property
    def nq(self):
        return self.qsl("opts").stop


class _Parts(NamedTuple):
    """The pieces of S and q one LFOPC step reads."""

    run: list
    alo: object
    ahi: object
    ph: list
    theta: object
    wlo: object
    whi: object
    weq: object
    lo: object
    hi: object
    teq: object
    beta: object
    opts: list
    mu0: object
    mu1: object
    keepf: object


def _parts(L: Layout, S, q) -> _Parts:
    run, alo, ahi, ph = L.unpack(S)
    o = q[L.qsl("opts")]
    return _Parts(run, alo, ahi, ph, q[L.qsl("theta")], q[L.qsl("wlo")], q[L.qsl("whi")], q[L.qsl("weq")],
                  q[L.qsl("lo")], q[L.qsl("hi")], q[L.qsl("teq")], q[L.qsl("beta")], [o[j] for j in range(6)], o[6],
                  o[7], o[8])


def lfopc_step(W, L: Layout, S, q, penalty):
    """One leap-frog step of LFOPC, phases included.

    ``W``: :class:`~.step.SXOps` or :class:`~.step.NPOps`; ``S``: the state
    (:meth:`Layout.unpack`); ``q``: problem parameters, constraint bounds
    and masks, options; ``penalty``: ``(x, qpen) -> (-grad P(x), G(x))``
    with ``qpen = [theta, mu, w_f, w_lo, w_hi, w_eq, lo, hi, t_eq]``.
    Returns the next state.
    """
    P = _parts(L, S, q)
    qpen, probe = _penalty_params(W, P)
    out, G = lfop_step(W, L.n, P.run, P.opts, lambda xx: penalty(xx, qpen))
    return W.where(P.run[11], S, _next_state(W, L, P, probe, out, G))


def _penalty_params(W, P: _Parts):
    """``(qpen, probe)``: the parameters of the penalty function of the current phase."""
    phase, pinned, fscale = P.ph[0], P.ph[1], P.ph[6]
    alo, ahi, lo, hi, teq, weq = P.alo, P.ahi, P.lo, P.hi, P.teq, P.weq
    where = W.where
    in_p2 = phase == 2
    drop_f = in_p2 * pinned
    # Phase -1 only probes |grad f(x0)| for the objective scale (4.2.8).
    probe = phase == -1
    mu = where(probe, 0.0, where(phase == 0, P.mu0, P.mu1))
    act = alo + ahi
    # Phase 0 / 1 (B.6): f + mu [sum h^2 + sum beta_j g_j^2].
    # Phase 2, pinned (B.7): mu1 [sum h^2 + sum_active g^2], f dropped.
    # Phase 2 keeping f: B.6 with the active inequalities two-sided.
    # beta_j: the row weights of the solve (:func:`row_weights`), which give every row the same
    # stiffness in x: the penalty's curvature along a row is 2 mu beta_j |grad G_j|^2.
    w2 = (weq + in_p2 * act) * P.beta
    t2 = teq * weq + in_p2 * (alo * lo + ahi * hi)
    one = (1 - in_p2 * act) * (1 - drop_f) * P.beta
    qpen = W.cat(P.theta, mu, where(probe, 1.0, fscale * (1 - drop_f)), P.wlo * one, P.whi * one, w2, lo, hi, t2)
    return qpen, probe


def _next_state(W, L: Layout, P: _Parts, probe, out, G):
    """The state after the LFOP step ``out``: the same phase, or the next one restarted."""
    phase, pinned, k0, k1, k2, dt0end, fscale = P.ph
    wlo, whi, weq, mu0, mu1 = P.wlo, P.whi, P.weq, P.mu0, P.mu1
    where = W.where
    done_in = P.run[11]
    stat = out[13]
    conv = (1 - done_in) * ((stat == CONV_G) + (stat == CONV_X))
    # Phase 1 over: the active set is the set of violated inequalities at
    # x*(mu1) (B.6); it pins x when n_eq + n_active >= n.
    new_lo = wlo * (G < P.lo)
    new_hi = whi * (G > P.hi) * (1 - new_lo)
    new_pin = (W.sum(weq) + W.sum(new_lo) + W.sum(new_hi)) >= L.n
    has_g = W.sum(wlo) + W.sum(whi) + W.sum(weq) > 0
    nxt = where(phase == 0, where(has_g, 1, FINISHED),
                where(phase == 1, where(W.fmax(new_pin, P.keepf), 2, FINISHED), FINISHED))
    go_on = conv * (nxt < FINISHED)
    # Bookkeeping: iterations of each phase, dt at the end of phase 0.
    kr = out[12]
    k0n = where(phase == 0, kr, k0)
    k1n = where(phase == 1, kr, k1)
    k2n = where(phase == 2, kr, k2)
    dt0n = where(phase == 0, out[5], dt0end)
    at1 = conv * (phase == 1)
    alo_n = where(at1, new_lo, P.alo)
    ahi_n = where(at1, new_hi, P.ahi)
    pin_n = where(at1, new_pin, pinned)
    phase_n = where(conv, nxt, phase)
    # After the probe: f is scaled by 1 / max(1, |grad f(x0)| / DELTA), so
    # that |grad f| <= DELTA and the violation phase 0 accepts,
    # |grad f| / (2 mu0), is at most DELTA / 200: the penalty dominates an
    # objective whose gradient is large on the scale of the step (e.g. the
    # angle omega of problem (b) on its small circle, 4.2.8).  Then phase 0.
    an = out[2]
    gnorm = W.norm(an)
    fs_new = where(W.allfinite(an), 1.0 / W.fmax(1.0, gnorm / P.opts[0]), 1.0)
    fscale_n = where(probe, fs_new, fscale)
    go_on = where(probe, 1 - done_in, go_on)
    phase_n = where(probe * (1 - done_in), 0.0, phase_n)
    # A new phase restarts LFOP from the point reached (v0 = a0 dt/2 again),
    # with dt scaled by sqrt(mu_old/mu_new) (package docstring).
    x, v, a, xb, vb, dt, pm, s, i, skip, init, done, k, status = out
    dt_new = dt * where(phase == 0, W.sqrt(mu0 / mu1), 1.0)
    dt_new = where(probe, P.run[5], dt_new)
    restart = [x, 0 * v, a, x, 0 * vb, dt_new, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, float(RUNNING)]
    run_n = [where(go_on, r, c) for r, c in zip(restart, out)]
    k0n = where(probe, k0, k0n)
    dt0n = where(probe, dt0end, dt0n)
    return W.cat(*run_n, alo_n, ahi_n, phase_n, pin_n, k0n, k1n, k2n, dt0n, fscale_n)


_STEP_PARTS: dict = {}          # (n, npar, mg) -> (pre, post), see step_parts


def step_parts(L: Layout):
    """:func:`lfopc_step` in SX around a call of the penalty, for every problem of layout L.

    ``pre(S, q) -> (x, qpen)``, the point and the parameters the penalty is
    evaluated with, and ``post(S, q, -grad P, G) -> S_next``.  The step of a
    problem is ``post(S, q, penalty(pre(S, q)))``, evaluated symbolically
    (C++, a fraction of a millisecond, and the same operations as writing
    the step out against the penalty; built once per layout, in Python,
    several ms).

    The folds call the step only while not done (a short-circuit if_else on
    done, :mod:`.kernel`), as the Python regime does: so the step is
    specialised to done = 0, which drops the copies of a finished state from
    it (about 10% of its operations); the values computed are the same.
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
        out = lfopc_step(SXOps, L, S0, q, penalty)
        (xx, qp), = calls
        parts = _STEP_PARTS[key] = (ca.Function("lfopc_pre", [S, q], [xx, qp]),
                                    ca.Function("lfopc_post", [S, q, a, G], [out]))
    return parts


# --------------------------------------------------------------------------
# Running the phases, and reading the state they end in.
# --------------------------------------------------------------------------
def row_weights(J) -> np.ndarray:
    """The weights beta_j (B.6) of the rows of G with Jacobian ``J`` (mg x n) at the start:
    1 / |grad G_j|^2 where that gradient is longer than 1, else 1.  The penalty's curvature
    along a row, 2 mu beta_j |grad G_j|^2, is then at most 2 mu for every row: an angle limit
    of a short leg (a gradient of 20 in NLP units, against about 1 for the leg lengths) no longer
    makes the trajectory 400 times stiffer, with a time step 20 times shorter, and x*(mu) lies
    within |grad f| / (2 mu) of every row in x whatever the row's units."""
    nrm2 = np.einsum("ij,ij->i", J, J) if J.size else np.zeros(len(J))
    return np.where(np.isfinite(nrm2) & (nrm2 > 1.0), 1.0 / np.where(nrm2 > 1.0, nrm2, 1.0), 1.0)


def parameters(L: Layout, template, p, delta, o, beta=None) -> np.ndarray:
    """The parameter vector q of one solve: ``template`` (the per-row blocks of the kernel) with
    the problem parameters p, the row weights ``beta`` (:func:`row_weights`; default 1) and the
    option block (``o``: the options, ``delta``: DELTA)."""
    q = template.copy()
    q[L.qsl("theta")] = p
    q[L.qsl("beta")] = 1.0 if beta is None else beta
    q[L.qsl("opts")] = [delta, o.eps_g, o.eps_x, o.max_iter, o.m, o.delta1, o.mu0, o.mu1,
                        1.0 if o.phase2_unpinned == "keep_f" else 0.0]
    return q


def initial_state(L: Layout, x0, dt, fscale) -> np.ndarray:
    """The state LFOPC starts from at x0; ``fscale`` "auto": phase -1 probes grad f(x0) first."""
    n = L.n
    S = np.zeros(L.nstate)
    S[0:n] = x0
    S[3 * n:4 * n] = x0
    S[L.idx("dt")] = dt
    S[L.idx("pm")] = 1.0
    S[L.idx("init")] = 1.0
    S[L.idx("phase")] = -1.0 if fscale == "auto" else 0.0
    S[L.idx("fscale")] = 1.0 if fscale == "auto" else float(fscale)
    return S


def run_phases(kernel, x0, q, dt, fscale, python: bool, expected):
    """Run LFOPC (phases -1 to 2) from x0; return ``(final state, polish block)`` (numpy).

    ``kernel``: a :class:`~.kernel.Kernel`.  ``python``: the numpy step, one
    Python call per step (the reference); else the kernel's folds, the
    first of a chunk that covers ``expected`` steps.
    """
    L = kernel.L
    S = initial_state(L, x0, dt, fscale)
    idone, ns = L.idx("done"), L.nstate
    if python:
        def pen(xx, qp):
            a, G = kernel.penalty(xx, qp)
            return np.asarray(a).reshape(-1), np.asarray(G).reshape(-1)
        while not S[idone]:
            S = np.asarray(lfopc_step(NPOps, L, S, q, pen), float)
        out = np.asarray(kernel.polish_fn(S, q)).reshape(-1)
        return out[:ns], out[ns:]
    F = kernel.fast_fold(kernel.chunk_for(expected))
    while True:
        out = F(S, q)[0]
        if out[idone]:
            break
        # Not done yet: go on in the largest chunk; in the VM, where a call
        # costs little next to its steps, in chunks of 512 (a fold of 2048
        # steps takes ~10 ms to build).
        F = kernel.fast_fold(kernel.CHUNKS[-1] if kernel.regime == "compiled" else 512)
        S = out[0:ns]
    return out[:ns], out[ns:]


@dataclass(frozen=True)
class Outcome:
    """A finished LFOPC run, read from its final state (:meth:`from_state`)."""

    x: np.ndarray          # the point reached
    code: int              # termination code of the last LFOP run (.step)
    phase: float           # the phase it stopped in (FINISHED when through)
    pinned: bool           # the active set pins the point (B.7)
    k: tuple               # iterations of phases 0, 1, 2
    dt0end: float          # the time step phase 0 ended with
    fscale: float          # the factor on f in the penalty
    alo: np.ndarray        # active lower / upper bounds of G found in phase 1
    ahi: np.ndarray

    @classmethod
    def from_state(cls, L: Layout, S) -> "Outcome":
        run, alo, ahi, ph = L.unpack(S)
        phase, pinned, k0, k1, k2, dt0end, fscale = ph
        return cls(x=run[0].copy(), code=int(run[13]), phase=phase, pinned=bool(pinned), k=(k0, k1, k2),
                   dt0end=dt0end, fscale=fscale, alo=alo > 0.5, ahi=ahi > 0.5)

    @property
    def iterations(self) -> int:
        return int(self.k[0] + self.k[1] + self.k[2])

    @property
    def finished(self) -> bool:
        return self.phase >= FINISHED

    def stopped(self):
        """``(status, message)`` of a run that stopped before it was through."""
        word = STATUS_WORD[self.code]
        return word, f"LFOP phase {int(self.phase)} stopped: {word} after {int(self.k[int(self.phase)])} iterations"


def phase_report(out: Outcome, o, has_g: bool, names, is_eq) -> dict:
    """``info`` entries of a run: the phases that ran, the objective scale, and for a finished
    run the active set, whether it pins the point and the case of phase 2 (module docstring)."""
    phase, pinned = out.phase, out.pinned
    ran = (True, has_g and (phase >= 1), has_g and (phase == 2 or (phase == FINISHED and (
        pinned or o.phase2_unpinned == "keep_f"))))
    info = {"f_scale": float(out.fscale),
            "phases": [{"phase": j, "mu": o.mu0 if j == 0 else o.mu1, "iterations": int(kj)}
                       for j, kj in enumerate(out.k) if ran[j]]}
    if not out.finished:
        info["phase2"] = "not reached" if phase < 2 else "failed"
        return info
    n_pin = int(is_eq.sum() + out.alo.sum() + out.ahi.sum())
    info["active_lfopc"] = tuple(nm for nm, a in zip(names, out.alo | out.ahi) if a)
    info["pinned"] = pinned
    if not has_g:
        info["phase2"] = "skipped (unconstrained)"
    elif pinned:
        info["phase2"] = "pinned"
    elif o.phase2_unpinned == "keep_f":
        info["phase2"] = "keep_f"
    else:
        info["phase2"] = (f"skipped: {n_pin} equalities + active inequalities < {len(out.x)} variables; "
                          "x*(mu1) already minimises f + the penalty of the active set")
    return info
