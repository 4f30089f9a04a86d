"""Closed forms written once for the CasADi graphs and the vectorized numpy membership.

Every function here takes an operations table, :data:`NUMPY` or :data:`CASADI`, and
vectors as 3-tuples of elements (numpy arrays of any one shape, floats, or CasADi SX
scalars), so that the same lines build a graph and test thousands of points.

* :func:`rotation`: R = Rz(yaw) Ry(pitch) Rx(roll) (roll about x first, then pitch about
  y, then yaw about z), as a 3 x 3 tuple of elements.
* :func:`segment_distance_sq`: the exact squared distance between two segments and the
  parameters (s, t) of a closest pair of points.  The squared distance
  ``f(s, t) = |w + s u - t v|^2`` is convex on the square [0, 1]^2, so its minimum is the
  stationary point of f when that lies in the square and the segments are not parallel,
  and otherwise lies on an edge of the square, where f restricted to the edge is a
  convex parabola minimized by clamping; the smallest of these five candidates, each a
  point of the square, is the minimum.
* :func:`separating_plane`: the plane halfway between the closest points, the one with
  the largest margin (half the distance) on both sides.
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np

__all__ = ["NUMPY", "CASADI", "rotation", "rotate", "add", "sub", "dot", "cross", "norm",
           "segment_distance_sq", "separating_plane"]

NUMPY = SimpleNamespace(cos=np.cos, sin=np.sin, sqrt=np.sqrt, atan2=np.arctan2, where=np.where,
                        fmin=np.minimum, fmax=np.maximum, and_=np.logical_and, inf=np.inf)
CASADI = SimpleNamespace(cos=ca.cos, sin=ca.sin, sqrt=ca.sqrt, atan2=ca.atan2, where=ca.if_else,
                         fmin=ca.fmin, fmax=ca.fmax, and_=ca.logic_and, inf=ca.inf)

#: Below this relative size of ``det = |u|^2 |v|^2 - (u.v)^2`` the segments count as parallel:
#: the minimum is then on an edge of the square (exactly so for parallel segments; for nearly
#: parallel ones f varies along its valley by at most about this fraction of |u|^2 |v|^2).
PARALLEL = 1e-12


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(k, a):
    return (k * a[0], k * a[1], k * a[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a, ops):
    return ops.sqrt(dot(a, a))


def rotation(roll, pitch, yaw, ops):
    """R = Rz(yaw) Ry(pitch) Rx(roll) as rows ``((r00, r01, r02), (r10, ...), ...)``."""
    cr, sr = ops.cos(roll), ops.sin(roll)
    cp, sp = ops.cos(pitch), ops.sin(pitch)
    cy, sy = ops.cos(yaw), ops.sin(yaw)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def rotate(R, p):
    """R p for a rotation of :func:`rotation` and a vector p (3-tuples)."""
    return tuple(R[k][0] * p[0] + R[k][1] * p[1] + R[k][2] * p[2] for k in range(3))


def _clip01(x, ops):
    return ops.fmin(ops.fmax(x, 0.0), 1.0)


def segment_distance_sq(p0, p1, q0, q1, ops):
    """The squared distance between the segments p0-p1 and q0-q1, and a closest pair.

    Returns
    -------
    (f, s, t)
        ``f = |p0 + s (p1 - p0) - q0 - t (q1 - q0)|^2``, minimal over s, t in [0, 1].
    """
    u, v, w = sub(p1, p0), sub(q1, q0), sub(p0, q0)
    a, b, c, d, e = dot(u, u), dot(u, v), dot(v, v), dot(u, w), dot(v, w)
    a_, c_ = ops.fmax(a, 1e-300), ops.fmax(c, 1e-300)         # a degenerate segment: any s
    det = a * c - b * b

    def f_at(s, t):
        r = (w[0] + s * u[0] - t * v[0], w[1] + s * u[1] - t * v[1], w[2] + s * u[2] - t * v[2])
        return dot(r, r)

    # the edges s = 0, s = 1 (t minimizing f there, clamped), t = 0, t = 1
    cands = [(0.0, _clip01(e / c_, ops)), (1.0, _clip01((e + b) / c_, ops)),
             (_clip01(-d / a_, ops), 0.0), (_clip01((b - d) / a_, ops), 1.0)]
    best_s, best_t = cands[0]
    best = f_at(best_s, best_t)
    for s, t in cands[1:]:
        fk = f_at(s, t)
        better = fk < best
        best, best_s, best_t = ops.where(better, fk, best), ops.where(better, s, best_s), ops.where(better, t, best_t)
    # the stationary point: a s - b t = -d, -b s + c t = e
    ok = det > PARALLEL * a_ * c_
    den = ops.where(ok, det, 1.0)
    s, t = (b * e - c * d) / den, (a * e - b * d) / den
    inside = ops.and_(ok, ops.and_(ops.and_(s >= 0.0, s <= 1.0), ops.and_(t >= 0.0, t <= 1.0)))
    fk = ops.where(inside, f_at(ops.where(inside, s, 0.0), ops.where(inside, t, 0.0)), ops.inf)
    better = fk < best
    return (ops.where(better, fk, best), ops.where(better, s, best_s), ops.where(better, t, best_t))


def separating_plane(p0, p1, q0, q1, ops, floor=0.0):
    """The plane ``n . x = c`` halfway between the closest points X (on p0-p1) and Y (on q0-q1),
    ``n = (X - Y) / |X - Y|``: p0-p1 lies on its positive side, q0-q1 on its negative one, each
    at least |X - Y| / 2 from it (the supporting planes of two convex sets at their closest
    points).

    Parameters
    ----------
    floor : float
        Added under the square root of |X - Y|^2, so that n stays finite where the segments
        meet (n is then shorter than 1).

    Returns
    -------
    (n, c, dist)
        n a 3-tuple, c and the distance |X - Y| elements.
    """
    f, s, t = segment_distance_sq(p0, p1, q0, q1, ops)
    X = add(p0, scale(s, sub(p1, p0)))
    Y = add(q0, scale(t, sub(q1, q0)))
    g = sub(X, Y)
    n = scale(1.0 / ops.sqrt(dot(g, g) + floor), g)
    mid = scale(0.5, add(X, Y))
    return n, dot(n, mid), ops.sqrt(f)
