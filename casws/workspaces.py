"""The workspace classes of Merlet's classification (thesis 1.3) by the optimization approach.

Five classes, for a working point P (phi is the platform orientation, in
radians, as everywhere in casws):

* ``maximal``: reachable with at least one phi (2.7);
* ``constant``: reachable with phi = PHI;
* ``inclusive``: reachable with at least one phi in [MIN, MAX];
* ``total``: reachable with every phi in [MIN, MAX];
* ``dextrous``: reachable with every phi.

Each class is turned into a *derived* :class:`~casws.model.Manipulator`
that the tracer of :mod:`casws.tracing` handles as it is, so that the
tracer has no class-specific code and every constraint family of the model
format (leg lengths (3.5), passive joint angles (3.15)-(3.16), orientation
limits (2.3)) comes from the same CasADi graphs:

* constant: the platform frozen at PHI: the platform joints turned by PHI,
  no orientation coordinate, and xi measured from the normal N_U (3.9) at
  PHI (``normal_angles``).  PHI outside the orientation limits (2.3): the
  workspace is empty.
* inclusive: the model with its orientation limits (2.3) intersected with
  [MIN, MAX]: the maximal workspace of that model.
* total and dextrous: a point belongs when the worst orientation of the
  range still satisfies every constraint, a semi-infinite condition (du
  Plessis's approach, thesis 2.1).  It is solved by discretize-then-refine,
  the exchange idea of semi-infinite programming:

  1. *Discretize.*  The intersection of the constant-orientation workspaces
     at K orientations phi_k spanning the range is one derived model whose
     legs are copies of the legs at each phi_k (:func:`frozen_model`).  Its
     workspace contains the true one; between samples a margin dips below
     its sampled values by at most about g_phiphi h^2 / 8 (h the spacing),
     so its boundary is O(h^2) outside the true boundary.
  2. *Refine.*  At every traced boundary point the worst orientation is
     found by a local 1-D minimization of the model's min scaled margin over
     the continuous range (:meth:`WorstCase.worst`); where that worst margin
     is negative the point is moved inward along the boundary normal to the
     zero of the worst-case margin by a 1-D root find (bisection).  Each
     point records its worst phi.  The refined boundary is then checked
     segment by segment against the worst-case margin; a failure makes the
     result incomplete.

  h is at most :data:`SPACING` (5 degrees): the superset boundary is then
  within about 1e-3 of the model's length scale of the true one on the
  models in ``models/`` (so the inward moves are short and the topology of
  the superset is the true one), while the derived model has K copies of
  every constraint (7 for a range of 30 degrees).  Dextrous uses K = 72
  over the circle, but first looks for a closed-form proof of emptiness.

A model without an orientation coordinate (every platform joint at P) has
one configuration per working point whatever phi is: every class is its
maximal workspace.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from .geometry import line_params, segment_distances, winding
from .model import JointLimit, Leg, Manipulator
from .result import BoundaryPoint, Workspace

__all__ = ["CLASSES", "SPACING", "check_spec", "add_class_arguments", "class_arguments", "orientation_record", "frozen_model", "inclusive_model",
           "WorstCase", "trace_class"]

CLASSES = ("maximal", "constant", "inclusive", "total", "dextrous")
#: Largest spacing of the orientation samples of the total and dextrous classes (radians).
SPACING = math.radians(5.0)
#: Orientation samples of the dextrous class over the circle.
DEXTROUS_SAMPLES = 72
#: Sample points per axis of the tracer's sample search on the frozen models (at least).
FROZEN_SAMPLES = 160
#: Rounds of corner points added where a refined segment fails the check.
CORNER_ROUNDS = 4
_PI = math.pi


# ----------------------------------------------------------------- the specification
def check_spec(workspace, phi=None, phi_range=None, names=None):
    """Validate a workspace class and its orientation data.

    Parameters
    ----------
    workspace : str
        One of :data:`CLASSES`.
    phi : float, optional
        PHI of the constant class, radians in [-pi, pi].
    phi_range : (float, float), optional
        [MIN, MAX] of the inclusive and total classes, radians in [-pi, pi], MIN < MAX.
    names : dict, optional
        How to name ``workspace``, ``phi`` and ``phi_range`` in messages
        (the command line passes its option names).

    Returns
    -------
    (workspace, phi, phi_range)
        phi a float or None, phi_range a tuple of two floats or None.

    Raises
    ------
    ValueError
        ``"<name>: <what is wrong>"``.
    """
    nm = {"workspace": "workspace", "phi": "phi", "phi_range": "phi_range", **(names or {})}
    if workspace not in CLASSES:
        raise ValueError(f"{nm['workspace']}: must be one of {', '.join(CLASSES)}, got {workspace!r}")
    if phi is not None:
        phi = float(phi)
        if not math.isfinite(phi) or not -_PI <= phi <= _PI:
            raise ValueError(f"{nm['phi']}: must be an angle in [-180deg, 180deg], got {phi!r}")
    if phi_range is not None:
        try:
            lo, hi = (float(t) for t in phi_range)
        except (TypeError, ValueError):
            raise ValueError(f"{nm['phi_range']}: must be two angles MIN MAX, got {phi_range!r}") from None
        for t in (lo, hi):
            if not math.isfinite(t) or not -_PI <= t <= _PI:
                raise ValueError(f"{nm['phi_range']}: angles must lie in [-180deg, 180deg], got {t!r}")
        if not lo < hi:
            raise ValueError(f"{nm['phi_range']}: MIN must be less than MAX, got {lo!r} >= {hi!r}")
        phi_range = (lo, hi)
    need_phi = workspace == "constant"
    need_range = workspace in ("inclusive", "total")
    if need_phi and phi is None:
        raise ValueError(f"{nm['phi']}: is required for the constant workspace")
    if not need_phi and phi is not None:
        raise ValueError(f"{nm['phi']}: only the constant workspace takes a fixed orientation, "
                         f"not the {workspace} one")
    if need_range and phi_range is None:
        raise ValueError(f"{nm['phi_range']}: is required for the {workspace} workspace")
    if not need_range and phi_range is not None:
        raise ValueError(f"{nm['phi_range']}: only the inclusive and total workspaces take an orientation range, "
                         f"not the {workspace} one")
    return workspace, phi, phi_range


#: The class options of the command lines and how many values each takes.
CLASS_OPTIONS = {"--phi": 1, "--phi-range": 2}


def add_class_arguments(ap):
    """Add ``--workspace``, ``--phi`` and ``--phi-range`` to an argument parser."""
    ap.add_argument("--workspace", default="maximal", choices=CLASSES,
                    help="workspace class (default maximal): constant (phi = PHI), inclusive (some phi in "
                         "[MIN, MAX]), total (every phi in [MIN, MAX]), dextrous (every phi)")
    ap.add_argument("--phi", metavar="PHI", help="orientation of the constant workspace, radians or with a "
                                                "trailing 'deg', in [-180deg, 180deg]")
    ap.add_argument("--phi-range", nargs=2, metavar=("MIN", "MAX"),
                    help="orientation range of the inclusive and total workspaces, radians or with a trailing "
                         "'deg', in [-180deg, 180deg]")


def class_arguments(args):
    """(workspace, phi, phi_range) from parsed arguments, angles in radians.

    Raises
    ------
    ValueError
        Naming the option, as :func:`check_spec`.
    """
    from .expr import ExprError, parse_number

    def num(opt, text):
        try:
            return parse_number(text)
        except ExprError as exc:
            raise ValueError(f"{opt}: must be an angle (radians, or with a trailing 'deg'), got {text!r} "
                             f"({exc})") from None
    phi = None if args.phi is None else num("--phi", args.phi)
    rng = None if args.phi_range is None else tuple(num("--phi-range", t) for t in args.phi_range)
    return check_spec(args.workspace, phi, rng,
                      names={"workspace": "--workspace", "phi": "--phi", "phi_range": "--phi-range"})


def orientation_record(workspace, phi=None, phi_range=None):
    """The ``orientation`` entry of a result: ``{"phi": PHI}``, ``{"phi_range": [MIN, MAX]}`` or None."""
    if workspace == "constant":
        return {"phi": float(phi)}
    if workspace in ("inclusive", "total"):
        return {"phi_range": [float(phi_range[0]), float(phi_range[1])]}
    if workspace == "dextrous":
        return {"phi_range": [-_PI, _PI]}
    return None


# ------------------------------------------------------------------- derived models
def _turn(xy, a):
    c, s = math.cos(a), math.sin(a)
    return (c * xy[0] - s * xy[1], s * xy[0] + c * xy[1])


def frozen_model(model: Manipulator, phis):
    """The platform frozen at each orientation of ``phis``, all at once.

    A model without an orientation coordinate whose legs are copies of the
    model's legs with the platform turned by phi_k (joint ``A@k`` at
    R(phi_k) A, leg ``l1@k``; no suffix for a single orientation), each with
    its joint limits, xi measured from N_U (3.9) at phi_k; a leg attached at
    the working point without a platform joint limit once (``l3@0``).  A working point
    satisfies its constraints exactly when it satisfies the model's at every
    phi_k; the orientation limits (2.3) are not part of it.

    Returns
    -------
    (Manipulator, dict)
        The derived model and the map from its constraint names to the model's.
    """
    phis = [float(p) for p in phis]
    one = len(phis) == 1
    suffix = (lambda k: "") if one else (lambda k: f"@{k}")
    platform, legs, limits, normals, names = {}, [], [], [], {}
    # A leg whose platform joint is the working point and that has no platform joint limit
    # does not depend on phi (its zeta neither): one copy, not K identical ones (with K = 72
    # for dextrous, every pair of them was a bifurcation candidate of the tracer).
    at_p = {i for i, leg in enumerate(model.legs) if math.hypot(*leg.platform_xy) == 0.0
            and not any(jl.leg_index == i and jl.at == "platform" for jl in model.joint_limits)}
    index = {}
    for k, ph in enumerate(phis):
        for j, xy in model.platform.items():
            platform[j + suffix(k)] = _turn(xy, ph)
        for i, leg in enumerate(model.legs):
            if i in at_p and k > 0:
                continue
            name = leg.name + suffix(k)
            index[i, k] = len(legs)
            legs.append(Leg(name, leg.base, leg.platform + suffix(k), leg.min, leg.max, leg.base_xy,
                            platform[leg.platform + suffix(k)]))
            normals.append(ph)
            for side in ("min", "max"):
                names[f"{name}.{side}"] = f"{leg.name}.{side}"
        for jl in model.joint_limits:
            if jl.leg_index in at_p and k > 0:
                continue
            new = JointLimit(jl.leg + suffix(k), index[jl.leg_index, k], jl.at, jl.min, jl.max)
            limits.append(new)
            for side in ("min", "max"):
                names[f"{new.angle}.{side}"] = f"{jl.angle}.{side}"
    derived = Manipulator(name=model.name, description=model.description, source=model.source,
                          base=model.base, platform=platform, legs=legs, joint_limits=limits,
                          orientation=None, has_w=False, normal_angles=normals)
    return derived, names


def inclusive_model(model: Manipulator, phi_range):
    """The model with its orientation limits (2.3) intersected with ``phi_range``; None if empty."""
    lo, hi = phi_range
    if model.orientation is not None:
        lo, hi = max(lo, model.orientation[0]), min(hi, model.orientation[1])
    if not lo < hi:
        return None
    return Manipulator(name=model.name, description=model.description, source=model.source,
                       base=model.base, platform=model.platform, legs=model.legs,
                       joint_limits=model.joint_limits, orientation=(lo, hi), has_w=True)


def _dextrous_empty(model):
    """A closed-form proof that no point is reachable at every orientation, or None.

    Over a full turn the length of leg i, |q + R(phi) p| with q = P - b_i
    (4.15), sweeps [||q| - |p||, |q| + |p|].  It stays in [l_min, l_max]
    (3.5) for some |q| >= |p| only if l_min + 2|p| <= l_max, and for some
    |q| < |p| only if l_min <= |p| <= l_max (then |q| = 0 works best).
    """
    if model.orientation is not None and model.orientation[1] - model.orientation[0] < 2 * _PI:
        return "the orientation limits (2.3) leave out part of the circle"
    for leg in model.legs:
        p = math.hypot(*leg.platform_xy)
        if leg.min + 2 * p > leg.max and not leg.min <= p <= leg.max:
            return (f"leg {leg.name} cannot keep its length in [{leg.min:.6g}, {leg.max:.6g}] over a full turn "
                    f"of the platform (its joint is {p:.6g} from the working point)")
    return None


# --------------------------------------------------------------- the worst case
@dataclass
class WorstCase:
    """The worst orientation of a range at working points, on the model's margin graph.

    Parameters
    ----------
    oracle
        A :class:`~casws.tracing.Tracer` of the (original) model, whose
        ``min_margins(U, W)`` gives the smallest scaled margin at poses.
    lo, hi : float
        The orientation range (``periodic``: the whole circle).
    samples : int
        Orientations of the dense first pass.
    """

    oracle: object
    lo: float
    hi: float
    periodic: bool = False
    samples: int = 96

    def worst(self, U, sign_only=False):
        """Smallest min scaled margin over the range at each point of U (n, 2), and its phi.

        The range is sampled densely, then the smallest sample is refined by
        golden-section search on the bracket of its two neighbours (the
        margins are smooth in phi between the kinks of the min, so a dip
        narrower than one sample spacing is the only one missed).  With
        ``sign_only``, a point whose smallest sample is already negative is not
        refined (its worst margin is negative all the same).
        """
        U = np.asarray(U, float).reshape(-1, 2)
        n = len(U)
        if self.periodic:
            ph = self.lo + (self.hi - self.lo) * np.arange(self.samples) / self.samples
        else:
            ph = np.linspace(self.lo, self.hi, self.samples)
        h = (self.hi - self.lo) / (self.samples if self.periodic else self.samples - 1)
        m = self.oracle.min_margins(np.repeat(U, len(ph), axis=0), np.tile(ph, n)).reshape(n, len(ph))
        k = m.argmin(axis=1)
        best, bphi = m[np.arange(n), k], ph[k]
        sel = np.flatnonzero(best >= 0) if sign_only else np.arange(n)
        if len(sel) == 0:
            return best, bphi
        Us = U[sel]
        a, b = bphi[sel] - h, bphi[sel] + h
        if not self.periodic:
            a, b = np.maximum(a, self.lo), np.minimum(b, self.hi)
        g = 0.5 * (math.sqrt(5.0) - 1.0)
        x1, x2 = b - g * (b - a), a + g * (b - a)
        f = self._at(np.vstack([Us, Us]), np.concatenate([x1, x2]))
        f1, f2 = f[:len(sel)], f[len(sel):]
        for _ in range(22):                       # bracket to 0.618^22 ~ 2.5e-5 of 2h: the margin within ~1e-11
            left = f1 < f2
            b = np.where(left, x2, b)
            a = np.where(left, a, x1)
            # one new evaluation per point: x1 on the left, x2 on the right
            x1, x2 = np.where(left, b - g * (b - a), x2), np.where(left, x1, a + g * (b - a))
            fn = self._at(Us, np.where(left, x1, x2))
            f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
        fx = np.minimum(f1, f2)
        xg = np.where(f1 <= f2, x1, x2)
        better = fx < best[sel]
        best[sel] = np.where(better, fx, best[sel])
        bphi[sel] = np.where(better, xg, bphi[sel])
        return best, bphi

    def _at(self, U, phi):
        if len(U) == 0:
            return np.zeros(0)
        return self.oracle.min_margins(U, phi)


def _inward_normals(xy):
    """Unit left normals of the chords through each point's neighbours: inward for outer
    loops (counter-clockwise) and voids (clockwise) alike."""
    d = np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)
    nrm = np.column_stack([-d[:, 1], d[:, 0]])
    return nrm / np.maximum(np.hypot(nrm[:, 0], nrm[:, 1]), 1e-300)[:, None]


def _refine(wc: WorstCase, xy, step, tol, only=None, toward=None):
    """Move every point onto the zero of the worst-case margin along the boundary normal.

    A point with a negative worst-case margin (the superset's boundary points)
    moves inward, one with a positive margin (a point inserted in the middle
    of a chord) outward.  Returns (refined xy, worst margin, worst phi, moved
    mask, failed mask).  The root is bracketed by doubling from ``step / 64``
    up to ``4 step``, then located by the Illinois method to a worst margin of ``tol``
    on the inside end (or a bracket of ``4 step / 2**32``).
    ``only``: a mask of the points to treat (default all).  ``toward``: per point, a point
    on the other side of the worst-case boundary to search towards instead of the normal
    (rows of NaN: none); a corner point outside a sharp corner can lie beside the set, where
    its normal misses it, but not the middle of the chord it replaces.
    """
    xy = np.array(xy, float)
    m, ph = wc.worst(xy)
    bad = np.flatnonzero((np.abs(m) > tol) & (True if only is None else only))
    moved = np.zeros(len(xy), bool)
    failed = np.zeros(len(xy), bool)
    if len(bad) == 0:
        return xy, m, ph, moved, failed
    # Oriented so that the worst margin is negative at t = 0 and increases along nrm.
    sign = np.where(m[bad] < 0, 1.0, -1.0)
    nrm = _inward_normals(xy)[bad] * sign[:, None]
    p0 = xy[bad]
    lo = np.zeros(len(bad))                   # g = sign * worst margin < 0 at lo
    hi = np.full(len(bad), np.nan)            # g >= 0 at hi
    gl, gh = sign * m[bad], np.full(len(bad), np.nan)
    if toward is not None:
        tw = np.asarray(toward, float)[bad]
        dv = tw - p0
        ln = np.hypot(dv[:, 0], dv[:, 1])
        use = np.flatnonzero(np.isfinite(ln) & (ln > 0))
        if len(use):
            mt, _ = wc.worst(tw[use], sign_only=True)
            use, mt = use[mt * sign[use] >= 0], mt[mt * sign[use] >= 0]
            nrm[use] = dv[use] / ln[use, None]
            hi[use], gh[use] = ln[use], mt * sign[use]
    for flip in (1.0, -1.0):             # the other way too: a normal is reversed where the loop folds
        t = step / 64
        open0 = np.isnan(hi)
        nrm[open0] *= flip
        lo[open0], gl[open0] = 0.0, sign[open0] * m[bad[open0]]
        while t <= 4 * step and np.isnan(hi).any():
            open_ = np.isnan(hi)
            mt, _ = wc.worst(p0[open_] + t * nrm[open_], sign_only=True)
            idx = np.flatnonzero(open_)
            g = mt * sign[open_]
            ok = g >= 0
            hi[idx[ok]], gh[idx[ok]] = t, g[ok]
            lo[idx[~ok]], gl[idx[~ok]] = t, g[~ok]
            t *= 2
    found = ~np.isnan(hi)
    # Illinois (regula falsi that halves the value kept twice at one end) on g: the worst
    # margin is smooth along the normal near the boundary, so a few steps replace the 32
    # bisections; values on the inside (g >= 0 for sign > 0) are exact (WorstCase.worst).
    vl, vh = gl.copy(), gh.copy()             # the true values at lo and hi
    last = np.zeros(len(bad))
    width = 4 * step / 2 ** 32
    for _ in range(60):
        inside_v = np.where(sign > 0, vh, -vl)
        live = np.flatnonzero(found & (inside_v > tol) & (hi - lo > width))
        if len(live) == 0:
            break
        a, b, fa, fb = lo[live], hi[live], gl[live], gh[live]
        t = b - fb * (b - a) / (fb - fa)
        t = np.clip(np.where(np.isfinite(t), t, 0.5 * (a + b)), a + 1e-3 * (b - a), b - 1e-3 * (b - a))
        mt, _ = wc.worst(p0[live] + t[:, None] * nrm[live], sign_only=True)
        g = mt * sign[live]
        up = g >= 0
        i_up, i_dn = live[up], live[~up]
        gl[i_up] = np.where(last[i_up] > 0, 0.5 * gl[i_up], gl[i_up])
        gh[i_dn] = np.where(last[i_dn] < 0, 0.5 * gh[i_dn], gh[i_dn])
        hi[i_up], gh[i_up], vh[i_up], last[i_up] = t[up], g[up], g[up], 1.0
        lo[i_dn], gl[i_dn], vl[i_dn], last[i_dn] = t[~up], g[~up], g[~up], -1.0
    out = xy.copy()
    # The end of the bracket that satisfies the worst case: inside for certain.
    end = np.where(sign[found] > 0, hi[found], lo[found])
    out[bad[found]] = p0[found] + end[:, None] * nrm[found]
    moved[bad[found]] = True
    failed[bad[~found]] = True
    m2, ph2 = wc.worst(out[bad[found]])
    m[bad[found]], ph[bad[found]] = m2, ph2
    return out, m, ph, moved, failed


def _check_segments(wc: WorstCase, xy, min_len):
    """Indices of segments that do not follow the worst-case boundary.

    As the tracer's segment check: a point a little inside the middle of the
    segment (a quarter, a twentieth or a hundredth of its length) must
    satisfy the worst case, and a point a quarter or a twentieth outside
    must not.
    """
    a, b = xy, np.roll(xy, -1, axis=0)
    d = b - a
    ln = np.hypot(d[:, 0], d[:, 1])
    sel = np.flatnonzero(ln > min_len)
    if len(sel) == 0:
        return []
    nrm = np.column_stack([-d[sel, 1], d[sel, 0]]) / ln[sel, None]
    mid = 0.5 * (a[sel] + b[sel])
    ins = np.zeros(len(sel), bool)
    for f in (0.25, 0.05, 0.01):
        ins |= wc.worst(mid + f * ln[sel, None] * nrm, sign_only=True)[0] >= 0
    outs = np.ones(len(sel), bool)
    for f in (0.25, 0.05):
        outs &= wc.worst(mid - f * ln[sel, None] * nrm, sign_only=True)[0] >= 0
    return list(sel[~ins | outs])


# ------------------------------------------------------------------------ tracing
def _label(model, active):
    """The (X1X2X3) label of 4.2.5 from the model's constraint names."""
    return "(" + "".join("1" if f"{leg.name}.max" in active else "0" if f"{leg.name}.min" in active else "-"
                         for leg in model.legs) + ")"


def _empty(model, workspace, method, solver, orient, reason, complete, t0):
    ws = Workspace(model=model.name, method=method, solver=getattr(solver, "name", solver), loops=[],
                   workspace=workspace, orientation=orient, complete=complete,
                   missing=[] if complete else [reason], base=dict(model.base))
    ws.stats = {"subproblems": 0, "failed": 0, "seconds": time.perf_counter() - t0, "empty": reason}
    return ws


def trace_class(model: Manipulator, workspace, phi=None, phi_range=None, method="chord", solver="lfopc",
                **options) -> Workspace:
    """Trace a workspace class of a model (see the module docstring).

    Parameters
    ----------
    model : Manipulator
    workspace : {"constant", "inclusive", "total", "dextrous"} (or "maximal")
    phi : float, optional
        PHI of the constant class (radians).
    phi_range : (float, float), optional
        [MIN, MAX] of the inclusive and total classes (radians).
    method, solver, **options
        As for :func:`casws.tracing.trace_workspace`.

    Returns
    -------
    Workspace
        ``workspace`` names the class, ``orientation`` records PHI or the
        range.  Boundary points carry PHI (constant), a feasible phi
        (inclusive) or the worst phi of the range (total, dextrous).  An
        empty class is a complete result without loops when its emptiness is
        proven, an incomplete one otherwise.
    """
    from .tracing import TraceError, TraceOptions, Tracer
    workspace, phi, phi_range = check_spec(workspace, phi, phi_range)
    t0 = time.perf_counter()
    orient = orientation_record(workspace, phi, phi_range)
    opts = TraceOptions(**options)
    if workspace == "maximal" or not model.has_w:
        # Without an orientation coordinate the configuration does not depend on phi.
        ws = Tracer(model, method, solver, opts).run()
        ws.workspace, ws.orientation = workspace, orient
        return ws
    names = None
    phis = None
    if workspace == "inclusive":
        derived = inclusive_model(model, phi_range)
        if derived is None:
            return _empty(model, workspace, method, solver, orient,
                          "the range does not meet the orientation limits (2.3)", True, t0)
    else:
        lim = model.orientation
        if workspace == "constant":
            if lim is not None and not lim[0] <= phi <= lim[1]:
                return _empty(model, workspace, method, solver, orient,
                              "PHI lies outside the orientation limits (2.3)", True, t0)
            phis = [phi]
        elif workspace == "total":
            if lim is not None and not (lim[0] <= phi_range[0] and phi_range[1] <= lim[1]):
                return _empty(model, workspace, method, solver, orient,
                              "the range is not within the orientation limits (2.3)", True, t0)
            k = max(3, math.ceil((phi_range[1] - phi_range[0]) / SPACING) + 1)
            phis = list(np.linspace(phi_range[0], phi_range[1], k))
        else:
            reason = _dextrous_empty(model)
            if reason is not None:
                return _empty(model, workspace, method, solver, orient, reason, True, t0)
            phis = list(-_PI + 2 * _PI * np.arange(DEXTROUS_SAMPLES) / DEXTROUS_SAMPLES)
        derived, names = frozen_model(model, phis)
    def make_tracer(o):
        tr = Tracer(derived, method, solver, o)
        if names is not None and len(phis) > 1:
            k, periodic = len(phis), workspace == "dextrous"
            tr.smooth_change = lambda a, b: _neighbour_copies(set(a) | set(b), names, derived, k, periodic)
        return tr
    tracer = make_tracer(opts)
    try:
        try:
            ws = tracer.run()
        except TraceError:
            if names is None or opts.samples >= FROZEN_SAMPLES:
                raise
            # Without an orientation each sample is one evaluation of the margins, not
            # ``phi_samples`` of them: a finer sample search is cheap, and finds the small
            # total workspaces of the Haug variations (0.002 of area, 0.015 wide).
            tracer = make_tracer(replace(opts, samples=FROZEN_SAMPLES))
            ws = tracer.run()
    except TraceError as exc:
        proof = _disjoint_constants(model, phis, method, solver, options) if workspace == "total" else None
        if proof is not None:
            return _empty(model, workspace, method, solver, orient, proof, True, t0)
        return _empty(model, workspace, method, solver, orient,
                      f"no feasible configuration found by the sample search, which does not prove the "
                      f"workspace empty ({exc})", False, t0)
    ws.workspace, ws.orientation = workspace, orient
    if names is None:                          # inclusive: the model's own names and phi
        return ws
    ws.stats["orientation_samples"] = len(phis)
    ws.stats["derived_constraints"] = len(derived.constraint_names)
    if workspace == "constant":
        for lp in ws.loops:
            lp.points = [_remap(model, p, names, phi) for p in lp.points]
        return ws
    _refine_workspace(model, ws, names, tracer, opts, method, solver, workspace, phi_range)
    ws.stats["seconds"] = time.perf_counter() - t0
    return ws


def _segments(ws):
    """The boundary segments of a workspace as (start, end) arrays."""
    a = np.vstack([lp.xy for lp in ws.loops])
    b = np.vstack([np.roll(lp.xy, -1, axis=0) for lp in ws.loops])
    return a, b


def _separation(a: Workspace, b: Workspace):
    """The distance between the regions of two traced workspaces when they are disjoint
    with room to spare, else None.

    No vertex of one lies in the other (winding numbers of the loops: outer +1, void -1), no
    boundary segments cross, and every segment of one is farther from every segment of the
    other than a quarter of the sum of their lengths: each trace passed the segment check, by
    which a point a quarter of a segment outside its middle is unreachable, so neither region
    reaches farther than that beyond its polygon.
    """
    (p0, p1), (q0, q1) = _segments(a), _segments(b)
    for pts, ws in ((p0, b), (q0, a)):
        if (sum(winding(lp.xy, pts) for lp in ws.loops) > 0).any():
            return None
    r, s = p1 - p0, q1 - q0
    den, t, u = line_params(p0[:, None, :], r[:, None, :], q0[None, :, :], s[None, :, :])
    if np.any((den != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)):
        return None
    # without a crossing, two segments are closest at an end of one of them
    d = np.minimum.reduce([segment_distances(p0, q0, q1), segment_distances(p1, q0, q1),
                           segment_distances(q0, p0, p1).T, segment_distances(q1, p0, p1).T])
    room = 0.25 * (np.hypot(*r.T)[:, None] + np.hypot(*s.T)[None, :])
    return float(d.min()) if np.all(d > room) else None


def _disjoint_constants(model, phis, method, solver, options):
    """A proof that the total workspace of the orientations ``phis`` is empty, or None.

    The total workspace lies in the constant-orientation workspace at every phi of the
    range; two of them at the samples ``phis`` (the ends first), each traced complete and
    non-empty, that are disjoint (:func:`_separation`) leave it empty.
    """
    order = [phis[0], phis[-1]] + list(phis[1:-1])
    traced = []
    for ph in order:
        ws = trace_class(model, "constant", phi=float(ph), method=method, solver=solver, **options)
        if not ws.complete or not ws.loops:
            continue
        for ph2, other in traced:
            d = _separation(ws, other)
            if d is not None:
                return (f"the constant-orientation workspaces at {math.degrees(ph2):.6g} deg and "
                        f"{math.degrees(ph):.6g} deg, both traced complete, are disjoint ({d:.3g} apart)")
        traced.append((ph, ws))
    return None


def _remap(model, p: BoundaryPoint, names, phi, active=None):
    """A boundary point of a derived model as a point of the model at orientation phi."""
    act = list(dict.fromkeys(names.get(a, a) for a in p.active)) if active is None else list(active)
    legs = [float(v) for v in model.legs_at(p.x, p.y, phi)]
    bif = bool(p.bifurcation and len(act) >= 2)     # a corner between copies of one constraint is none
    return BoundaryPoint(x=float(p.x), y=float(p.y), phi=float(phi), legs=legs, active=act, bifurcation=bif,
                         label=_label(model, act) if bif else None, pi_point=bool(p.pi_point))


def _copy_of(derived, name):
    """The orientation index k of a constraint of a :func:`frozen_model` (``l1@k.min``, or a joint
    angle of leg ``l1@k`` by its 1-based leg position, ``xi4.max``)."""
    head = name.rsplit(".", 1)[0]
    if "@" not in head:
        head = derived.legs[int(head.lstrip("xizeta")) - 1].name
    return int(head.split("@")[1]) if "@" in head else 0


def _neighbour_copies(active, names, derived, k, periodic):
    """Whether the constraints ``active`` of a :func:`frozen_model` of ``k`` orientations are
    copies of one constraint of the model at two neighbouring orientations.

    Where the active copy changes from phi_k to phi_k+1 the superset has a corner, but the
    worst-case boundary is smooth there (the envelope of the copies) and lies about one
    sample's dip, O(h^2), farther in.  Such a corner needs no bifurcation point: moved there
    along their own normals, it and the chord point next to it could cross and fold the loop
    (merlet_M3_C), and on the dextrous class of 72 copies locating them all took minutes
    (merlet_M4_C).  A corner between copies farther apart (the worst phi jumps, as between
    the ends of the range) is a true corner.
    """
    if len({names.get(a, a) for a in active}) != 1:
        return False
    ks = sorted({_copy_of(derived, a) for a in active})
    return len(ks) == 2 and (ks[1] - ks[0] == 1 or (periodic and ks[1] - ks[0] == k - 1))


def _true_points(points, names, derived, k, periodic):
    """The points of a superset loop without its corners between neighbouring copies of one
    constraint (:func:`_neighbour_copies`)."""
    keep = [p for p in points if p.pi_point or not p.bifurcation
            or not _neighbour_copies(p.active, names, derived, k, periodic)]
    return keep if len(keep) >= 3 else list(points)


def _densify(points, step):
    """The loop with a point inserted in the middle of every segment longer than ``step``
    (active set empty until refined): the chord polygon's area error falls fourfold."""
    out = []
    for k, p in enumerate(points):
        out.append(p)
        q = points[(k + 1) % len(points)]
        if math.hypot(q.x - p.x, q.y - p.y) > step:
            out.append(BoundaryPoint(x=0.5 * (p.x + q.x), y=0.5 * (p.y + q.y), phi=None, legs=[], active=[]))
    return out


def _corner(xy, i):
    """Where the tangents at the ends of segment i meet (the lines through points i-1, i
    and i+2, i+1), or its midpoint when they do not meet ahead of both ends within the
    longest of the three segments (the tip of a thin wedge lies several lengths of a short
    segment ahead): the new point of a segment that cuts a corner."""
    n = len(xy)
    a0, a1, b1, b0 = xy[(i - 1) % n], xy[i], xy[(i + 1) % n], xy[(i + 2) % n]
    mid = 0.5 * (a1 + b1)
    da, db = a1 - a0, b1 - b0
    den, t, u = line_params(a1, da, b1, db)
    if abs(den) > 1e-12 * float(np.dot(da, da) + np.dot(db, db)):
        c = a1 + t * da
        reach = max(np.hypot(*(b1 - a1)), np.hypot(*da), np.hypot(*db))
        if t > 0 and u > 0 and np.hypot(*(c - mid)) <= reach:
            return c
    return mid


def _folds(xy0, xy, drop):
    """``drop`` (a mask of points) grown until no segment between kept points runs against
    the superset segment between the same points: of the two ends of a reversed segment,
    the one that moved farther is dropped.  Points moved onto the worst-case boundary along
    their own normals can cross where the superset lies far outside it (a dip of 0.2 next
    to a chord point 0.05 away on merlet_M3_C and merlet_M1_C)."""
    drop = np.array(drop, bool)
    moved = np.hypot(*(xy - xy0).T)
    for _ in range(len(xy)):
        idx = np.flatnonzero(~drop)
        if len(idx) < 4:
            break
        a, a0 = xy[idx], xy0[idx]
        rev = np.flatnonzero(((np.roll(a, -1, axis=0) - a) * (np.roll(a0, -1, axis=0) - a0)).sum(axis=1) < 0)
        if len(rev) == 0:
            break
        i, j = idx[rev], idx[(rev + 1) % len(idx)]
        drop[np.where(moved[i] >= moved[j], i, j)] = True
    return drop


def _cuts_corner(xy, i, gap=0.02):
    """Whether the tangents at the ends of segment i meet more than ``gap`` of its length
    away from it (a chord across a corner, not along a smooth arc)."""
    a, b = xy[i], xy[(i + 1) % len(xy)]
    d = b - a
    ln = math.hypot(*d)
    c = _corner(xy, i) - a
    return ln > 0 and abs(d[0] * c[1] - d[1] * c[0]) > gap * ln * ln


def _refine_workspace(model, ws, names, tracer, opts, method, solver, workspace, phi_range):
    """Step 2 of the module docstring on every loop of ``ws`` (in place).

    The superset's corners between neighbouring copies of one constraint are
    dropped first (:func:`_true_points`), and a point is added in the middle
    of every chord longer than l / 2; all are moved onto the worst-case
    boundary, and a superset point whose normal misses it is dropped.  A
    segment that fails the segment check, or whose end tangents meet off it
    (:func:`_cuts_corner`; typically a chord cutting a corner, where the
    superset's boundary is a chain of arcs of several copies, each shorter
    than l), gets a new point where the tangents meet, moved towards the
    chord's middle onto the worst-case boundary; up to :data:`CORNER_ROUNDS`
    times.  The tracer's own segment check of the
    superset is replaced by the final check against the worst case.
    """
    from .tracing import Tracer
    oracle = Tracer(model, method, solver, opts)
    if workspace == "dextrous":
        wc = WorstCase(oracle, -_PI, _PI, periodic=True, samples=4 * DEXTROUS_SAMPLES)
    else:
        k = ws.stats["orientation_samples"]
        wc = WorstCase(oracle, phi_range[0], phi_range[1], samples=max(96, 8 * k))
    scale = np.array([model.length_scale if u == "length" else 1.0 for u in model.constraint_units])
    tol = 1e-8                  # scaled margin (length / L): far below the area tolerance
    n_moved = n_failed = n_corner = n_dropped = 0
    bad_segments = 0
    for lp in ws.loops:
        if len(lp.points) < 3:
            continue
        if lp.closed:
            pts0 = _true_points(lp.points, names, tracer.m, ws.stats["orientation_samples"], wc.periodic)
            src = _densify(pts0, 0.5 * tracer.l)
        else:
            src = list(lp.points)
        xy0 = np.array([[p.x, p.y] for p in src])
        xy, m, ph, moved, failed = _refine(wc, xy0, tracer.l, tol)
        fresh = moved | np.array([not p.legs for p in src])
        if lp.closed:
            # A superset point beside a sharp corner, whose normal misses the set, and one that
            # moved past its neighbour (the loop would fold): dropped; the chord that replaces
            # it cuts the corner and gets a corner point below.
            drop = _folds(xy0, xy, failed)
            if (~drop).sum() >= 3:
                xy, m, ph, fresh = xy[~drop], m[~drop], ph[~drop], fresh[~drop]
                src = [p for p, f in zip(src, drop) if not f]
                n_dropped += int(drop.sum())
                failed = failed[~drop]
        for _ in range(CORNER_ROUNDS if lp.closed else 0):
            bad = set(_check_segments(wc, xy, 0.01 * tracer.l))
            # A superset corner moved along its normal slides along one of the two arcs that
            # meet there, and the chord on the other side cuts the corner: a sliver too thin
            # for the segment check, but the tangents at the chord's ends meet well off it.
            bad |= {i for i in range(len(xy)) if _cuts_corner(xy, i)}
            if not bad:
                break
            order = []
            for i in range(len(xy)):
                order.append((i, None, None))
                if i in bad:
                    order.append((None, _corner(xy, i), 0.5 * (xy[i] + xy[(i + 1) % len(xy)])))
            toward = np.array([[np.nan, np.nan] if i is not None else mid for i, _, mid in order])
            order = [(i, c) for i, c, _ in order]
            xy = np.array([xy[i] if i is not None else c for i, c in order])
            new = np.array([i is None for i, _ in order])
            keep = [i for i, _ in order if i is not None]
            src = [src[i] if i is not None else None for i, _ in order]
            m, ph, failed = _spread(m, keep, new), _spread(ph, keep, new), _spread(failed, keep, new, False)
            fresh = _spread(fresh, keep, new, True)
            xy, m2, ph2, moved2, failed2 = _refine(wc, xy, tracer.l, tol, only=new, toward=toward)
            m, ph = np.where(new, m2, m), np.where(new, ph2, ph)
            ok = ~failed2                      # a corner point that finds no boundary is not kept
            xy, m, ph, failed, fresh = xy[ok], m[ok], ph[ok], failed[ok], fresh[ok]
            src = [p for p, k in zip(src, ok) if k]
            n_corner += int((new & ok).sum())
        n_moved += int(moved.sum())
        n_failed += int(failed.sum())
        pts = []
        for k, p in enumerate(src):
            base = p if p is not None else BoundaryPoint(x=0.0, y=0.0, phi=None, legs=[], active=[])
            q = BoundaryPoint(**{**base.__dict__, "x": float(xy[k, 0]), "y": float(xy[k, 1])})
            active = None
            if fresh[k]:
                mg = np.asarray(model.functions["margins"](xy[k], [ph[k]])).reshape(-1) / scale
                active = [nm for nm, v in zip(model.constraint_names, mg) if abs(v) <= 1e-6]
            pts.append(_remap(model, q, names, float(ph[k]), active))
        lp.points = pts
        if lp.closed:
            bad_segments += len(_check_segments(wc, xy, 0.01 * tracer.l))
    ws.missing = [t for t in ws.missing if "boundary segments do not follow the boundary" not in t]
    if n_failed:
        ws.missing.append(f"{n_failed} boundary points could not be moved onto the worst-case boundary")
    if bad_segments:
        ws.missing.append(f"{bad_segments} refined boundary segments do not follow the worst-case boundary")
    ws.complete = not ws.missing and all(lp.closed for lp in ws.loops)
    ws.stats["refined_points"] = n_moved
    ws.stats["corner_points"] = n_corner
    ws.stats["dropped_points"] = n_dropped
    ws.stats["refine_failed"] = n_failed


def _spread(a, keep, new, fill=np.nan):
    """``a`` laid out on the grown loop: old entries at ``keep``, ``fill`` at the new ones."""
    out = np.full(len(new), fill, dtype=np.asarray(a).dtype if fill is not np.nan else float)
    out[~new] = np.asarray(a)[keep]
    return out
