"""Area maximization: a gradient-based outer loop on traced areas and their exact gradients.

The design variables are scaled to the box of their bounds, x = (theta - LO) / (HI - LO) in
[0, 1]; the objective is f(x) = -A(theta) / A0 divided by |grad f(x0)| (so that its gradient has
length 1 at the start); each constraint row (the user's and the model's validity conditions,
:meth:`Spec.validity`) is divided by the length of its gradient at the start.

* ``lfopc`` (default): Snyman and Hay's Dynamic-Q on the traced areas
  (:func:`casws.solvers.lfopc.dynamicq.minimize_q`): at each evaluated design a quadratic model
  of the area (its gradient and a BFGS Hessian from the gradients so far) is maximized by LFOPC
  on the exact constraints within a move limit, and only its maximizer is traced; the move
  limit is a trust region, judged by the gradients alone (the traced area jumps by a few 1e-5
  between neighbouring designs, its gradient does not).  It stops when the projected gradient
  is below half of :data:`KKT_TOL`.  A failed evaluation (an incomplete trace, an invalid
  model) halves the move limit and is recorded.  The leap-frog outer loop it replaces
  (``options={"outer": "leapfrog"}``: the projected phase of
  :func:`casws.solvers.lfopc.blackbox.minimize`, leap-frog steps on the feasible set) uses no
  curvature: it took 47 traces on haug_standard where IPOPT takes 19 and Dynamic-Q 10
  (scripts/BENCHMARKS.md, 2026-12-25).
* ``ipopt``: IPOPT with a limited-memory Hessian, the objective and its gradient a
  ``casadi.Callback`` on the same evaluations; a failed evaluation is NaN, which makes IPOPT's
  line search cut the step.  It is stopped at the first iterate that passes the same KKT test
  (:class:`_KKTStop`).

The solver's end point is projected onto the feasible set (a design IPOPT ends on may violate
a constraint by its tolerance), evaluated (traced) if it is new, and the design reported is the
best feasible one evaluated (:data:`FEAS_TOL`), never an infeasible one.  It is checked: the KKT
residual, the gradient of the area projected on the cone of the active constraints' normals
(:func:`casws.solvers.lfopc.blackbox.kkt`), in area per unit parameter, relative to the area;
``converged`` means the solver converged and that residual is within :data:`KKT_TOL`, else the
status is ``not_converged`` (or ``infeasible``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = ["OuterResult", "maximize_area", "LFOPC_DEFAULTS", "KKT_TOL", "FEAS_TOL"]

#: LFOPC's options for the scaled outer problem: ``outer`` ``dynamic-q`` (the default) or
#: ``leapfrog``; ``delta`` the first move limit of Dynamic-Q, or the leap-frog step limit (a tenth
#: of the box); the rest for the leap-frog loop only (a mild phase-0 penalty: the constraints are
#: scaled to unit gradients and f to a unit gradient).
LFOPC_DEFAULTS = {"outer": "dynamic-q", "delta": 0.1, "dt0": 0.5, "mu0": 10.0, "mu1": 100.0, "eps_g": 2e-4,
                  "f_scale": 1.0, "max_iter": 400, "final": "project", "penalty_phases": False}
#: A KKT point: the projected gradient of the area at most this fraction of the area per unit parameter.
KKT_TOL = 1e-3


@dataclass
class OuterResult:
    """The outcome of :func:`maximize_area`.

    Attributes
    ----------
    theta : numpy.ndarray
        The optimized design.
    best : Evaluation
        Its evaluation.
    start : Evaluation
    success : bool
        The solver converged and the design reported, the best feasible one evaluated, is a KKT
        point within :data:`KKT_TOL`.
    status, message : str
    kkt : dict
        ``projected_gradient`` (dA/dkey minus the active constraints' part), ``relative``
        (its largest entry / area), ``active`` (constraint names), ``multipliers``.
    solver : dict
        The solver's own record (phases, iterations, backoffs, IPOPT's return status).
    feasibility : dict
        ``tolerance`` (:data:`FEAS_TOL`), ``max_violation`` at the design reported, and whether
        the solver's own end point was feasible (``end_feasible``, ``end_violation``).
    """

    theta: np.ndarray
    best: object
    start: object
    success: bool
    status: str
    message: str
    kkt: dict = field(default_factory=dict)
    solver: dict = field(default_factory=dict)
    feasibility: dict = field(default_factory=dict)


@dataclass(frozen=True)
class _Scaled:
    """The problem in the box-scaled variables x."""

    lo: np.ndarray
    span: np.ndarray
    a0: float
    fs: float                  # 1 / |grad(A/A0)| at x0
    g: object                  # ca.Function x -> g (scaled rows)
    lbg: np.ndarray
    ubg: np.ndarray
    names: tuple
    GJ: object                 # ca.Function x -> (G, jac G) of the rows and the box, G = [g; x]

    def rows(self, x):
        """``(G, jac G)`` of the scaled rows and the box at x, with their bounds ``(lo, hi)``."""
        n = len(self.lo)
        G, J = self.GJ(np.asarray(x, float))
        lo, hi = np.concatenate([self.lbg, np.zeros(n)]), np.concatenate([self.ubg, np.ones(n)])
        return np.asarray(G, float).reshape(-1), np.asarray(J, float).reshape(-1, n), lo, hi

    def theta(self, x):
        return self.lo + self.span * np.asarray(x, float)

    def x(self, theta):
        return (np.asarray(theta, float) - self.lo) / self.span


def _scaled(spec, start):
    lo, span = spec.lo, spec.hi - spec.lo
    x = ca.SX.sym("x", len(lo))
    th = lo + span * x
    cons = list(spec.constraints) + spec.validity()
    exprs, lbg, ubg, names = [], [], [], []
    x0 = (spec.design.theta - lo) / span
    for c in cons:
        e = ca.substitute(c.expr, spec.theta, th)
        gn = float(np.linalg.norm(np.asarray(ca.Function("dg", [x], [ca.gradient(e, x)])(x0)).ravel()))
        if gn == 0.0:                                  # constant in the varied keys: nothing to enforce
            continue
        exprs.append(e / gn)
        lbg.append(c.lo / gn)
        ubg.append(c.hi / gn)
        names.append(c.name)
    gx = ca.vertcat(*exprs) if exprs else ca.SX(0, 1)
    g = ca.Function("outer_g", [x], [gx])
    G = ca.vertcat(gx, x)
    GJ = ca.Function("outer_GJ", [x], [G, ca.densify(ca.jacobian(G, x))])
    gx0 = -start.gradient * span / start.area
    return _Scaled(lo, span, float(start.area), 1.0 / max(float(np.linalg.norm(gx0)), 1e-300), g,
                   np.array(lbg), np.array(ubg), tuple(names), GJ)


def _objective(evaluator, S: _Scaled):
    """``x -> (f, grad f)`` or None: the scaled negative area of the traced design."""
    def fun(x):
        ev = evaluator(S.theta(x))
        if not ev.ok:
            return None
        return -ev.area / S.a0 * S.fs, -ev.gradient * S.span / S.a0 * S.fs
    return fun


def _run_lfopc(fun, S: _Scaled, x0, options, max_evaluations):
    from ..solvers.lfopc.blackbox import minimize
    from ..solvers.lfopc.dynamicq import minimize_q
    n = len(x0)
    opts = {**LFOPC_DEFAULTS, **(options or {})}
    outer = opts.pop("outer")
    flow = {k: opts.pop(k) for k in ("final", "penalty_phases") if k in opts}
    # the KKT test, in the scaled f: half of KKT_TOL (of the area per unit parameter)
    tol = 0.5 * KKT_TOL * S.span * S.fs
    common = dict(g=lambda xx: S.g(xx), lbg=S.lbg, ubg=S.ubg, names=S.names, lbx=np.zeros(n), ubx=np.ones(n),
                  max_evaluations=max_evaluations, kkt_tol=tol)
    if outer == "dynamic-q":
        r = minimize_q(fun, x0, delta=opts["delta"], **common)
    else:
        r = minimize(fun, x0, options=opts, **common, **flow)
    rec = {"name": "lfopc", "status": r.status, "message": r.message, "iterations": r.iterations,
           "evaluations": r.evaluations, "failures": r.failures, "backoffs": r.backoffs,
           "active": list(r.active), "max_violation": r.max_violation, "phases": r.info.get("phases", []),
           "phase2": r.info.get("phase2"), "projected": r.info.get("projected"), "outer": outer,
           "models": r.info.get("dynamic_q")}
    return r.x, r.status == "converged", rec


class _Area(ca.Callback):
    """f(x) for IPOPT, a Callback on the evaluations; NaN where the design cannot be evaluated."""

    def __init__(self, fun, n, name="area"):
        ca.Callback.__init__(self)
        self.fun, self.n = fun, n
        self.grad = _AreaGrad(fun, n)
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, 1)

    def eval(self, arg):
        out = self.fun(np.asarray(arg[0], float).reshape(-1))
        return [np.nan if out is None else out[0]]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        return self.grad.jac(name, inames, onames, opts)


class _AreaGrad:
    """The Jacobian Function of :class:`_Area`: ``(x, f) -> df/dx`` (1 x n), NaN where it fails."""

    def __init__(self, fun, n):
        self.fun, self.n = fun, n
        self._cb = None

    def jac(self, name, inames, onames, opts):
        fun, n = self.fun, self.n

        class Jac(ca.Callback):
            def __init__(self):
                ca.Callback.__init__(self)
                self.construct(name, {**opts, "enable_fd": False})

            def get_n_in(self):
                return 2

            def get_n_out(self):
                return 1

            def get_sparsity_in(self, i):
                return ca.Sparsity.dense(n, 1) if i == 0 else ca.Sparsity.dense(1, 1)

            def get_sparsity_out(self, i):
                return ca.Sparsity.dense(1, n)

            def eval(self, arg):
                out = fun(np.asarray(arg[0], float).reshape(-1))
                return [np.full((1, n), np.nan) if out is None else np.asarray(out[1], float).reshape(1, n)]
        self._cb = Jac()            # kept alive: CasADi holds a raw pointer
        return self._cb


class _KKTStop(ca.Callback):
    """IPOPT's iteration callback: stop (``User_Requested_Stop``) at the first iterate that is a
    KKT point by the test LFOPC stops on (:func:`_run_lfopc`'s tolerance, on the projected
    gradient of the evaluation there).  IPOPT's own test, on its barrier problem, is not met
    where the traced area jumps by a few 1e-5 between neighbouring designs: on merlet_M3_centroid
    its line search then wandered about the optimum until the evaluation cap (150 traces)."""

    def __init__(self, S: _Scaled, done: dict, tol, ng):
        ca.Callback.__init__(self)
        self.S, self.done, self.tol, self.ng, self.met = S, done, tol, ng, False
        self.construct("outer_kkt_stop", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        n, name = len(self.S.lo), ca.nlpsol_out(i)
        size = {"f": 1, "x": n, "lam_x": n, "g": self.ng, "lam_g": self.ng}.get(name)
        return ca.Sparsity.dense(size, 1) if size is not None else ca.Sparsity(0, 0)

    def eval(self, arg):
        from ..solvers.lfopc.projected import kkt
        x = np.asarray(arg[0], float).reshape(-1)
        out = self.done.get(x.tobytes())
        if out is None or _violation(self.S, x) > FEAS_TOL:
            return [0]
        G, J, lo, hi = self.S.rows(x)
        self.met = bool(np.all(np.abs(kkt(out[1], G, J, lo, hi, tol=1e-6)["residual"]) <= self.tol))
        return [1 if self.met else 0]


def _run_ipopt(fun, S: _Scaled, x0, options, max_evaluations):
    """IPOPT (limited-memory quasi-Newton) on the evaluations, stopped at the first iterate that
    passes the KKT test of LFOPC (:class:`_KKTStop`).  Its ``max_iter`` does not bound the
    evaluations (a line search that meets untraceable designs backs off many times), so past
    ``max_evaluations`` distinct designs the callbacks answer NaN without tracing (a failed
    evaluation to IPOPT, which then stops within its iterations): the status is then
    ``evaluation budget exhausted``, and the caller reports the best design evaluated."""
    n = len(x0)
    done, hit = {}, []

    def capped(x):
        key = np.asarray(x, float).tobytes()
        if key not in done and len(done) >= max_evaluations:
            hit.append(True)
            return None
        if key not in done:
            done[key] = fun(x)
        return done[key]
    f = _Area(capped, n)
    x = ca.MX.sym("x", n)
    stop = _KKTStop(S, done, 0.5 * KKT_TOL * S.span * S.fs, len(S.lbg))
    opts = {"print_time": False, "iteration_callback": stop,
            "ipopt": {"print_level": 0, "sb": "yes", "hessian_approximation": "limited-memory",
                      "tol": 1e-6, "acceptable_tol": 1e-4, "acceptable_iter": 2,
                      "max_iter": max(5, max_evaluations // 2), **(options or {})}}
    solver = ca.nlpsol("outer", "ipopt", {"x": x, "f": f(x), "g": S.g(x)}, opts)
    r = solver(x0=x0, lbx=np.zeros(n), ubx=np.ones(n), lbg=S.lbg, ubg=S.ubg)
    if stop.met:
        return np.asarray(r["x"], float).reshape(-1), True, {
            "name": "ipopt", "status": "kkt_point", "success": True,
            "message": "stopped at an iterate that passes the KKT test (IPOPT: User_Requested_Stop)",
            "iterations": int(solver.stats().get("iter_count", 0))}
    if hit:
        return np.asarray(r["x"], float).reshape(-1), False, {
            "name": "ipopt", "status": "evaluation budget exhausted", "success": False,
            "message": f"{max_evaluations} workspace evaluations", "iterations": int(solver.stats().get("iter_count", 0))}
    st = solver.stats()
    rec = {"name": "ipopt", "status": st.get("return_status", ""), "iterations": int(st.get("iter_count", 0)),
           "success": bool(st.get("success", False))}
    return np.asarray(r["x"], float).reshape(-1), rec["success"], rec


def _kkt(spec, S: _Scaled, ev):
    """The KKT residual of the area (maximized) at an evaluated design, in theta units."""
    from ..solvers.lfopc.blackbox import kkt
    G, J, lo, hi = S.rows(S.x(ev.theta))
    grad_x = -ev.gradient * S.span                       # minimize -A: d(-A)/dx
    res = kkt(grad_x, G, J, lo, hi, tol=1e-6)
    proj = -res["residual"] / S.span                      # back to dA/dtheta units
    act = [S.names[i] if i < len(S.names) else f"{spec.keys[i - len(S.names)]} at "
           f"{'LO' if G[i] - lo[i] <= 1e-6 else 'HI'}" for i in res["active"]]
    return {"projected_gradient": dict(zip(spec.keys, map(float, proj))),
            "relative": float(np.max(np.abs(proj)) / abs(ev.area)), "tolerance": KKT_TOL, "active": act,
            "multipliers": [float(m) for m in res["multipliers"]]}


def maximize_area(spec, evaluator, solver="lfopc", options=None, max_evaluations=150) -> OuterResult:
    """Maximize the traced area over the design parameters of ``spec``.

    Parameters
    ----------
    spec : casws.optimize.spec.Spec
        With ``objective.kind == "area"``.
    evaluator : casws.optimize.evaluate.Evaluator
    solver : {"lfopc", "ipopt"}
    options : dict, optional
        LFOPC options (:data:`LFOPC_DEFAULTS`) or IPOPT options.
    max_evaluations : int
        Workspace evaluations at most (each a trace).

    Returns
    -------
    OuterResult

    Raises
    ------
    RuntimeError
        When the starting design cannot be evaluated.
    """
    start = evaluator(spec.design.theta)
    if not start.ok:
        raise RuntimeError(f"the starting design cannot be evaluated: {start.message}")
    S = _scaled(spec, start)
    fun = _objective(evaluator, S)
    x0 = S.x(spec.design.theta)
    run = _run_lfopc if solver == "lfopc" else _run_ipopt
    x, converged, rec = run(fun, S, x0, options, max_evaluations)
    end = evaluator(S.theta(_project(S, x)))
    return _report(spec, S, evaluator, start, end, converged, rec)


def _report(spec, S: _Scaled, evaluator, start, end, converged, rec) -> OuterResult:
    """The outcome: the best feasible design evaluated (never an infeasible one), its KKT residual,
    and the status (``converged``: the solver converged and the design reported is a KKT point
    within :data:`KKT_TOL`; ``not_converged``; ``infeasible``: no feasible design was evaluated)."""
    good = [e for e in evaluator.history if e.ok and _feasible(S, S.x(e.theta))]
    feas = {"tolerance": FEAS_TOL, "end_feasible": bool(end.ok and _feasible(S, S.x(end.theta))),
            "end_violation": _violation(S, S.x(end.theta))}
    if not good:
        return OuterResult(theta=start.theta, best=start, start=start, success=False, status="infeasible",
                           message="no feasible design was evaluated (constraints within "
                           f"{FEAS_TOL:g} of the box)", solver=rec, feasibility=feas)
    best = max(good, key=lambda e: e.area)
    feas["max_violation"] = _violation(S, S.x(best.theta))
    kkt = _kkt(spec, S, best)
    ok = bool(converged and kkt["relative"] <= KKT_TOL)
    what = (f"KKT residual {kkt['relative']:.2e} of the area per unit parameter (tolerance {KKT_TOL:g}) at the "
            f"best feasible design (evaluation {best.index})")
    if ok:
        return OuterResult(best.theta, best, start, True, "converged", what, kkt, rec, feas)
    why = rec.get("status") or "failed"
    if converged:
        why = "the solver converged, but not to a KKT point within the tolerance"
    elif rec.get("message"):
        why = f"{why}: {rec['message']}"
    return OuterResult(best.theta, best, start, False, "not_converged", f"not converged ({why}); {what}", kkt,
                       rec, feas)


#: A feasible design: every constraint row (scaled to a unit gradient in the box-scaled variables)
#: and every bound within this of its bound, in units of the box.
FEAS_TOL = 1e-7


def _violation(S: _Scaled, x) -> float:
    """The largest violation of the scaled rows and the box at x."""
    g = np.asarray(S.g(x), float).reshape(-1)
    return float(max(np.max(S.lbg - g, initial=0.0), np.max(g - S.ubg, initial=0.0), np.max(-x, initial=0.0),
                     np.max(x - 1, initial=0.0), 0.0))


def _project(S: _Scaled, x):
    """x projected onto the feasible set (:func:`casws.solvers.lfopc.projected.project` on the rows
    and the box), x itself when it is feasible."""
    from ..solvers.lfopc.projected import project
    _, _, lo, hi = S.rows(x)
    xp, _ = project(lambda xx: S.rows(xx)[:2], np.asarray(x, float), lo, hi)
    return xp


def _feasible(S: _Scaled, x, tol=FEAS_TOL) -> bool:
    return _violation(S, x) <= tol
