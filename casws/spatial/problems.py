"""The NLPs of a spatial plane: the chord, ray and nearest problems and the bifurcation family.

They are those of :mod:`casws.problems` in the plane's two coordinates u: the same
objectives, the same parameters first (``u0, s, sense, phi_sign`` for the ray problem,
``ub, s1, l, direction, phi_sign`` for the chord problem, ``ut`` for the nearest one),
the same rows ``ray.line``, ``ray.forward``, ``chord.circle``, followed by

* ``fixed`` (4): the pose coordinates the plane fixes, (z, roll, pitch, yaw) for a slice
  (``kind = "slice"``, u = (x, y)), (x, y, z, yaw) for the orientation plane
  (``kind = "orientation"``, u = (roll, pitch));
* ``clear_scale`` (one per interference pair, :func:`plane_problems` sets it): the factor
  of each pair's row (below);
* ``design``: every number of the model (:class:`~casws.spatial.manipulator.SpatialGeometry`,
  with L and A), so that designs of one structure share their compiled kernels.

``phi_sign`` has no effect: no pose coordinate is left to the NLP (it stays for the layout).
Decision variables ``x = u / S`` (S = L for a slice, A for the orientation plane,
:attr:`~casws.spatial.manipulator.SpatialManipulator.angle_scale`); length rows are divided
by L, angle rows are in radians.  The orientation plane's problems (not the bifurcation
family) also keep u in the plane's window of the torus (parameter ``window`` (4), roll_lo,
roll_hi, pitch_lo, pitch_hi; rows ``window.roll.min`` and so on, never active at a member:
the window's edges hold none), so that a ray does not run on to a copy of the set 2 pi
away (membership is periodic); a parameter, not a bound, so that every window shares one
kernel.

Leg interference: the exact segment distance
--------------------------------------------
A pair of legs is the row ``clear_scale * (dist - D) / L``, dist the exact distance of the
two segments (:func:`~casws.spatial.kinematics.segment_distance_sq`: the minimum of the
convex ``|w + s u - t v|^2`` over the square, in closed form).  Its zero set is the true
boundary, so a boundary point lies exactly on it.  dist is C^1 wherever the segments are
neither parallel nor touching (the minimizer (s, t) is unique and, by Danskin's theorem,
the gradient of the minimum is that of f at it) and analytic away from the curves where
the closest points pass between a joint and the inside of a leg; on those curves (s, t)
is still continuous and dist still C^1, which is what the solvers' Newton steps use.

The alternatives the issue names were built and measured
(``interference="plane"`` keeps the first):

* the segment parameters (s, t) as NLP variables with ``|X_i(s) - X_j(t)|^2 >= D^2``
  are a relaxation, not the constraint: variables say that *some* (s, t) satisfy a row,
  and the constraint must hold for *every* (s, t), so the NLP would need the inner
  problem's complementarity conditions (nonsmooth where a closest point reaches a
  joint);
* a separating plane (n, c) per pair, with rows ``n . x - c - D/2`` at the joints of one
  leg, ``c - n . x - D/2`` at those of the other and ``|n| = 1``, is exact and smooth in
  (u, n, c), and IPOPT places its boundary points where the distance formulation does
  (to 1e-9 of the plane's diameter).  But the distance changes slowly with u (0.04 mm per
  mm in the slice z = 650 of ``nategh_agheli_interference``, where both legs move nearly
  together), and a violation can be spread over the plane's variables, whose gradients
  (about |x| / L) set LFOPC's row weights: the penalty of phase 0 then held the chord's
  point so weakly that it slid around the circle to omega = 0 (the cycling of 4.2.8), and
  its chord sub-problems ran to 100,000 steps and failed, whatever the plane's
  regularization (1 to 1e6) or scale.  The distance row with its scale (below) took 120
  to 170 steps on the same sub-problems.

``clear_scale`` makes the soft row as stiff as the others: :func:`plane_problems` sets it to
``L / (S g)`` (within [1, 100]), g the pair's median gradient in u near its zero over the
plane (``casws.spatial.plane``); the row's zero set, and the row's margin over gscale, are
unchanged.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..nlp import Problem
import casws.spatial.kinematics as K     # the module, not the package (whose __init__ imports us)
from .manipulator import rows

__all__ = ["SpatialProblem", "SpatialProblems", "ray_problem", "chord_problem", "nearest_problem",
           "bifurcation_family", "plane_problems", "design_vector", "pose_of", "REG", "KINDS", "DOMAIN"]

TWO_PI = 2.0 * math.pi
KINDS = ("slice", "orientation")
#: The principal range of roll and pitch (the orientation plane's domain is a window of the
#: torus, :class:`casws.spatial.membership.OrientationMembership`; the NLPs have no bounds).
DOMAIN = ((-math.pi, math.pi), (-0.5 * math.pi, 0.5 * math.pi))
#: Weight of the separating planes' regularization (``interference="plane"``), NLP units.
REG = 1e3
#: Added to |X - Y|^2 / L^2 under the separating plane's square root (legs that meet).
_FLOOR = 1e-18


@dataclass(frozen=True, eq=False)
class SpatialProblem(Problem):
    """A :class:`~casws.nlp.Problem` whose :meth:`encode` also starts the separating planes
    (``interference="plane"``).

    Parameters
    ----------
    seed : callable or None
        ``u -> x[index["sep"]]`` at the plane's fixed values (:func:`plane_problems`).
    """

    seed: object = None

    def encode(self, u, w=None) -> np.ndarray:
        x = super().encode(u, w)
        if self.seed is not None and "sep" in self.index:
            x[self.index["sep"]] = self.seed(np.asarray(u, float).reshape(-1))
        return x


@dataclass(frozen=True)
class SpatialProblems:
    """The NLPs of one plane: ``chord``, ``ray``, ``nearest``, ``bifurcation``."""

    chord: SpatialProblem
    ray: SpatialProblem
    nearest: SpatialProblem
    bifurcation: SpatialProblem


def pose_of(kind, u, fixed) -> tuple:
    """The pose (x, y, z, roll, pitch, yaw) of a plane's point u with its fixed values."""
    if kind == "slice":
        return (u[0], u[1], fixed[0], fixed[1], fixed[2], fixed[3])
    if kind == "orientation":
        return (fixed[0], fixed[1], fixed[2], u[0], u[1], fixed[3])
    raise ValueError(f"unknown plane kind {kind!r}; known: {', '.join(KINDS)}")


def design_vector(model) -> np.ndarray:
    """The default of every problem's parameter ``design``: the model's numbers."""
    return model.geometry.vector()


@lru_cache(maxsize=None)
def _design(model):
    """``(geo, sym)``: the model's geometry whose numbers are the symbols ``sym`` (``design``)."""
    sym = ca.SX.sym("design", design_vector(model).size)
    return model.geometry.symbolic(sym), sym


@dataclass(frozen=True)
class _Vars:
    """The symbols of one problem: decision vector z, u, the pose, the separating planes (or
    none), the fixed values, the pairs' scales and the plane's scale S."""

    z: object
    u: object
    pose: tuple
    planes: tuple
    fixed: object
    cscale: object
    S: object
    window: object


def _vars(model, kind, pairs, interference):
    geo, _ = _design(model)
    S = geo.L if kind == "slice" else geo.A
    nsep = 4 * len(pairs) if interference == "plane" else 0
    z = ca.SX.sym("z", 2 + nsep)
    u = S * z[0:2]
    fixed = ca.SX.sym("fixed", 4)
    pose = pose_of(kind, [u[0], u[1]], [fixed[k] for k in range(4)])
    planes = tuple(((z[2 + 4 * k], z[3 + 4 * k], z[4 + 4 * k]), geo.L * z[5 + 4 * k]) for k in range(nsep // 4))
    cscale = ca.SX.sym("clear_scale", len(pairs) if interference == "distance" else 0)
    window = ca.SX.sym("window", 4 if kind == "orientation" else 0)
    return _Vars(z, u, pose, planes, fixed, cscale, S, window)


def _window_part(kind, v):
    """The rows that keep u in the window (orientation plane), as parts of :func:`_problem`."""
    if kind != "orientation":
        return []
    w, u = v.window, v.u
    g = ca.vertcat(u[0] - w[0], w[1] - u[0], u[1] - w[2], w[3] - u[1]) / v.S
    names = ("window.roll.min", "window.roll.max", "window.pitch.min", "window.pitch.max")
    return [(g, names, [0.0] * 4, [np.inf] * 4, [1.0] * 4)]


def _angles(kind):
    return ("roll", "pitch") if kind == "orientation" else ()


def _constraint_part(model, kind, v, pairs, interference):
    """The plane's rows, scaled (lengths / L, a pair's distance by its ``clear_scale``), as a
    part of :func:`_problem`, and the regularization of the separating planes (if any)."""
    geo, _ = _design(model)
    g, names, units = rows(model, v.pose, geo, pairs, _angles(kind), sep=v.planes if interference == "plane" else None)
    L = model.length_scale
    clears = {f"clear{i + 1}_{j + 1}": k for k, (i, j) in enumerate(pairs)}
    expr, gscale = [], []
    for gi, n, un in zip(g, names, units):
        k = clears.get(n) if interference == "distance" else None
        expr.append(gi / geo.L * (v.cscale[k] if k is not None else 1.0) if un == "length" else gi)
        gscale.append(L if un == "length" else 1.0)
    ubg = [0.0 if un == "none" else np.inf for un in units]          # |n| = 1: an equality
    reg = ca.SX(0)
    J = [K.add(v.pose[:3], K.rotate(K.rotation(*v.pose[3:], K.CASADI), p)) for p in geo.platform]
    for (i, j), (nv, c) in zip(pairs, v.planes):
        ns, cs, _ = K.separating_plane(geo.base[i], J[i], geo.base[j], J[j], K.CASADI, _FLOOR * geo.L ** 2)
        reg = reg + ca.sumsqr(ca.vertcat(*K.sub(nv, ns))) + ((c - cs) / geo.L) ** 2
    return (ca.vertcat(*expr), names, [0.0] * len(names), ubg, gscale), REG * reg


def _problem(model, kind, v, p, f, parts, pindex, pdefault, pairs, interference, meta):
    """Assemble a SpatialProblem from (expr, names, lbg, ubg, gscale) parts; p gets ``fixed``,
    ``clear_scale`` and ``design``."""
    _, sym = _design(model)
    n, m, k = p.numel(), v.cscale.numel(), v.window.numel()
    p = ca.vertcat(p, v.fixed, v.cscale, sym, v.window)
    pindex = {**pindex, "fixed": slice(n, n + 4), "clear_scale": slice(n + 4, n + 4 + m),
              "design": slice(n + 4 + m, n + 4 + m + sym.numel())}
    end = n + 4 + m + sym.numel()
    pdefault = {**pdefault, "design": design_vector(model), "clear_scale": np.ones(m)}
    if k:
        pindex["window"] = slice(end, end + k)
        pdefault["window"] = np.array([lo for lim in DOMAIN for lo in lim])
    exprs, names, lbg, ubg, gscale = zip(*parts) if parts else ((),) * 5
    flat = lambda cols: [x for col in cols for x in col]                     # noqa: E731
    index = {"u": slice(0, 2)}
    if v.planes:
        index["sep"] = slice(2, 2 + 4 * len(v.planes))
    scale = model.length_scale if kind == "slice" else model.angle_scale
    # no bounds on the angles: membership is periodic, and the tracer accepts a solution only
    # within its exact bracket (an equivalent point 2 pi away is refused there)
    lbx, ubx = np.full(v.z.numel(), -np.inf), np.full(v.z.numel(), np.inf)
    return SpatialProblem(kind=meta.pop("problem"), nlp={"x": v.z, "p": p, "f": f, "g": ca.vertcat(*exprs)},
                          lbg=np.array(flat(lbg)), ubg=np.array(flat(ubg)), names=tuple(flat(names)), index=index,
                          pindex=pindex, lbx=lbx, ubx=ubx, scale=scale, gscale=np.array(flat(gscale)),
                          pdefault=pdefault, meta={"model": model.name, "plane": kind, "pairs": tuple(pairs),
                                                   "interference": interference, **meta})


@lru_cache(maxsize=None)
def ray_problem(model, kind: str, pairs: tuple = (), interference: str = "distance") -> SpatialProblem:
    """Problem (i)/(a) in the plane: maximize ``(u - u0) . s`` (``sense = -1``: minimize) on
    the line ``cross(u - u0, s) = 0`` with ``(u - u0) . s >= 0``, as
    :func:`casws.problems.ray_problem`; ``pairs`` (0-based leg index pairs) are the
    interference pairs of the plane.  Parameters ``u0, s, sense, phi_sign, fixed,
    clear_scale, design``."""
    v = _vars(model, kind, pairs, interference)
    p = ca.SX.sym("p", 6)
    u0, s, sense = p[0:2], p[2:4], p[4]
    d = (v.u - u0) / v.S
    reach = ca.dot(d, s)
    part, reg = _constraint_part(model, kind, v, pairs, interference)
    line = d[0] * s[1] - d[1] * s[0]
    sc = model.length_scale if kind == "slice" else model.angle_scale
    parts = [part, (ca.vertcat(line, reach), ("ray.line", "ray.forward"), [0.0, 0.0], [0.0, np.inf], [sc, sc]),
             *_window_part(kind, v)]
    pindex = {"u0": slice(0, 2), "s": slice(2, 4), "sense": slice(4, 5), "phi_sign": slice(5, 6)}
    return _problem(model, kind, v, p, -sense * reach + reg, parts, pindex, {"sense": 1.0, "phi_sign": 0.0},
                    pairs, interference, {"problem": "ray"})


@lru_cache(maxsize=None)
def chord_problem(model, kind: str, pairs: tuple = (), interference: str = "distance",
                  omega_weight: float = 1.0) -> SpatialProblem:
    """Problem (b) in the plane: minimize omega (4.9) ((4.12) with ``direction = -1``) on the
    circle ``|u - u_b| = l``, as :func:`casws.problems.chord_problem`.  Parameters
    ``ub, s1, l, direction, phi_sign, fixed, clear_scale, design``."""
    v = _vars(model, kind, pairs, interference)
    p = ca.SX.sym("p", 7)
    ub, s1, chord, direction = p[0:2], p[2:4], p[4], p[5]
    d = (v.u - ub) / v.S
    lam = chord / v.S
    alpha = direction * (s1[0] * d[1] - s1[1] * d[0])
    om = ca.atan2(alpha, ca.dot(s1, d))            # (4.9) with a finite gradient where acos's is not
    omega = ca.if_else(om < 0, om + TWO_PI, om)
    part, reg = _constraint_part(model, kind, v, pairs, interference)
    circle = (ca.sumsqr(d) - lam ** 2) / (2 * lam)
    sc = model.length_scale if kind == "slice" else model.angle_scale
    parts = [part, (circle, ("chord.circle",), [0.0], [0.0], [sc]), *_window_part(kind, v)]
    pindex = {"ub": slice(0, 2), "s1": slice(2, 4), "l": slice(4, 5), "direction": slice(5, 6),
              "phi_sign": slice(6, 7)}
    return _problem(model, kind, v, p, omega_weight * omega + reg, parts, pindex, {"direction": 1.0, "phi_sign": 0.0},
                    pairs, interference, {"problem": "chord", "omega_weight": omega_weight})


@lru_cache(maxsize=None)
def nearest_problem(model, kind: str, pairs: tuple = (), interference: str = "distance") -> SpatialProblem:
    """The member of the plane nearest a target: minimize ``|u - u_t|^2 / S^2`` subject to
    every constraint of the plane.  Parameters ``ut, fixed, clear_scale, design``."""
    v = _vars(model, kind, pairs, interference)
    p = ca.SX.sym("p", 2)
    part, reg = _constraint_part(model, kind, v, pairs, interference)
    return _problem(model, kind, v, p, ca.sumsqr((v.u - p) / v.S) + reg, [part, *_window_part(kind, v)],
                    {"ut": slice(0, 2)}, {},
                    pairs, interference, {"problem": "nearest"})


@lru_cache(maxsize=None)
def bifurcation_family(model, kind: str, pairs: tuple = ()) -> SpatialProblem:
    """The least squares (3.22) of every active set of the plane as one problem:
    ``f = sum_k a_k g_k^2`` over the rows of the plane (meta ``names``: its legs, cones,
    ``pairs`` and its varying orientation limits), lengths / L, with the weights ``active`` in
    {0, 1}.  Parameters ``active, fixed, clear_scale, design``."""
    v = _vars(model, kind, pairs, "distance")
    (g, names, _, _, _), _ = _constraint_part(model, kind, v, pairs, "distance")
    p = ca.SX.sym("p", len(names))
    return _problem(model, kind, v, p, ca.dot(p, g ** 2), [], {"active": slice(0, len(names))},
                    {"active": np.zeros(len(names))}, pairs, "distance",
                    {"problem": "bifurcation", "family": True, "names": tuple(names)})


def plane_problems(model, kind, fixed, pairs=None, clear_scale=None, interference="distance",
                   window=None) -> SpatialProblems:
    """The problems of one plane: the structure's problems (built once) with the plane's
    ``fixed`` values and ``clear_scale`` (one per pair, default 1) as their defaults.

    Parameters
    ----------
    pairs : tuple, optional
        The interference pairs that can matter in the plane (default: every pair).
    window : (roll_lo, roll_hi, pitch_lo, pitch_hi), optional
        The orientation plane's window (default the principal range, :data:`DOMAIN`).
    interference : {"distance", "plane"}
        The interference rows (module docstring); with ``"plane"``,
        :meth:`SpatialProblem.encode` starts each separating plane halfway between the
        closest points.
    """
    pairs = tuple(model.pairs if pairs is None else pairs)
    fixed = np.asarray(fixed, float).reshape(4)
    scales = np.ones(len(pairs)) if clear_scale is None else np.asarray(clear_scale, float).reshape(len(pairs))
    seed = _seed(model, kind, fixed, pairs) if pairs and interference == "plane" else None

    def bind(problem):
        pd = {**problem.pdefault, "fixed": fixed}
        if window is not None and "window" in problem.pindex:
            pd["window"] = np.asarray(window, float).reshape(4)
        gs = problem.gscale.copy()
        if "clear_scale" in problem.pindex and problem.pindex["clear_scale"].stop > problem.pindex["clear_scale"].start:
            pd["clear_scale"] = scales
            for k, (i, j) in enumerate(pairs):
                name = f"clear{i + 1}_{j + 1}"
                if name in problem.names:                 # not in the bifurcation family's (no rows)
                    gs[problem.names.index(name)] /= scales[k]
        return dataclasses.replace(problem, pdefault=pd, gscale=gs, seed=seed)
    return SpatialProblems(chord=bind(chord_problem(model, kind, pairs, interference)),
                           ray=bind(ray_problem(model, kind, pairs, interference)),
                           nearest=bind(nearest_problem(model, kind, pairs, interference)),
                           bifurcation=bind(bifurcation_family(model, kind, pairs)))


def _seed(model, kind, fixed, pairs):
    """``u -> (n, c / L)`` per pair: the planes halfway between the closest points at u."""
    geo, L = model.geometry, model.length_scale

    def seed(u):
        pose = pose_of(kind, u, fixed)
        J = [K.add(pose[:3], K.rotate(K.rotation(*pose[3:], K.NUMPY), p)) for p in geo.platform]
        out = []
        for i, j in pairs:
            n, c, _ = K.separating_plane(geo.base[i], J[i], geo.base[j], J[j], K.NUMPY, _FLOOR * L * L)
            out += [float(n[0]), float(n[1]), float(n[2]), float(c) / L]
        return np.array(out)
    return seed
