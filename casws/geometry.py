"""Plane geometry primitives shared by the tracer, the result and the grid."""

from __future__ import annotations

import math

import numpy as np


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
