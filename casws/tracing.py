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
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from .compiled import compiled
from .model import Manipulator, load_model
from .problems import (bifurcation_family, bifurcation_weights, chord_problem, nearest_problem, pi_point_problem,
                       radiating_problem, ray_problem)
from .result import BoundaryPoint, Loop, Workspace, dist_to_polyline, segment_distances, shoelace, winding
from .solvers import get_solver

__all__ = ["TraceOptions", "trace_workspace", "Tracer", "TraceError"]

METHODS = ("chord", "ray")


class TraceError(RuntimeError):
    """A trace could not start (for example: no feasible configuration at all)."""


@dataclass
class TraceOptions:
    """Options of a trace (all lengths in the model's units).

    Attributes
    ----------
    chord_length : float or None
        Chord l of problem (b); default one twentieth of the mean actuator
        range (4.2.4).
    ray_step : float
        Ray increment delta in degrees (2.2.8), default 5.
    k_max : int
        Most chord steps per loop (K_max of 4.2.9).
    samples : int
        Grid points per axis of the feasible-sample search.
    phi_samples : int
        Orientations tried per sample point.
    radiating_point : (float, float) or None
        Start from this radiating point instead of (2.12).
    check_eps : float
        Outward offset of the boundary check, as a fraction of l.
    redundancy : bool
        Detect redundancy and trace with both phi modifications.
    record : list or None
        If a list, every sub-problem is appended to it as
        ``(kind, problem, x0, p, SolveResult)`` (for cross-checking).
    """

    chord_length: float | None = None
    ray_step: float = 5.0
    k_max: int = 4000
    samples: int = 48
    phi_samples: int = 120
    radiating_point: tuple | None = None
    check_eps: float = 0.1
    redundancy: bool = True
    max_components: int = 12
    max_voids: int = 12
    progress: bool = False
    solver_options: dict = field(default_factory=dict)
    record: list | None = None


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
        from .workspaces import trace_class      # derived models; no class-specific code in the tracer
        return trace_class(model, workspace, phi, phi_range, method, solver, **options)
    opts = TraceOptions(**options)
    return Tracer(model, method, solver, opts).run()


def _rot(v, ang):
    c, s = math.cos(ang), math.sin(ang)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _unit(v):
    n = float(np.hypot(v[0], v[1]))
    return np.asarray(v, float) / n if n > 0 else np.asarray(v, float)


def _seg_intersect(p1, p2, q1, q2):
    """Intersection parameters (t, s) of segments p1p2 and q1q2, or None."""
    d1, d2 = p2 - p1, q2 - q1
    den = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(den) < 1e-300:
        return None
    r = q1 - p1
    t = (r[0] * d2[1] - r[1] * d2[0]) / den
    s = (r[0] * d1[1] - r[1] * d1[0]) / den
    if 0.0 <= t <= 1.0 and 0.0 <= s <= 1.0:
        return t, s
    return None


_dist_to_polyline = dist_to_polyline


@dataclass
class _Pt:
    """A traced point in the tracer's own bookkeeping."""

    u: np.ndarray
    w: float | None
    active: tuple
    s1: np.ndarray            # outward reference vector at the point
    bif: bool = False
    label: str | None = None
    pi: bool = False
    switched: bool = False    # chord step moved to an earlier feasible point by the arc check
    bnd: bool | None = None   # Tracer.on_boundary(u, s1), when already known


@lru_cache(maxsize=None)
def _minmargin_map(model: Manipulator, b: int):
    """Min scaled margin over the constraints (lengths divided by L), mapped over b points:
    ``f(U (2, b), W (nw, b)) -> [m (b,)]`` on numpy arrays, built once per model and batch
    size (like the problems, :mod:`casws.problems`)."""
    u, w = model.symbols()
    gscale = np.array([model.length_scale if un == "length" else 1.0 for un in model.constraint_units])
    mm = ca.mmin(model.margin_expr(u, w) / ca.DM(gscale))
    # The feasibility oracle is evaluated ~10^5 times per trace: compiled once, from the
    # disk cache in later runs, and in this run as soon as the background build lands
    # (built at once, not after the delay: a small build that lands within a short run).
    # (swap=True: called on numpy arrays through the Function's buffer, casws.fastcall.)
    return compiled(ca.Function(f"minmargin_{b}", [u, w], [mm], ["u", "w"], ["m"]).map(b, "serial"),
                    swap=True, soon=True)


class Tracer:
    """One trace of one model (see the module docstring for the algorithm)."""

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

    # ---------------------------------------------------------------- utils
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

    # ------------------------------------------------------ feasibility oracle
    _BATCHES = (16, 128, 1024)

    def _minmargin(self, n):
        """The feasibility oracle for a batch of at least min(n, 1024) points (three fixed
        batch sizes): :func:`_minmargin_map`, shared by every tracer of the model."""
        b = next((b for b in self._BATCHES if b >= n), self._BATCHES[-1])
        return _minmargin_map(self.m, b), b

    def min_margins(self, U, W):
        """Min scaled margin at many (u, phi) pairs: U (n, 2), W (n,) (ignored without w).

        Points that no leg can reach at any orientation (|P - b_i| outside
        [l_min - |p_i|, l_max + |p_i|], the triangle inequality on (4.15)) are
        not evaluated: their value is a negative lower bound.
        """
        U = np.asarray(U, float).reshape(-1, 2)
        W = np.asarray(W, float).reshape(-1) if self.m.has_w else np.zeros(len(U))
        out = np.full(len(U), -1.0)
        q = np.hypot(U[:, None, 0] - self._bxy[None, :, 0], U[:, None, 1] - self._bxy[None, :, 1])
        maybe = np.flatnonzero(np.all((q >= self._reach_lo) & (q <= self._reach_hi), axis=1))
        k = 0
        while k < len(maybe):
            f, B = self._minmargin(len(maybe) - k)
            idx = maybe[k:k + B]
            n = len(idx)
            Ub = np.zeros((2, B))
            Ub[:, :n] = U[idx].T
            Ub[:, n:] = U[idx[0]][:, None]
            Wb = np.zeros((self.m.nw, B))
            if self.m.has_w:
                Wb[0, :n] = W[idx]
            out[idx] = f(Ub, Wb)[0][:n]
            k += B
        return out

    def _phi_span(self):
        """(lo, hi) of the sampled orientations: the orientation limits (2.3) within [-pi, pi]."""
        lim = self.m.orientation
        return (-math.pi, math.pi) if lim is None else (max(-math.pi, lim[0]), min(math.pi, lim[1]))

    def phis(self):
        # Within the orientation limits: outside them every sample is infeasible, and a narrow
        # range (an inclusive class of 20 degrees) would get a sixth of the samples.
        lo, hi = self._phi_span()
        k = self.opts.phi_samples
        return lo + (np.arange(k) + 0.5) * ((hi - lo) / k)

    def best_phi(self, pts):
        """For each point, the sampled orientation with the largest min margin."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        if not self.m.has_w:
            return self.min_margins(pts, np.zeros(len(pts))), np.full(len(pts), np.nan)
        ph = self.phis()
        U = np.repeat(pts, len(ph), axis=0)
        W = np.tile(ph, len(pts))
        mm = self.min_margins(U, W).reshape(len(pts), len(ph))
        k = mm.argmax(axis=1)
        return mm[np.arange(len(pts)), k], ph[k]

    def reachable(self, u, hint_w=None):
        """(True, phi) if a configuration with working point u satisfies every constraint.

        Tries ``phi_samples`` orientations, then refines tenfold, twice, around
        the best one and the best three local maxima of the samples (a feasible
        orientation window narrower than the sample spacing is still found when
        a sample near it is close to feasible, even if another orientation
        range has a better sample), and up to ``REACH_ROUNDS`` times while the
        best margin is close enough to zero for a finer window to exist.
        """
        u = np.asarray(u, float)
        if not self.m.has_w:
            return bool(self.min_margins(u[None], [0.0])[0] >= 0), None
        ph = self.phis()
        if hint_w is not None:
            ph = np.append(ph, np.asarray(hint_w, float).reshape(-1))
        mm = self.min_margins(np.repeat(u[None], len(ph), axis=0), ph)
        k = int(np.argmax(mm))
        if mm[k] >= 0:
            return True, float(ph[k])
        K = self.opts.phi_samples
        lo, hi = self._phi_span()
        step = (hi - lo) / K
        if self._lengths_only and mm[:K].max() < -self._phi_tol():
            # no orientation between the samples can reach zero: a proof when every constraint
            # is a leg length (the bound of _phi_tol holds everywhere, feasible or not)
            return False, float(ph[k])
        reg = mm[:K]
        peaks = np.flatnonzero((reg >= np.roll(reg, 1)) & (reg >= np.roll(reg, -1)))
        cen = np.unique(np.append(peaks[np.argsort(reg[peaks])[::-1][:3]], k))
        phc, val = ph[cen].astype(float), mm[cen].astype(float)
        lip = 2.0 * self._phi_tol() / step          # bound on |d margin / d phi| (scaled)
        for rnd in range(self.REACH_ROUNDS):
            # Past the second round, only while the best margin is within what the next
            # rounds could still gain (|d margin / d phi| times twice the window searched):
            # windows of 1e-5 rad occur where two length limits nearly meet (a slit's mouth).
            if rnd >= 2 and val.max() < -lip * 2.0 * step:
                break
            loc = phc[:, None] + np.linspace(-step, step, 21)[None, :]
            m2 = self.min_margins(np.repeat(u[None], loc.size, axis=0), loc.ravel()).reshape(loc.shape)
            j = np.argmax(m2, axis=1)
            better = m2[np.arange(len(j)), j] > val
            phc = np.where(better, loc[np.arange(len(j)), j], phc)
            val = np.where(better, m2[np.arange(len(j)), j], val)
            if val.max() >= 0:
                return True, float(phc[np.argmax(val)])
            step /= 10
        return False, float(phc[np.argmax(val)])

    #: Most rounds of the orientation refinement in :meth:`reachable` (each tenfold finer):
    #: feasible windows down to about 2 pi / phi_samples / 10^5 (5e-7 rad by default) are found.
    REACH_ROUNDS = 6

    # ------------------------------------------------------------- samples
    def bbox(self):
        """Box holding every reachable working point: |P - b_i| <= l_max_i + |p_i| for each leg."""
        lo, hi = np.full(2, -np.inf), np.full(2, np.inf)
        for leg in self.m.legs:
            r = leg.max + math.hypot(*leg.platform_xy)
            lo = np.maximum(lo, np.array(leg.base_xy) - r)
            hi = np.minimum(hi, np.array(leg.base_xy) + r)
        return lo, hi

    def feasible_samples(self):
        lo, hi = self.bbox()
        n = self.opts.samples
        xs = np.linspace(lo[0], hi[0], n + 2)[1:-1]
        ys = np.linspace(lo[1], hi[1], n + 2)[1:-1]
        X, Y = np.meshgrid(xs, ys)
        pts = np.column_stack([X.ravel(), Y.ravel()])
        best, ph = self.best_phi(pts)
        self.sample_spacing = float(max((hi - lo) / (n + 1)))
        feas = best >= 0
        self._samples = (pts, feas, ph, best)
        return self._samples

    # ------------------------------------------------------------ problems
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
        s = _unit(s)
        x0 = self.x_of(u0, w0) if x0 is None else x0
        r = self.solve(self.ray, x0, self.ray.pack(u0=u0, s=s, sense=sense, phi_sign=phi_sign), "ray")
        u, w = self.uw_of(r.x)
        return r, u, w

    def on_boundary(self, u, s1, w=None):
        """True when no configuration reaches a point a little outside u along s1."""
        eps = self.opts.check_eps * self.l
        ok, _ = self.reachable(u + eps * _unit(s1))
        return not ok

    def redundant(self, active):
        return bool(self.opts.redundancy and len(active) == 1 and active[0] in self._redundant_names)

    # ------------------------------------------------------------ chord step
    def _solve_chord(self, pt: _Pt, x0, direction, phi_sign):
        """One problem (b); with a redundancy modification (5.9), polished with the plain
        omega afterwards so that the reach is not traded against phi.  ``r.f`` is omega."""
        p0 = self.chord.pack(ub=pt.u, s1=pt.s1, l=self.l, direction=direction, phi_sign=0.0)
        if phi_sign:
            p1 = self.chord.pack(ub=pt.u, s1=pt.s1, l=self.l, direction=direction, phi_sign=phi_sign)
            r = self.solve(self.chord, x0, p1, "chord", self._chord_overrides)
            if r.success:
                r2 = self.solve(self.chord, r.x, p0, "chord", self._chord_overrides)
                return r2 if r2.success else r2
            return r
        return self.solve(self.chord, x0, p0, "chord", self._chord_overrides)

    def _point_of(self, pt: _Pt, r, direction):
        u, w = self.uw_of(r.x)
        # (4.10) / (4.13): the new reference vector is perpendicular to s2 and points out.
        s1 = _rot(_unit(u - pt.u), -direction * math.pi / 2)
        return _Pt(u, w, self.model_active(r), s1)

    def _arc_check(self, pt: _Pt, omega, direction, k=12):
        """Feasible points on the circle before the found one (omega' < omega)?

        Problem (b) asks for the *first* feasible point counter-clockwise from
        s1, over every orientation; a local solve can stop at a later one (on
        another bifurcation path, e.g. past a P-I point).  Samples of the arc,
        each tried at many orientations, say whether an earlier feasible point
        exists; returns the earliest as (u, phi), or None.
        """
        if omega <= 1e-6:
            return None
        ang = omega * np.arange(1, k) / k
        c, s = np.cos(direction * ang), np.sin(direction * ang)
        d = np.column_stack([c * pt.s1[0] - s * pt.s1[1], s * pt.s1[0] + c * pt.s1[1]])
        pts = pt.u + self.l * d
        best, ph = self.best_phi(pts)
        ok = np.flatnonzero(best >= 0)
        if len(ok) == 0:
            return None
        i = int(ok[0])
        return pts[i], (float(ph[i]) if self.m.has_w else None)

    def chord_step(self, pt: _Pt, direction: float, phi_sign: float):
        """Problem (b) from pt: the next boundary point on the circle of radius l, or None."""
        tangent = _rot(pt.s1, direction * math.pi / 2)
        best = None
        # Start on the circle where the boundary most likely continues (along the previous
        # chord, i.e. perpendicular to s1) with the previous orientation; other starts only
        # when that fails or lands on an unlikely angle.  A ring of further starts reaches
        # the feasible arc past sharp corners.
        starts = [(0.0, 0.0), (0.0, 0.4), (0.0, -0.4)] + [(a, 0.0) for a in
                                                          (0.6, -0.6, 1.2, 1.8, 2.4, 3.0, -2.4, -1.8, -1.2)]
        if pt.w is not None:
            starts += [(a, dp) for a in (0.6, 1.2, 1.8, 2.4) for dp in (0.8, -0.8)]
        for ang, dphi in starts:
            d = _rot(tangent, direction * ang)
            w0 = None if pt.w is None else pt.w + dphi
            r = self._solve_chord(pt, self.x_of(pt.u + self.l * d, w0), direction, phi_sign)
            if r.success:
                if best is None or r.f < best[1] - 1e-9:
                    best = (self._point_of(pt, r, direction), r.f)
                if ang == 0.0 and dphi == 0.0 and 0.05 < r.f < 1.5 * math.pi:
                    break
        if best is None:
            return None
        for _ in range(3):       # the first feasible point over every orientation
            earlier = self._arc_check(pt, best[1], direction)
            if earlier is None:
                break
            r = self._solve_chord(pt, self.x_of(*earlier), direction, phi_sign)
            if not (r.success and r.f < best[1] - 1e-9):
                break
            best = (self._point_of(pt, r, direction), r.f)
            best[0].switched = True
        return best[0]

    # ------------------------------------------------------------ chord loop
    def chord_loop(self, start: _Pt, direction=1.0, phi_sign=0.0, stop=None, max_steps=None, end=None):
        """Chord-trace from ``start`` (4.2.9).

        Forward mode (``stop`` None): until closure (4.11) or K_max, handling P-I
        points by :meth:`_jump`; with ``end`` (a point on the boundary ahead), until
        a point within l of it instead of closure (a local re-trace; ``closed``
        then says that ``end`` was reached).  Backward mode: until the segment just
        traced crosses the polyline ``stop``; returns the crossing too.

        Returns
        -------
        (points, closed, crossing)
        """
        pts = [start]
        if max_steps:
            kmax = max_steps
        else:
            # K_max (4.2.9), and at most four times the perimeter of the reach box in chords: a
            # loop longer than that is cycling (e.g. after a P-I jump that missed its branch).
            lo, hi = self.bbox()
            kmax = min(self.opts.k_max, int(8 * float(np.sum(hi - lo)) / self.l) + 100)
        l = self.l
        jumped = False
        for k in range(kmax):
            cur = pts[-1]
            ps = phi_sign if self.redundant(cur.active) else 0.0
            new = self.chord_step(cur, direction, ps)
            if new is None:
                if stop is None:
                    self.missing.append(f"chord step failed near ({cur.u[0]:.4g}, {cur.u[1]:.4g})")
                return pts, False, None
            if stop is not None:
                hit = self._crossing(cur.u, new.u, stop)
                if hit is not None:
                    return pts, False, hit
                pts.append(new)
                continue
            if not self.on_boundary(new.u, new.s1):
                # The path went into the workspace past a P-I point (4.2.6).
                res = self._jump(pts, new, direction, phi_sign)
                if res is None:
                    self.missing.append(f"lost the boundary near ({new.u[0]:.4g}, {new.u[1]:.4g})")
                    return pts, False, None
                pts = res
                jumped = True
                continue
            if new.switched and len(pts) >= 2:
                # The first feasible point lies on another path: the two paths cross at a P-I
                # point (4.2.6) that may lie behind cur, less than the check depth inside.
                pts = self._pi_behind(pts, new)
            if end is not None:
                if float(np.hypot(*(new.u - end))) <= l:
                    # not past the end point, nor so near it that the last chord is a sliver
                    if float(np.dot(new.u - end, end - cur.u)) < 0.0 and np.hypot(*(new.u - end)) > 0.25 * l:
                        pts.append(new)
                    return pts, True, None
            elif len(pts) > 2:
                d0 = float(np.hypot(*(new.u - pts[0].u)))
                d1 = float(np.hypot(*(new.u - pts[1].u)))
                close = (d0 <= l and d1 <= l) or (jumped and d0 <= l)    # termination (4.11)
                close = close or (d0 <= l and self._crossing(cur.u, new.u, [p.u for p in pts[:3]]) is not None)
                if close:
                    # keep the new point only if it is not past the start (an overshoot would
                    # make the closing segment run backwards)
                    if float(np.dot(new.u - pts[0].u, pts[1].u - pts[0].u)) <= 0.0:
                        pts.append(new)
                    return pts, True, None
            pts.append(new)
            if len(pts) % 250 == 0:
                self.log(f"  {len(pts)} boundary points")
        self.missing.append(f"chord trace did not close within K_max = {kmax} steps")
        return pts, False, None

    @staticmethod
    def _crossing(a, b, poly):
        """First crossing of segment ab with the open polyline ``poly``: (j, point) or None."""
        best = None
        for j in range(len(poly) - 1):
            t = _seg_intersect(a, b, np.asarray(poly[j]), np.asarray(poly[j + 1]))
            if t is not None and t[0] > 1e-9 and (best is None or t[0] < best[0]):
                best = (t[0], j, a + t[0] * (b - a))
        return None if best is None else (best[1], best[2])

    def _jump(self, pts, new: _Pt, direction, phi_sign):
        """After a P-I point: jump out to the true boundary, trace back, intersect.

        Returns the new list of points (old branch up to the P-I point, the
        P-I point, the new branch up to the jump point), or None.
        """
        s = _unit(new.s1)
        b0 = self._outwards(_Pt(new.u, new.w, new.active, s), s)   # problem (i) out to the boundary
        if b0 is None:
            return None
        u2 = b0.u
        old = [p.u for p in pts] + [new.u]
        self.log(f"  P-I point near ({new.u[0]:.4g}, {new.u[1]:.4g}); new branch from ({u2[0]:.4g}, {u2[1]:.4g})")
        nmax = int(3 * np.hypot(*(u2 - pts[-1].u)) / self.l) + 60
        back, _, hit = self.chord_loop(b0, -direction, phi_sign, stop=old, max_steps=nmax)
        if hit is None:
            self.missing.append(f"P-I point near ({new.u[0]:.4g}, {new.u[1]:.4g}) not resolved")
            return pts + [b0]
        j, xpt = hit
        j = min(j, len(pts) - 1)
        xpt, wpi = self._refine_pi(np.asarray(xpt, float), pts[j], back[-1])
        act = tuple(sorted(set(pts[j].active) | set(back[-1].active)))
        pi_pt = _Pt(xpt, wpi, act, pts[j].s1, pi=True)
        # The backward branch reversed; outward vectors stay outward in either direction.
        return pts[:j + 1] + [pi_pt] + list(reversed(back))

    def _pi_behind(self, pts, new: _Pt):
        """After a path switch onto ``new``: the P-I point where the last point's path crosses
        new's, by :func:`~casws.problems.pi_point_problem`.  Points past it (inside the
        workspace) are dropped and the P-I point is appended; ``pts`` unchanged if none."""
        cur = pts[-1]
        need = self.m.dof - 1
        if not self.m.has_w or len(cur.active) < need or len(new.active) < need:
            return pts
        sol = self._pi_solve(cur, new)
        if sol is None:
            return pts
        u, w1, _ = sol
        # the segment of the path (the last few chords, or cur -> new) nearest the P-I point
        poly = [p.u for p in pts[-4:]] + [new.u]
        d = [float(_dist_to_polyline(u[None], np.array(poly[j:j + 2]), closed=False)[0])
             for j in range(len(poly) - 1)]
        j = int(np.argmin(d))
        if d[j] > 0.25 * self.l:
            return pts
        keep = len(pts) - (len(poly) - 2) + j             # points up to the segment's start
        act = tuple(sorted(set(cur.active) | set(new.active)))
        return pts[:keep] + [_Pt(u, w1, act, pts[keep - 1].s1, pi=True)]

    def _prune_interior(self, pts):
        """Drop points a trace left inside the workspace where it changed paths, and put the
        P-I point (4.2.6) of the two paths in their place.

        A path followed past its crossing with another (a P-I point) runs inside the
        workspace; where the trace then moves onto the other path, the orientation jumps.
        Near every such jump (within four points), a point is interior when a ring of
        radius 1e-3 l about it is reachable all round.  Points on the boundary always
        have unreachable points that close.  Bifurcation and P-I points are kept.
        """
        n = len(pts)
        if not self.m.has_w or n < 6:
            return pts
        jumps = [i for i in range(n) if abs(math.remainder(pts[(i + 1) % n].w - pts[i].w, 2 * math.pi)) > 0.3]
        cand = sorted({(i + k) % n for i in jumps for k in range(-3, 5)})
        ang = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        ring = 1e-3 * self.l * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        interior = set()
        for i in cand:
            p = pts[i]
            if p.pi or p.bif:
                continue
            if all(self.reachable(p.u + d, p.w)[0] for d in ring):
                interior.add(i)
        if not interior or len(interior) > n // 3:
            return pts
        self.log(f"  {len(interior)} interior points past a change of path dropped")
        out = []
        for i in range(n):
            if i in interior:
                continue
            out.append(pts[i])
            j = (i + 1) % n
            if j not in interior:
                continue
            while j in interior:
                j = (j + 1) % n
            a, b = pts[i], pts[j]
            sol = self._pi_solve(a, b) if min(len(a.active), len(b.active)) >= self.m.dof - 1 else None
            if sol is not None and float(_dist_to_polyline(sol[0][None], np.array([a.u, b.u]), closed=False)[0]) \
                    <= self.l:
                act = tuple(sorted(set(a.active) | set(b.active)))
                out.append(_Pt(sol[0], sol[1], act, _unit(a.s1 + b.s1), pi=True))
        return out

    def _refine_pi(self, xpt, a: _Pt, b: _Pt):
        """The P-I point from the crossing of two chord polylines, refined by the least
        squares of :func:`~casws.problems.pi_point_problem` when both branches are
        curves of two active constraints; returns (u, phi on the old branch)."""
        need = self.m.dof - 1
        if self.m.has_w and len(a.active) >= need and len(b.active) >= need:
            pp = pi_point_problem(self.m, tuple(a.active[:need]), tuple(b.active[:need]))
            x0 = np.concatenate([xpt / self.L, [a.w, b.w]])
            r = self.solve(pp, x0, pp.pack(), "pi_point")
            u = pp.decode_u(r.x)
            if r.success and r.f < 1e-14 and np.hypot(*(u - xpt)) < 2 * self.l:
                return u, float(r.x[2])
        ok, w = self.reachable(xpt, a.w)
        return xpt, (w if ok else a.w)

    # ------------------------------------------------------------- ray sweep
    def ray_sweep(self, u0, w0, theta0, sweep, delta, sense=1.0, phi_sign=0.0, x0=None, farthest=False):
        """Problem (i) at increments delta from theta0 through ``sweep`` radians (2.2.8 step ii).

        Each problem starts from the previous solution (:meth:`ray_at`).
        Returns a list of _Pt (None where the ray failed).
        """
        n = max(1, int(round(abs(sweep) / delta)))
        step = math.copysign(delta, sweep)
        out = []
        x = self.x_of(u0, w0) if x0 is None else x0
        for k in range(n + (0 if abs(abs(sweep) - 2 * math.pi) < 1e-9 else 1)):
            pt = self.ray_at(u0, w0, theta0 + k * step, x, sense, phi_sign, farthest)
            out.append(pt)
            if pt is not None:
                x = self.x_of(pt.u, pt.w)
        return out

    def ray_at(self, u0, w0, th, x, sense=1.0, phi_sign=0.0, farthest=False):
        """Problem (i) (or the minimizing problem of 2.2.7, ``sense`` -1) on the ray from u0 at
        angle th, started from x; the boundary point as a _Pt, or None when the ray fails.

        With ``farthest``, a solution with reachable points farther out on its
        ray is moved out to the farthest (:meth:`_farthest`).
        """
        s = np.array([math.cos(th), math.sin(th)])
        r, u, w = self.ray_point(u0, w0, s, x0=x, sense=sense)
        ps = phi_sign if (r.success and self.redundant(self.model_active(r))) else 0.0
        if ps:   # (5.8), then polish with the plain objective
            r1, _, _ = self.ray_point(u0, w0, s, x0=r.x, sense=sense, phi_sign=ps)
            if r1.success:
                r2, _, _ = self.ray_point(u0, w0, s, x0=r1.x, sense=sense)
                if r2.success:
                    r = r2
                    u, w = self.uw_of(r.x)
        if not r.success:
            r, u, w = self.ray_point(u0, w0, s, sense=sense)       # cold start from u0
        if not r.success:
            return None
        pt = _Pt(u, w, self.model_active(r), s if sense > 0 else -s, bnd=True)
        if not self.on_boundary(u, pt.s1):
            # a local maximum (minimum) inside the workspace, optimal in (u, phi) but not in u
            # alone: go on along the ray, outwards (towards u0)
            pt2 = self._outwards(pt, pt.s1)
            pt.bnd = False
            if pt2 is not None:
                pt = pt2
                pt.bnd = True         # _outwards stops where on_boundary holds
        e = 1e-3 * self.l
        for _ in range(3):
            # A solution on a path that runs inside the workspace (past a P-I point, 4.2.6): a
            # point just beyond is reachable at another orientation; solve again from there.
            ok, wj = self.reachable(pt.u + e * pt.s1, pt.w)
            if not ok:
                break
            r2, u2, w2 = self.ray_point(u0, w0, s, x0=self.x_of(pt.u + e * pt.s1, wj), sense=sense)
            if not r2.success or float(np.dot(u2 - pt.u, pt.s1)) <= 0.0:
                break
            pt = _Pt(u2, w2, self.model_active(r2), pt.s1)
        if farthest and sense > 0:
            pt2 = self._farthest(u0, w0, pt, s)
            if pt2 is not pt:
                pt2.bnd = None
            pt = pt2
        return pt

    def _farthest(self, u0, w0, pt: _Pt, s):
        """The farthest boundary point of pt's component on the ray from u0 along s.

        Problem (i) asks for the global maximum (2.2.4); a local one, on a void
        (2.2.7) or on a nearer fold of the boundary, has feasible samples of the
        same component (:meth:`_sample_label`) farther out on the ray.  Problem
        (i) is then solved again from the farthest of them.  Samples of another
        component (a separate part of the workspace) are not followed.
        """
        labels, lo, dx = self._sample_labels()
        if labels is None:
            return pt
        lab = self._sample_label(pt.u)
        hi = lo + dx * (labels.shape[0] + 1)
        sph = self._samples[2].reshape(labels.shape)
        for _ in range(4):
            if lab is None:
                return pt
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(s > 0, (hi - pt.u) / s, np.where(s < 0, (lo - pt.u) / s, np.inf))
            h = 0.5 * float(dx.min())
            cand = pt.u + np.arange(2, max(2, int(float(np.min(t)) / h)) + 1)[:, None] * h * s
            k = np.rint((cand - lo) / dx - 1).astype(int)              # nearest sample (ix, iy)
            inside = np.all((k >= 0) & (k < labels.shape[0]), axis=1)
            ok = np.flatnonzero(inside)
            ok = ok[labels[k[ok, 1], k[ok, 0]] == lab]
            if len(ok) == 0:
                return pt
            c = int(ok[-1])
            wc = None if not self.m.has_w else float(sph[k[c, 1], k[c, 0]])
            r, u, w = self.ray_point(u0, w0, s, x0=self.x_of(cand[c], wc))
            if not r.success or float(np.dot(u - pt.u, s)) <= h or not self.reachable(u, w)[0]:
                return pt
            pt = _Pt(u, w, self.model_active(r), s)
            if not self.on_boundary(u, s):
                pt = self._outwards(pt, s) or pt
        return pt

    def _sample_labels(self):
        """The 4-connected components of the feasible samples: (labels (n, n) with -1 where
        infeasible, the low corner of the sample box, the spacing), or (None, None, None)."""
        if getattr(self, "_labels", None) is None:
            if getattr(self, "_samples", None) is None:
                return None, None, None
            n = self.opts.samples
            feas = self._samples[1].reshape(n, n)                       # [iy, ix]
            lab = np.full((n, n), -1)
            c = 0
            for start in zip(*np.nonzero(feas)):
                if lab[start] >= 0:
                    continue
                lab[start] = c
                stack = [start]
                while stack:
                    a, b = stack.pop()
                    for e in ((a + 1, b), (a - 1, b), (a, b + 1), (a, b - 1)):
                        if 0 <= e[0] < n and 0 <= e[1] < n and feas[e] and lab[e] < 0:
                            lab[e] = c
                            stack.append(e)
                c += 1
            lo, hi = self.bbox()
            self._labels = (lab, lo, (hi - lo) / (n + 1))               # as in feasible_samples
        return self._labels

    def _sample_label(self, u):
        """The component label of the feasible samples around u (its 3 x 3 neighbourhood),
        or None when there is none or more than one."""
        labels, lo, dx = self._sample_labels()
        if labels is None:
            return None
        k = np.rint((np.asarray(u, float) - lo) / dx - 1).astype(int)
        near = labels[max(k[1] - 1, 0):max(k[1] + 2, 0), max(k[0] - 1, 0):max(k[0] + 2, 0)]
        found = set(near[near >= 0].tolist())
        return found.pop() if len(found) == 1 else None

    def _outwards(self, pt: _Pt, s):
        """Problem (i) along s from pt, repeated until no point just beyond is reachable:
        the boundary point farther out along s (None if a solve fails)."""
        eps = self.opts.check_eps * self.l
        u, w, act = pt.u, pt.w, pt.active
        for _ in range(8):
            ok, wj = self.reachable(u + eps * s)
            if not ok:
                return _Pt(u, w, act, s)
            r, u, w = self.ray_point(u, w, s, x0=self.x_of(u + eps * s, wj))
            if not r.success:
                return None
            act = self.model_active(r)
        return None

    #: Most rounds of remapping in the modified ray method (2.2.8 steps (ii)-(v)).
    RAY_ROUNDS = 40

    def ray_loop(self, u0, w0, phi_sign=0.0):
        """The modified ray method (2.2.8) for one component's outer boundary.

        Step (ii) sweeps 2 pi from u0; steps (iv)-(v), done by the user in the
        thesis, are automated by :meth:`_ray_remap`.
        """
        delta = math.radians(self.opts.ray_step)
        raw = self.ray_sweep(u0, w0, 0.0, 2 * math.pi, delta, phi_sign=phi_sign, farthest=True)
        self.radiating.append(tuple(map(float, u0)))
        pts, failed = self._drop_failed(raw)
        pts = self._ray_complete(pts, delta, phi_sign, failed)
        return pts, len(pts) >= 3

    def _ray_complete(self, pts, delta, phi_sign, failed=()):
        """Missed sections remapped (:meth:`_ray_remap`), the bifurcation points located as
        step (ii) asks, and the sections next to them remapped again (between a ray point and
        a corner the boundary may bulge by more than the check allows)."""
        pts = self._ray_remap(pts, delta, phi_sign, failed)
        if len(pts) < 3:
            return pts
        return self._ray_remap(self.insert_bifurcations(pts), delta, phi_sign)

    @staticmethod
    def _drop_failed(raw):
        """The points of a sweep without its failed rays, and the (id, id) pairs of the
        neighbours of each failure: a constraint violation marks a missed section (2.2.5)."""
        pts = [p for p in raw if p is not None]
        failed = set()
        n = len(raw)
        for k, p in enumerate(raw):
            if p is None:
                before = next((raw[(k - j) % n] for j in range(1, n) if raw[(k - j) % n] is not None), None)
                after = next((raw[(k + j) % n] for j in range(1, n) if raw[(k + j) % n] is not None), None)
                if before is not None and after is not None:
                    failed.add((id(before), id(after)))
        return pts, failed

    def _ray_remap(self, pts, delta, phi_sign, suspect=()):
        """Steps (iii)-(v) of 2.2.8 without a user, repeated until nothing is missing.

        A section is taken as missed when the jump rule of step (iv) fires, when a
        ray failed next to it, or when the segment fails the boundary check
        (:meth:`_bad_segments`: a point a little inside is not reachable, or one
        a little outside is) or strays from the boundary by more than
        ``RAY_TOL`` (:meth:`_coarse_segments`).  Each is remapped from a new radiating point
        (:meth:`_remap`) and merged in order (step (iii)).  A section remapped
        without finding anything is not tried again; after ``RAY_ROUNDS``
        rounds the segment check of :meth:`run` decides what is still missing.
        """
        tried = set()            # (id, id) of sections already remapped
        passed = set()           # (id, id) of segments that passed the boundary check
        for _ in range(self.RAY_ROUNDS):
            n = len(pts)
            if n < 3:
                return pts
            key = [(id(pts[i]), id(pts[(i + 1) % n])) for i in range(n)]
            todo = [i for i in range(n) if key[i] not in passed]
            phis = [p.w for p in pts] if self.m.has_w else None
            xy = np.array([p.u for p in pts])
            bad = set(self._bad_segments(xy, phis, 0.25 * self.l, idx=todo))
            bad |= set(self._coarse_segments(xy, phis, [i for i in todo if i not in bad]))
            passed.update(key[i] for i in todo if i not in bad)
            gaps = bad | set(self._missed_sections(pts)) | {i for i in range(n) if key[i] in suspect}
            gaps = sorted((i for i in gaps if key[i] not in tried), reverse=True)
            if not gaps:
                return pts
            for i in gaps:
                tried.add(key[i])
                new = self._remap(pts, i, delta, phi_sign)              # step (v)
                if new:
                    pts = pts[:i + 1] + new + pts[i + 1:]               # step (iii): merge in order
        self.log(f"  modified ray method: sections still missing after {self.RAY_ROUNDS} rounds of remapping")
        return pts

    #: Largest distance, as a fraction of the loop's extent, by which the boundary may stray
    #: from the middle of a traced segment (issue 4 allows 1% of the diameter anywhere).
    RAY_TOL = 1e-3

    def _coarse_segments(self, xy, phis, idx):
        """Indices i in ``idx`` of segments xy[i] -> xy[i+1] whose middle is farther than
        ``RAY_TOL`` of the extent from the boundary: the point that far inside (left) is not
        reachable, or the point that far outside is.  Only segments longer than four times
        that distance are tested (shorter ones cannot stray farther than the check of
        :meth:`_bad_segments` allows)."""
        idx = np.asarray(idx, int)
        if len(idx) == 0:
            return []
        tol = self.RAY_TOL * float(np.max(np.ptp(xy, axis=0)))
        d = np.roll(xy, -1, axis=0)[idx] - xy[idx]
        ln = np.hypot(d[:, 0], d[:, 1])
        keep = ln > 4.0 * tol
        idx, d, ln = idx[keep], d[keep], ln[keep]
        if len(idx) == 0:
            return []
        nrm = np.column_stack([-d[:, 1], d[:, 0]]) / ln[:, None]          # left normal: inside
        mid = xy[idx] + 0.5 * d
        inner, _ = self.best_phi(mid + tol * nrm)
        outer, _ = self.best_phi(mid - tol * nrm)
        bad = []
        for k in np.flatnonzero((inner < 0) | (outer >= -self._phi_tol())):
            hint = None if phis is None else [phis[idx[k]], phis[(idx[k] + 1) % len(xy)]]
            if not self.reachable(mid[k] + tol * nrm[k], hint)[0] or self.reachable(mid[k] - tol * nrm[k], hint)[0]:
                bad.append(int(idx[k]))
        return bad

    def _missed_sections(self, pts):
        """Step (iv) of 2.2.8: a jump greater than twice the previous spacing."""
        n = len(pts)
        if n < 4:
            return []
        xy = np.array([p.u for p in pts])
        d = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)          # d[i]: pts[i] -> pts[i+1]
        return [int(i) for i in np.flatnonzero((d > 2.0 * np.roll(d, 1)) & (d > 2.0 * self.l))]

    def _remap(self, pts, i, delta, phi_sign):
        """Remap the section between p = pts[i] and q = pts[i+1] (2.2.5); the new points in order.

        The new radiating point is (2.15) on either side of pq, then nearer to
        pq.  From a feasible radiating point the rays maximize (problem (i)) and
        sweep counter-clockwise from p to q; from an infeasible one (inside a
        pocket of the exterior, or a void) they minimize (2.2.7) and sweep
        clockwise, so that either way the boundary is met with the workspace on
        its left.  Rays are swept from p onwards while they continue p along the
        boundary (:meth:`_chain`), then from q backwards over the angles left; a
        gap remaining between the two chains is remapped in the next round.
        """
        n = len(pts)
        p, q = pts[i], pts[(i + 1) % n]
        uc = 0.5 * (p.u + q.u)                                   # (2.14)
        d = float(np.hypot(*(q.u - p.u)))
        beta = math.atan2(q.u[1] - p.u[1], q.u[0] - p.u[0])
        nrm = np.array([math.sin(beta), -math.cos(beta)])
        xy = np.array([t.u for t in pts])
        others = np.delete(np.stack([xy, np.roll(xy, -1, axis=0)], axis=1), i, axis=0)   # all segments but pq
        for frac in (0.5, 0.25, 0.1):
            for side in (1.0, -1.0):
                u0 = uc + side * frac * d * nrm                  # (2.15) for frac = 1/2, side = +1
                ok, w0 = self.reachable(u0, p.w)
                sense = 1.0 if ok else -1.0
                a0 = math.atan2(p.u[1] - u0[1], p.u[0] - u0[0])
                a1 = math.atan2(q.u[1] - u0[1], q.u[0] - u0[0])
                sweep = (a1 - a0) % (2 * math.pi) if ok else -((a0 - a1) % (2 * math.pi))
                if not 1e-3 < abs(sweep) < 2 * math.pi - 1e-3:
                    continue
                m = max(6, int(math.ceil(abs(sweep) / delta)))
                ang = a0 + sweep * np.arange(1, m) / m           # increments of at most delta
                w0 = w0 if ok else p.w
                fwd, k = self._chain(p, u0, w0, ang, sense, phi_sign, abs(sweep) / m, others)
                back, _ = self._chain(q, u0, w0, ang[k:][::-1], sense, phi_sign, abs(sweep) / m, others)
                chain = fwd + back[::-1]
                if chain:
                    self.radiating.append(tuple(map(float, u0)))
                    return chain
        return []

    def _chain(self, start: _Pt, u0, w0, angles, sense, phi_sign, step, others):
        """Rays from u0 at ``angles`` (in order), each started from the previous solution,
        while they continue ``start`` along the boundary; returns (points, rays used).

        The chain stops at a failed ray (a constraint violation), at a point not
        on the boundary, at a jump (step (iv): longer than twice the previous
        spacing and than four times the ray increment's arc at that distance
        from u0) and at a segment that would cross the boundary traced so far
        (``others``, segments as in :meth:`_crosses`).
        """
        out = []
        last, prev = start.u, 0.0
        x = self.x_of(start.u, start.w)
        for k, th in enumerate(angles):
            t = self.ray_at(u0, w0, th, x, sense, phi_sign)
            if t is None:
                return out, k
            dstep = float(np.hypot(*(t.u - last)))
            if dstep <= 1e-9 * self.L:
                continue
            arc = step * max(np.hypot(*(t.u - u0)), np.hypot(*(last - u0)))
            if dstep > 2.0 * max(prev, 2.0 * arc):
                return out, k
            if not (t.bnd if t.bnd is not None else self.on_boundary(t.u, t.s1)) or self._crosses(last, t.u, others):
                return out, k
            out.append(t)
            last, prev = t.u, dstep
            x = self.x_of(t.u, t.w)
        return out, len(angles)

    @staticmethod
    def _crosses(a, b, segs):
        """True when segment ab crosses one of the segments ``segs`` ((n, 2, 2): ends c, e)."""
        if len(segs) == 0:
            return False
        c, e = segs[:, 0], segs[:, 1]
        d1, d2 = b - a, e - c
        den = d1[0] * d2[:, 1] - d1[1] * d2[:, 0]
        r = c - a
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (r[:, 0] * d2[:, 1] - r[:, 1] * d2[:, 0]) / den
            s = (r[:, 0] * d1[1] - r[:, 1] * d1[0]) / den
        eps = 1e-9
        return bool(np.any((np.abs(den) > 1e-300) & (t > eps) & (t < 1 - eps) & (s > eps) & (s < 1 - eps)))

    # ------------------------------------------------------------ bifurcation
    def insert_bifurcations(self, pts, closed=True):
        """Step (vi) of 4.2.9: locate the corners where the active set changes, insert in order.

        With ``closed`` False, ``pts`` is an open chain: its last and first points are not
        neighbours.
        """
        out = [pts[0]]
        n = len(pts)
        dof = self.m.dof
        legs = [leg.name for leg in self.m.legs]
        for i in range(1, n + 1 if closed else n):
            a, b = pts[i - 1], pts[i % n]
            # an open chain's ends have no outer neighbour (a zero step: no turn to test)
            prev = pts[i - 2].u if closed or i >= 2 else a.u
            nxt = pts[(i + 1) % n].u if closed or i + 1 < n else b.u
            if (a.pi or b.pi or a.bif or b.bif or set(a.active) == set(b.active) or not (a.active and b.active)
                    or (self.smooth_change is not None and self.smooth_change(a.active, b.active))):
                if i < n:
                    out.append(b)
                continue
            union = tuple(sorted(set(a.active) | set(b.active)))
            cands = []
            if len(union) >= dof:
                from itertools import combinations
                cands = [(c, None) for c in combinations(union, dof)]
            elif len(union) == dof - 1:
                # (3.23): two active constraints and a leg collinear with P; the collinear leg is
                # the one whose limit is alone on one side of the corner.
                lone = [x for x in (a.active, b.active) if len(x) == 1]
                lone_legs = [x[0].split(".")[0] for x in lone if x[0].split(".")[0] in legs]
                others = [c.split(".")[0] for c in union if c.split(".")[0] in legs]
                for leg in dict.fromkeys(lone_legs + others):
                    cands.append((union, leg))
            best = None
            for names, col in cands:
                # one problem for every active set (weights as parameters): one kernel per trace
                bp = bifurcation_family(self.m)
                # the mean orientation on the circle (a and b may lie either side of +-pi)
                wm = None if a.w is None else a.w + 0.5 * math.remainder(b.w - a.w, 2 * math.pi)
                x0 = self.x_of(0.5 * (a.u + b.u), wm)
                r = self.solve(bp, x0, bp.pack(**bifurcation_weights(self.m, tuple(names), col)), "bifurcation")
                if not r.success or r.f > 1e-14:
                    continue
                u, w = self.uw_of(r.x)
                # feasible and between the neighbours
                mm = self.min_margins(u[None], [0.0 if w is None else w])[0]
                if mm < -1e-7:
                    continue
                da, db = np.hypot(*(u - a.u)), np.hypot(*(u - b.u))
                if not self._between(u, a.u, b.u, prev, nxt):
                    continue
                if best is None or da + db < best[0]:
                    best = (da + db, u, w, names)
            if best is not None:
                _, u, w, names = best
                out.append(_Pt(u, w, tuple(names), _unit(a.s1 + b.s1), bif=True, label=self.label(names)))
            elif self.m.has_w and len(a.active) >= dof - 1 and len(b.active) >= dof - 1:
                # No corner in x-y-phi: the two paths may cross only in the x-y plane, at two
                # orientations, a P-I point (4.2.6) between neighbours on different paths.
                pi = self._pi_between(a, b, prev, nxt)
                if pi is not None:
                    out.append(pi)
            if i < n:
                out.append(b)
        return out

    def _between(self, u, a, b, prev, nxt):
        """A corner found by a least squares belongs between neighbours a and b: within two
        spacings of both, and inserting it does not make the boundary turn back on itself
        (a turn of more than 120 degrees at a or at b)."""
        dab = float(np.hypot(*(b - a)))
        if max(np.hypot(*(u - a)), np.hypot(*(u - b))) > 2.0 * max(dab, self.l):
            return False
        for p, q, r in ((prev, a, u), (u, b, nxt)):
            d1, d2 = q - p, r - q
            n1, n2 = float(np.hypot(*d1)), float(np.hypot(*d2))
            if n1 > 1e-12 * self.L and n2 > 1e-12 * self.L and float(np.dot(d1, d2)) < -0.5 * n1 * n2:
                return False
        return True

    def _pi_solve(self, a: _Pt, b: _Pt):
        """The P-I point of a's and b's paths by :func:`~casws.problems.pi_point_problem`, from
        their midpoint: (u, phi on a's path, phi on b's), or None (no crossing, one configuration
        or infeasible)."""
        need = self.m.dof - 1
        pp = pi_point_problem(self.m, tuple(a.active[:need]), tuple(b.active[:need]))
        r = self.solve(pp, np.concatenate([0.5 * (a.u + b.u) / self.L, [a.w, b.w]]), pp.pack(), "pi_point")
        if not r.success or r.f > 1e-14:
            return None
        u = pp.decode_u(r.x)
        w1, w2 = float(r.x[2]), float(r.x[3])
        if abs(math.remainder(w1 - w2, 2 * math.pi)) < 1e-3:
            return None                                   # one configuration: not a P-I point
        if min(self.min_margins(np.vstack([u, u]), [w1, w2])) < -1e-7:
            return None
        return u, w1, w2

    def _pi_between(self, a: _Pt, b: _Pt, prev, nxt):
        sol = self._pi_solve(a, b)
        if sol is None:
            return None
        u, w1, _ = sol
        if not self._between(u, a.u, b.u, prev, nxt):
            return None
        return _Pt(u, w1, tuple(sorted(set(a.active) | set(b.active))), _unit(a.s1 + b.s1), pi=True)

    def label(self, active):
        """The (X1X2X3) label of 4.2.5: 0 at a minimum length, 1 at a maximum, - otherwise."""
        s = ""
        for leg in self.m.legs:
            s += "1" if f"{leg.name}.max" in active else "0" if f"{leg.name}.min" in active else "-"
        return f"({s})"

    # ------------------------------------------------------------ components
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
        start = _Pt(ub, wb, act, _unit(s_in))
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

    def _segment_check(self, ws):
        """Check that each boundary segment of the result follows the boundary.

        Segments shorter than a quarter of the shortest chord used are not
        checked (near corners the inserted bifurcation points make short ones).
        Returns the bad segments as (a, b) pairs.
        """
        bad = []
        for lp in ws.loops:
            if len(lp.xy) < 3 or not lp.closed:
                continue
            phis = [p.phi for p in lp.points] if self.m.has_w else None
            xy = lp.xy
            bad += [(xy[i], xy[(i + 1) % len(xy)]) for i in self._bad_segments(xy, phis, 0.25 * self._lmin)]
        return bad

    def _phi_tol(self):
        """How far below zero the best sampled margin of a point may be while the point is
        reachable in an orientation window between the samples: a margin rises by at most
        its phi-derivative times half the sample spacing.  The derivative of a leg length
        |P - b_i + R(phi) p_i| is at most |p_i| (|p_i| / L scaled); that of a joint angle
        or of phi itself is below 1 + |p_i| / l_i."""
        if not self.m.has_w:
            return 0.0
        pn = [math.hypot(*leg.platform_xy) for leg in self.m.legs]
        if self._lengths_only:
            lip = max(pn) / self.L
        else:
            lip = 1.0 + max(p / max(leg.min, 1e-3 * self.L) for p, leg in zip(pn, self.m.legs))
        lo, hi = self._phi_span()
        return lip * 0.5 * (hi - lo) / self.opts.phi_samples

    def _bad_segments(self, xy, phis, lmin, idx=None):
        """Indices i of the segments xy[i] -> xy[i+1] of a closed loop that do not follow the boundary.

        At the middle of each segment longer than ``lmin`` (only those in
        ``idx``, if given), a point a little inside (left of the segment, a
        quarter of its length) must be reachable and a point as far outside
        must not.  A segment across a missed section (a pocket the trace jumped
        over, a bulge it cut off) fails one of the two tests.
        """
        xy = np.asarray(xy, float)
        n = len(xy)
        a, b = xy, np.roll(xy, -1, axis=0)
        d = b - a
        ln = np.hypot(d[:, 0], d[:, 1])
        sel = np.flatnonzero(ln > lmin)
        if idx is not None:
            sel = np.intersect1d(sel, np.asarray(idx, int) % n)
        if len(sel) == 0:
            return []
        nrm = np.column_stack([-d[sel, 1], d[sel, 0]]) / ln[sel, None]     # left normal: inside
        mid = 0.5 * (a[sel] + b[sel])
        off = 0.25 * ln[sel, None]
        inner, _ = self.best_phi(mid + off * nrm)
        outer, _ = self.best_phi(mid - off * nrm)
        bad = []
        for k in np.flatnonzero((inner < 0) | (outer >= -self._phi_tol())):
            i = sel[k]
            # Refine the doubtful ones with the full orientation search, at a quarter and at
            # a twentieth of the segment: near a corner or in a cusp thinner than a quarter
            # segment one offset may cross the boundary; a missed section fails both.
            hint = None
            if phis is not None:
                pa, pb = phis[i], phis[(i + 1) % n]
                hint = [pa, pb, 0.5 * (pa + pb)]        # the orientations at the ends
            # lazily: the first reachable point inside, the first unreachable one outside decide
            inside = any(self.reachable(mid[k] + f * ln[i] * nrm[k], hint)[0] for f in (0.25, 0.05, 0.01))
            if not inside or all(self.reachable(mid[k] - f * ln[i] * nrm[k], hint)[0] for f in (0.25, 0.05)):
                # A loop that passes through a pinch (two parts of the workspace touching at
                # a point, e.g. tangent leg circles) runs by this segment a second time there.
                others = np.delete(np.arange(n), [(i - 1) % n, i, (i + 1) % n])
                if len(others):
                    pa, pd = a[others], d[others]
                    t = np.clip(((mid[k] - pa) * pd).sum(axis=1) / np.maximum((pd ** 2).sum(axis=1), 1e-300),
                                0.0, 1.0)
                    if np.hypot(*(mid[k] - pa - t[:, None] * pd).T).min() <= 0.1 * ln[i]:
                        continue
                bad.append(int(i))
        return bad

    # ------------------------------------------------------- local refinement
    #: Most halvings of the chord length in a local re-trace: down to l / 64.
    REFINE_HALVINGS = 6

    def _refine_loops(self, loops):
        """Re-trace with shorter chords where the chord l is too long for the boundary, in place.

        The thesis notes (4.2.4) that too long a chord misses whole sections of
        the boundary.  Two signs of it are handled locally, by re-tracing the
        stretch between two traced points with the chord halved (l/2, l/4, ...,
        at most ``REFINE_HALVINGS`` times) until the new stretch is acceptable,
        and splicing it in:

        * outer-boundary chords closer to a void than twice their length (a
          slit narrower than a chord, jumped over, makes a part of the outer
          boundary look like a void).  Accepted when the stretch either keeps
          two chords from the void (a true void) or runs once around it (the
          "void" is then dropped); still unresolved at l / 64, it is reported
          missing;
        * a segment that fails the segment check (it jumps over a pocket or
          cuts off a bulge).

        A re-traced stretch is accepted only if it passes the segment check
        and does not cross the rest of its loop.  Bifurcation points are
        inserted (again) on the loops that changed.
        """
        for kind in ("outer", "void"):
            for k in range(len(loops)):
                if k >= len(loops) or loops[k][1] != kind or not loops[k][3] or len(loops[k][2]) < 3:
                    continue
                changed = self._clear_voids(loops, k) if kind == "outer" else False
                comp, knd, pts, closed = loops[k]
                phis = [p.w for p in pts] if self.m.has_w else None
                for i in sorted(self._bad_segments(np.array([p.u for p in pts]), phis, 0.25 * self.l), reverse=True):
                    res = self._retrace(pts, i, i + 1)
                    if res is not None:
                        pts, changed = res[0], True
                if changed:
                    loops[k] = (comp, knd, self.insert_bifurcations(pts), closed)
        # The segment check of run() tests every segment longer than a quarter of the shortest
        # chord used anywhere: corners cut at that scale get their tips (:meth:`_tips`).
        for k, (comp, knd, pts, closed) in enumerate(loops):
            if closed and len(pts) >= 3:
                loops[k] = (comp, knd, self._tips(pts, range(len(pts)), 0.25 * self._lmin)[0], closed)

    def _trace_between(self, a: _Pt, b: _Pt, l, budget):
        """The points strictly between boundary points a and b, chord-traced with chord l
        (counter-clockwise, at most ``budget`` steps); None if b is not reached."""
        l0, nmiss = self.l, len(self.missing)
        self.l = l
        if self.solver.name == "lfopc":
            # LFOPC scales f by DELTA / |grad f| = (l/L)^2 (times a constant), and its gradient
            # test is absolute: with a shorter chord it stops short on a path where phi moves
            # much for little omega.  Its tolerance follows that scale.
            self._chord_overrides = {"eps_g": self.solver.opts["eps_g"] * (l / l0) ** 2}
        try:
            # at most 600 steps per attempt: short chords are slow, and a stretch that needs more
            # is better reported unresolved than traced for minutes
            steps = min(self.opts.k_max, int(budget / l) + 100, 600)
            sub, reached, _ = self.chord_loop(replace(a), 1.0, 0.0, max_steps=steps, end=b.u)
        finally:
            self.l = l0
            self._chord_overrides = {}
            del self.missing[nmiss:]          # a failed attempt is not a result: the checks decide
        return sub[1:] if reached else None

    def _retrace(self, pts, i0, i1, accept=None):
        """Re-trace the stretch of a closed loop between pts[i0] and pts[i1] (indices taken
        modulo the length, i0 < i1) with chords l/2, l/4, ...

        Returns ``(new_pts, lh)`` for the first chord lh whose stretch passes the
        segment check, does not cross the rest of the loop and satisfies
        ``accept(new_pts, stretch_indices, lh)``; None if none does.  The new
        loop may start elsewhere than ``pts`` (a stretch through the start is
        rotated first).
        """
        n = len(pts)
        if i1 >= n:                                    # rotate so that the stretch does not wrap
            pts = pts[i0:] + pts[:i0]
            i0, i1 = 0, i1 - i0
        a, b = pts[i0], pts[i1 % n]
        xy = np.array([p.u for p in pts] + [pts[0].u])
        # At most twice the perimeter, and thirty times the stretch's span: a slit re-traced at a
        # short chord runs in and out, but a re-trace that wanders for longer is lost (at l/64 the
        # whole perimeter would be thousands of slow steps).
        span = max(float(np.hypot(*(b.u - a.u))), self.l)
        budget = min(2.0 * float(np.hypot(*np.diff(xy, axis=0).T).sum()), 30.0 * span)
        for h in range(1, self.REFINE_HALVINGS + 1):
            lh = self.l / 2 ** h
            sub = self._trace_between(a, b, lh, budget)
            if sub is None:
                continue
            # its corners first: a chord across one (a slit's sharp tip) would fail the check
            sub = self.insert_bifurcations([a] + sub + [b], closed=False)[1:-1]
            cand = pts[:i0 + 1] + sub + pts[i1:] if i1 < n else pts[:i0 + 1] + sub
            idx = np.arange(i0, i0 + len(sub) + 1)
            cand, idx, bad = self._tips(cand, idx, 0.25 * lh)
            cxy = np.array([p.u for p in cand])
            if bad is None:                    # (else _tips checked these very points)
                bad = self._bad_segments(cxy, [p.w for p in cand] if self.m.has_w else None, 0.25 * lh, idx=idx)
            if bad or self._self_crossing(cxy, idx):
                continue
            if accept is not None and not accept(cand, idx, lh):
                continue
            self.log(f"  boundary from ({a.u[0]:.4g}, {a.u[1]:.4g}) to ({b.u[0]:.4g}, {b.u[1]:.4g}) re-traced "
                     f"with l = {lh:.4g}: {len(sub)} points")
            self._lmin = min(self._lmin, lh)
            return cand, lh
        return None

    def _tips(self, pts, idx, lmin, rounds=3):
        """Tips put on the segments pts[i] -> pts[i+1] (i in idx) that cut one off.

        A corner where the active set does not change (the tip of a slit's wall, where
        the feasible orientation window closes and the projection of one bifurcation
        path turns back) has no bifurcation point, and a chord always cuts it off, by
        nearly the chord's length.  Its tip is the feasible point nearest a target
        outside the segment (the nearest-feasible problem, started in the part cut
        off).  Returns the points, the indices of the segments now in the stretch, and
        the bad segments among them (:meth:`_bad_segments` at ``lmin``) when the last
        round checked the points returned, else None.
        """
        idx = list(idx)                        # contiguous: the segments of one stretch
        bad = None
        for _ in range(rounds if idx else 0):
            xy = np.array([p.u for p in pts])
            phis = [p.w for p in pts] if self.m.has_w else None
            bad = self._bad_segments(xy, phis, lmin, idx=idx)
            added = 0
            for i in sorted(bad, reverse=True):
                tip = self._tip(pts[i], pts[(i + 1) % len(pts)])
                if tip is not None:
                    pts = pts[:i + 1] + [tip] + pts[i + 1:]
                    added += 1
            if not added:
                break
            bad = None                         # the points changed: not checked yet
            idx = list(range(idx[0], idx[-1] + added + 1))
        return pts, idx, bad

    def _tip(self, a: _Pt, b: _Pt):
        """The boundary point nearest a target a segment's length outside ab's middle, when
        ab cuts off a part of the workspace (a point a quarter of its length outside is
        reachable) and the point lies beside ab, outside it; else None."""
        d = b.u - a.u
        ln = float(np.hypot(*d))
        if ln <= 1e-12 * self.L:
            return None
        out = np.array([d[1], -d[0]]) / ln                 # right of ab: outside
        mid = 0.5 * (a.u + b.u)
        hint = None if a.w is None else [a.w, b.w]
        ok, w0 = self.reachable(mid + 0.25 * ln * out, hint)
        target = mid + ln * out
        if not ok or self.reachable(target, hint)[0]:
            return None
        r = self.solve(self.nearest, self.x_of(mid + 0.25 * ln * out, w0), self.nearest.pack(ut=target), "tip")
        if not r.success:
            return None
        # the nearest feasible point to an unreachable target is on the boundary
        u, w = self.uw_of(r.x)
        t = float(np.dot(u - a.u, d)) / ln ** 2
        if not (0.0 < t < 1.0 and float(np.dot(u - mid, out)) > 0.25 * ln and self.reachable(u, w)[0]):
            return None
        return _Pt(u, w, self.model_active(r), out)

    @staticmethod
    def _self_crossing(xy, idx):
        """True if a segment xy[i] -> xy[i+1] (i in idx) of a closed loop crosses a
        non-adjacent segment of the loop."""
        n = len(xy)
        a, b = xy, np.roll(xy, -1, axis=0)
        for i in np.asarray(idx, int) % n:
            j = np.delete(np.arange(n), [(i - 1) % n, i, (i + 1) % n])
            p, r = a[i], b[i] - a[i]
            q, s = a[j], b[j] - a[j]
            den = r[0] * s[:, 1] - r[1] * s[:, 0]
            ok = np.abs(den) > 1e-300
            w = q - p
            t = np.where(ok, (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / np.where(ok, den, 1.0), -1.0)
            v = np.where(ok, (w[:, 0] * r[1] - w[:, 1] * r[0]) / np.where(ok, den, 1.0), -1.0)
            if np.any(ok & (t > 1e-9) & (t < 1 - 1e-9) & (v > 1e-9) & (v < 1 - 1e-9)):
                return True
        return False

    def _clearance(self, xy, idx, voids):
        """Distance of each segment xy[i] -> xy[i+1] (i in idx) of a closed loop to the void polylines."""
        n = len(xy)
        idx = np.asarray(idx, int) % n
        out = np.full(len(idx), np.inf)
        a, b = xy[idx], xy[(idx + 1) % n]
        for v in voids:
            v = np.asarray(v, float).reshape(-1, 2)
            ends = _dist_to_polyline(xy, v)                          # the segments' ends to the void
            d = np.minimum(ends[idx], ends[(idx + 1) % n])
            for k in range(0, len(idx), 512):                       # the void's points to the segments
                sl = slice(k, k + 512)
                d[sl] = np.minimum(d[sl], segment_distances(v, a[sl], b[sl]).min(axis=0))
            out = np.minimum(out, d)
        return out

    def _clear_voids(self, loops, k):
        """Re-trace the stretches of the outer boundary loops[k] whose chords pass closer to a
        void of the same component than twice their length (see :meth:`_refine_loops`);
        voids the boundary comes to run around are dropped.  Returns True if it changed."""
        comp = loops[k][0]
        changed = False
        for _ in range(self.opts.max_voids):
            voids = [(j, np.array([p.u for p in lp])) for j, (c, kd, lp, _) in enumerate(loops)
                     if c == comp and kd == "void"]
            pts = loops[k][2]
            xy = np.array([p.u for p in pts])
            n = len(xy)
            if not voids or n < 3:
                break
            seg = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)
            close = np.flatnonzero(self._clearance(xy, range(n), [v for _, v in voids]) < 2.0 * seg)
            if len(close) == 0:
                break
            # the run of consecutive close chords through the first one, and one chord beyond each end
            i0, i1 = int(close[0]), int(close[0])
            while (i1 + 1) % n in close and i1 - i0 < n - 2:
                i1 += 1
            while (i0 - 1) % n in close and i1 - i0 < n - 2:
                i0 -= 1
            i0 -= 1
            i1 += 2
            if i0 < 0:
                i0, i1 = i0 + n, i1 + n

            def accept(cand, idx, lh):
                others = [lp for lp in loops if lp[2] is not pts]
                trial = others + [(comp, "outer", cand, True)]
                left = [v for j, v in voids if self._void_inside(loops[j][2], trial, comp)]
                if any(self._void_winding(loops[j][2], trial, comp) < 0 for j, _ in voids):
                    return False                          # ran around a void twice
                return bool(not left or self._clearance(np.array([p.u for p in cand]), idx, left).min() >= 2 * lh)

            res = self._retrace(pts, i0, i1, accept)
            if res is None:
                self.missing.append(f"the boundary near ({xy[close[0]][0]:.4g}, {xy[close[0]][1]:.4g}) passes within "
                                    f"two chords of a void, and no chord down to l/{2 ** self.REFINE_HALVINGS} "
                                    f"resolves whether a slit joins them")
                break
            loops[k] = (comp, loops[k][1], res[0], loops[k][3])
            changed = True
            loops[:] = [lp for j, lp in enumerate(loops) if not (lp[1] == "void" and lp[0] == comp
                                                                  and not self._void_inside(lp[2], loops, comp))]
            k = next(j for j, lp in enumerate(loops) if lp[2] is res[0])
            # done when every chord keeps two chords from what is left of the voids; else the
            # next pass takes the next stretch
            nxy = np.array([p.u for p in res[0]])
            left = [np.array([p.u for p in lp]) for c, kd, lp, _ in loops if c == comp and kd == "void"]
            if np.all(self._clearance(nxy, range(len(nxy)), left) >= 2 * np.hypot(*(np.roll(nxy, -1, axis=0) - nxy).T)):
                break
        return changed

    def _void_winding(self, vpts, loops, comp):
        """Winding number, about most of a void's hole (probes just right of its segments), of
        the outer boundary of its component (1: inside it, 0: outside, < 0: run around twice)."""
        xy = np.array([p.u for p in vpts])
        d = np.roll(xy, -1, axis=0) - xy
        probe = xy + 0.5 * d + 0.25 * np.column_stack([d[:, 1], -d[:, 0]])    # right of the segment: the hole
        wn = np.zeros(len(xy), dtype=int)
        for c, k, lp, _ in loops:
            if c == comp and k == "outer":
                wn += winding(np.array([p.u for p in lp]), probe)
        return int(np.median(wn))

    def _void_inside(self, vpts, loops, comp):
        """True when a void lies inside the outer boundary of its component."""
        return self._void_winding(vpts, loops, comp) > 0

    def _uncovered(self, pts, loops):
        """Indices of points outside every traced region and away from every traced loop."""
        if len(pts) == 0:
            return np.zeros(0, dtype=int)
        w = np.zeros(len(pts), dtype=int)
        near = np.zeros(len(pts), dtype=bool)
        for _, _, lp, closed in loops:
            xy = np.array([p.u for p in lp])
            w += winding(xy, pts)
            near |= _dist_to_polyline(pts, xy) < max(self.l, 0.5 * self.sample_spacing)
        return np.flatnonzero((w <= 0) & ~near)

    def _find_voids(self, comp, u0, w0, loops):
        """Voids of a component by rays cold-started at the radiating point (2.2.7)."""
        outer = np.array([p.u for p in loops[-1][2]])
        known = [np.array([p.u for p in lp]) for c, k, lp, _ in loops if c == comp and k == "void"]
        for th in np.arange(0, 2 * math.pi, math.radians(10)):
            s = np.array([math.cos(th), math.sin(th)])
            r, ub, wb = self.ray_point(u0, w0, s)
            if not r.success:
                continue
            if _dist_to_polyline(ub[None], outer)[0] < 2 * self.l:
                continue
            if winding(outer, ub[None])[0] <= 0:
                continue
            if any(_dist_to_polyline(ub[None], v)[0] < 2 * self.l for v in known):
                continue
            if not self.on_boundary(ub, s):
                continue
            if len(known) >= self.opts.max_voids:
                break
            self.log(f"  void found at ({ub[0]:.4g}, {ub[1]:.4g})")
            pts, closed = self.trace_void(ub, wb, self.model_active(r), s)
            if len(pts) >= 3 and shoelace(np.array([p.u for p in pts])) < 0:
                loops.append((comp, "void", pts, closed))
                known.append(np.array([p.u for p in pts]))

    def _voids_from_samples(self, bad, loops):
        """Infeasible samples well inside a traced outer boundary mark voids not yet traced."""
        for _ in range(self.opts.max_voids):
            if len(bad) == 0:
                return
            w = np.zeros(len(bad), dtype=int)
            near = np.zeros(len(bad), dtype=bool)
            for _, _, lp, _ in loops:
                xy = np.array([p.u for p in lp])
                w += winding(xy, bad)
                near |= _dist_to_polyline(bad, xy) < max(2 * self.l, self.sample_spacing)
            idx = np.flatnonzero((w > 0) & ~near)
            if len(idx) == 0:
                return
            uv = bad[idx[0]]
            comp = self._component_of(uv, loops)
            # nearest feasible point along a ray from inside the void: the minimizing problem (2.2.7)
            s = np.array([1.0, 0.0])
            _, wg = self.best_phi(uv[None])
            found = False
            for th in np.arange(0, 2 * math.pi, math.pi / 4):
                s = np.array([math.cos(th), math.sin(th)])
                r, ub, wb = self.ray_point(uv, None if not self.m.has_w else float(wg[0]), s, sense=-1.0)
                if r.success and self.on_boundary(ub, -s):
                    found = True
                    break
            if not found:
                self.missing.append(f"void near ({uv[0]:.4g}, {uv[1]:.4g}) could not be traced")
                bad = np.delete(bad, idx[0], axis=0)
                continue
            self.log(f"  void found from a sample at ({uv[0]:.4g}, {uv[1]:.4g})")
            pts, closed = self.trace_void(ub, wb, self.model_active(r), -s)
            if len(pts) >= 3 and shoelace(np.array([p.u for p in pts])) < 0:
                loops.append((comp, "void", pts, closed))
            else:
                self.missing.append(f"void near ({uv[0]:.4g}, {uv[1]:.4g}) could not be traced")
                bad = np.delete(bad, idx[0], axis=0)

    def _overlapping(self, ws):
        """Pairs of components whose outer loops overlap: a point of one lies inside the other,
        farther than a tenth of a chord from its boundary.  Components are disjoint (2.7), so
        the areas of overlapping loops would be counted twice."""
        outer = [lp for lp in ws.loops if lp.kind == "outer" and len(lp.points) >= 3]
        pairs = []
        for a in outer:
            for b in outer:
                if a.component >= b.component:
                    continue
                for p, q in ((a, b), (b, a)):
                    inside = winding(q.xy, p.xy) > 0
                    if inside.any() and (_dist_to_polyline(p.xy[inside], q.xy) > 0.1 * self.l).any():
                        pairs.append((a.component, b.component))
                        break
        return pairs

    def _component_of(self, u, loops):
        for c, k, lp, _ in loops:
            if k == "outer" and winding(np.array([p.u for p in lp]), u[None])[0] > 0:
                return c
        return 0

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
