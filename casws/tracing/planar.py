"""The plane of a planar manipulator's workspace class: what the tracer reads, wrapping the planar code.

The tracer (:mod:`.tracer`) traces *a plane* (``design/plane-seams.md``): two traced
coordinates, an exact membership, the chord, ray and bifurcation NLPs in those coordinates,
a scale, a box, an empty proof and the fields of a result's points.  :func:`planar_plane`
builds the plane of a class of a :class:`~casws.manipulator.Manipulator` from today's
planar code, unchanged: :func:`casws.workspaces.check_spec` and
:func:`~casws.workspaces.inclusive_model`, :class:`casws.membership.Membership`,
:func:`casws.problems.chord_problem` and the others, :func:`casws.grid.default_bbox` and
:func:`casws.workspaces.dextrous_empty`.  The spatial planes are
:class:`casws.spatial.plane.Plane`, with the same attributes.

The protocol (what :mod:`casws.tracing` reads of ``ctx.plane``)
------------------------------------------------------------------
``model``, ``spec`` (:class:`ClassSpec`), ``membership`` (``member(X, Y, slack)``),
``problems`` (:class:`Problems`), ``scale`` (the unit of the traced coordinates: chord
length, accuracies), ``has_w`` (a hidden coordinate, phi, that the NLPs solve for or take
per point; never in a spatial plane), ``n_free`` (hidden coordinates the NLPs solve for:
1 for the planar maximal and inclusive classes, else 0), ``constraint_names``,
``bbox()``, ``empty_proof()``, ``tightened(diameter)`` (the plane whose membership's slack
suits a workspace of that diameter), ``active_of(rows)``, ``active_at(u, w, tol)``,
``label(active)``, ``bifurcation_weights(active, collinear, envelope, names)``,
``point_records(xy, ws)`` and the result's metadata ``workspace``, ``orientation_record``,
``slice_record``, ``coords``, ``units``, ``markers``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..labels import bifurcation_label
from ..membership import Membership, default_bbox
from ..problems import bifurcation_family, bifurcation_weights, chord_problem, nearest_problem, ray_problem

__all__ = ["ClassSpec", "Problems", "PlanarPlane", "planar_plane"]


@dataclass(frozen=True)
class ClassSpec:
    """A workspace class as the tracer sees it.

    ``fixed``: the sub-problems are solved at a fixed orientation, a parameter
    (PHI for the constant class, the worst orientation of the range at each
    point for the total and dextrous classes); otherwise phi is a variable.
    """

    workspace: str = "maximal"
    phi: float | None = None
    phi_range: tuple | None = None
    fixed: bool = False


@dataclass(frozen=True)
class Problems:
    """The NLPs of a trace, each built once (:mod:`casws.problems`)."""

    chord: object
    ray: object
    nearest: object
    bifurcation: object

    @staticmethod
    def of(model, fixed):
        return Problems(chord=chord_problem(model, fixed_w=fixed), ray=ray_problem(model, fixed_w=fixed),
                        nearest=nearest_problem(model, fixed_w=fixed),
                        bifurcation=bifurcation_family(model, fixed_w=fixed))


#: The tracer's membership slack, at most this fraction of the workspace's diameter (a hundredth of
#: the 1e-6 D to which points are held on the boundary), and at least :data:`MIN_TOL` (relative to
#: the design's size: far above the rounding of its margins).
SLACK_OF_D = 1e-8
MIN_TOL = 1e-13


@dataclass(frozen=True, eq=False)
class PlanarPlane:
    """The plane (x, y) of a class of a planar model (module docstring).

    Attributes
    ----------
    model : Manipulator
        The model whose sub-problems are solved (the inclusive class: its orientation
        limits narrowed to the range).
    source_model : Manipulator
        The model traced (its legs, base joints and empty proofs).
    spec : ClassSpec
    membership : Membership
    problems : Problems
    """

    model: object
    source_model: object
    spec: ClassSpec
    membership: Membership
    problems: Problems

    coords = ("x", "y")
    units = ("length", "length")
    slice_record = None

    @property
    def scale(self) -> float:
        """L of section 4.2.8, the mean actuator range."""
        return self.model.length_scale

    @property
    def has_w(self) -> bool:
        return self.model.has_w

    @property
    def n_free(self) -> int:
        return 1 if self.model.has_w and not self.spec.fixed else 0

    @property
    def constraint_names(self) -> tuple:
        return self.model.constraint_names

    @property
    def workspace(self) -> str:
        return self.spec.workspace

    @property
    def orientation_record(self):
        from ..workspaces import orientation_record
        return orientation_record(self.spec.workspace, self.spec.phi, self.spec.phi_range)

    @property
    def markers(self) -> dict:
        """The base joints (the figure's markers), global frame."""
        return dict(self.source_model.base)

    def tightened(self, diameter: float) -> "PlanarPlane":
        """The plane with its membership's slack at most :data:`SLACK_OF_D` of the workspace's
        ``diameter``: points placed by bisection on the membership then lie that close to the
        boundary, also where the workspace is far smaller than the design's coordinates (the
        slack's scale, :func:`casws.membership.tolerance_scale`), as the total class of a platform
        large beside its strokes is."""
        m = self.membership
        tol = max(MIN_TOL, min(m.tol, SLACK_OF_D * diameter / m.tol_scale)) if diameter > 0 else m.tol
        return self if tol >= m.tol else replace(self, membership=m.with_tol(tol))

    def empty_proof(self):
        """Why the class is empty for certain, or None (the checks before the box)."""
        from ..workspaces import dextrous_empty
        if self.membership.quantifier == "none":
            return "the class's orientations lie outside the orientation limits (2.3)"
        if self.spec.workspace == "dextrous":
            return dextrous_empty(self.source_model)
        return None

    def bbox(self) -> tuple:
        """The box of the legs' reach; ValueError (with the empty proof) when they do not meet."""
        try:
            return default_bbox(self.source_model)
        except ValueError:
            raise ValueError("the legs' reaches do not intersect") from None

    def active_of(self, rows) -> tuple:
        """The model's constraints among the active rows of a solution."""
        names = self.model.constraint_names
        return tuple(n for n in rows if n in names)

    def active_at(self, u, w, tol=1e-6) -> tuple:
        """The constraints whose scaled margin at (u, phi) is within ``tol`` (for points that no
        sub-problem placed)."""
        ms = self.membership.margins(u[0], u[1], 0.0 if w is None else w)
        scale = [self.scale if un == "length" else 1.0 for un in self.model.constraint_units]
        out = tuple(n for n, m, s in zip(self.model.constraint_names, ms, scale) if abs(float(m)) / s <= tol)
        if self.spec.fixed:
            out = tuple(n for n in out if not n.startswith("phi."))
        return out

    def label(self, active) -> str:
        return bifurcation_label(self.model.legs, active)

    def bifurcation_weights(self, active, collinear, envelope, names) -> dict:
        return bifurcation_weights(self.model, tuple(active), collinear, envelope, names)

    def point_records(self, xy, ws) -> list:
        """Per point (rows of ``xy``, orientations ``ws``, None without one): ``{"phi", "legs"}``."""
        phis = np.array([0.0 if w is None else w for w in ws])
        legs = _leg_lengths(self.source_model, xy, phis) if len(xy) else np.zeros((0, len(self.source_model.legs)))
        return [{"phi": None if w is None else float(w), "legs": [float(v) for v in legs[k]]}
                for k, w in enumerate(ws)]


def _leg_lengths(model, xy, phi):
    """Leg lengths (n, legs) at the poses, (4.15)/(3.6)."""
    c, s = np.cos(phi), np.sin(phi)
    out = []
    for leg in model.legs:
        (px, py), (bx, by) = leg.platform_xy, leg.base_xy
        out.append(np.hypot(xy[:, 0] + c * px - s * py - bx, xy[:, 1] + s * px + c * py - by))
    return np.column_stack(out)


def planar_plane(model, workspace="maximal", phi=None, phi_range=None) -> PlanarPlane:
    """The plane of a class of a planar model: its membership and problems (the tracer's
    ``build`` before the plane seam, unchanged)."""
    from ..workspaces import check_spec, inclusive_model
    # (a model without an orientation coordinate has one configuration per working point: its
    # membership in every class is the maximal one's, class_window)
    workspace, phi, phi_range = check_spec(workspace, phi, phi_range)
    nlp_model = model
    if workspace == "inclusive" and inclusive_model(model, phi_range) is not None:
        # the maximal workspace of the model with its orientation limits narrowed to the range
        nlp_model = inclusive_model(model, phi_range)
        membership = Membership(nlp_model, "maximal")
    else:
        membership = Membership(model, workspace, phi, phi_range)
    fixed = workspace in ("constant", "total", "dextrous") and model.has_w
    return PlanarPlane(model=nlp_model, source_model=model, spec=ClassSpec(workspace, phi, phi_range, fixed),
                       membership=membership, problems=Problems.of(nlp_model, fixed))
