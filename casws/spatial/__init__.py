"""Spatial (Gough-Stewart) platforms: the model, its graphs, exact membership and the NLPs of
the planes a tracer sees (issue 24, its first layers).

Data flow::

    YAML (three coordinates per joint) -> casws.model.model_from_dict -> spatial.model
      -> SpatialManipulator (CasADi graphs of the pose)
      -> Plane = slice_plane(model, z, R) | orientation_plane(model, position, yaw)
           membership (exact, numpy), problems (chord, ray, nearest, bifurcation NLPs)

Modules: ``model`` (format and validation), ``manipulator`` (:class:`SpatialManipulator`,
its Functions, margins and NLP rows), ``kinematics`` (rotation and segment distance, written
once for numpy and CasADi), ``membership`` (the two planes' exact membership and slack
certificates), ``problems`` (the NLPs), ``plane`` (:class:`Plane` and its factories).

The pose and the constraints
----------------------------
The pose is (x, y, z, roll, pitch, yaw), R = Rz(yaw) Ry(pitch) Rx(roll); the platform
joint of leg i is ``J_i = P + R p_i``, its leg vector ``d_i = J_i - b_i``.  Constraint
families (names as in :mod:`.manipulator`): leg lengths ``l.min``/``l.max``, joint cones
``cone<k>.base``/``cone<k>.platform`` (the angle between d_i and the cone's axis, a platform
axis turned by R), leg interference ``clear<i>_<j>`` (the two legs' segments b_i-J_i keep
the leg diameter D apart) and orientation limits ``roll.*``, ``pitch.*``, ``yaw.*``.

Planes
------
A spatial workspace is traced one plane at a time, and a plane is two traced coordinates
with the four others fixed:

* a slice z = Z of the constant-orientation workspace at a fixed R: points (x, y);
* the orientation workspace at a fixed position and yaw: points (roll, pitch), radians,
  on the principal range roll in [-pi, pi], pitch in [-pi/2, pi/2].

A point of a plane is then a whole pose: there is no hidden coordinate for the NLP to
choose (the planar tracer's ``has_w = False`` path), so membership is a conjunction of
closed-form tests at one pose, exact, and the NLPs' variables are the two coordinates
(plus the separating planes of interference).  Its slack certificate (:mod:`.membership`)
bounds how far each constraint can change over a displacement r in the plane: the platform
joints move by r in a slice, by r |p_i| in the orientation plane (there the angular speed
of R equals the speed in (roll, pitch), since Ry(pitch) e_x is orthogonal to e_y).

The NLPs
--------
The chord, ray and nearest problems are those of :mod:`casws.problems` (the same objective,
parameters and named rows, lengths scaled by L) in the plane's coordinates, the plane's
fixed values and the model's numbers as parameters ``fixed`` and ``design`` (one kernel
for every plane of one kind and every design of one structure).  Leg interference enters
them, for the pairs that can come within D in the plane (a certified grid test), as the
exact distance of the two legs' segments minus D: the true boundary, so a boundary point
lies exactly on it, and C^1 in the pose (analytic away from the curves where a closest
point passes between a joint and the inside of a leg).  The distance changes slowly with
the pose where two legs move together (0.04 mm per mm in low slices), so each pair's row
is scaled to a gradient of about 1, without which LFOPC's penalty holds a chord's point
too weakly.  :mod:`.problems` records why this and not the issue's alternatives: segment
parameters as NLP variables are a relaxation, and separating planes (kept as
``interference="plane"``, exact and smooth, IPOPT agrees) made LFOPC's chords fail.  The
bifurcation least squares weights the squared rows of an active set.

The orientation plane's domain
------------------------------
With the yaw fixed, R = Rz(yaw) Ry(pitch) Rx(roll) is a distinct rotation for every (roll,
pitch) of the torus ([-pi, pi)^2; (roll + pi, pi - pitch) is the rotation of yaw + pi), and
membership is 2 pi periodic in both.  The plane's domain is a window of the torus cut, in each
angle without limits, through the widest band of that angle that certainly holds no member
(:meth:`.membership.OrientationMembership.window`); the NLPs keep u in the window by rows with
a parameter, so one kernel serves every window.  A set with no such band wraps round the torus
(``Plane.wraps``): casws.trace_workspace reports it incomplete.  A platform without limits has
components at (+-pi, +-pi) (upside down, and yaw + pi).

Tracing, volumes
----------------
:class:`.plane.Plane` is the seam of ``design/plane-seams.md``: :func:`casws.tracing.trace_plane`
traces it as it traces the planar classes (:mod:`casws.tracing.planar`), with no hidden
coordinate (``has_w = False``, ``n_free = 0``: no P-I points, no envelopes); its points'
records, labels and active sets are its own.  :func:`casws.trace_workspace` takes ``z`` and
``orientation`` or ``position`` and ``yaw``; :mod:`casws.volume` integrates slices, and
:mod:`casws.mesh` meshes them.  The independent reference of the tests is
``tests/spatial_reference.py``.
"""

from __future__ import annotations

from .manipulator import SpatialManipulator
from .membership import OrientationMembership, SliceMembership
from .model import spatial_model_from_dict
from .plane import Plane, orientation_plane, slice_plane

__all__ = ["SpatialManipulator", "spatial_model_from_dict", "Plane", "slice_plane", "orientation_plane",
           "SliceMembership", "OrientationMembership"]
