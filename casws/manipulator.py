"""The manipulator and its CasADi graphs: kinematics and every constraint family.

:class:`Manipulator` is the immutable, validated model that :func:`casws.model.load_model`
and :func:`casws.model.model_from_dict` build from a model file (README, "Model format").
It holds the symbolic kinematics and every constraint family as CasADi SX graphs, with
stable constraint names used everywhere later:

* leg lengths ``l1.min``, ``l1.max`` (3.5), margins in length units;
* passive joint angles ``xi1.min``, ``zeta2.max`` (3.15)-(3.16), margins in
  radians, angles in (-pi, pi] with the sign rule (3.12)/(3.14); the number
  is the leg's position in ``legs`` (1-based).  Leg interference (3.18)-(3.20)
  and singularity avoidance (3.21) are written as such joint limits;
* the Type II singularity index ``kappa.min`` (:class:`Singularity`): |kappa| >= EPS, or
  kappa >= EPS / -kappa >= EPS in one aspect, kappa dimensionless (:meth:`Manipulator.kappa_expr`);
* orientation limits ``phi.min``, ``phi.max`` (2.3).

Generalized coordinates q = [u; v; w] (2.5): u = (x, y) of the working point,
v the leg lengths, w = phi (absent when every platform joint sits at the
working point, the two-leg manipulator of Figure 1-5).

The names here are imported from :mod:`casws.model` too, as they always were.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

__all__ = ["Leg", "JointLimit", "Singularity", "Geometry", "Manipulator", "triangle_vertices", "triangle_bc",
           "can_be_singular"]


@dataclass(frozen=True)
class Leg:
    """One actuated leg: base joint (global frame) to platform joint (platform frame)."""

    name: str
    base: str
    platform: str
    min: float
    max: float
    base_xy: tuple
    platform_xy: tuple


@dataclass(frozen=True)
class Geometry:
    """The numbers the model's CasADi graphs are built from (:meth:`Manipulator.geometry`).

    With design parameters (:mod:`casws.design`) the varied entries are CasADi
    expressions of theta, the others numbers.
    """

    platform: dict          # platform joint -> (x, y), platform frame
    leg_base: tuple         # per leg, its base joint (x, y), global frame
    leg_min: tuple          # per leg
    leg_max: tuple
    limits: tuple           # per joint limit, (min, max); None for an open side
    orientation: tuple | None
    singularity: object = None     # EPS of the singularity constraint, or None without one


@dataclass(frozen=True)
class JointLimit:
    """Limits on a passive joint angle: ``xi`` at the platform, ``zeta`` at the base.

    ``min``/``max`` are None for a side that is not constrained (that side
    keeps the end of (-pi, pi]).
    """

    leg: str
    leg_index: int          # 0-based position in Manipulator.legs
    at: str                 # "platform" -> xi, "base" -> zeta
    min: float | None
    max: float | None

    @property
    def angle(self) -> str:
        """Angle name, e.g. ``xi1`` or ``zeta3``."""
        return ("xi" if self.at == "platform" else "zeta") + str(self.leg_index + 1)


@dataclass(frozen=True)
class Singularity:
    """The Type II singularity constraint ``kappa.min`` (Appendix A, (A.6)-(A.8)).

    ``sign`` None: |kappa| >= ``min`` (both aspects, the band about the singular curves
    removed); ``"positive"``: kappa >= ``min``; ``"negative"``: -kappa >= ``min`` (one aspect).
    """

    min: float
    sign: str | None = None

    @property
    def factor(self) -> int:
        """+1 or -1: the aspect's sign (0 for both aspects)."""
        return {"positive": 1, "negative": -1}.get(self.sign, 0)


def can_be_singular(n_legs: int, has_w: bool) -> bool:
    """Whether kappa is defined: a square matrix, three legs with an orientation coordinate or
    two without (the two-leg manipulator)."""
    return n_legs == (3 if has_w else 2)


def triangle_vertices(r1, r3, mu, working_point="centroid"):
    """Vertices A, B, C of a ``triangle`` platform in the platform frame.

    From r1 = |AB|, r3 = |CA| and the interior angle mu at A, the x-axis along
    A->B, the origin at ``working_point``.  The arguments may be numbers or
    CasADi symbols (design parameters, :mod:`casws.design`).
    """
    sym = any(isinstance(t, (ca.SX, ca.MX)) for t in (r1, r3, mu))
    cos, sin = (ca.cos, ca.sin) if sym else (math.cos, math.sin)
    a, b, c = (0.0, 0.0), (r1, 0.0), (r3 * cos(mu), r3 * sin(mu))
    origin = {"centroid": ((a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3), "A": a, "B": b, "C": c}[working_point]
    return {n: (pt[0] - origin[0], pt[1] - origin[1]) for n, pt in zip("ABC", (a, b, c))}


def triangle_bc(r1, r3, mu):
    """|BC| of the triangle built from r1, r3 and mu (:func:`triangle_vertices`); numbers or CasADi symbols."""
    v = triangle_vertices(r1, r3, mu, "A")
    dx, dy = v["C"][0] - v["B"][0], v["C"][1] - v["B"][1]
    sym = any(isinstance(t, (ca.SX, ca.MX)) for t in (dx, dy))
    return ca.sqrt(dx * dx + dy * dy) if sym else math.sqrt(dx * dx + dy * dy)


# ------------------------------------------------------------------ symbolics
def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _vec(pt):
    """A point as a CasADi column: DM for numbers (the graphs of a model without design
    parameters are exactly those of numbers), SX where a coordinate is an expression of theta."""
    if all(isinstance(t, (int, float)) for t in pt):
        return ca.DM(pt)
    return ca.vertcat(*pt)


def _signed_angle(a, b):
    """Signed angle from a to b in (-pi, pi]: arccos of the dot product (3.11),
    sign of the z-component of a x b (3.12); atan2 is the same angle.

    atan2 returns -pi for an anti-parallel pair whose cross product is -0.0
    (e.g. a leg hanging straight down from the base, G_U x S = -0); that
    angle is pi in (-pi, pi]."""
    ang = ca.atan2(_cross(a, b), ca.dot(a, b))
    return ca.if_else(ang <= -math.pi, math.pi, ang)


class Manipulator:
    """An immutable, validated manipulator with its CasADi graphs.

    Attributes
    ----------
    name, description, source : str
    base : dict            joint name -> (x, y), global frame
    platform : dict        joint name -> (xi, eta), platform frame (origin P)
    legs : tuple of Leg
    joint_limits : tuple of JointLimit
    orientation : (float, float) or None    limits on phi (2.3)
    has_w : bool           False when every platform joint sits at P (no phi)
    parameters : Design or None
        The declared design parameters theta (:mod:`casws.design`).
    """

    def __init__(self, *, name, description, source, base, platform, legs, joint_limits, orientation, has_w,
                 parameters=None, singularity=None):
        self.name = name
        self.description = description
        self.source = source
        self.base = dict(base)
        self.platform = dict(platform)
        self.legs = tuple(legs)
        self.joint_limits = tuple(joint_limits)
        self.orientation = orientation
        self.has_w = bool(has_w)
        self.parameters = parameters
        self.singularity = singularity
        if singularity is not None and not can_be_singular(len(self.legs), self.has_w):
            raise ValueError(f"{name}: kappa needs three legs and an orientation coordinate, or two legs without")
        self._frozen = True

    _FIELDS = ("name", "description", "source", "base", "platform", "legs", "joint_limits", "orientation", "has_w",
               "parameters", "singularity")

    def replace(self, **changes) -> "Manipulator":
        """A copy with some fields changed (every field, the families a later change adds too)."""
        return Manipulator(**{**{k: getattr(self, k) for k in self._FIELDS}, **changes})

    def with_parameters(self, parameters) -> "Manipulator":
        """The same model whose graphs also take the design parameters theta of ``parameters``
        (a :class:`casws.design.Design`: ``n``, ``keys`` and ``geometry(model, theta)``)."""
        return self.replace(parameters=parameters)

    def __setattr__(self, key, value):
        if getattr(self, "_frozen", False):
            raise AttributeError("a Manipulator is immutable")
        object.__setattr__(self, key, value)

    def __repr__(self):
        return f"Manipulator({self.name!r}, legs={len(self.legs)}, has_w={self.has_w})"

    # ------------------------------------------------------------- numbers
    @property
    def nw(self) -> int:
        """Number of intermediate coordinates (1 = phi, 0 = none)."""
        return 1 if self.has_w else 0

    @property
    def dof(self) -> int:
        """Degrees of freedom of the output plus orientation, nu + nw."""
        return 2 + self.nw

    @property
    def v_min(self) -> np.ndarray:
        return np.array([leg.min for leg in self.legs])

    @property
    def v_max(self) -> np.ndarray:
        return np.array([leg.max for leg in self.legs])

    @property
    def length_scale(self) -> float:
        """L of section 4.2.8: the mean actuator range; NLPs divide lengths by it
        so that they are of the order of radians."""
        return float(np.mean(self.v_max - self.v_min))

    @property
    def w_bar(self) -> np.ndarray:
        """Mid orientation (w_min + w_max)/2 of (2.11); 0 when phi is unlimited."""
        if not self.has_w:
            return np.zeros(0)
        return np.array([0.5 * sum(self.orientation)]) if self.orientation else np.zeros(1)

    @cached_property
    def constraint_names(self) -> tuple:
        """Names of the inequality constraints, in the order of :meth:`margin_expr`."""
        return tuple(n for n, _ in self._constraints())

    @cached_property
    def constraint_units(self) -> tuple:
        """``"length"`` or ``"angle"`` per constraint name."""
        return tuple(u for _, u in self._constraints())

    def _constraints(self):
        out = []
        for leg in self.legs:
            out += [(f"{leg.name}.min", "length"), (f"{leg.name}.max", "length")]
        for jl in self.joint_limits:
            # both ends of the arc, the open side of a one-sided limit too (the end of (-pi, pi]):
            # see margin_expr
            out += [(f"{jl.angle}.min", "angle"), (f"{jl.angle}.max", "angle")]
        if self.singularity is not None:
            out.append(("kappa.min", "index"))        # dimensionless; before phi.*, which stay last
        if self.orientation:
            out += [("phi.min", "angle"), ("phi.max", "angle")]
        return out

    # ------------------------------------------------------------ symbolic
    def symbols(self):
        """Fresh symbols ``(u, w)``: u = (x, y), w = (phi,) or empty."""
        return ca.SX.sym("u", 2), ca.SX.sym("w", self.nw)

    @cached_property
    def _geometry(self) -> Geometry:
        return Geometry(platform=dict(self.platform), leg_base=tuple(leg.base_xy for leg in self.legs),
                        leg_min=tuple(leg.min for leg in self.legs), leg_max=tuple(leg.max for leg in self.legs),
                        limits=tuple((jl.min, jl.max) for jl in self.joint_limits), orientation=self.orientation,
                        singularity=None if self.singularity is None else self.singularity.min)

    def geometry(self, theta=None) -> Geometry:
        """The numbers of the graphs; with ``theta`` (an SX of the design parameters) the varied
        ones as expressions of it (:meth:`casws.design.Design.geometry`)."""
        if theta is None:
            return self._geometry
        if self.parameters is None:
            raise ValueError(f"{self.name}: the model declares no design parameters")
        return self.parameters.geometry(self, theta)

    def _rot(self, w):
        if not self.has_w:
            return ca.SX.eye(2)
        c, s = ca.cos(w[0]), ca.sin(w[0])
        return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))

    def platform_points_expr(self, u, w, theta=None) -> dict:
        """Global positions of the platform joints, transformation (4.15)/(5.2).

        ``theta``: the design parameters (SX), for models that declare them
        (:meth:`geometry`); likewise below.
        """
        R = self._rot(w)
        return {n: u + R @ _vec(pt) for n, pt in self.geometry(theta).platform.items()}

    def leg_vectors_expr(self, u, w, theta=None) -> list:
        """Leg vectors (platform joint - base joint), global frame; S_i of (3.8) times l_i."""
        pts = self.platform_points_expr(u, w, theta)
        bases = self.geometry(theta).leg_base
        return [pts[leg.platform] - _vec(b) for leg, b in zip(self.legs, bases)]

    def ik_expr(self, u, w, theta=None):
        """Explicit inverse kinematics v(u, w), (3.6)/(4.19)/(5.6)."""
        return ca.vertcat(*[ca.norm_2(d) for d in self.leg_vectors_expr(u, w, theta)])

    def kinematic_expr(self, u, v, w):
        """Kinematic constraints Phi(u, v, w) = 0, (3.4)/(4.17)/(5.4): v_i^2 - |d_i|^2."""
        return ca.vertcat(*[v[i] ** 2 - ca.sumsqr(d) for i, d in enumerate(self.leg_vectors_expr(u, w))])

    def _normals(self, w):
        """Per leg, the platform normal N_U = R(phi) G_U (3.9) that its xi is measured from (G_U
        without an orientation coordinate)."""
        return [self._rot(w) @ ca.DM([0.0, 1.0])] * len(self.legs)          # N_U = (-sin phi, cos phi)

    def angle_expr(self, u, w, theta=None):
        """Passive joint angles (xi_1..xi_n, zeta_1..zeta_n), (3.11)-(3.14).

        xi_i is the signed angle from the platform normal N_U (3.9) to S_i,
        zeta_i from the base normal G_U = (0, 1) (3.10) to S_i.  Without an
        orientation coordinate xi is measured from G_U as well.
        """
        g_u = ca.DM([0.0, 1.0])           # G_U                          (3.10)
        n_us = self._normals(w)
        legs = self.leg_vectors_expr(u, w, theta)
        xi = [_signed_angle(n_u, d) for n_u, d in zip(n_us, legs)]      # (3.11), (3.12): scale-free in |d|
        zeta = [_signed_angle(g_u, d) for d in legs]    # (3.13), (3.14)
        return ca.vertcat(*xi), ca.vertcat(*zeta)

    def margin_expr(self, u, w, theta=None):
        """Signed margins of every inequality constraint, >= 0 when satisfied.

        Each in its own unit (length or radian), in the order of
        :attr:`constraint_names`; g(u, w; theta) with the design parameters
        ``theta`` (SX) of a model that declares them.
        """
        geo = self.geometry(theta)
        v = self.ik_expr(u, w, theta)
        out = []
        for i in range(len(self.legs)):           # (3.5)
            out += [v[i] - geo.leg_min[i], geo.leg_max[i] - v[i]]
        if self.joint_limits:
            normals = self._normals(w)
            legs = self.leg_vectors_expr(u, w, theta)
            for jl, (lo, hi) in zip(self.joint_limits, geo.limits):    # (3.15), (3.16)
                lo = -math.pi if lo is None else lo
                hi = math.pi if hi is None else hi
                # The angle measured from the middle of the arc [lo, hi]: equal to the angle of
                # (3.11)-(3.14) minus the middle inside the arc, and continuous across the branch
                # cut at +-pi, whose jump moves to the far side of the arc, where both margins are
                # negative.  So a one-sided limit's open end (the cut) is a smooth constraint.
                mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
                n = normals[jl.leg_index] if jl.at == "platform" else ca.DM([0.0, 1.0])
                cm, sm = (ca.cos(mid), ca.sin(mid)) if isinstance(mid, ca.SX) else (math.cos(mid), math.sin(mid))
                n_mid = ca.vertcat(cm * n[0] - sm * n[1], sm * n[0] + cm * n[1])      # n turned by mid
                ang = _signed_angle(n_mid, legs[jl.leg_index])
                out += [ang + half, half - ang]
        if self.singularity is not None:
            kappa = self.kappa_expr(u, w, theta)
            k = self.singularity.factor
            out.append((ca.fabs(kappa) if k == 0 else k * kappa) - geo.singularity)
        if self.orientation:                      # (2.3)
            out += [w[0] - geo.orientation[0], geo.orientation[1] - w[0]]
        return ca.vertcat(*out)

    def kappa_expr(self, u, w, theta=None):
        """The Type II singularity index kappa (dimensionless), zero exactly where det A = 0 (A.3)-(A.4).

        Row i (legs in model order) is ``[u_i^T, ((R p_i) x u_i) / rho]``: u_i the unit vector
        of leg i from its base joint to its platform joint, R p_i the platform joint relative
        to P, rho = max_i |p_i|.  kappa has the sign of ``det [e_i^T, (R p_i) x e_i]`` (e_i the
        leg vector), which is -det A: A's rows are -[e_i^T, (R p_i) x e_i] by (A.3), since
        dPhi_i/du = -2 e_i and dPhi_i/dphi = -2 (R p_i) x e_i.  Without an orientation
        coordinate (two legs), ``kappa = det [u_1^T; u_2^T]``.
        """
        legs = self.leg_vectors_expr(u, w, theta)
        units = [d / ca.norm_2(d) for d in legs]
        if not self.has_w:
            return _cross(units[0], units[1])
        geo = self.geometry(theta)
        R = self._rot(w)
        pts = [_vec(geo.platform[leg.platform]) for leg in self.legs]
        norms = [ca.norm_2(p) for p in pts]
        rho = norms[0]
        for n in norms[1:]:
            rho = ca.fmax(rho, n)
        rows = [ca.horzcat(e[0], e[1], _cross(R @ p, e) / rho) for e, p in zip(units, pts)]
        return ca.det(ca.vertcat(*rows))

    def jacobian_expr(self, u, v, w):
        """The partition Phi_q = [A | B] of (A.2)-(A.4).

        A = (1/2) dPhi/d(u, w), B = (1/2) dPhi/dv; the factor 1/2 is the one of
        (A.3), so that A is the printed (A.3) matrix for the normalized design.
        Its determinant is 4 times the expression printed as (A.6), which drops
        that constant factor; the zero set (A.7)/(A.8) is the same.
        """
        phi = self.kinematic_expr(u, v, w)
        uw = ca.vertcat(u, w)
        return 0.5 * ca.jacobian(phi, uw), 0.5 * ca.jacobian(phi, v)

    def det_a_expr(self, u, w):
        """det A, the Type II singularity measure, for any geometry (for the normalized
        design 4 x (A.6), see :meth:`jacobian_expr`)."""
        v = ca.SX.sym("v", len(self.legs))
        a, _ = self.jacobian_expr(u, v, w)
        if a.size1() != a.size2():
            return ca.SX.nan()
        return ca.det(a)    # A does not depend on v

    def collinearity_expr(self, u, w, theta=None):
        """a_i . b_i of (3.23) per leg: a_i along leg i, b_i perpendicular to the line
        from leg i's platform joint to P; zero when leg i is collinear with P."""
        pts = self.platform_points_expr(u, w, theta)
        out = []
        for leg, d in zip(self.legs, self.leg_vectors_expr(u, w, theta)):
            r = u - pts[leg.platform]                 # platform joint -> P
            b = ca.vertcat(-r[1], r[0])               # perpendicular to it
            out.append(ca.dot(d, b))
        return ca.vertcat(*out)

    # ------------------------------------------------------------ functions
    @cached_property
    def functions(self) -> dict:
        """Named CasADi Functions of the model (built once).

        ``ik(u, w) -> v``, ``kinematics(u, v, w) -> Phi``,
        ``margins(u, w) -> m``, ``angles(u, w) -> (xi, zeta)``,
        ``jacobian(u, v, w) -> (A, B)``, ``det_A(u, w) -> det``,
        ``collinearity(u, w) -> ab``, ``joints(u, w) -> pts`` (2 x n_platform).
        A model with design parameters also has ``margins_theta(u, w, theta) -> m``
        and ``margin_derivatives(u, w, theta) -> (m, m_u, m_w, m_theta)``.
        """
        u, w = self.symbols()
        v = ca.SX.sym("v", len(self.legs))
        xi, zeta = self.angle_expr(u, w)
        a, b = self.jacobian_expr(u, v, w)
        pts = self.platform_points_expr(u, w)
        F = ca.Function
        extra = {}
        if self.parameters is not None:
            # g(u, w; theta) and its derivatives for the design gradients (casws.gradient)
            th = ca.SX.sym("theta", self.parameters.n)
            m = self.margin_expr(u, w, th)
            extra = {
                "margins_theta": F("margins_theta", [u, w, th], [m], ["u", "w", "theta"], ["m"]),
                "margin_derivatives": F("margin_derivatives", [u, w, th],
                                        [m, ca.jacobian(m, u), ca.jacobian(m, w), ca.jacobian(m, th)],
                                        ["u", "w", "theta"], ["m", "m_u", "m_w", "m_theta"]),
            }
        return {**extra, 
            "ik": F("ik", [u, w], [self.ik_expr(u, w)], ["u", "w"], ["v"]),
            "kinematics": F("kinematics", [u, v, w], [self.kinematic_expr(u, v, w)], ["u", "v", "w"], ["Phi"]),
            "margins": F("margins", [u, w], [self.margin_expr(u, w)], ["u", "w"], ["m"]),
            "angles": F("angles", [u, w], [xi, zeta], ["u", "w"], ["xi", "zeta"]),
            "jacobian": F("jacobian", [u, v, w], [a, b], ["u", "v", "w"], ["A", "B"]),
            "det_A": F("det_A", [u, w], [self.det_a_expr(u, w)], ["u", "w"], ["det_A"]),
            **({} if not can_be_singular(len(self.legs), self.has_w) else
               {"kappa": F("kappa", [u, w], [self.kappa_expr(u, w)], ["u", "w"], ["kappa"])}),
            "collinearity": F("collinearity", [u, w], [self.collinearity_expr(u, w)], ["u", "w"], ["ab"]),
            "joints": F("joints", [u, w], [ca.horzcat(*pts.values())], ["u", "w"], ["pts"]),
        }

    def _uw(self, x, y, phi=0.0):
        return np.array([x, y], float), (np.array([phi], float) if self.has_w else np.zeros(0))

    def legs_at(self, x, y, phi=0.0) -> np.ndarray:
        """Leg lengths at a pose (phi ignored without orientation)."""
        return np.asarray(self.functions["ik"](*self._uw(x, y, phi))).reshape(-1)

    def margins_at(self, x, y, phi=0.0) -> dict:
        """Named margins at a pose, each in its own unit."""
        m = np.asarray(self.functions["margins"](*self._uw(x, y, phi))).reshape(-1)
        return dict(zip(self.constraint_names, (float(t) for t in m)))

    def det_a_at(self, x, y, phi=0.0) -> float:
        return float(self.functions["det_A"](*self._uw(x, y, phi)))

    def pose(self, x, y, phi=0.0, tol: float = 0.0) -> dict:
        """Legs, margins, feasibility and det A at one pose (the ``--pose`` report)."""
        legs = self.legs_at(x, y, phi)
        margins = self.margins_at(x, y, phi)
        feasible = all(m >= -tol for m in margins.values())
        out = {"legs": {leg.name: float(v) for leg, v in zip(self.legs, legs)},
               "constraints": margins, "feasible": bool(feasible), "det_A": self.det_a_at(x, y, phi)}
        if "kappa" in self.functions:
            out["kappa"] = float(self.functions["kappa"](*self._uw(x, y, phi)))
        return out

    def summary(self) -> str:
        """A human-readable summary of the model."""
        lines = [f"model: {self.name}" + (f" ({self.source})" if self.source else "")]
        if self.description:
            lines.append(f"  {self.description}")
        coords = "u = (x, y), v = (" + ", ".join(l.name for l in self.legs) + ")" + (", w = phi" if self.has_w else "")
        lines.append(f"coordinates: {coords}")
        lines.append(f"degrees of freedom: {self.dof} ({'x, y, phi' if self.has_w else 'x, y'}), "
                     f"{len(self.legs)} actuated legs")
        lines.append("base joints: " + ", ".join(f"{n} {tuple(round(c, 6) for c in p)}" for n, p in self.base.items()))
        lines.append("platform joints: " + ", ".join(f"{n} {tuple(round(c, 6) for c in p)}"
                                                     for n, p in self.platform.items()))
        lines.append("legs:")
        for leg in self.legs:
            lines.append(f"  {leg.name}: {leg.base} -> {leg.platform}, {leg.min:.6g} <= {leg.name} <= {leg.max:.6g}")
        for jl in self.joint_limits:
            lo = "-180" if jl.min is None else f"{math.degrees(jl.min):.6g}"
            hi = "180" if jl.max is None else f"{math.degrees(jl.max):.6g}"
            lines.append(f"  {jl.angle} ({jl.leg} at {jl.at}): [{lo}, {hi}] deg")
        if self.singularity is not None:
            sg = self.singularity
            what = {"positive": "kappa", "negative": "-kappa"}.get(sg.sign, "|kappa|")
            lines.append(f"singularity: {what} >= {sg.min:.6g}" + (" (one aspect)" if sg.sign else " (both aspects)"))
        if self.orientation:
            lines.append(f"orientation: [{math.degrees(self.orientation[0]):.6g}, "
                         f"{math.degrees(self.orientation[1]):.6g}] deg")
        lines.append(f"constraints ({len(self.constraint_names)}): " + ", ".join(self.constraint_names))
        lines.append(f"length scale (4.2.8): {self.length_scale:.6g}")
        return "\n".join(lines)
