"""The spatial manipulator and its CasADi graphs of the pose (x, y, z, roll, pitch, yaw).

:class:`SpatialManipulator` is the immutable, validated model that
:func:`casws.spatial.model.spatial_model_from_dict` builds.  Its constraint names:

* leg lengths ``l1.min``, ``l1.max``: ``|d_i| - l_min``, ``l_max - |d_i|`` (length), d_i the
  leg vector from the base joint to the platform joint;
* joint cones ``cone<k>.base``, ``cone<k>.platform`` (k: the leg's 1-based position):
  ``max - angle(d_i, a)`` (angle), a the cone's axis (a platform axis turned by R);
* leg interference ``clear<i>_<j>`` (i < j, 1-based): the distance between the two legs'
  segments minus the leg diameter D (length);
* orientation limits ``roll.min``, ``roll.max``, ``pitch.*``, ``yaw.*`` (angle), those given.

:func:`margins` gives these exact margins; :func:`rows` the rows the NLPs impose instead,
with the same zero sets (:mod:`casws.spatial.problems`): a cone as
``(cos angle - cos max) / sin max`` (smooth where the leg is along the axis), an interference
pair as its distance minus D or as a separating plane.  Both are written once against an operations table
(:mod:`casws.spatial.kinematics`), so the numpy membership evaluates the same lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType

import casadi as ca
import numpy as np

import casws.spatial.kinematics as K     # the module, not the package (whose __init__ imports us)

__all__ = ["SpatialLeg", "ConeLimit", "SpatialGeometry", "SpatialManipulator", "margins", "rows",
           "joint_positions", "leg_vectors", "POSE", "ANGLES"]

#: The pose coordinates, in the order of every graph's input ``pose``.
POSE = ("x", "y", "z", "roll", "pitch", "yaw")
ANGLES = ("roll", "pitch", "yaw")


@dataclass(frozen=True)
class SpatialLeg:
    """One actuated leg: base joint (global frame) to platform joint (platform frame)."""

    name: str
    base: str
    platform: str
    min: float
    max: float
    base_xyz: tuple
    platform_xyz: tuple


@dataclass(frozen=True)
class ConeLimit:
    """The angle between leg ``leg`` (base joint to platform joint) and ``axis`` (a unit vector;
    at the platform in the platform frame) is at most ``max`` (radians, in (0, pi))."""

    leg: str
    leg_index: int          # 0-based position in SpatialManipulator.legs
    at: str                 # "base" or "platform"
    axis: tuple
    max: float

    @property
    def name(self) -> str:
        return f"cone{self.leg_index + 1}.{self.at}"


@dataclass(frozen=True)
class SpatialGeometry:
    """Every number of the graphs, as floats or as CasADi symbols (the parameter ``design`` of
    :mod:`casws.spatial.problems`), in the order of :meth:`vector`."""

    base: tuple             # per leg, its base joint (x, y, z)
    platform: tuple         # per leg, its platform joint (platform frame)
    lmin: tuple
    lmax: tuple
    cone_axis: tuple        # per cone, the unit axis
    cone_max: tuple
    diameter: object        # D, or 0.0 without interference
    orientation: tuple      # per limited angle (ANGLES order), (min, max)
    L: object               # the length scale
    A: object               # the angle scale

    def vector(self) -> np.ndarray:
        """The numbers, flat: joints, lengths, cones, D, orientation limits, L, A."""
        out = [c for pt in self.base + self.platform for c in pt] + list(self.lmin) + list(self.lmax)
        out += [c for ax in self.cone_axis for c in ax] + list(self.cone_max) + [self.diameter]
        out += [c for lim in self.orientation for c in lim] + [self.L, self.A]
        return np.array(out, float)

    def symbolic(self, sym) -> "SpatialGeometry":
        """This geometry's layout with the entries of ``sym`` (SX, as long as :meth:`vector`)."""
        it = iter(range(sym.numel()))
        take = lambda: sym[next(it)]                                           # noqa: E731
        tup = lambda rows, k: tuple(tuple(take() for _ in range(k)) for _ in rows)  # noqa: E731
        base, platform = tup(self.base, 3), tup(self.platform, 3)
        lmin, lmax = tuple(take() for _ in self.lmin), tuple(take() for _ in self.lmax)
        axis, cmax = tup(self.cone_axis, 3), tuple(take() for _ in self.cone_max)
        d = take()
        orient = tup(self.orientation, 2)
        return SpatialGeometry(base, platform, lmin, lmax, axis, cmax, d, orient, take(), take())


# ------------------------------------------------------------------ the graphs
def joint_positions(model, pose, geo, ops):
    """Per leg, its platform joint P + R p_i in the global frame (3-tuples) and R."""
    R = K.rotation(pose[3], pose[4], pose[5], ops)
    P = (pose[0], pose[1], pose[2])
    return [K.add(P, K.rotate(R, p)) for p in geo.platform], R


def leg_vectors(model, pose, geo, ops):
    """Per leg, d_i = platform joint - base joint; the platform joints; R."""
    J, R = joint_positions(model, pose, geo, ops)
    return [K.sub(j, b) for j, b in zip(J, geo.base)], J, R


def _cone_axes(model, geo, R):
    """Per cone, its axis in the global frame (a platform axis turned by R)."""
    return [K.rotate(R, a) if c.at == "platform" else a for c, a in zip(model.cones, geo.cone_axis)]


def margins(model, pose, geo, ops) -> list:
    """The exact signed margins of :attr:`SpatialManipulator.constraint_names`, each in its own
    unit, >= 0 when satisfied; elements of the pose's shape (numpy) or SX (CasADi)."""
    d, J, R = leg_vectors(model, pose, geo, ops)
    out = []
    lengths = [K.norm(di, ops) for di in d]
    for v, lo, hi in zip(lengths, geo.lmin, geo.lmax):
        out += [v - lo, hi - v]
    for c, a, cmax in zip(model.cones, _cone_axes(model, geo, R), geo.cone_max):
        di = d[c.leg_index]
        out.append(cmax - ops.atan2(K.norm(K.cross(a, di), ops), K.dot(a, di)))
    for i, j in model.pairs:
        f, _, _ = K.segment_distance_sq(geo.base[i], J[i], geo.base[j], J[j], ops)
        out.append(ops.sqrt(f) - geo.diameter)
    for (lo, hi), name in zip(geo.orientation, model.orientation):
        w = pose[3 + ANGLES.index(name)]
        out += [w - lo, hi - w]
    return out


def rows(model, pose, geo, pairs, angles=ANGLES, ops=K.CASADI, sep=None):
    """The NLP rows, >= 0 when satisfied, with their names and units (unscaled).

    Legs as :func:`margins`; a cone as ``(a . d / |d| - cos max) / sin max`` (its zero set is
    the cone, its value max - angle to first order there, and it is smooth where d is along
    the axis, where the angle is not); a pair ``(i, j)`` of ``pairs`` as its exact segment
    distance minus D (``clear<i>_<j>``, as :func:`margins`), or, given its separating plane
    ``sep[k] = (n, c)``, as ``n . x - c - D/2`` at both joints of leg i (rows
    ``clear<i>_<j>.b<i>``, ``.p<i>``), ``c - n . x - D/2`` at those of leg j, and
    ``(1 - |n|^2) / 2`` (``.n``, unit ``"none"``: an equality, |n| = 1); orientation limits of
    ``angles`` only.
    """
    d, J, R = leg_vectors(model, pose, geo, ops)
    g, names, units = [], [], []
    for leg, di, lo, hi in zip(model.legs, d, geo.lmin, geo.lmax):
        v = K.norm(di, ops)
        g += [v - lo, hi - v]
        names += [f"{leg.name}.min", f"{leg.name}.max"]
        units += ["length", "length"]
    for c, a, cmax in zip(model.cones, _cone_axes(model, geo, R), geo.cone_max):
        di = d[c.leg_index]
        g.append((K.dot(a, di) / K.norm(di, ops) - ops.cos(cmax)) / ops.sin(cmax))
        names.append(c.name)
        units.append("angle")
    half = 0.5 * geo.diameter
    for k, (i, j) in enumerate(pairs):
        tag = f"clear{i + 1}_{j + 1}"
        if sep is None:
            f, _, _ = K.segment_distance_sq(geo.base[i], J[i], geo.base[j], J[j], ops)
            g.append(ops.sqrt(f) - geo.diameter)
            names.append(tag)
            units.append("length")
            continue
        n, cc = sep[k]
        g += [K.dot(n, geo.base[i]) - cc - half, K.dot(n, J[i]) - cc - half,
              cc - K.dot(n, geo.base[j]) - half, cc - K.dot(n, J[j]) - half, 0.5 * (1.0 - K.dot(n, n))]
        names += [f"{tag}.b{i + 1}", f"{tag}.p{i + 1}", f"{tag}.b{j + 1}", f"{tag}.p{j + 1}", f"{tag}.n"]
        units += ["length"] * 4 + ["none"]
    for (lo, hi), name in zip(geo.orientation, model.orientation):
        if name in angles:
            w = pose[3 + ANGLES.index(name)]
            g += [w - lo, hi - w]
            names += [f"{name}.min", f"{name}.max"]
            units += ["angle", "angle"]
    return g, names, units


def row_constraint(row: str) -> str:
    """The constraint a row of :func:`rows` belongs to: ``clear1_2.b1`` -> ``clear1_2``."""
    return row.split(".")[0] if row.startswith("clear") else row


# ------------------------------------------------------------------ the model
@dataclass(frozen=True, eq=False)
class SpatialManipulator:
    """An immutable, validated spatial platform with its CasADi graphs.

    Attributes
    ----------
    name, description, source : str
    base : dict              joint name -> (x, y, z), global frame, z up
    platform : dict          joint name -> (x, y, z), platform frame (origin: the working point)
    legs : tuple of SpatialLeg
    cones : tuple of ConeLimit
    leg_diameter : float or None
    orientation : dict       angle name -> (min, max), in the order roll, pitch, yaw (those given)
    """

    name: str
    description: str
    source: str
    base: dict
    platform: dict
    legs: tuple
    cones: tuple = ()
    leg_diameter: float | None = None
    orientation: dict = field(default_factory=dict)

    def __post_init__(self):
        for key in ("base", "platform", "orientation"):              # read-only views: immutable
            object.__setattr__(self, key, MappingProxyType(dict(getattr(self, key))))
        object.__setattr__(self, "legs", tuple(self.legs))
        object.__setattr__(self, "cones", tuple(self.cones))

    #: The values of ``python -m casws.model MODEL --pose``.
    pose_names = ("X", "Y", "Z", "ROLL", "PITCH", "YAW")
    #: No hidden coordinate: every pose coordinate of a plane is traced or fixed.
    has_w = False
    #: No singularity constraint (the planar tracer's kappa widths look for one).
    singularity = None

    def __repr__(self):
        return f"SpatialManipulator({self.name!r}, legs={len(self.legs)})"

    # ------------------------------------------------------------- numbers
    @property
    def pairs(self) -> tuple:
        """The leg pairs (i, j), i < j, 0-based, that must keep ``leg_diameter`` apart."""
        n = len(self.legs)
        return tuple((i, j) for i in range(n) for j in range(i + 1, n)) if self.leg_diameter else ()

    @property
    def length_scale(self) -> float:
        """L of section 4.2.8: the mean actuator range."""
        return float(np.mean([leg.max - leg.min for leg in self.legs]))

    @property
    def lever_arm(self) -> float:
        """The largest distance of a platform joint from the working point."""
        return max(math.sqrt(sum(c * c for c in leg.platform_xyz)) for leg in self.legs)

    @property
    def angle_scale(self) -> float:
        """A, the unit of roll and pitch in the NLPs of the orientation plane: the rotation that
        moves the farthest platform joint by L (as W does for the planar phi), at most 1 rad."""
        arm = self.lever_arm
        return float(min(1.0, self.length_scale / arm)) if arm > 0 else 1.0

    @cached_property
    def geometry(self) -> SpatialGeometry:
        return SpatialGeometry(
            base=tuple(leg.base_xyz for leg in self.legs), platform=tuple(leg.platform_xyz for leg in self.legs),
            lmin=tuple(leg.min for leg in self.legs), lmax=tuple(leg.max for leg in self.legs),
            cone_axis=tuple(c.axis for c in self.cones), cone_max=tuple(c.max for c in self.cones),
            diameter=float(self.leg_diameter or 0.0), orientation=tuple(self.orientation.values()),
            L=self.length_scale, A=self.angle_scale)

    @cached_property
    def constraint_names(self) -> tuple:
        """Names of the constraints, in the order of :func:`margins`."""
        out = [f"{leg.name}.{side}" for leg in self.legs for side in ("min", "max")]
        out += [c.name for c in self.cones]
        out += [f"clear{i + 1}_{j + 1}" for i, j in self.pairs]
        return tuple(out + [f"{a}.{side}" for a in self.orientation for side in ("min", "max")])

    @cached_property
    def constraint_units(self) -> tuple:
        """``"length"`` or ``"angle"`` per constraint name."""
        n, k, m = 2 * len(self.legs), len(self.cones), len(self.pairs)
        return ("length",) * n + ("angle",) * k + ("length",) * m + ("angle",) * (2 * len(self.orientation))

    # ------------------------------------------------------------ functions
    @cached_property
    def functions(self) -> dict:
        """Named CasADi Functions of the pose (built once).

        ``rotation(pose) -> R`` (3 x 3), ``joints(pose) -> pts`` (3 x legs: each leg's
        platform joint), ``legs(pose) -> d`` (3 x legs), ``ik(pose) -> v``,
        ``margins(pose) -> m`` (:attr:`constraint_names`), ``rows(pose) -> g`` (the NLP rows
        of :func:`rows`, :attr:`row_names`) and ``plane_rows(pose, sep) -> g`` (the same with
        a separating plane ``sep`` = (n, c) per pair, :attr:`plane_row_names`).
        """
        pose = ca.SX.sym("pose", 6)
        q = [pose[k] for k in range(6)]
        geo = self.geometry
        d, J, R = leg_vectors(self, q, geo, K.CASADI)
        col = lambda vs: ca.horzcat(*[ca.vertcat(*v) for v in vs])           # noqa: E731
        sep = ca.SX.sym("sep", 4 * len(self.pairs))
        planes = [((sep[4 * k], sep[4 * k + 1], sep[4 * k + 2]), sep[4 * k + 3]) for k in range(len(self.pairs))]
        F = ca.Function
        return {
            "rotation": F("rotation", [pose], [ca.vertcat(*[ca.horzcat(*r) for r in R])], ["pose"], ["R"]),
            "joints": F("joints", [pose], [col(J)], ["pose"], ["pts"]),
            "legs": F("legs", [pose], [col(d)], ["pose"], ["d"]),
            "ik": F("ik", [pose], [ca.vertcat(*[K.norm(di, K.CASADI) for di in d])], ["pose"], ["v"]),
            "margins": F("margins", [pose], [ca.vertcat(*margins(self, q, geo, K.CASADI))], ["pose"], ["m"]),
            "rows": F("rows", [pose], [ca.vertcat(*rows(self, q, geo, self.pairs)[0])], ["pose"], ["g"]),
            "plane_rows": F("plane_rows", [pose, sep], [ca.vertcat(*rows(self, q, geo, self.pairs, sep=planes)[0])],
                            ["pose", "sep"], ["g"]),
        }

    @cached_property
    def row_names(self) -> tuple:
        """The names of ``functions["rows"]``'s outputs."""
        return tuple(rows(self, [0.0] * 6, self.geometry, self.pairs, ops=K.NUMPY)[1])

    @cached_property
    def plane_row_names(self) -> tuple:
        """The names of ``functions["plane_rows"]``'s outputs (every pair)."""
        sep = [((0.0, 0.0, 1.0), 0.0)] * len(self.pairs)
        return tuple(rows(self, [0.0] * 6, self.geometry, self.pairs, ops=K.NUMPY, sep=sep)[1])

    def legs_at(self, *pose) -> np.ndarray:
        """Leg lengths at a pose (x, y, z, roll, pitch, yaw)."""
        return np.asarray(self.functions["ik"](np.array(pose, float))).reshape(-1)

    def margins_at(self, *pose) -> dict:
        """Named exact margins at a pose, each in its own unit."""
        m = np.asarray(self.functions["margins"](np.array(pose, float))).reshape(-1)
        return dict(zip(self.constraint_names, (float(t) for t in m)))

    def pose(self, x, y, z, roll=0.0, pitch=0.0, yaw=0.0, tol: float = 0.0) -> dict:
        """Legs, margins and feasibility at one pose (the ``--pose`` report)."""
        legs = self.legs_at(x, y, z, roll, pitch, yaw)
        m = self.margins_at(x, y, z, roll, pitch, yaw)
        return {"legs": {leg.name: float(v) for leg, v in zip(self.legs, legs)}, "constraints": m,
                "feasible": bool(all(v >= -tol for v in m.values()))}

    def summary(self) -> str:
        """A human-readable summary of the model."""
        fmt = lambda pts: ", ".join(f"{n} {tuple(round(c, 6) for c in p)}" for n, p in pts.items())  # noqa: E731
        lines = [f"model: {self.name}" + (f" ({self.source})" if self.source else "")]
        if self.description:
            lines.append(f"  {self.description}")
        lines.append("spatial: pose (x, y, z, roll, pitch, yaw), R = Rz(yaw) Ry(pitch) Rx(roll), "
                     f"{len(self.legs)} actuated legs")
        lines.append("base joints: " + fmt(self.base))
        lines.append("platform joints: " + fmt(self.platform))
        lines.append("legs:")
        for leg in self.legs:
            lines.append(f"  {leg.name}: {leg.base} -> {leg.platform}, {leg.min:.6g} <= {leg.name} <= {leg.max:.6g}")
        for c in self.cones:
            ax = ", ".join(f"{v:.6g}" for v in c.axis)
            lines.append(f"  {c.name} ({c.leg} at {c.at}): angle to ({ax}) <= {math.degrees(c.max):.6g} deg")
        if self.leg_diameter:
            lines.append(f"leg diameter: {self.leg_diameter:.6g} ({len(self.pairs)} pairs)")
        for a, (lo, hi) in self.orientation.items():
            lines.append(f"{a}: [{math.degrees(lo):.6g}, {math.degrees(hi):.6g}] deg")
        lines.append(f"constraints ({len(self.constraint_names)}): " + ", ".join(self.constraint_names))
        lines.append(f"length scale (4.2.8): {self.length_scale:.6g}; angle scale: {self.angle_scale:.6g} rad")
        return "\n".join(lines)
