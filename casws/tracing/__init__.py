"""Tracing the maximal workspace with no user in the loop: the chord and modified ray methods.

The tracer finds every connected component of the accessible output set
(2.7), traces its outer boundary and its voids, and inserts the bifurcation
and projection-intersection (P-I) points:

1. *Feasible samples.*  A coarse x-y grid over the legs' reach, each point
   tried at many orientations through the model's margin graph (one CasADi
   call for the whole grid).  Every feasible sample must end up inside a
   traced component; that is the stopping rule.
2. *A component.*  The radiating point comes from the least squares (2.12)
   (the first component) or is a feasible sample not yet covered.  Problem
   (a) along a ray gives the first boundary point; the chord method then
   solves problem (b) around the boundary (4.2.9), the modified ray method
   sweeps rays (2.2.8).
3. *Boundary check and P-I points.*  Every new point is tested: is a point
   a little outside it (along the outward reference vector) reachable at
   some orientation?  Then the trace has followed a bifurcation path into
   the workspace past a P-I point (4.2.6).  The tracer jumps out along that
   vector to the true boundary (problem (i)), traces the new branch back
   clockwise ((4.12), (4.13)) until it crosses the old one, and puts the P-I
   point at the crossing of the two curves in the x-y plane.
4. *Voids* (2.2.7, 4.2.7): rays cold-started at the radiating point that end
   inside the traced outer boundary, and infeasible samples inside it, mark
   a void; it is traced from a point inside it with the minimizing ray
   problem and then the chord method (clockwise by construction).
5. *Redundancy* (chapter 5): where the only active inequality is a length
   limit of a leg attached at the working point, phi is not unique; the
   sub-problems then use the modified objectives (5.8)/(5.9), and (by the
   chord method) the component is traced with the +phi and the -phi
   modification and the two boundaries are superposed (the one enclosing the
   other's points is kept).
6. *Bifurcation points* (2.2.6, 3.3, step (vi) of 4.2.9): wherever the
   active set changes between neighbours, the least squares (3.22) or
   (3.23) locates the corner, which is inserted in order and labelled with
   the (X1X2X3) notation of 4.2.5.

Layout: the :class:`~casws.tracing.tracer.Tracer` composes one mixin class per role (their
methods share the tracer's state):

============== ==============================================================
module         role
============== ==============================================================
options        :class:`TraceOptions`, :class:`TraceError`
state          ``_Pt``, a traced point in the tracer's bookkeeping
oracle         feasibility oracle: min margins, reachability, samples, box
chord          the chord method: problem (b) steps and the loop (4.2.9)
ray            the modified ray method: sweeps, remapping, chains (2.2.8)
pi_points      P-I points (4.2.6): jump out, trace back, place, prune
bifurcation    bifurcation points (3.3, 4.2.9 (vi)) and their labels (4.2.5)
voids          voids (2.2.7, 4.2.7): finding, tracing, clearing
refine         local re-traces with shorter chords, tips of cut corners
checks         segment check, self-crossing, overlap, uncovered samples
tracer         the driver (:class:`Tracer`) and :func:`trace_workspace`
============== ==============================================================
"""

from __future__ import annotations

from ..geometry import dist_to_polyline as _dist_to_polyline
from .options import TraceError, TraceOptions
from .state import _Pt
from .tracer import METHODS, Tracer, trace_workspace

__all__ = ["TraceOptions", "trace_workspace", "Tracer", "TraceError"]
