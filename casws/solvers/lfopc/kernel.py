"""The per-problem kernel of LFOPC: its CasADi functions, folds and the recipe of its library.

:class:`Kernel` builds, for one problem structure, the penalty function
(B.6) on the augmented constraint vector ``G = [g; x_j for every finitely
bounded x_j]`` with per-row weights (one function serves phases 0, 1 and
2), the LFOPC step around it (:func:`.phases.step_parts`), its folds (a
short-circuit ``if_else`` on ``done``, so that finished steps cost almost
nothing), the polish that follows the fold in the same call, and the
polish data ``(grad f, G, jac G, hess L)`` of the Python polish.

The folds and the polish are the functions of the kernel's compiled
library (:mod:`.library`).  What that code is made of is in its cache key:
:meth:`Kernel.key_parts` (the problem's f and G serialized, the layout)
and the source of this module and of every casws module it imports
(:data:`GENERATORS`, :func:`casws.sources.source_digest`).
"""

from __future__ import annotations

from functools import cached_property
from types import SimpleNamespace

import casadi as ca
import numpy as np

from ...fastcall import FastCall
from ...nlp import Problem
from .phases import QOPTS, Layout, step_parts

__all__ = ["Kernel", "GENERATORS", "AL_RHO", "AL_ITER", "SX_DENSE_LIMIT", "kernel_functions", "build_functions"]

#: The modules whose code (with every casws module it imports) shapes a compiled kernel.
GENERATORS = (__name__,)
# Compiled augmented-Lagrangian polish: penalty rho (NLP units) and steps.
AL_RHO = 1e6
AL_ITER = 4
#: The polish's dense linear algebra in SX up to this many operations (n^2 mg + n^3), in MX past it.
SX_DENSE_LIMIT = 100_000


def _solve(A, b):
    """``A \\ b``: in SX the symbolic solve; in MX LAPACK's QR, which, as the symbolic solve,
    gives NaN for a singular A (the Gauss-Newton half when the active set does not pin the
    point, which the caller then ignores) where CasADi's own ``qr`` fails the whole call."""
    return ca.solve(A, b) if isinstance(A, ca.SX) else ca.solve(A, b, "lapackqr")


class _LazyFolds(dict):
    """Chunk size -> fold, each built when first asked for."""

    def __init__(self, make):
        super().__init__()
        self._make = make

    def __missing__(self, c):
        F = self[c] = self._make(c)
        return F


class Kernel:
    """Everything LFOPC needs for one problem structure (module docstring).

    Parameters
    ----------
    problem : Problem
        Or anything with its ``nlp``, ``nx``, ``npar``, bounds and ``names``.
    cse : bool
        Common subexpression elimination in the step: ~10% fewer operations
        (the same values) for several ms of building; for the code that is
        compiled (:func:`build_functions`), not for the VM.
    """

    CHUNKS = (32, 64, 128, 256, 512, 1024, 2048)
    BLOCK = 16

    def __init__(self, problem: Problem, cse: bool = False):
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
        L = Layout(n=n, npar=problem.npar, mg=G.numel())
        self.L = L
        # The symbolic problem, with p renamed theta: everything else is built
        # from it on first use (a kernel whose library is cached needs none of
        # the SX functions below).
        th = ca.SX.sym("theta", L.npar)
        fx = ca.substitute(f, p, th) if L.npar else f
        Gx = ca.substitute(G, p, th) if L.npar else G
        self._sym = (x, th, fx, Gx)
        self._fg = ca.Function("lfopc_fg", [x, th], [fx, Gx])
        # What a build makes the same functions from (build_functions, recipe).
        self._src = ((x, p, f, g), problem.lbx, problem.ubx, problem.lbg, problem.ubg, tuple(problem.names))
        self.cse = bool(cse)
        self._compiled = None          # (chunk -> fold, polish) of the library in use
        self._fast = {}                # chunk -> FastCall of its fold

    # ------------------------------------------------------------ SX pieces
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
        """``(S, q) -> S``: one LFOPC step (:func:`.phases.lfopc_step` in SX)."""
        L = self.L
        S = ca.SX.sym("S", L.nstate)
        q = ca.SX.sym("q", L.nq)
        pre, post = step_parts(L)
        xx, qp = pre(S, q)
        a, G = self.penalty(xx, qp)
        out = post(S, q, a, G)
        if self.cse:
            # pre and post both hold the first part of the step (the point
            # x_{k+1}): common subexpression elimination merges the two copies.
            out = ca.cse(out)
        return ca.Function("lfopc_step", [S, q], [out])

    @cached_property
    def GJ(self):
        """``(x, p) -> (G, jac G dense, grad f)`` (polish pieces)."""
        x, th, fx, Gx = self._sym
        return ca.Function("lfopc_gj", [x, th], [Gx, ca.densify(ca.jacobian(Gx, x)), ca.gradient(fx, x)])

    @cached_property
    def _dense(self):
        """The symbol type of the polish's linear algebra: SX (every entry its own expression,
        the fastest code for the tracer's small problems) or, past :data:`SX_DENSE_LIMIT`
        operations, MX (one node per product and one linear solve), whose graph grows as the
        matrices and not as the n^2 mg products of J'WJ: the SX graph of a prescribed
        workspace's NLP (a hundred variables, hundreds of rows) took gigabytes per exchange round."""
        n, mg = self.L.n, self.L.mg
        return ca.SX if n * n * mg + n ** 3 <= SX_DENSE_LIMIT else ca.MX

    @cached_property
    def gn_dx(self):
        """Gauss-Newton step on the active rows: ``-(J'WJ)^-1 J'W (G - t)``."""
        n, mg, T = self.L.n, self.L.mg, self._dense
        Gs, Js = T.sym("G", mg), T.sym("J", mg, n)
        As, ts = T.sym("A", mg), T.sym("t", mg)
        JW = Js * ca.repmat(As, 1, n)                # diag(A) J
        return ca.Function("lfopc_gn_dx", [Gs, Js, As, ts],
                           [-_solve(ca.mtimes(JW.T, Js), ca.mtimes(JW.T, Gs - ts))])

    @cached_property
    def HL(self):
        """``(x, p, lam) -> Hessian of f + lam' G`` (dense)."""
        x, th, fx, Gx = self._sym
        lam_s = ca.SX.sym("lam", self.L.mg)
        return ca.Function("lfopc_hl", [x, th, lam_s], [ca.densify(ca.hessian(fx + ca.dot(lam_s, Gx), x)[0])])

    @cached_property
    def al_dx(self):
        """Augmented-Lagrangian Newton step ``-(H + rho J'WJ)^-1 (grad f + J' m)``, m = lam + rho c."""
        n, mg, T = self.L.n, self.L.mg, self._dense
        Js, As = T.sym("J", mg, n), T.sym("A", mg)
        gfs, Hs, ms = T.sym("gf", n), T.sym("H", n, n), T.sym("m", mg)
        JW = Js * ca.repmat(As, 1, n)
        return ca.Function("lfopc_al_dx", [gfs, Js, Hs, As, ms],
                           [-_solve(Hs + AL_RHO * ca.mtimes(JW.T, Js), gfs + ca.mtimes(Js.T, ms))])

    @cached_property
    def _kkt_pair(self):
        # Polish data: grad f, G, jac G and the Hessian of the Lagrangian
        # f + lam' G, one dense output vector each (one conversion per call):
        # [grad f; G; vec(jac G); vec(H)] (column-major).
        x, th, fx, Gx = self._sym
        lam = ca.SX.sym("lam", self.L.mg)
        H = ca.hessian(fx + ca.dot(lam, Gx), x)[0]
        gf = ca.gradient(fx, x)
        Jd = ca.densify(ca.jacobian(Gx, x))
        return (ca.Function("lfopc_kkt", [x, th, lam], [ca.vertcat(gf, Gx, ca.vec(Jd), ca.vec(ca.densify(H)))]),
                ca.Function("lfopc_kkt_gn", [x, th], [ca.vertcat(gf, Gx, ca.vec(Jd))]))

    @property
    def kkt(self):
        """``(x, p, lam) -> [grad f; G; vec J; vec H]`` (CasADi VM, built on first use)."""
        return self._kkt_pair[0]

    @property
    def kkt_gn(self):
        """``(x, p) -> [grad f; G; vec J]`` (CasADi VM, built on first use)."""
        return self._kkt_pair[1]

    # ------------------------------------------------------------ MX: polish and folds
    @cached_property
    def _mx(self):
        L = self.L
        return ca.MX.sym("S", L.nstate), ca.MX.sym("q", L.nq)

    @cached_property
    def _polish_mx(self):
        """``F(S, q) -> [S; polish]``: the compiled polish on the active set LFOPC found.

        out = [S; x_gn; G; grad f; jac G (column-major); x_al; G; grad f; jac G]:
        Gauss-Newton (used when the set pins the point) and augmented-Lagrangian
        Newton (when it does not), at their polished points.
        """
        L, n = self.L, self.L.n
        GJ, gn_dx = self.GJ, self.gn_dx
        Sm, qm = self._mx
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
        # Augmented-Lagrangian Newton on the same set, from the penalty
        # multipliers 2 mu1 (G - t) / f_scale: AL_ITER steps of Newton on
        # f + lam'c + rho/2 |c|^2, each followed by lam <- lam + rho c.
        mu1, fs = qm[L.qsl("opts")][QOPTS.index("mu1")], Sm[L.idx("fscale")]
        xa = Sm[0:n]
        Ga, Ja, gfa = GJ(xa, th_m)
        lam = 2 * mu1 / fs * A_m * qm[L.qsl("beta")] * (Ga - t_m)
        for _ in range(AL_ITER):
            mvec = lam + AL_RHO * A_m * (Ga - t_m)
            xa = xa + self.al_dx(gfa, Ja, self.HL(xa, th_m, mvec), A_m, mvec)
            Ga, Ja, gfa = GJ(xa, th_m)
            lam = lam + AL_RHO * A_m * (Ga - t_m)
        return ca.Function("lfopc_gn", [Sm, qm], [ca.vertcat(Sm, xp, Gp, gfp, ca.vec(Jp), xa, Ga, gfa, ca.vec(Ja))])

    @cached_property
    def _block(self):
        """BLOCK unrolled steps acting on Z = [S; q], skipped whole once done (one copy instead
        of BLOCK), for the folds: a fold has no mapped input, so q is not replicated per step."""
        L, step = self.L, self.step
        Sm, qm = self._mx
        # Short-circuit on done: a finished state is copied, not recomputed.
        body = ca.Function("lfopc_body", [Sm, qm], [ca.if_else(Sm[L.idx("done")], Sm, step(Sm, qm), True)])
        Z = ca.MX.sym("Z", L.nstate + L.nq)
        Sb, qb = Z[0:L.nstate], Z[L.nstate:]
        for _ in range(self.BLOCK):
            Sb = body(Sb, qb)
        blk_run = ca.Function("lfopc_block_run", [Z], [ca.vertcat(Sb, qb)])
        return ca.Function("lfopc_block", [Z], [ca.if_else(Z[L.idx("done")], Z, blk_run(Z), True)])

    def _fold(self, c):
        """``lfopc_fold_<c>(S, q) -> [S; polish]``: c steps (c / BLOCK blocks), then the polish."""
        L = self.L
        Sm, qm = self._mx
        Zc = self._block.fold(c // self.BLOCK)(ca.vertcat(Sm, qm))
        return ca.Function(f"lfopc_fold_{c}", [Sm, qm], [self._polish_mx(Zc[0:L.nstate], qm)])

    @cached_property
    def _vm_folds(self):
        return _LazyFolds(self._fold)

    @property
    def folds(self):
        """Chunk size -> ``F(S, q) -> [S; polish]`` (compiled, or VM folds built on first use)."""
        return self._vm_folds if self._compiled is None else self._compiled[0]

    @property
    def polish_fn(self):
        """``F(S, q) -> [S; polish]`` without steps (compiled or VM)."""
        return self._polish_mx if self._compiled is None else self._compiled[1]

    @property
    def regime(self) -> str:
        """``"compiled"`` once a library is in use, else ``"casadi"`` (the VM)."""
        return "casadi" if self._compiled is None else "compiled"

    # ------------------------------------------------------------ the library
    def function_names(self):
        """Names of the functions in a compiled kernel."""
        return [f"lfopc_fold_{c}" for c in self.CHUNKS] + ["lfopc_gn"]

    def functions(self):
        """The functions of a compiled kernel, by name (for code generation)."""
        fs = {name: self._fold(c) for name, c in zip(self.function_names(), self.CHUNKS)}
        fs["lfopc_gn"] = self._polish_mx
        return fs

    def use_compiled(self, fs):
        """Use the functions ``fs`` (name -> Function, :meth:`function_names`) of a library;
        None: nothing to change."""
        if fs is not None:
            self._compiled = ({c: fs[f"lfopc_fold_{c}"] for c in self.CHUNKS}, fs["lfopc_gn"])

    def key_parts(self):
        """What the compiled code is made of, besides the code of :data:`GENERATORS`: the
        problem's f and G (serialized), its layout, the chunks and the block."""
        ser = self._fg.serialize()
        return (repr((self.CHUNKS, self.BLOCK, self.L, self.bound_rows)), ser)

    def recipe(self):
        """``("module:function", kwargs)`` with which a build process makes the compiled functions
        (:func:`casws.compiled.start_build`): the problem's f and g serialized, its bounds and
        names (JSON), so that the caller constructs nothing."""
        (x, p, f, g), lbx, ubx, lbg, ubg, names = self._src
        F = ca.Function("lfopc_nlp", [x, p], [f, g])
        as_list = lambda a: [float(v) for v in np.asarray(a, float).reshape(-1)]  # noqa: E731
        return (f"{__name__}:kernel_functions",
                {"fg": F.serialize(), "lbx": as_list(lbx), "ubx": as_list(ubx), "lbg": as_list(lbg),
                 "ubg": as_list(ubg), "names": list(names)})

    def build_functions(self):
        """The functions of the compiled kernel, made here (a build the caller waits for)."""
        (x, p, f, g), lbx, ubx, lbg, ubg, names = self._src
        return build_functions(x, p, f, g, lbx, ubx, lbg, ubg, names)

    # ------------------------------------------------------------ calls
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
        q[L.qsl("beta")] = 1.0
        return q

    @cached_property
    def _jac_g_fast(self):
        return FastCall(self.GJ)

    def jac_g(self, x, p) -> np.ndarray:
        """The Jacobian of G at x (mg x n), through :attr:`GJ`'s buffer (:class:`FastCall`)."""
        _, J, _ = self._jac_g_fast(np.asarray(x, float), np.asarray(p, float))
        return J.reshape(self.L.mg, self.L.n, order="F")

    def fast_fold(self, c):
        """:attr:`folds` ``[c]`` called on numpy arrays through its buffer (:class:`FastCall`)."""
        F = self.folds[c]
        fc = self._fast.get(c)
        if fc is None or fc.f is not F:
            fc = self._fast[c] = FastCall(F)
        return fc

    def chunk_for(self, expected):
        """The smallest chunk that covers the expected number of steps; in the VM, for a problem
        past :data:`SX_DENSE_LIMIT`, at most 512 (``run_phases`` goes on in 512s there anyway):
        building the fold of 2048 steps of a prescribed workspace's NLP took 350 MB for a moment."""
        cap = 512 if self.regime != "compiled" and self._dense is ca.MX else self.CHUNKS[-1]
        for c in self.CHUNKS:
            if c >= expected:
                return min(c, cap)
        return cap


def build_functions(x, p, f, g, lbx, ubx, lbg, ubg, names):
    """The functions of the compiled kernel of the problem (x, p, f, g) with these bounds and
    names (built with common subexpression elimination)."""
    problem = SimpleNamespace(nlp={"x": x, "p": p, "f": f, "g": g}, nx=int(x.numel()), npar=int(p.numel()),
                              lbx=np.asarray(lbx, float), ubx=np.asarray(ubx, float),
                              lbg=np.asarray(lbg, float), ubg=np.asarray(ubg, float), names=tuple(names))
    return list(Kernel(problem, cse=True).functions().values())


def kernel_functions(fg, lbx, ubx, lbg, ubg, names):
    """The functions of the compiled kernel of a problem given by :meth:`Kernel.recipe` (in a
    build process)."""
    F = ca.Function.deserialize(fg)
    x, p = ca.SX.sym("x", F.size1_in(0)), ca.SX.sym("p", F.size1_in(1))
    f, g = F(x, p)
    return build_functions(x, p, f, g, lbx, ubx, lbg, ubg, names)
