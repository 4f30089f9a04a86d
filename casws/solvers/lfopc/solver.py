"""The LFOPC backend, registered as ``"lfopc"``: kernels per problem, one solve, the retry."""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..base import RawResult, Solver, register
from ...nlp import Problem
from .kernel import Kernel
from .library import KernelLibrary
from .options import LfopcOptions, default_delta
from .phases import Outcome, parameters, phase_report, row_weights, run_phases
from .polish import compiled_polish, polish, verify

__all__ = ["LfopcSolver"]


@dataclass(eq=False)
class _Entry:
    """What a solver keeps per problem: its kernel and library, and what the next solve of it
    starts from."""

    problem: weakref.ref
    kernel: Kernel
    library: KernelLibrary | None = None     # regimes "auto" and "compiled"
    solves: int = 0
    prepared: bool = False                   # announced by prepare()
    last_dt: float | None = None             # the time step phase 0 last ended with (warm_dt)
    last_iter: int | None = None             # iterations of the last run (the first chunk)

    @property
    def compile_error(self) -> str:
        return self.library.error if self.library is not None else ""


@register
class LfopcSolver(Solver):
    """Snyman's LFOPC (thesis appendix B) on CasADi-generated gradients.

    Parameters
    ----------
    options : LfopcOptions, optional
        The options (default: :class:`~.options.LfopcOptions` ``()``).
    active_tol, feas_tol
        See :class:`~casws.solvers.base.Solver`.
    **kw
        Fields of :class:`~.options.LfopcOptions` (``delta``, ``dt0``, ``m``,
        ``delta1``, ``eps_g``, ``eps_x``, ``max_iter``, ``mu0``, ``mu1``,
        ``phase2_unpinned``, ``polish``, ``polish_iter``, ``warm_dt``,
        ``f_scale``, ``retry``, ``regime``, ``background_compile``), which
        replace those of ``options``; an unknown name raises ``TypeError``.

    Notes
    -----
    :meth:`solve` takes per-call overrides of the method's options as keyword
    arguments (:data:`~.options.PER_CALL`), e.g. ``solver.solve(problem, x0,
    p, delta=0.05)``.  ``opts`` holds the solver's options.
    """

    name = "lfopc"
    #: Solves of one problem in the VM before its compilation starts (regime "auto").
    COMPILE_AFTER = 16

    def __init__(self, *, options: LfopcOptions | None = None, active_tol: float = 1e-6,
                 feas_tol: float = 1e-7, **kw):
        super().__init__(active_tol=active_tol, feas_tol=feas_tol)
        self.opts = (options or LfopcOptions()).with_options(**kw)
        self._kernels: dict = {}

    @property
    def _follow(self) -> bool:
        """Background builds: regime "auto" with ``background_compile``."""
        return self.opts.regime == "auto" and self.opts.background_compile

    # ------------------------------------------------------------ kernels
    def prepare(self, problems) -> None:
        """Say that ``problems`` will be solved many times (a trace's ray and chord problems).

        In regime "auto" their builds are queued now instead of after
        ``COMPILE_AFTER`` solves: the first one (at ``-O0``,
        :data:`~.library.QUICK`) starts when the build delay is over (a few
        seconds into the run, :mod:`casws.compiled`), or is made at ``-O1``
        for the next run if this one ends first.  Costs one queued job per
        structure; does nothing when the library is cached.
        """
        for problem in problems:
            e = self._entry(problem)
            e.prepared = True
            self._advance(e)

    def _entry(self, problem: Problem) -> _Entry:
        """The (cached) entry of ``problem``, its kernel compiled when the regime allows.

        A library in the cache is loaded at once.  Otherwise, in regime
        "auto" with ``background_compile``, the problem runs in the CasADi VM
        and a background build is queued once it has been solved
        ``COMPILE_AFTER`` times, or at once after :meth:`prepare` (a
        structure solved only a few times, such as a bifurcation least
        squares, is not worth a compiler run); the compiled functions are
        swapped in when ready (:mod:`.library`: ``-O0`` first, then
        ``-O1``).  Regime "compiled" (or ``background_compile=False``)
        compiles at ``-O1`` at once and waits.
        """
        e = self._kernels.get(id(problem))
        if e is not None and e.problem() is problem:
            return e
        self._forget_dead()
        e = _Entry(weakref.ref(problem), Kernel(problem))
        if self.opts.regime in ("auto", "compiled"):
            e.library = KernelLibrary(e.kernel)
            now = self.opts.regime == "compiled" or not self.opts.background_compile
            e.kernel.use_compiled(e.library.open(now=now, follow=self._follow))
        self._kernels[id(problem)] = e
        return e

    def _forget_dead(self) -> None:
        """Drop the entries of problems that are gone.  A kernel holds its problem's graphs and
        functions (tens of MB for a prescribed workspace's NLP), and a solver that outlives its
        problems (the exchange method builds a larger NLP every round) kept them all."""
        for key in [key for key, e in self._kernels.items() if e.problem() is None]:
            del self._kernels[key]

    def _advance(self, e: _Entry) -> None:
        """Start the background build when due; swap in a finished one."""
        if e.library is not None:
            due = self._follow and (e.prepared or e.solves >= self.COMPILE_AFTER)
            e.kernel.use_compiled(e.library.advance(start=due, follow=self._follow))

    # ------------------------------------------------------------ solve
    def call_options(self, overrides: dict) -> LfopcOptions:
        """The options of one :meth:`solve`: ``opts`` with the per-call ``overrides``."""
        return self.opts.for_call(**overrides)

    def _solve(self, problem: Problem, x0: np.ndarray, p: np.ndarray, o: LfopcOptions) -> RawResult:
        e = self._entry(problem)
        e.solves += 1
        self._advance(e)
        k = e.kernel
        if self.opts.regime == "compiled" and k.regime != "compiled":
            raise RuntimeError(f"LFOPC compilation failed: {e.compile_error}")
        regime = "python" if self.opts.regime == "python" else k.regime
        delta = default_delta(problem, p) if o.delta is None else o.delta
        q = parameters(k.L, k.q_template, p, delta, o, self._row_weights(k, x0, p))
        dt = e.last_dt if (o.warm_dt and e.last_dt) else o.dt0
        raw = self._attempt(e, x0, p, q, dt, o.f_scale, o, regime, delta)
        if not raw.converged and o.retry and raw.status != "nonfinite":
            # One retry from x0 with Snyman's initial time step and f scaled a
            # further 10 times down (a stronger penalty, 4.2.8): the first
            # trajectory may have settled in an infeasible minimum of the
            # penalty function, or may have been started with a warm time
            # step that does not suit this sub-problem.
            fs = float(raw.info.get("f_scale", 1.0))
            raw2 = self._attempt(e, x0, p, q, o.dt0, 0.1 * fs, o, regime, delta)
            raw2.iterations += raw.iterations
            raw2.n_f += raw.n_f
            raw2.n_grad += raw.n_grad
            raw2.info["retry"] = {"first_status": raw.status, "first_message": raw.message,
                                  "first_iterations": raw.iterations}
            raw = raw2
        return raw

    @staticmethod
    def _row_weights(k: Kernel, x0, p):
        """beta (:func:`.phases.row_weights`) from the Jacobian of G at x0 (1 where it is not finite)."""
        if k.L.mg == 0:
            return None
        return row_weights(k.jac_g(x0, p))

    def _attempt(self, e: _Entry, x0, p, q, dt, f_scale, o, regime, delta) -> RawResult:
        """One LFOPC run (phases -1 to 2) and its polish."""
        k = e.kernel
        expected = 1.3 * e.last_iter if e.last_iter else 512
        S, pol = run_phases(k, np.asarray(x0, float), q, dt, f_scale, regime == "python", expected)
        out = Outcome.from_state(k.L, S)
        iters = out.iterations
        e.last_iter = iters
        if o.warm_dt and out.phase >= 1 and out.dt0end > 0:
            e.last_dt = float(out.dt0end)
        has_g = k.L.mg > 0
        info = {"regime": regime, "delta": delta, **phase_report(out, o, has_g, k.names, k.is_eq)}
        if regime != "compiled" and e.compile_error:
            info["compile_error"] = e.compile_error
        n_eval = iters + (1 if f_scale == "auto" else 0)     # + the probe of grad f
        if not out.finished:
            status, message = out.stopped()
            return RawResult(x=out.x, converged=False, status=status, message=message, iterations=iters,
                             n_f=n_eval, n_grad=n_eval, info=info)
        if not o.polish:
            info["polish"] = None
            return RawResult(x=out.x, converged=True, status="converged", message="LFOPC without polish",
                             iterations=iters, n_f=n_eval, n_grad=n_eval, info=info)
        x, ok, info["polish"], nev = self._polish(k, out, pol, p, o, has_g, q[k.L.qsl("beta")])
        n_eval += nev
        return RawResult(x=x, converged=ok, status="converged" if ok else "polish_failed",
                         message=info["polish"].get("message", ""), iterations=iters, n_f=n_eval,
                         n_grad=n_eval, info=info)

    def _polish(self, k: Kernel, out: Outcome, pol, p, o, has_g, beta):
        """``(x, ok, info, evaluations)``: the compiled call's polish on LFOPC's active set
        (Gauss-Newton when it pins the point, augmented-Lagrangian Newton otherwise) if it
        passes :func:`~.polish.verify`, else the Python polish (:func:`~.polish.polish`)."""
        xg, G, gf, J = compiled_polish(k.L, pol, out.pinned)
        ok, rec = verify(k, out.x, xg, G, gf, J, out.alo, out.ahi, self.feas_tol, stationarity=not out.pinned)
        if ok:
            rec["method"] = "compiled " + ("Gauss-Newton" if out.pinned else "augmented-Lagrangian Newton")
            return xg, True, {"rounds": [rec], "message": "converged"}, 0
        mu_f = (o.mu1 if has_g else o.mu0) / max(float(out.fscale), 1e-300)
        return polish(k, out.x, p, out.alo, out.ahi, mu_f, o.polish_iter, self.feas_tol, beta)
