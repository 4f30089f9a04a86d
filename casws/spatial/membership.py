"""Exact membership in the two planes of a spatial platform, with the slack certificates.

Both planes fix four of the six pose coordinates, so a point of the plane is one pose and
its membership is the conjunction of the constraints at that pose: leg annuli
``l_min <= |d_i| <= l_max``, cones ``a . d_i >= cos(max) |d_i|``, interference
``dist(segment_i, segment_j) >= D`` by the exact closed form of
:func:`casws.spatial.kinematics.segment_distance_sq`, and the orientation limits.

* :class:`SliceMembership`: the slice z = Z at a fixed orientation R, points (x, y) in
  lengths.
* :class:`OrientationMembership`: the orientations (roll, pitch) at a fixed position and
  yaw, points in radians.

The slack (as in :mod:`casws.membership`)
-----------------------------------------
``slack = r > 0`` widens every constraint so that a point fails the widened test only if
no point within r of it (Euclidean distance in the plane's two coordinates) is a member;
``slack = -r`` narrows them so that a point passes only if every point within r of it is
a member.  Each constraint is widened or narrowed by a bound of how much it can change
over a displacement r in the plane:

* the platform joint J_i = P + R p_i moves by at most ``rho_i``: ``r`` in the slice (a
  translation of P moves every joint by exactly r), ``r |p_i|`` in the orientation plane
  (along a path of length r in (roll, pitch) the angular velocity of R has norm
  ``|(d roll, d pitch)|`` exactly, because ``R_y(pitch) e_x`` is a unit vector
  orthogonal to ``e_y``; so R turns by an angle theta <= r, and R p_i moves by
  ``2 sin(theta / 2) |p_i| <= r |p_i|``);
* a leg length |d_i| changes by at most rho_i (Lipschitz constant 1 resp. |p_i|);
* a cone angle by at most ``asin(rho_i / l_min)`` for the widened test (a member has
  |d_i| >= l_min, and d_i moves by at most rho_i; dropped where rho_i >= l_min) and
  ``asin(rho_i / (l_min + rho_i))`` for the narrowed one (the narrowed leg test ensures
  |d_i| >= l_min + rho_i), plus, for a platform cone in the orientation plane, the turn
  of its axis R a, at most r;
* a segment distance by at most ``max(|dJ_i|, |dJ_j|, |dJ_i - dJ_j|)`` (a point of the
  segments' difference ``s J_i - t J_j + ...`` moves by ``s dJ_i - t dJ_j``, largest at a
  corner of [0, 1]^2): r in the slice (dJ_i = dJ_j), ``r max(|p_i|, |p_j|, |p_i - p_j|)``
  in the orientation plane;
* roll and pitch limits by r in the orientation plane (Lipschitz constant 1); limits of a
  fixed coordinate do not change over the plane and are never widened.

Every test also carries :data:`casws.membership.TOL` (lengths relative to
:func:`casws.membership.tolerance_scale`), so that points placed on the boundary pass.
"""

from __future__ import annotations

import math

import numpy as np

from ..membership import TOL, tolerance_scale
import casws.spatial.kinematics as K     # the module, not the package (whose __init__ imports us)
from .manipulator import ANGLES, joint_positions, margins

__all__ = ["SliceMembership", "OrientationMembership", "certified_box"]

_CHUNK = 8192


class _PlaneMembership:
    """What both planes share; a subclass gives :meth:`poses` and the displacement bounds."""

    coords: tuple = ()

    def __init__(self, model, tol=TOL):
        self.model = model
        self.geo = model.geometry
        self.tol = float(tol)
        self.tol_len = self.tol * tolerance_scale(model)
        self.lmin = np.array(self.geo.lmin, float)
        self.lmax = np.array(self.geo.lmax, float)
        self.pn = np.array([math.sqrt(sum(c * c for c in p)) for p in self.geo.platform])

    # -------------------------------------------------------- the plane
    def poses(self, X, Y) -> tuple:
        """The six pose coordinates (arrays of X's shape) of the plane's points (X, Y)."""
        raise NotImplementedError

    def joint_reach(self, r) -> np.ndarray:
        """Per leg, how far its platform joint moves at most over a displacement r."""
        raise NotImplementedError

    def pair_reach(self, r) -> np.ndarray:
        """Per pair of ``model.pairs``, how much the segment distance changes at most."""
        raise NotImplementedError

    def axis_turn(self, r) -> float:
        """How far a platform axis turns at most over a displacement r."""
        raise NotImplementedError

    def angle_reach(self, r) -> dict:
        """Per limited orientation angle, how much it changes at most (0: fixed)."""
        raise NotImplementedError

    @property
    def constant_ok(self) -> bool:
        """The constraints that do not depend on the point (limits of fixed angles) hold."""
        fixed = [a for a in self.model.orientation if self.angle_reach(1.0)[a] == 0.0]
        pose = self.poses(np.zeros(1), np.zeros(1))
        return all(lo - self.tol <= float(pose[3 + ANGLES.index(a)][0]) <= hi + self.tol
                   for a, (lo, hi) in self.model.orientation.items() if a in fixed)

    # ------------------------------------------------------- membership
    def member(self, X, Y, slack=0.0) -> np.ndarray:
        """Exact membership of the points (X, Y), widened (slack > 0) or narrowed (slack < 0).

        Returns
        -------
        ndarray of bool with the shape of X and Y broadcast.
        """
        X, Y = np.broadcast_arrays(np.asarray(X, float), np.asarray(Y, float))
        shape, x, y = X.shape, X.ravel(), Y.ravel()
        out = np.zeros(x.size, bool)
        if not self.constant_ok:
            return out.reshape(shape)
        for k in range(0, x.size, _CHUNK):
            out[k:k + _CHUNK] = self._decide(x[k:k + _CHUNK], y[k:k + _CHUNK], float(slack))
        return out.reshape(shape)

    def _decide(self, x, y, slack):
        r, widen = abs(slack), slack >= 0
        sgn = 1.0 if widen else -1.0
        pose = self.poses(x, y)
        J, R = joint_positions(self.model, pose, self.geo, K.NUMPY)
        d = [K.sub(j, b) for j, b in zip(J, self.geo.base)]
        rho = self.joint_reach(r)
        lo = self.lmin - sgn * rho - self.tol_len
        hi = self.lmax + sgn * rho + self.tol_len
        if np.any(lo >= hi):
            return np.zeros(x.size, bool)
        sq = np.stack([K.dot(di, di) for di in d])                       # (legs, N)
        ok = ((sq <= (hi ** 2)[:, None]) & (sq >= (np.maximum(lo, 0.0) ** 2)[:, None])).all(axis=0)
        ok &= self._cones(d, R, r, widen, rho)
        ok &= self._clearance(J, r, widen)
        for a, (alo, ahi) in self.model.orientation.items():
            grow = sgn * self.angle_reach(r)[a] + self.tol
            if self.angle_reach(1.0)[a] > 0.0:
                w = pose[3 + ANGLES.index(a)]
                ok &= (w >= alo - grow) & (w <= ahi + grow)
        return ok

    def _cones(self, d, R, r, widen, rho):
        ok = np.ones(np.shape(d[0][0]), bool)
        for c, axis in zip(self.model.cones, self.geo.cone_axis):
            i, lmin = c.leg_index, self.lmin[c.leg_index]
            if widen:
                if rho[i] >= lmin and r > 0:
                    continue                         # no bound on how far d_i turns: dropped
                delta = math.asin(min(1.0, rho[i] / lmin))
            else:
                delta = -math.asin(rho[i] / (lmin + rho[i]))
            turn = self.axis_turn(r) if c.at == "platform" else 0.0
            top = c.max + (delta + turn if widen else delta - turn) + self.tol
            if top >= math.pi:
                continue
            if top < 0:
                return np.zeros_like(ok)
            a = K.rotate(R, axis) if c.at == "platform" else axis
            di = d[i]
            ok &= K.dot(a, di) >= math.cos(top) * K.norm(di, K.NUMPY)
        return ok

    def _clearance(self, J, r, widen):
        ok = np.ones(np.shape(J[0][0]), bool)
        reach = self.pair_reach(r)
        for k, (i, j) in enumerate(self.model.pairs):
            need = self.geo.diameter + (-reach[k] if widen else reach[k]) - self.tol_len
            if need <= 0:
                continue
            f, _, _ = K.segment_distance_sq(self.geo.base[i], J[i], self.geo.base[j], J[j], K.NUMPY)
            ok &= f >= need * need
        return ok

    def margins(self, X, Y) -> list:
        """Exact signed margins of every constraint of ``model.constraint_names`` (each in its
        own unit, >= 0 when satisfied) at the points (X, Y); no slack."""
        X, Y = np.broadcast_arrays(np.asarray(X, float), np.asarray(Y, float))
        with np.errstate(invalid="ignore", divide="ignore"):
            out = margins(self.model, self.poses(X, Y), self.geo, K.NUMPY)
        return [np.broadcast_to(np.asarray(m, float), X.shape) for m in out]

    # --------------------------------------------------------------- bbox
    def default_bbox(self, margin=0.02, n=64):
        """A box ``(xmin, xmax, ymin, ymax)`` that contains every member (see the subclass):
        the plane's proven box, shrunk by :func:`certified_box`, widened by ``margin`` of its
        size.

        Raises
        ------
        ValueError
            When the plane's workspace is empty for certain.
        """
        box = certified_box(self, self.outer_box(), n)
        if box is None:
            raise ValueError(f"{self.model.name}: the plane's workspace is empty (no cell of the "
                             "certified grid can hold a member)")
        wx, wy = margin * (box[1] - box[0]), margin * (box[3] - box[2])
        return (box[0] - wx, box[1] + wx, box[2] - wy, box[3] + wy)


def certified_box(membership, box, n=64):
    """The bounding box of the cells of an n x n grid over ``box`` that may hold a member, or
    None when none may.

    A cell whose centre fails ``member(slack=h)``, h the cell's half-diagonal, holds no
    member: every point of the cell lies within h of the centre, and the widened test fails
    only where no point within h is a member (the slack certificate).  So the box of the
    other cells contains every member that ``box`` contains.
    """
    xmin, xmax, ymin, ymax = box
    hx, hy = (xmax - xmin) / n, (ymax - ymin) / n
    xs, ys = xmin + hx * (np.arange(n) + 0.5), ymin + hy * (np.arange(n) + 0.5)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    keep = membership.member(X, Y, slack=0.5 * math.hypot(hx, hy))
    if not keep.any():
        return None
    ii, jj = np.nonzero(keep)
    return (float(xmin + hx * ii.min()), float(xmin + hx * (ii.max() + 1)),
            float(ymin + hy * jj.min()), float(ymin + hy * (jj.max() + 1)))


class SliceMembership(_PlaneMembership):
    """The slice z = Z at the orientation (roll, pitch, yaw): points (x, y).

    Parameters
    ----------
    model : SpatialManipulator
    z : float
    orientation : (roll, pitch, yaw), radians
    """

    coords = ("x", "y")

    def __init__(self, model, z, orientation=(0.0, 0.0, 0.0), tol=TOL):
        super().__init__(model, tol)
        self.z = float(z)
        self.orientation = tuple(float(a) for a in orientation)

    def poses(self, X, Y):
        full = lambda v: np.full(np.shape(X), v)                           # noqa: E731
        return (np.asarray(X, float), np.asarray(Y, float), full(self.z), *(full(a) for a in self.orientation))

    def joint_reach(self, r):
        return np.full(len(self.model.legs), float(r))

    def pair_reach(self, r):
        return np.full(len(self.model.pairs), float(r))

    def axis_turn(self, r):
        return 0.0

    def angle_reach(self, r):
        return {a: 0.0 for a in self.model.orientation}

    def outer_box(self):
        """The box of the legs' reach in the slice.

        Leg i's platform joint ``J_i = P + R p_i`` lies within l_max of b_i; at z = Z that
        puts (x, y) in the disc about ``(b_i - R p_i)_xy`` of radius
        ``sqrt(l_max^2 - (Z + (R p_i)_z - b_iz)^2)``, so every member lies in the
        intersection of those discs' bounding boxes.
        """
        R = K.rotation(*self.orientation, K.NUMPY)
        lo, hi = np.full(2, -np.inf), np.full(2, np.inf)
        for p, b, lmax in zip(self.geo.platform, self.geo.base, self.lmax):
            q = K.rotate(R, p)
            rad2 = lmax ** 2 - (self.z + q[2] - b[2]) ** 2
            if rad2 < 0:
                raise ValueError(f"{self.model.name}: no leg reaches z = {self.z:g}: the slice is empty")
            c = np.array([b[0] - q[0], b[1] - q[1]])
            lo, hi = np.maximum(lo, c - math.sqrt(rad2)), np.minimum(hi, c + math.sqrt(rad2))
        if np.any(lo >= hi):
            raise ValueError(f"{self.model.name}: the legs' reaches do not intersect at z = {self.z:g}")
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


class OrientationMembership(_PlaneMembership):
    """The orientations (roll, pitch) at the position (x, y, z) and yaw: points (roll, pitch).

    With the yaw fixed, R = Rz(yaw) Ry(pitch) Rx(roll) gives a distinct rotation for every
    (roll, pitch) of the torus [-pi, pi)^2 (``(roll + pi, pi - pitch)`` is the same rotation
    only with yaw + pi), and membership is 2 pi periodic in both angles.  The plane's domain
    (:meth:`outer_box`) is a window of the torus, 2 pi wide in an angle without limits, cut
    where the set certainly has no member (:meth:`window`), so that its members form a
    bounded planar set; an angle with limits keeps its limits.  Where no such cut exists
    (the members wrap round the torus), :attr:`wrapped` says so.

    Parameters
    ----------
    window : (roll_lo, roll_hi, pitch_lo, pitch_hi), optional
        The domain; default the cut of :meth:`window`.
    """

    coords = ("roll", "pitch")

    def __init__(self, model, position, yaw=0.0, tol=TOL, window=None):
        super().__init__(model, tol)
        self.position = tuple(float(c) for c in position)
        self.yaw = float(yaw)
        diff = lambda i, j: math.sqrt(sum((a - b) ** 2 for a, b in zip(self.geo.platform[i], self.geo.platform[j])))  # noqa: E731
        self.pair_arm = np.array([max(self.pn[i], self.pn[j], diff(i, j)) for i, j in model.pairs])
        self._window = None if window is None else tuple(float(v) for v in window)
        self.wrapped = ()

    def poses(self, X, Y):
        full = lambda v: np.full(np.shape(X), v)                           # noqa: E731
        return (*(full(c) for c in self.position), np.asarray(X, float), np.asarray(Y, float), full(self.yaw))

    def member(self, X, Y, slack=0.0) -> np.ndarray:
        """As :meth:`_PlaneMembership.member`, in the window once it is known: a point beyond
        the window's edges (grown by a slack > 0, shrunk by a slack < 0) is no member, so
        that the copies of the set 2 pi away, which a box about the window's members may
        reach when the window is a whole period, are never classified, seeded or traced (the
        window's edges hold no member, so no member of the window is lost).  While the window
        is being found (:meth:`window`), the torus."""
        out = super().member(X, Y, slack)
        if self._window is None:
            return out
        r0, r1, p0, p1 = self._window
        X, Y = np.broadcast_arrays(np.asarray(X, float), np.asarray(Y, float))
        s = float(slack)
        return out & (X >= r0 - s) & (X <= r1 + s) & (Y >= p0 - s) & (Y <= p1 + s)

    def joint_reach(self, r):
        return float(r) * self.pn

    def pair_reach(self, r):
        return float(r) * self.pair_arm

    def axis_turn(self, r):
        return float(r)

    def angle_reach(self, r):
        return {a: (float(r) if a in ("roll", "pitch") else 0.0) for a in self.model.orientation}

    def window(self, n=64) -> tuple:
        """The domain ``(roll_lo, roll_hi, pitch_lo, pitch_hi)``: per angle, its limits, or a
        window of the circle 2 pi wide whose ends lie on a line of the torus that holds no
        member for certain, the line nearest +-pi (so the window holds 0).

        On an n x n grid of cells over the torus (the limited angles over their limits), a cell
        whose centre fails the test widened by its half-diagonal holds no member (the slack
        certificate); a column of such cells is a free band of roll.  The cut is the centre line
        of the widest run of free columns (round the circle; of equal runs, the one nearest
        +-pi), so that the members keep at least half a cell from the window's edges.  An angle
        with no free band is listed in :attr:`wrapped` and keeps [-pi, pi].
        """
        if self._window is not None:
            return self._window
        lim = [self.model.orientation.get(a, (-math.pi, math.pi)) for a in ("roll", "pitch")]
        (r0, r1), (p0, p1) = lim
        hx, hy = (r1 - r0) / n, (p1 - p0) / n
        X, Y = np.meshgrid(r0 + hx * (np.arange(n) + 0.5), p0 + hy * (np.arange(n) + 0.5), indexing="ij")
        keep = self.member(X, Y, slack=0.5 * math.hypot(hx, hy))
        out, wrapped = [], []
        for k, (name, (lo, hi), h) in enumerate(zip(("roll", "pitch"), lim, (hx, hy))):
            if name in self.model.orientation and hi - lo < 2 * math.pi - 1e-12:
                out += [lo, hi]
                continue
            busy = keep.any(axis=1 - k)
            if not busy.any() or busy.all():
                out += [-math.pi, math.pi]
                wrapped += [name] if busy.all() else []
                continue
            cut = float(lo + h * _widest_gap(busy))
            out += [cut - 2 * math.pi, cut] if cut > 0 else [cut, cut + 2 * math.pi]
        self._window, self.wrapped = tuple(out), tuple(wrapped)
        return self._window

    def default_bbox(self, margin=0.02, n=64):
        """As :meth:`_PlaneMembership.default_bbox`, cut to the window (beyond it lie the members'
        copies 2 pi away)."""
        box = super().default_bbox(margin, n)
        win = self.outer_box()
        return (max(box[0], win[0]), min(box[1], win[1]), max(box[2], win[2]), min(box[3], win[3]))

    def outer_box(self):
        """The domain (class docstring).  Every member of the window lies in it, and every member
        of the torus has a copy (its angles shifted by multiples of 2 pi) in it, unless the
        members wrap round (:attr:`wrapped`)."""
        box = list(self.window())
        if box[0] >= box[1] or box[2] >= box[3]:
            raise ValueError(f"{self.model.name}: the roll and pitch limits leave no orientation in the plane")
        return tuple(box)


def _widest_gap(busy) -> float:
    """The centre (in cells from the start) of the widest run of False in the cyclic mask
    ``busy`` (some True, some False); of equal runs, the one whose centre is nearest an end."""
    n = len(busy)
    start = int(np.argmax(busy))                       # a busy cell: the runs do not wrap past it
    rolled = np.roll(busy, -start)
    best = None
    k = 0
    while k < n:
        if rolled[k]:
            k += 1
            continue
        j = k
        while j < n and not rolled[j]:
            j += 1
        centre = (start + 0.5 * (k + j)) % n
        key = (j - k, abs(centre - 0.5 * n))
        if best is None or key > best[0]:
            best = (key, centre)
        k = j
    return best[1]
