"""The geometry for a prescribed workspace (Hay and Snyman's problem) as one NLP.

Minimize an objective over the design parameters theta (the total stroke, or an expression)
such that a region lies inside the chosen workspace class of the design.  The region is
represented by N points p_j, on its boundary and inside it (a void could open inside), and the
NLP's variables are theta and, for the classes where some orientation must reach each point
(maximal, inclusive), one orientation phi_j per point:

    minimize  objective(theta)
    over      theta (scaled to the box of its bounds), phi_1 .. phi_N
    s.t.      g(p_j, phi_j; theta) >= 0  for every point j and every constraint of the model,
              the user's constraints and the model's validity conditions on theta,
              MIN <= phi_j <= MAX (inclusive class).

For the constant class phi_j is PHI; for the total and dextrous classes every point must be
reached at every orientation of the range, which is represented by K orientations phi_k (at
most :data:`casws.workspaces.SPACING` apart): g(p_j, phi_k; theta) >= 0 for all j, k.  The
margins are those of the model's graphs with theta as an input (:mod:`casws.design`), lengths
divided by the length scale L (4.2.8).

The answer is verified independently: 10,000 test points of the region (a fifth on its
boundary) are tested by the exact grid membership (:func:`casws.grid.class_membership`) of the
optimized design, and their smallest margin is reported.  Where test points fail (the region's
boundary bulges out of the workspace between two of the N points, or, for total and dextrous,
between two of the K orientations), the worst of them (and their worst orientations) are added
to the NLP, which is solved again from its solution: the exchange method of semi-infinite
programming, at most ``rounds`` times.  The optimized design is traced too.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..nlp import Problem

__all__ = ["ContainResult", "contain", "region_margins"]

#: Orientation samples per point where the verification looks for the best (or worst) orientation.
DENSE_PHI = 721


@dataclass
class ContainResult:
    """The outcome of :func:`contain`.

    Attributes
    ----------
    theta : numpy.ndarray
        The optimized design.
    objective, objective_start : float
    success : bool
        The NLP converged and every test point is in the optimized design's workspace class.
    status, message : str
    verification : dict
        ``test_points``, ``inside`` (exact membership), ``smallest_margin`` (scaled: length / L,
        radians) with its constraint and point, ``traced`` (the optimized design's trace: area,
        complete, test points inside the traced boundary).
    rounds : list of dict
        Per NLP solve: points, orientations, solver status, objective, test points outside.
    """

    theta: np.ndarray
    objective: float
    objective_start: float
    success: bool
    status: str
    message: str
    verification: dict = field(default_factory=dict)
    rounds: list = field(default_factory=list)


def _orientations(model, workspace, phi, phi_range):
    """(mode, values): ``free`` (one variable per point), ``fixed`` (PHI, or none without phi) or
    ``all`` (every orientation of the list must reach every point)."""
    from ..workspaces import DEXTROUS_SAMPLES, SPACING
    if not model.has_w:
        return "fixed", [0.0]
    if workspace == "constant":
        return "fixed", [float(phi)]
    if workspace in ("maximal", "inclusive"):
        return "free", None
    if workspace == "total":
        lo, hi = phi_range
        k = max(3, math.ceil((hi - lo) / SPACING) + 1)
        return "all", list(np.linspace(lo, hi, k))
    return "all", list(-math.pi + 2 * math.pi * np.arange(DEXTROUS_SAMPLES) / DEXTROUS_SAMPLES)


def region_margins(model, pts, workspace="maximal", phi=None, phi_range=None):
    """Exact membership and the smallest scaled margin of each point in a workspace class.

    The margin is that of the best orientation (maximal, inclusive: the best of the exact
    candidates of :func:`casws.grid.feasible_phi`, or of :data:`DENSE_PHI` samples for a point
    outside), the worst one (total, dextrous), or PHI (constant); lengths / L, radians.

    Returns
    -------
    (inside, margin, name) : arrays (n,)
        ``name``: the index of the constraint that is smallest.
    """
    from ..grid import class_membership, feasible_phi, margins
    pts = np.asarray(pts, float).reshape(-1, 2)
    X, Y = pts[:, 0], pts[:, 1]
    inside = np.asarray(class_membership(model, X, Y, workspace, phi, phi_range), bool)
    scale = np.array([model.length_scale if u == "length" else 1.0 for u in model.constraint_units])[:, None]
    if not model.has_w or workspace == "constant":
        ph = np.full(len(pts), 0.0 if phi is None else float(phi))
    else:
        window = None
        if workspace in ("inclusive", "total"):
            window = tuple(phi_range)
        elif workspace == "dextrous":
            window = (-math.pi, math.pi)
        ph = feasible_phi(model, X, Y, window=window, worst=workspace in ("total", "dextrous"))
        miss = np.isnan(ph)
        if miss.any():
            lo, hi = window or (model.orientation or (-math.pi, math.pi))
            grid = np.linspace(lo, hi, DENSE_PHI)
            m = np.stack(margins(model, X[miss, None], Y[miss, None], grid[None, :])) / scale[..., None]
            low = m.min(axis=0)                                  # (n_miss, K)
            pick = low.argmin(axis=1) if workspace in ("total", "dextrous") else low.argmax(axis=1)
            ph[miss] = grid[pick]
    m = np.stack(margins(model, X, Y, ph)) / scale
    return inside, m.min(axis=0), m.argmin(axis=0), ph


def _start_phis(model, pts, workspace, phi_range):
    """A starting orientation per point for the ``free`` mode: the best of the start design."""
    return region_margins(model, pts, workspace, None, phi_range)[3]


def _problem(spec, pts, mode, phis, phi_range, start_obj):
    """The NLP of the module docstring as a :class:`~casws.nlp.Problem` (variables [x; phi_j])."""
    d, n = spec.design, len(spec.lo)
    model = d.model
    N = len(pts)
    nv = N if mode == "free" else 0
    z = ca.SX.sym("z", n + nv)
    x = z[:n]
    th = spec.lo + (spec.hi - spec.lo) * x
    L = model.length_scale
    scale = np.array([L if u == "length" else 1.0 for u in model.constraint_units])
    u, w, t = ca.SX.sym("u", 2), ca.SX.sym("w", model.nw), ca.SX.sym("t", d.n)
    G = ca.Function("margins", [u, w, t], [model.margin_expr(u, w, t) / ca.DM(scale)])
    rows, names = [], []
    orients = [None] if mode == "free" else phis
    for j, p in enumerate(pts):
        for k, ph in enumerate(orients):
            wj = (z[n + j] if mode == "free" else ca.DM([ph])) if model.has_w else ca.DM.zeros(0, 1)
            rows.append(G(ca.DM(p), wj, th))
            names += [f"{c}@p{j}" + ("" if mode == "free" else f"@phi{k}") for c in model.constraint_names]
    lbg = [0.0] * len(names)
    ubg = [np.inf] * len(names)
    for c in list(spec.constraints) + spec.validity():
        e = ca.substitute(c.expr, spec.theta, th)
        rows.append(e)
        names.append(c.name)
        lbg.append(c.lo)
        ubg.append(c.hi)
    f = ca.substitute(spec.objective.expr, spec.theta, th) / abs(start_obj)
    lbx = np.concatenate([np.zeros(n), np.full(nv, -np.inf)])
    ubx = np.concatenate([np.ones(n), np.full(nv, np.inf)])
    if mode == "free" and phi_range is not None:
        lbx[n:], ubx[n:] = phi_range
    return Problem(kind="contain", nlp={"x": z, "p": ca.SX(0, 1), "f": f, "g": ca.vertcat(*rows)},
                   lbg=np.array(lbg), ubg=np.array(ubg), names=tuple(names), index={"x": slice(0, n)},
                   lbx=lbx, ubx=ubx, meta={"lfopc_delta": 0.1})


def _worst_orientations(model, pts, phi_range):
    """Per point, the orientation of the range where its smallest margin is lowest (dense samples)."""
    from ..grid import margins
    lo, hi = phi_range
    grid = np.linspace(lo, hi, DENSE_PHI)
    scale = np.array([model.length_scale if u == "length" else 1.0 for u in model.constraint_units])
    m = np.stack(margins(model, pts[:, 0, None], pts[:, 1, None], grid[None, :])) / scale[:, None, None]
    return grid[m.min(axis=0).argmin(axis=1)]


def contain(spec, region, workspace="maximal", phi=None, phi_range=None, solver="lfopc", n_boundary=48,
            n_interior=24, rounds=8, n_test=10000, progress=None, trace_method="chord",
            trace_solver="lfopc") -> ContainResult:
    """Minimize ``spec.objective`` subject to ``region`` inside the workspace class (module docstring).

    Parameters
    ----------
    spec : casws.optimize.spec.Spec
        Objective ``stroke`` or an expression.
    region : casws.optimize.region.Region
    workspace, phi, phi_range
        The class (radians).
    solver : {"lfopc", "ipopt"}
    n_boundary, n_interior : int
        Points of the region in the first NLP.
    rounds : int
        NLP solves at most (the exchange rounds).
    n_test : int
        Test points of the verification.
    progress : callable, optional
        One line per round.

    Returns
    -------
    ContainResult
    """
    from ..solvers import get_solver
    say = progress or (lambda line: None)
    model = spec.design.model
    mode, phis = _orientations(model, workspace, phi, phi_range)
    window = {"inclusive": phi_range, "total": phi_range, "dextrous": (-math.pi, math.pi)}.get(workspace)
    obj = spec.function(spec.objective.expr, "objective")
    f0 = float(obj(spec.design.theta))
    pts = np.vstack([region.boundary(n_boundary), region.interior(n_interior)])
    test = region.test_points(n_test)
    x = (spec.design.theta - spec.lo) / (spec.hi - spec.lo)
    ph = _start_phis(model, pts, workspace, phi_range) if mode == "free" else np.zeros(0)
    backend = get_solver(solver)
    log, theta, res = [], spec.design.theta.copy(), None
    for rnd in range(rounds):
        t0 = time.perf_counter()
        prob = _problem(spec, pts, mode, phis, window if workspace == "inclusive" else None, f0)
        z0 = np.concatenate([x, np.nan_to_num(ph)])
        say(f"[casws optimize contain {rnd}] solving with {solver}: {len(pts)} points, "
            f"{len(prob.lbg)} constraints, {len(z0)} variables")
        res = backend.solve(prob, z0)
        x = np.clip(res.x[:len(x)], 0.0, 1.0)
        theta = spec.lo + (spec.hi - spec.lo) * x
        ph = res.x[len(x):]
        rec = {"round": rnd, "points": len(pts), "orientations": None if phis is None else len(phis),
               "solver": res.solver, "status": res.status, "success": bool(res.success),
               "max_violation": float(res.max_violation), "objective": float(obj(theta)),
               "seconds": time.perf_counter() - t0}
        try:
            design = spec.design.at(theta)
        except Exception as exc:             # an invalid model at the solution: nothing to verify
            rec["outside"] = None
            rec["error"] = f"invalid model: {exc}"
            log.append(rec)
            say(f"[casws optimize contain {rnd}] {res.status}: invalid design ({exc})")
            break
        inside, margin, _, _ = region_margins(design.model, test, workspace, phi, phi_range)
        rec["outside"] = int((~inside).sum())
        log.append(rec)
        say(f"[casws optimize contain {rnd}] {res.solver} {res.status}, objective {rec['objective']:.6g} "
            f"(start {f0:.6g}), {len(pts)} points, {rec['outside']} of {len(test)} test points outside "
            f"({rec['seconds']:.1f} s)")
        if inside.all() or rnd == rounds - 1:
            break
        # the exchange: the worst failing test points join the NLP (their orientations for "all")
        bad = np.flatnonzero(~inside)
        add = test[bad[np.argsort(margin[bad])[:32]]]
        pts = np.vstack([pts, add])
        if mode == "free":
            ph = np.concatenate([ph, _start_phis(design.model, add, workspace, phi_range)])
        elif mode == "all":
            phis = sorted(set(phis) | set(map(float, _worst_orientations(design.model, add, window))))
    return _verify(spec, theta, obj, f0, test, workspace, phi, phi_range, res, log, trace_method, trace_solver)


def _verify(spec, theta, obj, f0, test, workspace, phi, phi_range, res, log, trace_method, trace_solver):
    """The independent check of the answer (module docstring) and the result."""
    from .. import trace_workspace
    from ..errors import ModelError
    f = float(obj(theta))
    try:
        design = spec.design.at(theta)
    except ModelError as exc:
        return ContainResult(theta, f, f0, False, "invalid", f"the optimized design is invalid: {exc}", {}, log)
    model = design.model
    inside, margin, which, _ = region_margins(model, test, workspace, phi, phi_range)
    k = int(np.argmin(margin))
    ver = {"test_points": len(test), "inside": int(inside.sum()), "smallest_margin": float(margin[k]),
           "smallest_margin_constraint": model.constraint_names[int(which[k])],
           "smallest_margin_at": [float(test[k, 0]), float(test[k, 1])]}
    cls = {"workspace": workspace, **({"phi": phi} if phi is not None else {}),
           **({"phi_range": phi_range} if phi_range is not None else {})}
    try:
        ws = trace_workspace(model, trace_method, trace_solver, **cls)
        ver["traced"] = {"area": float(ws.area), "complete": bool(ws.complete),
                         "test_points_inside_traced_boundary": int(ws.contains(test).sum())}
    except Exception as exc:                 # the check of a trace is information, not the verdict
        ver["traced"] = {"error": f"{type(exc).__name__}: {exc}"}
    ok = bool(inside.all()) and res is not None and res.success
    if inside.all() and res is not None and res.success:
        status, msg = "converged", f"all {len(test)} test points inside; objective {f:.6g} (start {f0:.6g})"
    else:
        status = "not_verified" if not inside.all() else (res.status if res is not None else "failed")
        msg = f"{len(test) - int(inside.sum())} of {len(test)} test points outside" if not inside.all() else \
            f"the NLP did not converge ({res.status}: {res.message})"
    return ContainResult(theta, f, f0, ok, status, msg, ver, log)
