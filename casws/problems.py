"""The NLPs of the optimization approach, built from a model's CasADi graphs.

Every builder returns one :class:`~casws.nlp.Problem` whose parameters p hold
everything that changes between sub-problems, so one built problem serves a
whole trace.  Decision variables are scaled as in section 4.2.8:
``x = [x_P / L, y_P / L, phi / W]`` (``[x_P / L, y_P / L]`` without
orientation), L = ``model.length_scale``; length margins are divided by L too,
angles stay in radians.  W (:func:`orientation_scale`) gives phi the lever arm
of the working point: a unit step of either moves the platform joints about L.
Without it a design whose platform is small next to its legs' strokes has a
flat direction in phi, along which LFOPC's trajectory creeps for thousands of
steps.  Use :func:`encode` / :func:`decode` (or the problem's ``index``,
``scale`` and ``wscale``) to convert.

Every number of the model (joint coordinates, leg, joint and orientation limits,
L and W) enters the graphs as an entry of the parameter ``design`` (appended to p,
default the model's values; :func:`design_vector`), not as a constant: two
designs with the same structure (legs, which joint limits, orientation limits)
then have the same graphs, so that a compiled solver kernel (LFOPC's, in the
cache of :mod:`casws.compiled`) built for one serves the other.

Builders
--------
ray_problem          Problem (i)/(a) (2.2.3, 4.2.3) and its minimizing form for voids (2.2.7)
chord_problem        Problem (b) (4.2.4) with omega (4.9) or (4.12)
radiating_problem    the least squares (2.12) for the radiating point
bifurcation_problem  the least squares (2.20), (3.22) and (3.23) for bifurcation points
nearest_problem      the feasible configuration nearest a given point (component search)
violation_problem    the nearest point where one constraint fails (the largest disc)
pi_point_problem     the least squares for a P-I point (4.2.6)
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from .nlp import Problem

__all__ = ["ray_problem", "chord_problem", "radiating_problem", "bifurcation_problem", "bifurcation_family",
           "bifurcation_weights", "nearest_problem", "violation_problem", "pi_point_problem", "crossing_family",
           "encode", "decode", "decode_u", "decode_w", "model_constraints", "design_vector", "orientation_scale"]

TWO_PI = 2.0 * np.pi
#: Bounds of the orientation scale W (:func:`orientation_scale`).  Above 16 a step of LFOPC's
#: (at most DELTA in x) turns phi by too much: seed 5551221 design 011's W of 28.6 made 627 of
#: 2,138 chord sub-problems fail, none at 16 (scripts/BENCHMARKS.md).
WSCALE_RANGE = (1.0, 16.0)


class _Numbers:
    """Every number of a model's graphs (its :class:`~casws.manipulator.Geometry`) as an entry of
    one vector, in a fixed order: platform joints (x, y; :meth:`platform_order`), leg base
    joints (x, y), leg minima,
    leg maxima, both sides of each joint limit (an open side as -pi or pi, the value
    :meth:`~casws.manipulator.Manipulator.margin_expr` gives it), EPS of the singularity
    constraint, the orientation limits.  The hook
    ``geometry(model, theta)`` of :meth:`casws.manipulator.Manipulator.with_parameters`."""

    def __init__(self, model):
        g = model.geometry()
        keys, vals = [], []
        for n in self.platform_order(model):
            pt = g.platform[n]
            keys += [f"platform.{n}.x", f"platform.{n}.y"]
            vals += list(pt)
        for leg, b in zip(model.legs, g.leg_base):
            keys += [f"{leg.name}.base.x", f"{leg.name}.base.y"]
            vals += list(b)
        keys += [f"{leg.name}.min" for leg in model.legs] + [f"{leg.name}.max" for leg in model.legs]
        vals += list(g.leg_min) + list(g.leg_max)
        for jl, sides in zip(model.joint_limits, g.limits):
            for side, v, open_end in zip(("min", "max"), sides, (-math.pi, math.pi)):
                keys.append(f"{jl.angle}.{side}")
                vals.append(open_end if v is None else v)      # an open side is the end of (-pi, pi] there

        if g.singularity is not None:
            keys.append("kappa.min")
            vals.append(g.singularity)
        if g.orientation is not None:
            keys += ["phi.min", "phi.max"]
            vals += list(g.orientation)
        self.keys, self.values = tuple(keys), np.array(vals, float)

    @property
    def n(self) -> int:
        return len(self.keys)

    @staticmethod
    def platform_order(model) -> list:
        """The platform joints in the order the legs first use them, then the others: designs
        that differ only in which joint each leg ends at (and in their names) get one graph."""
        used = list(dict.fromkeys(leg.platform for leg in model.legs))
        return used + [n for n in model.geometry().platform if n not in used]

    def geometry(self, model, theta):
        """The model's Geometry with its numbers replaced by the entries of ``theta`` (SX, n)."""
        from .manipulator import Geometry
        g, it = model.geometry(), iter(range(self.n))
        take = lambda: theta[next(it)]                                          # noqa: E731
        platform = {n: (take(), take()) for n in self.platform_order(model)}
        base = tuple((take(), take()) for _ in g.leg_base)
        lo, hi = tuple(take() for _ in g.leg_min), tuple(take() for _ in g.leg_max)
        limits = tuple((take(), take()) for _ in g.limits)
        kappa = None if g.singularity is None else take()
        orient = None if g.orientation is None else (take(), take())
        return Geometry(platform=platform, leg_base=base, leg_min=lo, leg_max=hi, limits=limits,
                        orientation=orient, singularity=kappa)


@lru_cache(maxsize=None)
def _design(model):
    """``(gm, theta, L, sym)``: the model whose graphs take its numbers as ``theta``
    (:class:`_Numbers`), those symbols, the symbol of L, and ``sym = [theta; L; W]`` (the
    parameter ``design``; W: :func:`orientation_scale`)."""
    numbers = _Numbers(model)
    sym = ca.SX.sym("design", numbers.n + 2)
    return model.with_parameters(numbers), sym[:numbers.n], sym[numbers.n], sym


def orientation_scale(model) -> float:
    """W, the unit of phi in the decision vectors (``phi = W x[2]``): L over the largest
    distance of a leg's platform joint from the working point (the lever arm through which
    phi moves the legs), within :data:`WSCALE_RANGE`; 1 without an orientation coordinate.

    A unit step in x then moves the platform joints about L whether it is a step of the
    working point or of phi (4.2.8, for phi).  Never below 1: the joint-angle and
    orientation limits are in radians, and on designs whose platform is larger than the
    legs' strokes a finer unit of phi made LFOPC take more steps (though fewer of its runs
    failed: scripts/BENCHMARKS.md)."""
    if not model.has_w:
        return 1.0
    arm = max(math.hypot(*leg.platform_xy) for leg in model.legs)
    lo, hi = WSCALE_RANGE
    return float(min(hi, max(lo, model.length_scale / arm))) if arm > 0 else hi


def design_vector(model) -> np.ndarray:
    """The default of every problem's parameter ``design``: the model's numbers, L and W
    (:class:`_Numbers`, :func:`orientation_scale`)."""
    return np.append(_Numbers(model).values, [model.length_scale, orientation_scale(model)])


def _with_design(model, p, pindex, pdefault):
    """p extended by the parameter ``design`` (the model's numbers, :func:`_design`)."""
    sym = _design(model)[3]
    n = p.numel()
    return (ca.vertcat(p, sym), {**pindex, "design": slice(n, n + sym.numel())},
            {**pdefault, "design": design_vector(model)})


def _vars(model, fixed_w=False):
    """Scaled decision symbols and the physical (u, w) they stand for.

    With ``fixed_w`` (a model with an orientation coordinate) phi is not a decision
    variable but the symbol returned last, which the builder appends to p as
    parameter ``w``: the problem at a fixed orientation (constant, total and
    dextrous workspaces, :mod:`casws.workspaces`).  Otherwise that symbol is empty.
    ``u = L z[0:2]`` and ``phi = W z[2]`` with the symbols L and W of :func:`_design`.
    """
    L, W = _design(model)[2], _design(model)[3][-1]
    fixed = bool(fixed_w and model.has_w)
    z = ca.SX.sym("z", 2 + (0 if fixed else model.nw))
    u = L * z[0:2]
    index = {"u": slice(0, 2)}
    wpar = ca.SX.sym("w", 1) if fixed else ca.SX(0, 1)
    if fixed:
        w = wpar
    elif model.has_w:
        w = W * z[2:3]
        index["w"] = slice(2, 3)
    else:
        w = ca.SX(0, 1)
    return z, u, w, index, wpar


def _with_w(p, pindex, pdefault, wpar):
    """p extended by the orientation parameter of a fixed-orientation problem (if any)."""
    if wpar.numel() == 0:
        return p, pindex, pdefault
    n = p.numel()
    return ca.vertcat(p, wpar), {**pindex, "w": slice(n, n + 1)}, {**pdefault, "w": 0.0}


def model_constraints(model, u, w, fixed_w=False):
    """Scaled margins of the model's inequality constraints and their unit factors.

    Returns ``(g, names, gscale)``: g >= 0 when satisfied, length margins
    divided by L (4.2.8), kappa's by L sum_i 1 / l_i^min (its steepness in the
    scaled u); ``gscale`` turns them back into the constraint's own unit.  The model's numbers are the symbols of :func:`_design` (parameter ``design``).
    With ``fixed_w`` the orientation limits (2.3) are left out: phi is a
    parameter there, checked by the caller, and its constant margins would only
    look active.
    """
    gm, theta, Ls, _ = _design(model)
    m = gm.margin_expr(u, w, theta)
    L = model.length_scale
    # kappa (unit "index") moves by up to about L sum_i 1 / l_i^min per unit of the scaled u
    # (casws.singularity, the slack's bound): divided by that, its rows are as steep as the
    # lengths', so that a least squares mixing them is not dominated by kappa's
    kscale = L * sum(1.0 / leg.min for leg in model.legs)
    ks = Ls * sum(1.0 / lo for lo in gm.geometry(theta).leg_min)
    unit_of = {"length": (L, Ls), "index": (kscale, ks)}
    gscale = np.array([unit_of.get(unit, (1.0, 1.0))[0] for unit in model.constraint_units])
    div = ca.vertcat(*[unit_of.get(unit, (1.0, 1.0))[1] for unit in model.constraint_units])
    g, names = m / div, model.constraint_names
    if fixed_w and model.has_w and model.orientation:
        keep = [i for i, n in enumerate(names) if not n.startswith("phi.")]
        g, names, gscale = g[keep], tuple(names[i] for i in keep), gscale[keep]
    return g, names, gscale


def encode(model, u, w=None) -> np.ndarray:
    """Physical (u, w) -> the scaled decision vector of every builder here."""
    u = np.asarray(u, float).reshape(2) / model.length_scale
    if not model.has_w:
        return u.copy()
    w = 0.0 if w is None else float(np.asarray(w, float).reshape(-1)[0])
    return np.concatenate([u, [w / orientation_scale(model)]])


def decode(model, x) -> tuple:
    """Scaled decision vector -> ``(u, phi)``; phi is None without orientation."""
    x = np.asarray(x, float).reshape(-1)
    return x[:2] * model.length_scale, (float(x[2]) * orientation_scale(model) if model.has_w else None)


def decode_u(model, x) -> np.ndarray:
    """Scaled decision vector -> u = (x_P, y_P)."""
    return decode(model, x)[0]


def decode_w(model, x):
    """Scaled decision vector -> phi (None without orientation)."""
    return decode(model, x)[1]


def _problem(model, kind, z, p, f, g_parts, index, pindex, pdefault, meta=None):
    """Assemble a Problem from (expr, names, lbg, ubg, gscale) parts; p gets the parameter
    ``design`` (:func:`_with_design`)."""
    p, pindex, pdefault = _with_design(model, p, pindex, pdefault)
    exprs, names, lbg, ubg, gscale = [], [], [], [], []
    for e, n, lo, hi, sc in g_parts:
        exprs.append(e)
        names += list(n)
        lbg += list(lo)
        ubg += list(hi)
        gscale += list(sc)
    g = ca.vertcat(*exprs) if exprs else ca.SX(0, 1)
    meta = dict(meta or {})
    meta.setdefault("model", model.name)
    return Problem(kind=kind, nlp={"x": z, "p": p, "f": f, "g": g}, lbg=np.array(lbg), ubg=np.array(ubg),
                   names=tuple(names), index=index, pindex=pindex, scale=model.length_scale,
                   wscale=orientation_scale(model) if "w" in index else 1.0, gscale=np.array(gscale),
                   pdefault=pdefault, meta=meta)


def _model_part(model, u, w, fixed_w=False):
    g, names, gscale = model_constraints(model, u, w, fixed_w)
    n = len(names)
    return (g, names, [0.0] * n, [np.inf] * n, gscale)


@lru_cache(maxsize=None)
def ray_problem(model, phi_weight: float = 1.0, fixed_w: bool = False) -> Problem:
    """Problem (i)/(a): the boundary point on the ray from u0 along s.

    maximize ``||u - u0||`` (2.2.3) on the line ``cross(u - u0, s) = 0`` with
    ``(u - u0) . s >= 0`` (the thesis's ``(x - x0)/s_x + (y - y0)/s_y`` divides
    by zero on axis-aligned rays); on that half-line ``||u - u0|| = (u - u0).s``
    for a unit s, which is smooth.  ``sense = -1`` turns it into the
    minimizing problem for voids (2.2.7).  ``phi_sign`` (0, +1, -1) adds the
    redundancy modification ``-/+ phi_weight * phi`` of (5.8).

    Parameters p: ``u0`` (2), ``s`` (2, unit), ``sense`` (default 1),
    ``phi_sign`` (default 0); with ``fixed_w`` also ``w``, the orientation (see
    :func:`_vars`; phi_sign then has no effect).
    """
    L, Ls = model.length_scale, _design(model)[2]
    z, u, w, index, wpar = _vars(model, fixed_w)
    p = ca.SX.sym("p", 6)
    u0, s, sense, phi_sign = p[0:2], p[2:4], p[4], p[5]
    d = (u - u0) / Ls
    reach = ca.dot(d, s)
    f = -sense * reach
    if "w" in index:
        f = f - phi_sign * phi_weight * w[0]            # (5.8): maximize ||u - u0|| +/- phi
    line = d[0] * s[1] - d[1] * s[0]                    # h(u, s) = 0: u on the line through u0 along s
    parts = [_model_part(model, u, w, fixed_w),
             (ca.vertcat(line, reach), ("ray.line", "ray.forward"), [0.0, 0.0], [0.0, np.inf], [L, L])]
    pindex = {"u0": slice(0, 2), "s": slice(2, 4), "sense": slice(4, 5), "phi_sign": slice(5, 6)}
    p, pindex, pdefault = _with_w(p, pindex, {"sense": 1.0, "phi_sign": 0.0}, wpar)
    return _problem(model, "ray", z, p, f, parts, index, pindex, pdefault,
                    {"phi_weight": phi_weight, "fixed_w": bool(wpar.numel())})


@lru_cache(maxsize=None)
def chord_problem(model, phi_weight: float = 1.0, omega_weight: float = 1.0, fixed_w: bool = False) -> Problem:
    """Problem (b): the next boundary point on the circle of radius l about u_b.

    minimize omega (4.9), the angle from the outward reference vector s1 to
    ``s2 = u - u_b`` (4.8) in the right-hand sense, in [0, 2 pi); with
    ``direction = -1`` omega is measured in the left-hand sense, (4.12), for
    clockwise mapping.  The circle ``|u - u_b|^2 - l^2 = 0`` is written divided
    by ``2 l L`` so that its value is close to the signed distance to the
    circle in scaled units (same zero set, better conditioned penalty).
    ``phi_sign`` adds the modification ``-/+ phi_weight * phi`` of (5.9);
    ``omega_weight`` scales the objective (4.2.8).

    Parameters p: ``ub`` (2), ``s1`` (2, unit), ``l`` (chord length),
    ``direction`` (+1 counter-clockwise, -1 clockwise; default +1),
    ``phi_sign`` (default 0); with ``fixed_w`` also ``w``, the orientation
    (see :func:`_vars`).
    """
    L, Ls = model.length_scale, _design(model)[2]
    z, u, w, index, wpar = _vars(model, fixed_w)
    p = ca.SX.sym("p", 7)
    ub, s1, chord, direction, phi_sign = p[0:2], p[2:4], p[4], p[5], p[6]
    d = (u - ub) / Ls                                      # s2 (4.8), scaled
    lam = chord / Ls
    alpha = direction * (s1[0] * d[1] - s1[1] * d[0])      # s1 x s2 = alpha z
    # (4.9): omega = acos(s1.s2/|s2|) if alpha >= 0 else 2 pi - acos(...); atan2 gives the
    # same angle with a gradient that stays finite where the acos argument reaches +-1.
    om = ca.atan2(alpha, ca.dot(s1, d))
    omega = ca.if_else(om < 0, om + TWO_PI, om)
    f = omega_weight * omega
    if "w" in index:
        f = f - phi_sign * phi_weight * w[0]               # (5.9): minimize omega +/- phi
    circle = (ca.sumsqr(d) - lam ** 2) / (2 * lam)         # h(u, l) = 0 of problem (b)
    parts = [_model_part(model, u, w, fixed_w), (circle, ("chord.circle",), [0.0], [0.0], [L])]
    pindex = {"ub": slice(0, 2), "s1": slice(2, 4), "l": slice(4, 5), "direction": slice(5, 6),
              "phi_sign": slice(6, 7)}
    p, pindex, pdefault = _with_w(p, pindex, {"direction": 1.0, "phi_sign": 0.0}, wpar)
    return _problem(model, "chord", z, p, f, parts, index, pindex, pdefault,
                    {"phi_weight": phi_weight, "omega_weight": omega_weight, "fixed_w": bool(wpar.numel())})


@lru_cache(maxsize=None)
def radiating_problem(model) -> Problem:
    """The least squares (2.12): minimize ``||v(u, w_bar) - v_bar||^2`` over u.

    v_bar = (v_min + v_max)/2 and w_bar (parameter ``w``, default the mid
    orientation of (2.11), 0 when phi is unlimited).  Decision variables are
    u / L only; residuals are divided by L.
    """
    gm, theta, Ls, _ = _design(model)
    z = ca.SX.sym("z", 2)
    u = Ls * z
    p = ca.SX.sym("p", model.nw)
    v = gm.ik_expr(u, p, theta)
    geo = gm.geometry(theta)
    vbar = ca.vertcat(*[0.5 * (lo + hi) for lo, hi in zip(geo.leg_min, geo.leg_max)])
    f = ca.sumsqr((v - vbar) / Ls)
    pindex = {"w": slice(0, model.nw)} if model.has_w else {}
    pdefault = {"w": model.w_bar} if model.has_w else {}
    return _problem(model, "radiating", z, p, f, [], {"u": slice(0, 2)}, pindex, pdefault)


def bifurcation_problem(model, active, collinear: str | None = None) -> Problem:
    """Least squares for a bifurcation point with the given active constraints.

    Three (more generally, dof) active constraints: (3.22), minimize
    ``||p(u, w) - p_ext||^2``, which is the sum of the squared margins of the
    named constraints (a margin is zero at its extreme value); for the two-leg
    manipulator this is (2.20).  Two active constraints and leg ``collinear``
    collinear with the working point: (3.23), adding ``(a_i . b_i)^2``.

    Parameters
    ----------
    active : iterable of str
        Constraint names from ``model.constraint_names`` (a tuple, list or
        set, e.g. ``SolveResult.active``).
    collinear : str, optional
        Name of the leg that stays collinear with P.
    """
    if isinstance(active, str):
        active = (active,)
    # lru_cache needs a hashable key: a list or set (unhashable) becomes a tuple, duplicates dropped
    return _bifurcation_problem(model, tuple(dict.fromkeys(active)), collinear)


@lru_cache(maxsize=None)
def _bifurcation_problem(model, active: tuple, collinear: str | None) -> Problem:
    bifurcation_weights(model, active, collinear)        # unknown names: KeyError
    gm, theta, Ls, _ = _design(model)
    z, u, w, index, _ = _vars(model)
    g, names, _ = model_constraints(model, u, w)
    idx = [names.index(n) for n in active]
    f = ca.sumsqr(g[idx]) if idx else ca.SX(0)
    if collinear is not None:
        legs = [leg.name for leg in model.legs]
        ab = gm.collinearity_expr(u, w, theta)[legs.index(collinear)]
        f = f + (ab / Ls ** 2) ** 2                         # collinearity term of (3.23)
    p = ca.SX(0, 1)
    return _problem(model, "bifurcation", z, p, f, [], index, {}, {},
                    {"active": active, "collinear": collinear})


@lru_cache(maxsize=None)
def bifurcation_family(model, fixed_w: bool = False) -> Problem:
    """Every bifurcation least squares of a model as one problem: the active set and the
    collinear leg are parameters.

    ``f = sum_k a_k g_k^2 + sum_j c_j (a_j . b_j / L^2)^2 + sum_k e_k (dg_k/dphi)^2`` with
    weights ``a`` (parameter ``active``, one per constraint of the model), ``c`` (parameter
    ``collinear``, one per leg) and, where phi is a variable, ``e`` (``envelope``, one per
    constraint: (3.23)'s condition for a lone constraint that is not a leg's) in {0, 1}: with the
    weights of
    :func:`bifurcation_weights` it is (3.22) or (3.23) exactly as
    :func:`bifurcation_problem` builds them, but one problem serves every
    active set, so that a solver builds one kernel for all the bifurcation
    points of a trace instead of one per active set.  With ``fixed_w``, at the
    orientation ``w`` (a parameter, :func:`_vars`), over the model's constraints
    without the orientation limits.
    """
    z, u, w, index, wpar = _vars(model, fixed_w)
    g, names, _ = model_constraints(model, u, w, fixed_w)
    m, nl = len(names), len(model.legs)
    free = "w" in index
    p = ca.SX.sym("p", m + nl + (m if free else 0))
    gm, theta, Ls, _ = _design(model)
    ab = gm.collinearity_expr(u, w, theta) / Ls ** 2
    f = ca.dot(p[:m], g ** 2) + ca.dot(p[m:m + nl], ab ** 2)          # (3.22), (3.23)
    pindex = {"active": slice(0, m), "collinear": slice(m, m + nl)}
    pdefault = {"active": np.zeros(m), "collinear": np.zeros(nl)}
    if free:
        # (3.23) for any lone constraint k: the envelope condition dg_k/dphi = 0 (for a leg it is
        # the collinearity above, a_i . b_i = -(1/2) d|d_i|^2/dphi); a joint limit's or kappa's corner
        gw = ca.jacobian(g, z)[:, index["w"].start] / _design(model)[3][-1]     # d/dphi = d/dz_w / W
        f = f + ca.dot(p[m + nl:], gw ** 2)
        pindex["envelope"] = slice(m + nl, 2 * m + nl)
        pdefault["envelope"] = np.zeros(m)
    p, pindex, pdefault = _with_w(p, pindex, pdefault, wpar)
    return _problem(model, "bifurcation", z, p, f, [], index, pindex, pdefault,
                    {"family": True, "names": names, "fixed_w": bool(wpar.numel())})


def bifurcation_weights(model, active, collinear: str | None = None, envelope: str | None = None,
                        names=None) -> dict:
    """The parameters of :func:`bifurcation_family` for one active set (``pack(**weights)``):
    ``collinear`` a leg, ``envelope`` a constraint whose envelope condition dg/dphi = 0 holds
    (phi free); ``names`` the family's constraints (default the model's)."""
    if isinstance(active, str):
        active = (active,)
    names, legs = tuple(model.constraint_names if names is None else names), [leg.name for leg in model.legs]
    unknown = [n for n in active if n not in names] + ([envelope] if envelope and envelope not in names else [])
    if unknown:
        raise KeyError(f"unknown constraint(s) {unknown}; known: {', '.join(names)}")
    if collinear is not None and collinear not in legs:
        raise KeyError(f"unknown leg {collinear!r}; known: {', '.join(legs)}")
    out = {"active": np.array([1.0 if n in active else 0.0 for n in names]),
           "collinear": np.array([1.0 if leg == collinear else 0.0 for leg in legs])}
    if envelope is not None:
        out["envelope"] = np.array([1.0 if n == envelope else 0.0 for n in names])
    return out


@lru_cache(maxsize=None)
def nearest_problem(model, fixed_w: bool = False) -> Problem:
    """The feasible configuration nearest a target point: minimize ``|u - u_t|^2``
    subject to every model constraint (used to find feasible configurations
    when searching for workspace components).  Parameter ``ut`` (2); with
    ``fixed_w`` also ``w`` (:func:`_vars`)."""
    z, u, w, index, wpar = _vars(model, fixed_w)
    p = ca.SX.sym("p", 2)
    f = ca.sumsqr((u - p[0:2]) / _design(model)[2])
    p, pindex, pdefault = _with_w(p, {"ut": slice(0, 2)}, {}, wpar)
    return _problem(model, "nearest", z, p, f, [_model_part(model, u, w, fixed_w)], index, pindex, pdefault)


@lru_cache(maxsize=None)
def violation_problem(model, fixed_w: bool = False) -> Problem:
    """The nearest point where one constraint fails: minimize ``|u - c|^2`` subject to
    ``g_k(u, phi) <= 0`` for the constraint k that the one-hot parameter ``select`` picks.

    The nearest point of the complement of a workspace whose members satisfy every constraint at
    one orientation (constant class: ``fixed_w``, parameter ``w``) or at every orientation of a
    window (total, dextrous: phi a variable within ``window`` = (lo, hi), rows ``window.lo``,
    ``window.hi``), for the largest disc about c (:mod:`casws.disc`).  Parameters ``c`` (2),
    ``select`` (one per constraint of :func:`model_constraints`), ``window`` (2, phi free).
    """
    z, u, w, index, wpar = _vars(model, fixed_w)
    g, names, gscale = model_constraints(model, u, w, fixed_w)
    m = len(names)
    p = ca.SX.sym("p", 2 + m + (0 if fixed_w else 2))
    f = ca.sumsqr((u - p[0:2]) / _design(model)[2])
    parts = [(-ca.dot(p[2:2 + m], g), ("violation",), [0.0], [np.inf], [1.0])]     # -g_k >= 0
    pindex, pdefault = {"c": slice(0, 2), "select": slice(2, 2 + m)}, {"select": np.zeros(m)}
    if "w" in index:
        win = p[2 + m:4 + m]
        parts.append((ca.vertcat(w[0] - win[0], win[1] - w[0]), ("window.lo", "window.hi"), [0.0, 0.0],
                      [np.inf, np.inf], [1.0, 1.0]))
        pindex["window"] = slice(2 + m, 4 + m)
        pdefault["window"] = np.array([-np.pi, np.pi])
    p, pindex, pdefault = _with_w(p, pindex, pdefault, wpar)
    return _problem(model, "violation", z, p, f, parts, index, pindex, pdefault, {"names": names})


@lru_cache(maxsize=None)
def pi_point_problem(model, active1: tuple, active2: tuple) -> Problem:
    """Least squares for a projection-intersection point (4.2.6).

    A P-I point is where two bifurcation paths cross in the x-y plane at two
    different orientations: find (u, phi1, phi2) with the constraints
    ``active1`` active at (u, phi1) and ``active2`` active at (u, phi2).
    Decision variables ``[x / L, y / L, phi1 / W, phi2 / W]``; no parameters.
    """
    if not model.has_w:
        raise ValueError("a P-I point needs an orientation coordinate")
    for n in tuple(active1) + tuple(active2):
        if n not in model.constraint_names:
            raise KeyError(f"unknown constraint {n!r}; known: {', '.join(model.constraint_names)}")
    z = ca.SX.sym("z", 4)
    u = _design(model)[2] * z[0:2]
    W = _design(model)[3][-1]
    f = ca.SX(0)
    for act, w in ((active1, W * z[2:3]), (active2, W * z[3:4])):
        g, names, _ = model_constraints(model, u, w)
        idx = [names.index(n) for n in act]
        f = f + ca.sumsqr(g[idx])
    return _problem(model, "pi_point", z, ca.SX(0, 1), f, [], {"u": slice(0, 2), "w": slice(2, 4)}, {}, {},
                    {"active1": tuple(active1), "active2": tuple(active2)})


@lru_cache(maxsize=None)
def crossing_family(model) -> Problem:
    """Least squares for the crossing of two boundary curves at two fixed orientations: the P-I
    point (4.2.6) of the fixed-orientation classes, whose boundary points each have their own
    orientation (the worst or best of the range, :mod:`casws.workspaces`).

    ``f = sum_k a_k g_k(u, w_1)^2 + sum_k b_k g_k(u, w_2)^2`` over the constraints without the
    orientation limits, with weights ``a`` (parameter ``active1``) and ``b`` (``active2``) in
    {0, 1} and orientations ``w`` (2); decision variables ``[x / L, y / L]``.  One problem
    serves every pair of active sets, as :func:`bifurcation_family` does.
    """
    if not model.has_w:
        raise ValueError("a crossing at two orientations needs an orientation coordinate")
    z = ca.SX.sym("z", 2)
    u = _design(model)[2] * z
    wp = ca.SX.sym("w", 2)
    g1, names, _ = model_constraints(model, u, wp[0:1], True)
    g2, _, _ = model_constraints(model, u, wp[1:2], True)
    m = len(names)
    p = ca.SX.sym("p", 2 * m)
    f = ca.dot(p[:m], g1 ** 2) + ca.dot(p[m:], g2 ** 2)
    pindex = {"active1": slice(0, m), "active2": slice(m, 2 * m), "w": slice(2 * m, 2 * m + 2)}
    pdefault = {"active1": np.zeros(m), "active2": np.zeros(m), "w": np.zeros(2)}
    return _problem(model, "crossing", z, ca.vertcat(p, wp), f, [], {"u": slice(0, 2)}, pindex, pdefault,
                    {"family": True, "names": names})
