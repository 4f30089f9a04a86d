"""The driver: one trace of one model, composed of the role mixins of :mod:`casws.tracing`,
and :func:`trace_workspace`, the entry point.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from ..geometry import shoelace, unit
from ..model import Manipulator, load_model
from ..problems import chord_problem, nearest_problem, radiating_problem, ray_problem
from ..result import BoundaryPoint, Loop, Workspace
from ..solvers import get_solver
from .bifurcation import BifurcationMixin
from .checks import ChecksMixin
from .chord import ChordMixin
from .options import TraceError, TraceOptions
from .oracle import OracleMixin
from .pi_points import PiPointsMixin
from .ray import RayMixin
from .refine import RefineMixin
from .state import _Pt
from .voids import VoidsMixin


METHODS = ("chord", "ray")


def trace_workspace(model, method: str = "chord", solver="lfopc", workspace: str = "maximal", phi=None,
                    phi_range=None, **options) -> Workspace:
    """Trace the complete workspace of a model: maximal, or another class of Merlet's.

    Parameters
    ----------
    model : str, path or Manipulator
        A model file or a loaded model.
    method : {"chord", "ray"}
    solver : {"lfopc", "ipopt"} or a Solver
    workspace : {"maximal", "constant", "inclusive", "total", "dextrous"}
        The class (:mod:`casws.workspaces`).
    phi : float, optional
        The orientation of the constant class, radians in [-pi, pi].
    phi_range : (float, float), optional
        [MIN, MAX] of the inclusive and total classes, radians in [-pi, pi].
    **options
        Fields of :class:`TraceOptions`.

    Returns
    -------
    Workspace
        With ``complete`` False (and ``missing`` saying what) when some part
        could not be traced.

    Raises
    ------
    ValueError
        An unknown method or class, or orientation data that do not fit the class.
    """
    if not isinstance(model, Manipulator):
        model = load_model(model)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    if workspace != "maximal" or phi is not None or phi_range is not None:
        from ..workspaces import trace_class      # derived models; no class-specific code in the tracer
        return trace_class(model, workspace, phi, phi_range, method, solver, **options)
    opts = TraceOptions(**options)
    return Tracer(model, method, solver, opts).run()


class Tracer(OracleMixin, ChordMixin, RayMixin, PiPointsMixin, BifurcationMixin, VoidsMixin, RefineMixin,
             ChecksMixin):
    """One trace of one model (see :mod:`casws.tracing` for the algorithm)."""

    def __init__(self, model: Manipulator, method: str, solver, opts: TraceOptions):
        self.m = model
        self.method = method
        self.opts = opts
        self.L = model.length_scale
        self.l = float(opts.chord_length) if opts.chord_length else self.L / 20.0   # (4.2.4)
        if not self.l > 0:
            raise ValueError("chord length must be positive")
        self._lmin = self.l            # the shortest chord used (local re-traces halve it)
        self._chord_overrides = {}     # solver options for problem (b) in local re-traces
        sopts = dict(opts.solver_options)
        self.solver = get_solver(solver, **sopts)
        self.ray = ray_problem(model)
        self.chord = chord_problem(model)
        self.nearest = nearest_problem(model)
        self.names = model.constraint_names
        self.n_sub = 0
        self.n_fail = 0
        self.failures = []
        self.missing = []
        self.radiating = []
        self._lengths_only = all(u == "length" for u in model.constraint_units)   # no joint or phi limits
        self._redundant_names = {f"{leg.name}.{s}" for leg in model.legs
                                 if math.hypot(*leg.platform_xy) <= 1e-12 * max(1.0, self.L)
                                 for s in ("min", "max")} if model.has_w else set()
        # (active_a, active_b) -> True where a change of active set needs no corner: a derived
        # model (casws.workspaces) sets it for copies of one constraint at neighbouring phi.
        self.smooth_change = None
        self._bxy = np.array([leg.base_xy for leg in model.legs], float)
        pn = np.array([math.hypot(*leg.platform_xy) for leg in model.legs])
        slack = 1e-9 * max(1.0, self.L)
        self._reach_lo = np.array([leg.min for leg in model.legs]) - pn - slack
        self._reach_hi = np.array([leg.max for leg in model.legs]) + pn + slack
        # The feasibility oracle's builds first (used by every sample search and
        # check, whatever the solver; small, and started at once), then the
        # solver's problems, announced before the sample search so that LFOPC's
        # kernels are built after the build delay even if the run is long.
        for b in self._BATCHES:
            self._minmargin(b)
        self.solver.prepare((self.chord, self.ray) if method == "chord" else (self.ray,))
        self.t0 = time.perf_counter()

    def log(self, msg):
        if self.opts.progress:
            print(f"[casws {time.perf_counter() - self.t0:6.2f}s] {msg}", file=sys.stderr, flush=True)

    def solve(self, problem, x0, p, kind=None, overrides=None):
        r = self.solver.solve(problem, x0, p, **overrides) if overrides else self.solver.solve(problem, x0, p)
        if overrides:
            r.info["options"] = dict(overrides)      # so that a replay (crosscheck) solves the same problem
        if self.opts.record is not None:
            self.opts.record.append((kind or problem.kind, problem, np.array(x0, float), np.array(p, float), r))
        self.n_sub += 1
        if not r.success:
            self.n_fail += 1
            if len(self.failures) < 50:
                self.failures.append({"kind": kind or problem.kind, "status": r.status, "message": r.message[:200]})
        return r

    def x_of(self, u, w):
        return self.ray.encode(u, None if w is None else [w])

    def uw_of(self, x):
        """(u, phi) of an NLP point; phi wrapped into [-pi, pi] when it is not limited (2.3).

        Unlimited, phi is periodic and drifts by whole turns along a trace; wrapped, the
        orientations of neighbouring points can be compared and averaged.
        """
        u = self.ray.decode_u(x)
        w = self.ray.decode_w(x)
        if w is None:
            return u, None
        w = float(w[0])
        return u, (w if self.m.orientation else math.remainder(w, 2 * math.pi))

    def model_active(self, r):
        return tuple(n for n in r.active if n in self.names)

    def radiating_point(self):
        """Radiating point by (2.12), made feasible by the nearest-feasible problem."""
        if self.opts.radiating_point is not None:
            u0 = np.asarray(self.opts.radiating_point, float)
            ok, w = self.reachable(u0)
            if not ok:
                raise TraceError(f"the given radiating point {tuple(u0)} is not in the workspace")
            return u0, w
        rp = radiating_problem(self.m)
        samples, feas, sphi, best = self._samples
        lo, hi = self.bbox()
        # Start (2.12) from the feasible sample nearest the middle of the reach: the least
        # squares has mirror-image solutions and a symmetric start would sit between them.
        good = samples[feas]
        if len(good) == 0:
            return None, None
        mid = 0.5 * (lo + hi)
        k0 = int(np.argmin(np.hypot(*(good - mid).T)))
        r = self.solve(rp, rp.encode(good[k0]), rp.pack())
        u0 = rp.decode_u(r.x)
        ok, w = self.reachable(u0)
        if r.success and ok:
            return u0, w
        # (2.12) ignores the joint and orientation limits: take the nearest feasible configuration.
        _, wb = self.best_phi(u0[None])
        x0 = self.x_of(u0, None if not self.m.has_w else float(wb[0]))
        r = self.solve(self.nearest, x0, self.nearest.pack(ut=u0))
        if r.success:
            u, w = self.uw_of(r.x)
            ok, w2 = self.reachable(u, w)
            if ok:
                return u, w2
        # fall back on the most comfortably feasible sample
        k = int(np.argmax(np.where(feas, best, -np.inf)))
        return samples[k], (float(sphi[k]) if self.m.has_w else None)

    def ray_point(self, u0, w0, s, x0=None, sense=1.0, phi_sign=0.0):
        """Problem (i)/(a) from u0 along s; returns (result, u, w)."""
        s = unit(s)
        x0 = self.x_of(u0, w0) if x0 is None else x0
        r = self.solve(self.ray, x0, self.ray.pack(u0=u0, s=s, sense=sense, phi_sign=phi_sign), "ray")
        u, w = self.uw_of(r.x)
        return r, u, w

    def redundant(self, active):
        return bool(self.opts.redundancy and len(active) == 1 and active[0] in self._redundant_names)

    def trace_outer(self, u0, w0, phi_sign=0.0):
        """Trace the outer boundary of the component containing u0; returns (points, closed)."""
        if self.method == "ray":
            return self.ray_loop(u0, w0, phi_sign)
        s = np.array([1.0, 0.0])
        r, ub, wb = self.ray_point(u0, w0, s)                   # problem (a) (4.2.3)
        if not r.success:
            return [], False
        start = _Pt(ub, wb, self.model_active(r), s)
        if not self.on_boundary(ub, s):
            start = self._outwards(start, s)
            if start is None:
                return [], False
        self.radiating.append(tuple(map(float, u0)))
        pts, closed, _ = self.chord_loop(start, 1.0, phi_sign)
        return pts, closed

    def trace_void(self, ub, wb, act, s_in, phi_sign=0.0):
        """Trace a void from its boundary point ub; s_in points into the void (out of A)."""
        if self.method == "ray":
            # rays with the minimizing problem from a point inside the void (2.2.7)
            uv = ub + 0.5 * self.l * s_in
            delta = math.radians(self.opts.ray_step)
            pts = self.ray_sweep(uv, wb, math.atan2(-s_in[1], -s_in[0]), 2 * math.pi, delta, sense=-1.0,
                                 phi_sign=phi_sign, x0=self.x_of(ub, wb))
            pts, failed = self._drop_failed(pts)
            self.radiating.append(tuple(map(float, uv)))
            pts = pts[::-1]
            done = self._ray_complete(pts, delta, phi_sign, failed) if len(pts) >= 3 else pts
            if len(done) >= 3 and shoelace(np.array([p.u for p in done])) < 0:
                pts = done
            # else the remapping left the void through a passage to the outside narrower than the
            # rays resolve (it then runs round the outer boundary): the void as swept is kept
            # and the refinement and the segment check of run() decide
            return pts, len(pts) >= 3
        start = _Pt(ub, wb, act, unit(s_in))
        pts, closed, _ = self.chord_loop(start, 1.0, phi_sign)
        return pts, closed

    def _redundant_loop(self, pts):
        return any(self.redundant(p.active) for p in pts)

    def component(self, u0, w0):
        """Outer boundary of one component, with the chord method's +phi/-phi passes where
        redundant (chapter 5)."""
        pts, closed = self.trace_outer(u0, w0, 0.0)
        # Not by the ray method: with (5.8), a redundant ray of problem (i) is polished with
        # the plain objective (ray_at), and the farthest point of the ray does not depend on
        # phi; the +phi and -phi passes would retrace the same x-y boundary (scripts/
        # reproduce_thesis.py, Figure 5-3: to 1.8e-4 of the diameter, the polygons' resolution), only
        # with other orientations.
        if self.opts.redundancy and self.method == "chord" and pts and self._redundant_loop(pts):
            self.log("  redundant boundary: tracing with the +phi and -phi modifications (5.8)/(5.9)")
            passes = [(pts, closed)]
            for sign in (1.0, -1.0):
                nmiss = len(self.missing)
                q, c = self.trace_outer(u0, w0, sign)
                if not c:
                    del self.missing[nmiss:]
                passes.append((q, c))
            good = [(shoelace(np.array([p.u for p in q])), q, c) for q, c in passes if c and len(q) >= 3]
            if good:
                # superpose: keep the pass whose boundary encloses the others (the largest area)
                _, pts, closed = max(good, key=lambda t: t[0])
        return pts, closed

    def run(self) -> Workspace:
        t0 = time.perf_counter()
        self.log(f"tracing {self.m.name} by the {self.method} method, solver {self.solver.name}, l = {self.l:.4g}")
        samples, feas, sphi, _ = self.feasible_samples()
        n_feas = int(feas.sum())
        self.log(f"{n_feas} of {len(samples)} samples feasible")
        loops = []          # (component, kind, pts, closed)
        comp = 0
        u0, w0 = self.radiating_point()
        if u0 is None and n_feas == 0:
            raise TraceError(f"{self.m.name}: no feasible configuration found (empty workspace?)")
        pending = [(u0, w0)] if u0 is not None else []
        tried = 0
        while True:
            if not pending:
                unc = self._uncovered(samples[feas], loops)
                if len(unc) == 0:
                    break
                k = unc[0]
                pending.append((samples[feas][k], float(sphi[feas][k]) if self.m.has_w else None))
            if comp >= self.opts.max_components or tried > self.opts.max_components + 4:
                self.missing.append("too many components or failed attempts")
                break
            u, w = pending.pop(0)
            tried += 1
            self.log(f"component {comp}: radiating point ({u[0]:.4g}, {u[1]:.4g})")
            pts, closed = self.component(u, w)
            if len(pts) < 3:
                self.missing.append(f"no boundary found from ({u[0]:.4g}, {u[1]:.4g})")
                continue
            # Traced with the workspace on the left, an outer boundary runs counter-clockwise and
            # a void clockwise: a ray that met a void first gave a void, and the samples still
            # uncovered lead to the outer boundary later.
            kind = "outer" if shoelace(np.array([p.u for p in pts])) > 0 else "void"
            loops.append((comp, kind, pts, closed))
            if kind == "outer":
                self._find_voids(comp, u, w, loops)
                comp += 1
        # voids from infeasible samples inside the traced regions
        self._voids_from_samples(samples[~feas], loops)
        loops = [(c, k, self.insert_bifurcations(pts) if (closed or len(pts) > 3) else pts, closed)
                 for c, k, pts, closed in loops]
        loops = [(c, k, self._prune_interior(pts) if closed else pts, closed) for c, k, pts, closed in loops]
        self._refine_loops(loops)
        ws = self._assemble(loops)
        bad = self._segment_check(ws)
        if bad:
            self.missing.append(f"{len(bad)} boundary segments do not follow the boundary, the first between "
                                f"({bad[0][0][0]:.4g}, {bad[0][0][1]:.4g}) and ({bad[0][1][0]:.4g}, {bad[0][1][1]:.4g})")
        unc = self._uncovered(samples[feas], loops)
        if len(unc):
            self.missing.append(f"{len(unc)} feasible samples lie outside every traced component")
        for i, j in self._overlapping(ws):
            self.missing.append(f"the outer boundaries of components {i} and {j} overlap (one component "
                                f"traced twice, or two that are one)")
        ws.complete = not self.missing and all(lp.closed for lp in ws.loops)
        ws.missing = list(dict.fromkeys(self.missing))
        ws.stats = {"subproblems": self.n_sub, "failed": self.n_fail, "seconds": time.perf_counter() - t0,
                    "samples": int(len(samples)), "feasible_samples": n_feas,
                    "chord_length": self.l, "shortest_chord": self._lmin, "length_scale": self.L,
                    "failures": self.failures[:20]}
        self.log(f"done: {ws.n_components} components, {ws.n_voids} voids, area {ws.area:.6g}")
        return ws

    def _assemble(self, loops) -> Workspace:
        out = []
        for comp, kind, pts, closed in loops:      # bifurcation points already inserted (run)
            bps = []
            for p in pts:
                legs = self.m.legs_at(p.u[0], p.u[1], 0.0 if p.w is None else p.w)
                bps.append(BoundaryPoint(x=float(p.u[0]), y=float(p.u[1]), phi=None if p.w is None else float(p.w),
                                         legs=[float(v) for v in legs], active=list(p.active),
                                         bifurcation=bool(p.bif), label=p.label if p.bif else None,
                                         pi_point=bool(p.pi)))
            out.append(Loop(component=comp, kind=kind, closed=bool(closed), points=bps))
        return Workspace(model=self.m.name, method=self.method, solver=self.solver.name, loops=out,
                         radiating_points=list(dict.fromkeys(self.radiating)),
                         base=dict(self.m.base),
                         options={"chord_length": self.l, "ray_step": self.opts.ray_step})
