"""The plane: what a tracer needs to trace one two-dimensional section of a spatial workspace.

A :class:`Plane` bundles the names of its two traced coordinates, the pose coordinates it
fixes, its exact membership, its NLPs and its scale (``design/plane-seams.md``,
"Recommended seam").  Two factories build one:

* :func:`slice_plane` ``(model, z, orientation=(0, 0, 0))``: the slice z = Z of the
  constant-orientation workspace, points (x, y) in lengths;
* :func:`orientation_plane` ``(model, position, yaw=0)``: the orientations (roll, pitch)
  reachable at a position and yaw, points in radians.

Neither has a hidden coordinate (``n_free = 0``): the whole pose is fixed by a point of the
plane, so membership is exact and there are no P-I points and no envelopes over a free
orientation.  The interference pairs that no point of the plane's box can bring into
contact are left out of its NLPs (:func:`interfering_pairs`, a certified test), so that
the NLPs carry the distance rows only of pairs that can matter there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..labels import bifurcation_label
import casws.spatial.kinematics as K     # the module, not the package (whose __init__ imports us)
from .manipulator import joint_positions, row_constraint
from .membership import OrientationMembership, SliceMembership
from .problems import SpatialProblems, plane_problems, pose_of

__all__ = ["Plane", "slice_plane", "orientation_plane", "interfering_pairs"]

#: A point's margin (lengths / L, angles in radians) within this counts as active in
#: :meth:`Plane.record` when no active set is given (the solvers' active tolerance).
ACTIVE_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class Plane:
    """One plane of a spatial platform's workspace.

    Attributes
    ----------
    kind : {"slice", "orientation"}
    model : SpatialManipulator
    coords : (str, str)
        The traced coordinates, ``("x", "y")`` or ``("roll", "pitch")``.
    units : (str, str)
        ``("length", "length")`` or ``("angle", "angle")`` (radians).
    fixed : dict
        ``{"z": Z, "orientation": (roll, pitch, yaw)}`` or ``{"position": (x, y, z), "yaw": YAW}``.
    fixed_values : tuple
        The same as the problems' parameter ``fixed``: (z, roll, pitch, yaw) or (x, y, z, yaw).
    membership : SliceMembership or OrientationMembership
    problems : SpatialProblems
        ``chord``, ``ray``, ``nearest``, ``bifurcation`` (their ``fixed`` defaults to this plane's).
    scale : float
        The unit of the traced coordinates in the NLPs: L (the mean stroke) or the angle
        scale A; the tracer's chord length and accuracies are multiples of it.
    pairs : tuple
        The interference pairs (0-based legs) in the NLPs.
    clear_scale : tuple
        Their rows' factors (:func:`interfering_pairs`).
    """

    kind: str
    model: object
    coords: tuple
    units: tuple
    fixed: dict
    fixed_values: tuple
    membership: object
    problems: SpatialProblems
    scale: float
    pairs: tuple = ()
    clear_scale: tuple = ()
    n_free: int = field(default=0)

    #: No hidden coordinate: a point of the plane is a whole pose (the tracer's ``has_w`` False).
    has_w = False

    # ------------------------------------------------ what the tracer reads
    @property
    def source_model(self):
        """The model traced (as :class:`casws.tracing.planar.PlanarPlane`'s)."""
        return self.model

    @property
    def spec(self):
        """The tracer's class spec: no orientation of its own, none fixed per point."""
        return _Spec(self.kind)

    @property
    def workspace(self) -> str:
        """The result's ``workspace``: ``"slice"`` or ``"orientation"``."""
        return self.kind

    orientation_record = None

    @property
    def slice_record(self) -> dict:
        """The result's ``slice``: ``{"z", "orientation": [r, p, y]}`` or ``{"position", "yaw"}``."""
        f = self.fixed
        if self.kind == "slice":
            return {"z": f["z"], "orientation": list(f["orientation"])}
        return {"position": list(f["position"]), "yaw": f["yaw"]}

    @property
    def markers(self) -> dict:
        """The figure's markers in the plane's coordinates: a slice's base joints projected on
        it; none in the orientation plane."""
        if self.kind != "slice":
            return {}
        return {name: (float(b[0]), float(b[1])) for name, b in self.model.base.items()}

    # --------------------------------------------------------- constraints
    @property
    def constraint_names(self) -> tuple:
        """Every constraint of the model, in the order of :meth:`margins`."""
        return self.model.constraint_names

    @property
    def constraint_units(self) -> tuple:
        return self.model.constraint_units

    def member(self, X, Y, slack=0.0) -> np.ndarray:
        """Exact membership, widened or narrowed by ``slack`` (in the plane's coordinates)."""
        return self.membership.member(X, Y, slack)

    def margins(self, X, Y) -> list:
        """Exact margins of :attr:`constraint_names` at (X, Y), each in its own unit."""
        return self.membership.margins(X, Y)

    def bbox(self, margin=0.02) -> tuple:
        """A box that contains every member (:meth:`SliceMembership.default_bbox`)."""
        return self.membership.default_bbox(margin)

    def tightened(self, diameter: float) -> "Plane":
        """The plane as it is: the spatial membership keeps the slack of :data:`casws.membership.TOL`
        (the planar plane scales it with the workspace's diameter, :meth:`casws.tracing.planar.
        PlanarPlane.tightened`; a spatial slice's workspace is of the design's size)."""
        return self

    def empty_proof(self):
        """Why the plane is empty for certain (a fixed orientation outside its limits, legs that
        cannot reach, no certified cell), or None."""
        if not self.membership.constant_ok:
            return "the plane's fixed orientation violates the orientation limits"
        try:
            self.membership.default_bbox()
        except ValueError as exc:
            return str(exc)
        return None

    @cached_property
    def wraps(self) -> bool:
        """The orientation plane's members wrap round the torus of (roll, pitch) in an angle
        without limits: no line of that angle is certainly free of members
        (:meth:`OrientationMembership.window`), so the set is no bounded planar region of any
        window, and a trace of the window is cut at its edges."""
        if self.kind != "orientation":
            return False
        self.membership.outer_box()
        return bool(self.membership.wrapped)

    def active_at(self, u, w=None, tol=ACTIVE_TOL) -> tuple:
        """The constraints whose margin at u is within ``tol`` (lengths over L, angles in
        radians); ``w`` is ignored (no hidden coordinate)."""
        ms = self.margins(u[0], u[1])
        L = self.model.length_scale
        return tuple(n for n, m, un in zip(self.constraint_names, ms, self.constraint_units)
                     if abs(float(m)) / (L if un == "length" else 1.0) <= tol)

    def label(self, active) -> str:
        """The (X1X2...) label of a bifurcation point, other constraints by name."""
        return bifurcation_label(self.model.legs, active)

    def bifurcation_weights(self, active, collinear=None, envelope=None, names=None) -> dict:
        """The parameters of the bifurcation family for one active set (no collinearity or
        envelope conditions: there is no free hidden coordinate)."""
        names = tuple(self.problems.bifurcation.meta["names"] if names is None else names)
        return {"active": np.array([1.0 if n in active else 0.0 for n in names])}

    def point_records(self, xy, ws) -> list:
        """Per point (rows of ``xy``): ``{"phi": None, "legs": [lengths in the model's order]}``."""
        return [{"phi": None, "legs": list(self.record(u, active=())["legs"].values())}
                for u in np.asarray(xy, float).reshape(-1, 2)]

    def active_of(self, rows) -> tuple:
        """The constraints of the NLP rows ``rows`` (a solution's active set): the rows
        ``ray.*``, ``chord.*`` and simple bounds drop (a separating plane's rows, with
        ``interference="plane"``, name their pair ``clear<i>_<j>``)."""
        names = set(self.constraint_names)
        return tuple(dict.fromkeys(c for c in map(row_constraint, rows) if c in names))

    # ------------------------------------------------------------ points
    def pose(self, u) -> tuple:
        """The pose (x, y, z, roll, pitch, yaw) of the point u."""
        u = np.asarray(u, float).reshape(2)
        return tuple(float(c) for c in pose_of(self.kind, u, self.fixed_values))

    def record(self, u, active=None) -> dict:
        """The fields of a point: its two coordinates by name, ``legs`` (lengths by leg name)
        and ``active`` (given, e.g. :meth:`active_of` a solution's; else the constraints whose
        margin is within :data:`ACTIVE_TOL`, lengths over L)."""
        u = np.asarray(u, float).reshape(2)
        pose = self.pose(u)
        legs = self.model.legs_at(*pose)
        if active is None:
            active = self.active_at(u)
        return {self.coords[0]: float(u[0]), self.coords[1]: float(u[1]),
                "legs": {leg.name: float(v) for leg, v in zip(self.model.legs, legs)}, "active": list(active)}


@dataclass(frozen=True)
class _Spec:
    """The fields of :class:`casws.tracing.planar.ClassSpec` that a plane without a hidden
    coordinate has."""

    workspace: str
    phi: None = None
    phi_range: None = None
    fixed: bool = False


def interfering_pairs(membership, box, n=64) -> tuple:
    """``(pairs, scales)``: the pairs of ``model.pairs`` that may come within D at some member
    of ``box``, and each one's ``clear_scale`` (:mod:`casws.spatial.problems`).

    On an n x n grid of cells (half-diagonal h), a pair is kept when some cell whose centre
    passes the widened test of every other constraint (slack h) has the pair's distance at
    its centre below D + (the pair's change over h, :meth:`pair_reach`); so a pair that is
    dropped keeps more than D apart at every point of ``box`` that satisfies the other
    constraints, where it is never active and never violated.  Points outside the box are
    not members (it contains every member), so the NLPs' feasible sets are unchanged.

    A kept pair's scale is ``L / (S g)`` within [1, 100], g the median gradient of its
    distance in u (central differences on the grid) over the tenth of those cells nearest
    its zero: the factor that gives its row a gradient of about 1 in the NLP's units.
    """
    model = membership.model
    if not model.pairs:
        return (), ()
    xmin, xmax, ymin, ymax = box
    hx, hy = (xmax - xmin) / n, (ymax - ymin) / n
    X, Y = np.meshgrid(xmin + hx * (np.arange(n) + 0.5), ymin + hy * (np.arange(n) + 0.5), indexing="ij")
    h = 0.5 * math.hypot(hx, hy)
    near = _without_pairs(membership).member(X, Y, slack=h)
    J, _ = joint_positions(model, membership.poses(X, Y), membership.geo, K.NUMPY)
    reach = membership.pair_reach(h)
    L, S = model.length_scale, (model.length_scale if isinstance(membership, SliceMembership) else model.angle_scale)
    pairs, scales = [], []
    for k, (i, j) in enumerate(model.pairs):
        f, _, _ = K.segment_distance_sq(membership.geo.base[i], J[i], membership.geo.base[j], J[j], K.NUMPY)
        gap = np.sqrt(f) - membership.geo.diameter
        if not np.any(gap[near] < reach[k]):
            continue
        gx, gy = np.gradient(gap, hx, hy)
        close = near & (np.abs(gap) <= np.quantile(np.abs(gap[near]), 0.1))
        g = float(np.median(np.hypot(gx, gy)[close]))
        pairs.append((i, j))
        scales.append(float(np.clip(L / (S * g), 1.0, 100.0)) if g > 0 else 100.0)
    return tuple(pairs), tuple(scales)


def _without_pairs(membership):
    """The same membership with the model's interference left out."""
    import dataclasses
    bare = dataclasses.replace(membership.model, leg_diameter=None)
    if isinstance(membership, SliceMembership):
        return SliceMembership(bare, membership.z, membership.orientation, membership.tol)
    return OrientationMembership(bare, membership.position, membership.yaw, membership.tol, membership.window())


def _plane(kind, model, membership, fixed, fixed_values, coords, units, scale) -> Plane:
    try:
        pairs, scales = interfering_pairs(membership, membership.default_bbox())
    except ValueError:                   # an empty plane (empty_proof says why): no pair matters
        pairs, scales = (), ()
    window = membership.outer_box() if kind == "orientation" else None
    return Plane(kind=kind, model=model, coords=coords, units=units, fixed=fixed, fixed_values=tuple(fixed_values),
                 membership=membership, problems=plane_problems(model, kind, fixed_values, pairs, scales, window=window),
                 scale=scale,
                 pairs=pairs, clear_scale=scales)


def slice_plane(model, z, orientation=(0.0, 0.0, 0.0)) -> Plane:
    """The slice z = ``z`` of the constant-orientation workspace at ``orientation`` (roll,
    pitch, yaw in radians; R = Rz(yaw) Ry(pitch) Rx(roll)).

    Raises
    ------
    ValueError
        When no leg reaches the slice (it is empty for certain).
    """
    o = tuple(float(a) for a in orientation)
    mem = SliceMembership(model, float(z), o)
    return _plane("slice", model, mem, {"z": float(z), "orientation": o}, (float(z), *o), ("x", "y"),
                  ("length", "length"), model.length_scale)


def orientation_plane(model, position, yaw=0.0) -> Plane:
    """The orientations (roll, pitch) reachable at ``position`` (x, y, z) with ``yaw``."""
    pos = tuple(float(c) for c in position)
    mem = OrientationMembership(model, pos, float(yaw))
    return _plane("orientation", model, mem, {"position": pos, "yaw": float(yaw)}, (*pos, float(yaw)),
                  ("roll", "pitch"), ("angle", "angle"), model.angle_scale)
