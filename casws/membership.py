"""Exact membership of working points in a workspace class, with an optional slack.

For a fixed working point P every constraint of the model family changes
sign in phi only at the roots of one equation

    a cos(phi) + b sin(phi) + c = 0,

* leg length (3.3)/(3.5), (4.15): ``|d_i(phi)|^2 = l^2`` with the leg vector
  ``d_i(phi) = P - b_i + R(phi) p_i``;
* passive joint angle at the platform (3.11)/(3.12), (3.15): ``xi_i = e``
  only where ``d_i`` is parallel to ``R(phi) R(e) e_y`` (the platform normal
  N_U (3.9) turned by e), i.e. ``cross(R(phi) R(e) e_y, d_i) = 0``;
* passive joint angle at the base (3.13)/(3.14), (3.16): likewise with the
  fixed base normal G_U = e_y (3.10): ``cross(R(e) e_y, d_i) = 0``;
* orientation limits (2.3): the ends of the phi window;
* the singularity constraint ``kappa.min``: a trigonometric polynomial of degree 4 in
  phi (degree 2 for a threshold of 0), whose up to 8 roots :mod:`casws.singularity`
  finds exactly (companion eigenvalues of its polynomial in tan(phi / 2)).

Between two consecutive roots no constraint changes sign, so testing every
root and every midpoint between consecutive roots decides whether some phi
(or every phi) of the window is feasible.  Roots of the "wrong" branch
(antiparallel instead of parallel) are harmless extra candidates.

A joint limit is an arc ``[lo, hi]`` of the circle of angles (a side the
model leaves open is the branch cut at -pi or pi, where (3.12)/(3.14) turn the
angle from pi to -pi), tested as ``(angle - lo) mod 2 pi <= hi - lo``; that
test is continuous across the cut, so its only sign changes are the arc's ends.

The slack
---------
``slack = r > 0`` widens every constraint so that a point fails the widened
test only if *no* point within distance r of it is a member: leg limits by
r (``|grad_u |d_i|| = 1``), a joint-angle arc by ``asin(r / l_i^min)`` (a
member has ``|d_i| >= l_i^min``, and moving its working point by r turns
``d_i`` by at most that), dropped where ``r >= l_i^min``.  ``slack = -r``
narrows them so that a point passes only if *every* point within r of it is a
member: leg limits by r, arcs by ``asin(r / (l_i^min + r))``.  The singularity
threshold moves by r times a Lipschitz bound of kappa (:mod:`casws.singularity`).  Orientation
limits do not depend on the working point and are never changed.  These are
the certificates of the classification (:mod:`casws.tracing.classify`): a
cell of half-diagonal r is wholly outside when its centre fails the widened
test, wholly inside when it passes the narrowed one.  The same holds for
every class, the quantifier over phi ("some" or "every" orientation of the
window, or the one orientation of the constant class) being applied to the
widened or narrowed constraints at the same phi.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .singularity import KappaFamily

__all__ = ["TOL", "Membership", "class_window", "default_bbox", "length_scale", "tolerance_scale"]

#: Tolerance on the margins at candidate phi: lengths relative to :func:`tolerance_scale`,
#: angles in radians.  Only roots sit on a margin's zero; midpoints are strictly inside.
TOL = 1e-9

_TWO_PI = 2.0 * math.pi
_CHUNK = 4096          # points per vectorized block (memory ~ chunk x candidates)


def length_scale(model) -> float:
    """The scale of lengths in the margins of :meth:`Membership.min_margin`: max of 1 and the
    largest joint coordinate."""
    pts = list(model.base.values()) + list(model.platform.values())
    return max(1.0, max(abs(c) for pt in pts for c in pt))


def tolerance_scale(model) -> float:
    """The scale of :data:`TOL` for lengths: the largest joint coordinate, at least 1 or, for a
    design whose legs are all shorter than 1, at least its longest leg.  A design of
    millimetres given in metres so gets a slack of 1e-9 of its size, not 1e-9 m (a millionth
    of a workspace 1e-3 across, which points placed by bisection on the membership would then
    be off by); any other design the slack of :func:`length_scale`."""
    pts = list(model.base.values()) + list(model.platform.values())
    floor = min(1.0, max(float(leg.max) for leg in model.legs))
    return max(floor, max(abs(c) for pt in pts for c in pt))


def default_bbox(model, margin=0.02):
    """A box that contains the workspace: the reach of every leg.

    P lies within the disc of radius ``l_i^max + |p_i|`` about base joint
    ``b_i`` for every leg i; the box is the intersection of those discs'
    bounding boxes, widened by ``margin`` of its size.

    Returns
    -------
    (xmin, xmax, ymin, ymax)
    """
    bxy = np.array([leg.base_xy for leg in model.legs], float)
    pxy = np.array([leg.platform_xy for leg in model.legs], float)
    hi = np.array([leg.max for leg in model.legs], float)
    reach = hi + np.hypot(pxy[:, 0], pxy[:, 1])
    xmin, xmax = np.max(bxy[:, 0] - reach), np.min(bxy[:, 0] + reach)
    ymin, ymax = np.max(bxy[:, 1] - reach), np.min(bxy[:, 1] + reach)
    if xmin >= xmax or ymin >= ymax:
        raise ValueError(f"{model.name}: the legs' reaches do not intersect, the workspace is empty")
    wx, wy = margin * (xmax - xmin), margin * (ymax - ymin)
    return (float(xmin - wx), float(xmax + wx), float(ymin - wy), float(ymax + wy))


def class_window(model, workspace="maximal", phi=None, phi_range=None):
    """The quantifier and phi window of a workspace class.

    Returns
    -------
    (quantifier, window)
        quantifier ``"some"``, ``"every"``, ``"fixed"`` or ``"none"`` (empty
        for certain: a constant orientation or a range outside the
        orientation limits (2.3)); window ``(lo, hi)`` in radians, hi - lo
        >= 2 pi for the whole circle, or ``(PHI, PHI)`` for ``"fixed"``.
    """
    lim = model.orientation
    full = (-math.pi, math.pi)
    if not model.has_w or workspace == "maximal":
        return "some", (tuple(lim) if lim is not None else full)
    if workspace == "constant":
        if lim is not None and not lim[0] <= phi <= lim[1]:
            return "none", (phi, phi)
        return "fixed", (float(phi), float(phi))
    if workspace == "inclusive":
        lo, hi = phi_range
        if lim is not None:
            lo, hi = max(lo, lim[0]), min(hi, lim[1])
        return ("some", (lo, hi)) if lo <= hi else ("none", (lo, hi))
    if workspace == "total":
        lo, hi = phi_range
        if lim is not None and not (lim[0] <= lo and hi <= lim[1]):
            return "none", (lo, hi)
        return "every", (float(lo), float(hi))
    if workspace == "dextrous":
        if lim is not None and lim[1] - lim[0] < _TWO_PI:
            return "none", full
        return "every", (-math.pi, math.pi)
    raise ValueError(f"unknown workspace class {workspace!r}")


@dataclass(frozen=True)
class _Limits:
    """The constraints of one slack: leg limits, joint-angle arcs."""

    lo: np.ndarray          # (k,) leg minima (<= 0: no minimum)
    hi: np.ndarray          # (k,) leg maxima
    arc_leg: np.ndarray     # (a,) leg index of each arc
    arc_xi: np.ndarray      # (a,) True at the platform (xi), False at the base (zeta)
    arc_lo: np.ndarray      # (a,) arc start (radians, may be < -pi)
    arc_w: np.ndarray       # (a,) arc width in (0, 2 pi)
    arc_u: np.ndarray       # (4, a) cos and sin of the arc's start, cos and sin of its end
    arc_small: np.ndarray   # (a,) the arc is at most pi wide
    empty: bool             # some narrowed interval is empty: no point passes
    W: np.ndarray           # (4, 3K): [x, y, 1, x^2 + y^2] @ W = [a | b | c] of the K boundary equations
    lo2: np.ndarray         # (k,) squared leg minima, 0 where there is none
    hi2: np.ndarray         # (k,) squared leg maxima
    ring_lo: np.ndarray     # (k,) lo - |p_i|: the necessary condition on |P - b_i|
    ring_hi: np.ndarray     # (k,) hi + |p_i|
    kappa: float | None = None      # threshold of the singularity test (casws.singularity), None: none


class Membership:
    """Exact membership in one workspace class of a model.

    Parameters
    ----------
    model : Manipulator
    workspace : {"maximal", "constant", "inclusive", "total", "dextrous"}
    phi : float, optional
        PHI of the constant class (radians).
    phi_range : (float, float), optional
        [MIN, MAX] of the inclusive and total classes (radians).
    tol : float
        Slack on the margins for rounding, see :data:`TOL`.
    """

    def __init__(self, model, workspace="maximal", phi=None, phi_range=None, tol=TOL):
        self.model = model
        self.workspace = workspace
        self._spec = (workspace, phi, phi_range, tol)
        self.quantifier, self.window = class_window(model, workspace, phi, phi_range)
        self.tol = float(tol)
        self.scale = length_scale(model)
        self.tol_scale = tolerance_scale(model)
        legs = model.legs
        self.bxy = np.array([leg.base_xy for leg in legs], float)
        self.pxy = np.array([leg.platform_xy for leg in legs], float)
        self.pn = np.hypot(self.pxy[:, 0], self.pxy[:, 1])
        self.lmin = np.array([leg.min for leg in legs], float)
        self.lmax = np.array([leg.max for leg in legs], float)
        arcs = []
        for jl in model.joint_limits:
            lo = -math.pi if jl.min is None else float(jl.min)
            hi = math.pi if jl.max is None else float(jl.max)
            arcs.append((jl.leg_index, jl.at == "platform", lo, hi))
        self._arcs = arcs
        self.kappa = KappaFamily.of(model)
        lo_w, hi_w = self.window
        self.periodic = hi_w - lo_w >= _TWO_PI - 1e-15
        self._cache = {}

    def with_tol(self, tol: float) -> "Membership":
        """The membership of the same class with the slack ``tol`` (see :data:`TOL`)."""
        workspace, phi, phi_range, _ = self._spec
        return Membership(self.model, workspace, phi, phi_range, tol)

    def without_kappa(self) -> "Membership":
        """The membership of the same class without the singularity constraint (self without one)."""
        if self.model.singularity is None:
            return self
        workspace, phi, phi_range, tol = self._spec
        return Membership(self.model.replace(singularity=None), workspace, phi, phi_range, tol)

    # ------------------------------------------------------------- limits
    def limits(self, slack=0.0) -> _Limits:
        """The leg limits and arcs widened (slack > 0) or narrowed (slack < 0); see the module docstring."""
        key = float(slack)
        if key in self._cache:
            return self._cache[key]
        r = abs(key)
        tl = self.tol * self.tol_scale
        if key >= 0:
            lo = self.lmin - r - tl
            hi = self.lmax + r + tl
            empty = False
        else:
            lo = self.lmin + r - tl
            hi = self.lmax - r + tl
            empty = bool(np.any(lo >= hi))
        leg, xi, alo, aw = [], [], [], []
        for i, at_xi, a, b in self._arcs:
            if key > 0:
                if r >= self.lmin[i]:
                    continue                     # no bound on how far d_i turns: dropped
                d = math.asin(r / self.lmin[i]) + self.tol
            elif key < 0:
                d = -math.asin(r / (self.lmin[i] + r)) + self.tol
            else:
                d = self.tol
            a2, b2 = a - d, b + d
            if b2 - a2 >= _TWO_PI:
                continue                         # the whole circle: no constraint
            if b2 < a2:
                empty = True
                continue
            leg.append(i)
            xi.append(at_xi)
            alo.append(a2)
            aw.append(b2 - a2)
        leg, xi, alo, aw = np.array(leg, int), np.array(xi, bool), np.array(alo, float), np.array(aw, float)
        out = _Limits(lo=lo, hi=hi, arc_leg=leg, arc_xi=xi, arc_lo=alo, arc_w=aw, empty=empty,
                      arc_u=np.array([np.cos(alo), np.sin(alo), np.cos(alo + aw), np.sin(alo + aw)]).reshape(4, -1),
                      arc_small=aw <= math.pi,
                      W=self._equations(lo, hi, leg, xi, alo, aw), lo2=np.where(lo > 0, lo, 0.0) ** 2,
                      hi2=hi ** 2, ring_lo=lo - self.pn, ring_hi=hi + self.pn,
                      kappa=None if self.kappa is None else self.kappa.threshold(key, self.tol))
        if len(self._cache) < 64:
            self._cache[key] = out
        return out

    def _equations(self, lo, hi, arc_leg, arc_xi, arc_lo, arc_w) -> np.ndarray:
        """The matrix W of :class:`_Limits`: every boundary equation's (a, b, c) as linear
        functions of (x, y, 1, x^2 + y^2), in the order upper leg limits, lower ones (legs
        with a minimum), arc starts, arc ends."""
        bx, by = self.bxy[:, 0], self.bxy[:, 1]
        px, py = self.pxy[:, 0], self.pxy[:, 1]
        one, zero = np.ones_like(bx), np.zeros_like(bx)
        # Leg lengths (3.3)/(4.15) with q = P - b_i: |q + R p|^2 - l^2 = a cos + b sin + c with
        # a = 2 q.p, b = 2 (qy px - qx py), c = |q|^2 + |p|^2 - l^2.
        a = np.stack([2 * px, 2 * py, -2 * (bx * px + by * py), zero])
        b = np.stack([-2 * py, 2 * px, 2 * (bx * py - by * px), zero])
        c0 = bx ** 2 + by ** 2 + px ** 2 + py ** 2
        has_lo = lo > 0
        cols = [(a, b, np.stack([-2 * bx, -2 * by, c0 - hi ** 2, one])),
                (a[:, has_lo], b[:, has_lo], np.stack([-2 * bx, -2 * by, c0 - lo ** 2, one])[:, has_lo])]
        if len(arc_leg):
            ends = np.concatenate([arc_lo, arc_lo + arc_w])
            legs = np.concatenate([arc_leg, arc_leg])
            at_xi = np.concatenate([arc_xi, arc_xi])
            nx, ny = -np.sin(ends), np.cos(ends)           # n = R(e) e_y
            bxi, byi, pxi, pyi = bx[legs], by[legs], px[legs], py[legs]
            cross_np = nx * pyi - ny * pxi
            zl = np.zeros_like(nx)
            # cross(n, q) = -ny x + nx y + (ny bx - nx by), linear in P
            lin = np.stack([-ny, nx, ny * bxi - nx * byi, zl])
            const = lambda v: np.stack([zl, zl, v, zl])     # noqa: E731
            # xi (3.11)-(3.12): cross(R n, q + R p) = cos (qy nx - qx ny) - sin (qy ny + qx nx) + cross(n, p)
            # zeta (3.13)-(3.14): cross(n, q + R p) = cross(n, q) + cos (nx py - ny px) + sin (nx px + ny py)
            dot = np.stack([-nx, -ny, nx * bxi + ny * byi, zl])        # -(n . q)
            cols.append((np.where(at_xi, lin, const(cross_np)), np.where(at_xi, dot, const(nx * pxi + ny * pyi)),
                         np.where(at_xi, const(cross_np), lin)))
        return np.hstack([np.hstack([col[j] for col in cols]) for j in range(3)])

    # ---------------------------------------------------------- membership
    def member(self, X, Y, slack=0.0) -> np.ndarray:
        """Exact membership of the working points (X, Y), widened or narrowed by ``slack``.

        Parameters
        ----------
        X, Y : array_like of the same shape
        slack : float
            A length; see the module docstring.

        Returns
        -------
        ndarray of bool with the shape of X.
        """
        X, Y = np.asarray(X, float), np.asarray(Y, float)
        if X.shape != Y.shape:
            X, Y = np.broadcast_arrays(X, Y)
        shape = X.shape
        x, y = X.ravel(), Y.ravel()
        lim = self.limits(slack)
        out = np.zeros(x.size, bool)
        if self.quantifier == "none" or lim.empty or x.size == 0:
            return out.reshape(shape)
        # A necessary condition for any phi: l_i^min - |p_i| <= |P - b_i| <= l_i^max + |p_i|
        # (triangle inequality on (4.15)); only the points that pass it are examined.
        qn = np.hypot(x[:, None] - self.bxy[:, 0], y[:, None] - self.bxy[:, 1])
        idx = np.flatnonzero(((qn >= lim.ring_lo) & (qn <= lim.ring_hi)).all(axis=1))
        if idx.size == x.size and x.size <= _CHUNK:
            return self._decide(x, y, lim).reshape(shape)
        for k in range(0, idx.size, _CHUNK):
            sel = idx[k:k + _CHUNK]
            out[sel] = self._decide(x[sel], y[sel], lim)
        return out.reshape(shape)

    def _decide(self, x, y, lim):
        if self.quantifier == "fixed" or not self.model.has_w:
            phi = np.full((len(x), 1), self.window[0] if self.model.has_w else 0.0)
            return self.feasible(x[:, None], y[:, None], phi, lim)[:, 0]
        every = self.quantifier == "every"
        if lim.kappa is not None:
            # the singularity test's roots cost most (casws.singularity): first the test at the other
            # constraints' candidates.  Every phi: a candidate that fails (with kappa or without)
            # settles the point out; some phi: one that passes with kappa settles it in, and none
            # passing without kappa settles it out.  The rest get the exact test with kappa's roots.
            rest = replace(lim, kappa=None)
            cand = self.candidates(x, y, rest)
            ok = self.feasible(x[:, None], y[:, None], cand, rest)
            okk = ok & self.kappa.holds(*self._legs(x, y, cand), lim.kappa)
            out = okk.all(axis=1) if every else okk.any(axis=1)
            todo = np.flatnonzero(out if every else ok.any(axis=1) & ~out)
            if todo.size:
                xs, ys = x[todo], y[todo]
                full = self.feasible(xs[:, None], ys[:, None], self.candidates(xs, ys, lim), lim)
                out[todo] = full.all(axis=1) if every else full.any(axis=1)
            return out
        cand = self.candidates(x, y, lim)
        ok = self.feasible(x[:, None], y[:, None], cand, lim)
        return ok.all(axis=1) if every else ok.any(axis=1)

    def candidates(self, x, y, lim, ends=False) -> np.ndarray:
        """One phi inside every interval between consecutive roots (and window ends), sorted,
        shape (N, M): the midpoints; with ``ends``, also the sorted roots and window ends
        (N, M + 1) that bound them, as ``(mids, ends)``.

        The limits carry :data:`TOL`, so a feasible (or infeasible) interval of the
        widened constraints has positive width and holds its midpoint; the roots
        themselves need no test.
        """
        a, b, c = self._coefficients(x, y, lim)
        k = a.shape[1]
        r = np.hypot(a, b)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = -c / r
            # a cos + b sin = r cos(phi - alpha); a tangency (|ratio| = 1 up to rounding) is a
            # double root; no root (|ratio| > 1, or r = 0): NaN, put onto the window's end below
            beta = np.where(np.abs(ratio) <= 1.0 + 1e-12, np.arccos(np.clip(ratio, -1.0, 1.0)), np.nan)
        if self.periodic:
            start, length = -math.pi, _TWO_PI
        else:
            start, length = self.window[0], self.window[1] - self.window[0]
        alpha = np.arctan2(b, a) - start
        # the singularity test's roots (casws.singularity): up to 8 more per point
        extra = None if lim.kappa is None or not self.model.has_w else \
            self.kappa.roots(x, y, lim.kappa, (start, start + length))
        ne = 0 if extra is None else extra.shape[1]
        t = np.empty((len(x), 2 * k + ne + 2))
        tt = t[:, :2 * k + ne]
        np.add(alpha, beta, out=t[:, :k])
        np.subtract(alpha, beta, out=t[:, k:2 * k])
        if ne:
            np.subtract(extra, start, out=t[:, 2 * k:2 * k + ne])
        np.mod(tt, _TWO_PI, out=tt)
        np.fmin(tt, length, out=tt)                 # outside the window, or no root (NaN): onto the end
        t[:, 2 * k + ne] = 0.0
        t[:, 2 * k + ne + 1] = length
        t.sort(axis=1)
        mids = 0.5 * (t[:, 1:] + t[:, :-1]) + start
        return (mids, t + start) if ends else mids

    def _coefficients(self, x, y, lim):
        """(a, b, c) of every boundary equation, each (N, K), in the order of :meth:`_equations`."""
        F = np.empty((len(x), 4))
        F[:, 0] = x
        F[:, 1] = y
        F[:, 2] = 1.0
        F[:, 3] = x * x + y * y
        abc = F @ lim.W
        k = lim.W.shape[1] // 3
        return abc[:, :k], abc[:, k:2 * k], abc[:, 2 * k:]

    def _legs(self, x, y, phi):
        """``(dx, dy, cos, sin)`` of the leg vectors at the points (N,) and orientations (N, M)."""
        c, s = np.cos(phi)[..., None], np.sin(phi)[..., None]
        px, py = self.pxy[:, 0], self.pxy[:, 1]
        dx = (x[:, None, None] - self.bxy[:, 0]) + (c * px - s * py)
        dy = (y[:, None, None] - self.bxy[:, 1]) + (s * px + c * py)
        return dx, dy, c, s

    def feasible(self, X, Y, PHI, lim) -> np.ndarray:
        """Every constraint of ``lim`` at the poses (X, Y, PHI), broadcast together: a bool array.

        Leg lengths (3.5) and joint angles (3.15)/(3.16), at every pose.
        """
        X, Y, PHI = np.asarray(X, float), np.asarray(Y, float), np.asarray(PHI, float)
        c, s = np.cos(PHI)[..., None], np.sin(PHI)[..., None]
        px, py = self.pxy[:, 0], self.pxy[:, 1]
        dx = (X[..., None] - self.bxy[:, 0]) + (c * px - s * py)      # leg vector (3.8), (4.15)
        dy = (Y[..., None] - self.bxy[:, 1]) + (s * px + c * py)
        sq = dx * dx + dy * dy
        ok = ((sq <= lim.hi2) & (sq >= lim.lo2)).all(axis=-1)
        if lim.kappa is not None:
            ok &= self.kappa.holds(dx, dy, c, s, lim.kappa)
        if len(lim.arc_leg) == 0:
            return ok
        legs = lim.arc_leg
        if ok.size <= _CHUNK:
            # every pose: on the small arrays of a trace, picking the poses the lengths pass
            # costs more than the angles
            return ok & self._arcs_hold(dx[..., legs], dy[..., legs], c, s, lim)
        sub = np.nonzero(ok)
        c, s = np.broadcast_to(c[..., 0], ok.shape)[sub][:, None], np.broadcast_to(s[..., 0], ok.shape)[sub][:, None]
        ok[sub] = self._arcs_hold(dx[sub][:, legs], dy[sub][:, legs], c, s, lim)
        return ok

    @staticmethod
    def _arcs_hold(dx, dy, c, s, lim):
        """Whether every joint angle of ``lim`` is in its arc, for the legs' vectors (dx, dy)
        (..., a) at the orientations with cosine and sine (c, s) (..., 1)."""
        # xi: the angle from N_U = R(phi) e_y (3.9), (3.11)-(3.12); zeta: from G_U = e_y (3.10), (3.13)-(3.14),
        # the angle of the vector (u, v) = (cos, sin) times the leg's length
        xi = lim.arc_xi
        if not xi.any():
            u, v = dy, -dx
        elif xi.all():
            u, v = c * dy - s * dx, -s * dy - c * dx
        else:
            u, v = np.where(xi, c * dy - s * dx, dy), np.where(xi, -s * dy - c * dx, -dx)
        # In the arc from e0 to e1 (counter-clockwise): cross(e0, w) >= 0 and cross(w, e1) >= 0 for
        # an arc at most pi wide, either of them for a wider one (its complement is narrower than
        # pi); exact to rounding at both ends, unlike an angle's arctan2 and modulo.
        c0, s0, c1, s1 = lim.arc_u
        after_start = c0 * v - s0 * u >= 0.0
        before_end = u * s1 - v * c1 >= 0.0
        inside = np.where(lim.arc_small, after_start & before_end, after_start | before_end)
        return np.all(inside, axis=-1)

    # ------------------------------------------------------------ margins
    @cached_property
    def _margin_scale(self):
        return np.array([self.scale if u == "length" else 1.0 for u in self.model.constraint_units])

    def min_margin(self, X, Y, PHI) -> np.ndarray:
        """Smallest margin over the model's constraints at (X, Y, PHI) (broadcast), lengths
        divided by :func:`length_scale` (so that both units are comparable)."""
        ms = self.margins(X, Y, PHI)
        return np.min(np.stack([m / s for m, s in zip(ms, self._margin_scale)]), axis=0)

    def margins(self, X, Y, PHI) -> list:
        """Signed margins of every constraint, in the order of ``model.constraint_names``,
        each in its own unit (>= 0 when satisfied); the model's own limits, no slack."""
        X, Y, PHI = np.broadcast_arrays(np.asarray(X, float), np.asarray(Y, float), np.asarray(PHI, float))
        model = self.model
        if not model.has_w:
            PHI = np.zeros_like(X)
        c, s = np.cos(PHI), np.sin(PHI)
        out, dx, dy = [], [], []
        for i, leg in enumerate(model.legs):
            (px, py), (bx, by) = self.pxy[i], self.bxy[i]
            x = X + c * px - s * py - bx                   # (4.15)/(3.2), (3.8)
            y = Y + s * px + c * py - by
            dx.append(x)
            dy.append(y)
            length = np.hypot(x, y)                        # (3.6)
            out += [length - leg.min, leg.max - length]    # (3.5)
        for jl in model.joint_limits:
            x, y = dx[jl.leg_index], dy[jl.leg_index]
            lo = -math.pi if jl.min is None else jl.min
            hi = math.pi if jl.max is None else jl.max
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            # The angle from the middle of the arc (Manipulator.margin_expr): (3.11)-(3.14) minus
            # the middle inside the arc, continuous across the cut at +-pi.
            if jl.at == "platform":
                ang = np.arctan2(-s * y - c * x, -s * x + c * y)     # xi (3.11)-(3.12)
            else:
                ang = np.arctan2(-x, y)                              # zeta (3.13)-(3.14)
            ang = np.mod(ang - mid + math.pi, _TWO_PI) - math.pi
            out += [ang + half, half - ang]                         # (3.15)/(3.16)
        if self.kappa is not None:
            kap = self.kappa.kappa(np.stack(dx, axis=-1), np.stack(dy, axis=-1), c[..., None], s[..., None])
            out.append(self.kappa.margin(kap))
        if model.orientation is not None and model.has_w:
            out += [PHI - model.orientation[0], model.orientation[1] - PHI]    # (2.3)
        return out

    # ------------------------------------------------------- orientations
    def best_phi(self, X, Y) -> np.ndarray:
        """Per working point, the phi of the class that a trace records there, NaN for a non-member.

        ``some``: the feasible candidate with the largest smallest margin; ``every``: the
        candidate with the smallest one (the limiting orientation); ``fixed``: PHI.
        Without an orientation coordinate: 0.0 for members.
        """
        x = np.atleast_1d(np.asarray(X, float)).ravel()
        y = np.atleast_1d(np.asarray(Y, float)).ravel()
        lim = self.limits(0.0)
        out = np.full(x.size, np.nan)
        if self.quantifier == "none":
            return out
        if self.quantifier == "fixed" or not self.model.has_w:
            ok = self._decide(x, y, lim)
            out[ok] = self.window[0] if self.model.has_w else 0.0
            return out
        for k in range(0, x.size, _CHUNK):
            xs, ys = x[k:k + _CHUNK], y[k:k + _CHUNK]
            cand = self.candidates(xs, ys, lim)
            ok = self.feasible(xs[:, None], ys[:, None], cand, lim)
            low = self.min_margin(xs[:, None], ys[:, None], cand)
            if self.quantifier == "every":
                pick = np.argmin(low, axis=1)
                good = ok.all(axis=1)
            else:
                pick = np.argmax(np.where(ok, low, -np.inf), axis=1)
                good = ok.any(axis=1)
            out[k:k + _CHUNK] = np.where(good, cand[np.arange(len(cand)), pick], np.nan)
        return out

    def intervals(self, x, y) -> list:
        """The feasible phi intervals of the class's window at one working point.

        Returns
        -------
        list of (lo, hi)
            Disjoint closed intervals, sorted; one that wraps around +-pi (a periodic
            window) is returned with ``hi > pi``.  ``[(0.0, 0.0)]`` or ``[]`` for a
            model without an orientation coordinate (or at the fixed PHI of the
            constant class: ``[(PHI, PHI)]`` or ``[]``).
        """
        xs, ys = np.array([float(x)]), np.array([float(y)])
        lim = self.limits(0.0)
        if self.quantifier == "none":
            return []
        if self.quantifier == "fixed" or not self.model.has_w:
            ph = self.window[0] if self.model.has_w else 0.0
            return [(ph, ph)] if self._decide(xs, ys, lim)[0] else []
        mids, ends = self.candidates(xs, ys, lim, ends=True)
        ok = self.feasible(xs[:, None], ys[:, None], mids, lim)[0]
        ends = ends[0]
        out = []
        for k in np.flatnonzero(ok):
            lo, hi = float(ends[k]), float(ends[k + 1])
            if out and lo <= out[-1][1] + 1e-15:
                out[-1][1] = hi
            else:
                out.append([lo, hi])
        if self.periodic and len(out) > 1 and out[0][0] <= ends[0] + 1e-15 and out[-1][1] >= ends[-1] - 1e-15:
            first = out.pop(0)
            out[-1][1] = first[1] + _TWO_PI
        return [(a, b) for a, b in out]

    def worst_phi(self, X, Y, iterations=40, samples=64) -> tuple:
        """The orientation of the window with the smallest min margin, and that margin (lengths /
        :func:`length_scale`).

        The window is sampled at ``samples`` orientations and at the midpoints between the
        roots (where a margin that dips below zero has its dip bracketed), and the smallest
        sample is refined by golden section between its two neighbours: the min margin is
        smooth between the kinks where the least constraint changes, so a dip narrower than
        the sampling that stays above zero is the only one that can be missed.
        """
        x = np.atleast_1d(np.asarray(X, float)).ravel()
        y = np.atleast_1d(np.asarray(Y, float)).ravel()
        lim = self.limits(0.0)
        lo_w, hi_w = self.window
        if self.periodic:
            lo_w, hi_w = -math.pi, math.pi
        dense = np.broadcast_to(np.linspace(lo_w, hi_w, samples), (len(x), samples))
        cand = np.sort(np.concatenate([self.candidates(x, y, lim), dense], axis=1), axis=1)
        low = self.min_margin(x[:, None], y[:, None], cand)
        k = np.argmin(low, axis=1)
        n = np.arange(len(x))
        a = cand[n, np.maximum(k - 1, 0)]
        b = cand[n, np.minimum(k + 1, cand.shape[1] - 1)]
        g = 0.5 * (math.sqrt(5.0) - 1.0)
        x1, x2 = b - g * (b - a), a + g * (b - a)
        f1, f2 = self.min_margin(x, y, x1), self.min_margin(x, y, x2)
        for _ in range(iterations):
            left = f1 < f2
            b = np.where(left, x2, b)
            a = np.where(left, a, x1)
            x1, x2 = np.where(left, b - g * (b - a), x2), np.where(left, x1, a + g * (b - a))
            fn = self.min_margin(x, y, np.where(left, x1, x2))
            f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
        best = np.where(f1 <= f2, x1, x2)
        fb = np.minimum(f1, f2)
        use = fb < low[n, k]
        return np.where(use, best, cand[n, k]), np.where(use, fb, low[n, k])
