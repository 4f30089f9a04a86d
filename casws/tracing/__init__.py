"""Tracing a workspace with no user in the loop: topology first, boundary exact.

The algorithm
-------------
1. *Classify* (:mod:`.classify`).  The box of the legs' reach is cut into a
   quadtree of cells, each certified wholly inside or wholly outside the
   workspace by the exact membership test widened or narrowed by the cell's
   half-diagonal (:class:`casws.membership.Membership`: every constraint changes
   sign in phi only at the roots of a cos(phi) + b sin(phi) + c = 0), down to
   cells of side h in a band about the boundary, whose centres get the exact
   test.  The result is a lattice of points of known membership and the
   *crossings*: pairs of neighbouring band centres of different membership,
   between which the boundary passes.
2. *Trace the loops* (:mod:`.loops`).  A crossing that no traced loop explains
   seeds a loop: problem (i) on the ray from its member end places the first
   point exactly (4.2.3, :mod:`.seeds`).  The loop is walked (:mod:`.walk`) by
   the chord method (problem (b), 4.2.4, :mod:`.chord`) or the modified ray
   method (problem (i) from the radiating point (2.15) of each section, 2.2.8,
   :mod:`.ray`).  Each step first scans its circle with the exact membership
   for the first point where it enters the workspace, and starts its
   sub-problem there, so that the NLP places the point the membership says
   comes next: past a P-I point (4.2.6), across a pinch or a neck, the walk
   stays on the true boundary.  The walk closes by (4.11).  The corners where
   the active set changes are located by the least squares (3.22)/(3.23) or,
   between two bifurcation paths at different orientations, as P-I points
   (step (vi) of 4.2.9; :mod:`.bifurcation`, :mod:`.pi_points`).  Stretches
   that leave crossings of their own loop unexplained are walked again with a
   shorter chord (4.2.4, :mod:`.refine`).  A walk that runs onto a loop
   already traced stops at once.
3. *Check and repair* (:mod:`.checks`, :mod:`.repair`).  Every lattice point
   must lie inside the traced region exactly when it is a member, unless the
   contradiction is narrower than the resolution; every traced segment must lie
   in the band; loops must be simple and must not cross.  The stretches that
   fail are walked again with a shorter chord.  A traced void must be a
   bounded region of non-members (:mod:`.pockets`): one that a path of
   non-member cells of the classification, certified by the exact membership,
   joins to the unbounded outside is a pocket of the outside whose slit the
   outer loop and the void's loop both cut across (the lattice check cannot see
   that: every point between the two chords is within the tolerance).  The
   outer loop is re-traced into the slit, round the pocket; where it cannot
   be, the trace is not complete.  A part narrower than a step's scan (the
   tip of a thin crescent, a wall between a pocket and the outside, a neck)
   is stepped across; where crossings are left unexplained next to a loop, or
   where a walk turned round at a tip, the loop is walked again with a chord of
   half a cell and the fine walk kept where the checks improve (:mod:`.thin`);
   a wall so found makes the stretch behind it a void of its own.
4. *Assemble* (:mod:`.components`, :mod:`.tracer`).  Outer loops run
   counter-clockwise and voids clockwise (the workspace is always on the
   left); each void belongs to the smallest outer loop about it; outer loops
   that touch (closer than the resolution) are one component (2.7), and the
   contact points are reported.

The guarantee.  h is ``TraceOptions.resolution`` times the diagonal of the box
in which the classification finds the workspace.  Every component and every
void that contains a disc of diameter 6 h (:data:`GUARANTEE_CELLS` cells) holds
a lattice point farther than h from its boundary, which a trace that passes the
checks must have on the right side: so it is traced.  What is narrower (a cusp
tip, a slit, a neck, a contact) may be simplified by the traced boundary; the
result lists it among its limitations, and never calls a trace complete that
fails a check.

What is traced is a *plane* (:mod:`.planar`: two traced coordinates, an exact membership,
its NLPs, a scale, a box and an empty proof, its points' records): a planar class
(:func:`.planar.planar_plane`, the planar code unchanged), or a spatial slice or orientation
plane (:class:`casws.spatial.Plane`, no hidden coordinate: no P-I points), by
:func:`.tracer.trace_plane`.

The workspace classes (:mod:`casws.workspaces`) need no code here but their
membership and the orientation their sub-problems are solved at
(:class:`.context.ClassSpec`): the maximal and inclusive classes solve for phi;
the constant class solves at PHI, the total and dextrous classes at the worst
orientation of the range (problems with ``fixed_w``).

Work is bounded: the classification by its evaluation budget, each walk by a
step budget that follows the boundary's length over the chord, each repair by
a few rounds, and the whole trace by ``time_limit``; a trace that stops says
what is missing.

============== ==============================================================
module         role
============== ==============================================================
options        :class:`TraceOptions`, :class:`TraceError`, :class:`StopTrace`
state          :class:`TracePoint`, :class:`TraceLoop`, :class:`TraceLog`
planar         the plane protocol; a planar class's plane (:func:`planar_plane`)
context        :class:`TraceContext` (frozen): the plane, runner, options, state
runner         the one place that solves sub-problems: counts, records, stops
classify       the quadtree classification, its lattice and crossings
scan           exact scans for the first change of membership along a path
placement      a bracketed point placed by its sub-problem, or by bisection
walk           the walk along a boundary, shared by both methods (4.11)
chord          the chord method's step, problem (b) (4.2.4)
ray            the modified ray method's step, problem (i) (2.2.5, 2.15)
seeds          first points of loops from crossings, problem (i) (4.2.3)
bifurcation    bifurcation points (3.22)/(3.23) and their labels (4.2.5)
pi_points      P-I points (4.2.6)
refine         local re-traces with a shorter chord
loops          seeding, walking and refining every loop
checks         the lattice, band and crossing checks
repair         re-traces where the checks fail; pockets of the outside entered
pockets        voids verified bounded by the classification's non-member cells
thin           parts narrower than a step's scan, followed with a fine chord
components     components, voids and contacts
tracer         the driver and the result
============== ==============================================================
"""

from __future__ import annotations

from .options import METHODS, StopTrace, TraceError, TraceOptions
from .tracer import GUARANTEE_CELLS, trace, trace_plane

__all__ = ["TraceOptions", "TraceError", "StopTrace", "METHODS", "GUARANTEE_CELLS", "trace", "trace_plane",
           "trace_workspace", "spatial_plane"]


def trace_workspace(model, method: str = "chord", solver="lfopc", workspace: str = "maximal", phi=None,
                    phi_range=None, *, z=None, orientation=None, position=None, yaw=None, **options):
    """Trace the complete workspace of a model: maximal, or another class of Merlet's; of a
    spatial model, a slice or an orientation workspace.

    Parameters
    ----------
    model : str, path, Manipulator or SpatialManipulator
        A model file or a loaded model.
    method : {"chord", "ray"}
    solver : {"lfopc", "ipopt"} or a Solver
    workspace : {"maximal", "constant", "inclusive", "total", "dextrous"}
        The class (:mod:`casws.workspaces`) of a planar model.
    phi : float, optional
        The orientation of the constant class, radians in [-pi, pi].
    phi_range : (float, float), optional
        [MIN, MAX] of the inclusive and total classes, radians in [-pi, pi].
    z, orientation : float, (roll, pitch, yaw), optional
        A spatial model's slice z = Z of its constant-orientation workspace at the orientation
        (radians, default (0, 0, 0)): points (x, y).
    position, yaw : (x, y, z), float, optional
        A spatial model's orientation workspace at the position and yaw (default 0): points
        (roll, pitch), radians; the area in rad^2.
    **options
        Fields of :class:`TraceOptions` (``chord_length``, ``resolution``,
        ``time_limit``, ``cancel``, ``progress``, ``record``, ...).

    Returns
    -------
    Workspace
        With ``complete`` False (and ``missing`` saying what) when some part
        could not be traced or the trace was stopped.

    Raises
    ------
    ValueError
        An unknown method, class or option, orientation data that do not fit the class, or
        plane options that do not fit the model.
    """
    from ..model import Manipulator, load_model
    if not isinstance(model, Manipulator) and not hasattr(model, "pairs"):
        model = load_model(model)
    try:
        opts = TraceOptions(**options)
    except TypeError as exc:
        raise ValueError(f"unknown trace option: {exc}") from None
    spatial = (z, orientation, position, yaw) != (None,) * 4
    if isinstance(model, Manipulator):
        if spatial:
            raise ValueError(f"{model.name}: z, orientation, position and yaw are for spatial models; this one is "
                             "planar")
        return trace(model, method, solver, workspace, phi, phi_range, opts)
    if workspace != "maximal" or phi is not None or phi_range is not None:
        raise ValueError(f"{model.name}: a spatial model has no workspace classes over phi: trace a slice (z, "
                         "orientation) or an orientation workspace (position, yaw)")
    plane = spatial_plane(model, z=z, orientation=orientation, position=position, yaw=yaw)
    ws = trace_plane(plane, method, solver, opts)
    if plane.kind == "orientation" and plane.wraps:
        ws.complete = False
        ws.missing.insert(0, f"the orientations wrap round the torus of (roll, pitch) in "
                             f"{' and '.join(plane.membership.wrapped)}: no window of it holds them whole (every "
                             "line of that angle may hold a member), so no trace of a window is the set")
    return ws


def spatial_plane(model, z=None, orientation=None, position=None, yaw=None):
    """The :class:`casws.spatial.Plane` of a spatial model that ``trace_workspace``'s plane
    options ask for: a slice (``z``, ``orientation``) or an orientation plane (``position``,
    ``yaw``).

    Raises
    ------
    ValueError
        Neither or both kinds asked for, or values that are not finite numbers.
    """
    import math
    from ..spatial import orientation_plane, slice_plane
    if z is None and position is None:
        raise ValueError(f"{model.name}: a spatial model is traced one plane at a time: give z (a slice) or "
                         "position (an orientation workspace)")
    if z is not None and (position is not None or yaw is not None):
        raise ValueError("a slice (z, orientation) or an orientation workspace (position, yaw), not both")
    if position is not None and orientation is not None:
        raise ValueError("orientation is a slice's; an orientation workspace takes position and yaw")
    values = [z] if z is not None else list(position) + [0.0 if yaw is None else yaw]
    values += list(orientation or ()) if z is not None else []
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        raise ValueError(f"the plane's coordinates must be finite numbers, got {values}")
    if z is not None:
        o = (0.0, 0.0, 0.0) if orientation is None else tuple(orientation)
        if len(o) != 3:
            raise ValueError(f"orientation must be (roll, pitch, yaw), got {orientation!r}")
        return slice_plane(model, z, o)
    if len(position) != 3:
        raise ValueError(f"position must be (x, y, z), got {position!r}")
    return orientation_plane(model, position, 0.0 if yaw is None else yaw)
