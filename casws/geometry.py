"""Plane geometry primitives: one routine per job, for the tracer, the result, the grid and
the workspace classes.

Plain numpy (the grid, the independent reference, imports it and nothing of the
optimization path).  Polygons are (n, 2) vertex arrays, closed implicitly (the last vertex
joins the first); counter-clockwise is positive.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rotate", "unit", "angle_ccw", "line_params", "crosses", "segment_gap", "shoelace", "winding",
           "inside", "segment_ends", "segment_distances", "dist_to_polyline"]


def rotate(v, ang):
    """The 2-vector v rotated by ``ang`` radians counter-clockwise; an array of angles gives
    one row per angle."""
    c, s = np.cos(ang), np.sin(ang)
    return np.stack([c * v[0] - s * v[1], s * v[0] + c * v[1]], axis=-1)


def unit(v):
    """v / |v|, or v itself when it is zero."""
    n = float(np.hypot(v[0], v[1]))
    return np.asarray(v, float) / n if n > 0 else np.asarray(v, float)


def line_params(p, d1, q, d2):
    """Where the lines p + t d1 and q + u d2 meet: (den, t, u), broadcast over leading axes.

    ``den`` is the cross product d1 x d2; where it is zero (parallel lines) t and u are
    inf or nan, so callers test ``den`` first.  Segment p0p1 and q0q1 intersect where
    ``0 <= t <= 1`` and ``0 <= u <= 1`` with ``d1 = p1 - p0`` and ``d2 = q1 - q0``.
    """
    p, d1, q, d2 = (np.asarray(v, float) for v in (p, d1, q, d2))
    den = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    r = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (r[..., 0] * d2[..., 1] - r[..., 1] * d2[..., 0]) / den
        u = (r[..., 0] * d1[..., 1] - r[..., 1] * d1[..., 0]) / den
    return den, t, u


def crosses(a, b, segs, eps=1e-9):
    """True when segment ab crosses one of the segments ``segs`` ((n, 2, 2): ends c, e) in
    their interiors (both parameters in (eps, 1 - eps): touching at an end is no crossing)."""
    segs = np.asarray(segs, float)
    if len(segs) == 0:
        return False
    c, e = segs[:, 0], segs[:, 1]
    den, t, s = line_params(a, np.asarray(b, float) - a, c, e - c)
    return bool(np.any((np.abs(den) > 1e-300) & (t > eps) & (t < 1 - eps) & (s > eps) & (s < 1 - eps)))


def angle_ccw(a, b) -> float:
    """The angle from a to b in the right-hand sense, in [0, 2 pi) (as omega (4.9))."""
    t = math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])
    return t + 2 * math.pi if t < 0 else t


def segment_gap(a, b, c, d) -> float:
    """Distance between segments ab and cd (0 when they cross)."""
    a, b, c, d = (np.asarray(v, float) for v in (a, b, c, d))
    den, t, u = line_params(a, b - a, c, d - c)
    if abs(float(den)) > 1e-300 and 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
        return 0.0
    ends = segment_distances(np.array([a, b]), c[None], d[None])[:, 0].tolist()
    ends += segment_distances(np.array([c, d]), a[None], b[None])[:, 0].tolist()
    return float(min(ends))


def shoelace(xy) -> float:
    """Signed area of a closed polygon given by its (n, 2) vertices (positive counter-clockwise)."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    if len(xy) < 3:
        return 0.0
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def winding(xy, pts) -> np.ndarray:
    """Winding numbers of the closed polygon ``xy`` about each point of ``pts``.

    Edges are taken half-open in y (a vertex at a point's height counts as below it), so a
    point's ray to +x meets each crossing once; for a simple polygon the result is 0
    outside and +1 (counter-clockwise) or -1 (clockwise) inside.
    """
    xy = np.asarray(xy, float).reshape(-1, 2)
    pts = np.asarray(pts, float).reshape(-1, 2)
    if len(xy) < 3:
        return np.zeros(len(pts), dtype=int)
    a = xy[None, :, :] - pts[:, None, :]
    b = np.roll(xy, -1, axis=0)[None, :, :] - pts[:, None, :]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    up = (a[..., 1] <= 0) & (b[..., 1] > 0) & (cross > 0)
    down = (a[..., 1] > 0) & (b[..., 1] <= 0) & (cross < 0)
    return up.sum(axis=1) - down.sum(axis=1)


def inside(xy, pts) -> np.ndarray:
    """Whether each point of ``pts`` is inside the closed polygon ``xy`` (even-odd rule).

    The crossing rule of :func:`winding` (edges half-open in y), but each edge meets only the
    points in its band of y, found by sorting: the work grows with the points times the edges
    that a horizontal line crosses, not times all the edges, so that thousands of points and a
    polygon of thousands of vertices cost milliseconds.
    """
    xy = np.asarray(xy, float).reshape(-1, 2)
    pts = np.asarray(pts, float).reshape(-1, 2)
    if len(xy) < 3 or len(pts) == 0:
        return np.zeros(len(pts), dtype=bool)
    a, b = xy, np.roll(xy, -1, axis=0)
    order = np.argsort(pts[:, 1], kind="stable")
    ys = pts[order, 1]
    lo = np.searchsorted(ys, np.minimum(a[:, 1], b[:, 1]), "left")       # the points with
    hi = np.searchsorted(ys, np.maximum(a[:, 1], b[:, 1]), "left")       # ylo <= y < yhi
    counts = hi - lo
    edge = np.repeat(np.arange(len(a)), counts)
    k = np.arange(int(counts.sum())) + np.repeat(lo - (np.cumsum(counts) - counts), counts)
    pi = order[k]
    ae, be = a[edge], b[edge]
    t = (pts[pi, 1] - ae[:, 1]) / (be[:, 1] - ae[:, 1])      # no horizontal edge here: its band is empty
    hit = ae[:, 0] + t * (be[:, 0] - ae[:, 0]) > pts[pi, 0]   # the crossing is right of the point
    return np.bincount(pi[hit], minlength=len(pts)) % 2 == 1


def segment_ends(xy, closed=True) -> np.ndarray:
    """The end of each segment that starts at a vertex of the polyline ``xy``: the next vertex
    (the first one after the last, when ``closed``; the last vertex itself, a segment of no
    length, when open)."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    return np.roll(xy, -1, axis=0) if closed else np.vstack([xy[1:], xy[-1:]])


def perimeter(xy, closed=True) -> float:
    """Length of the polyline ``xy`` (n, 2), closed or open."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    if len(xy) < 2:
        return 0.0
    d = segment_ends(xy, closed) - xy                  # open: the last segment has no length
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


def segment_distances(pts, a, b) -> np.ndarray:
    """Distances (n, m) from the points ``pts`` (n, 2) to the segments ``a[j] -> b[j]`` (m, 2 each)."""
    pts, a, b = (np.asarray(v, float).reshape(-1, 2) for v in (pts, a, b))
    ab = b - a
    den = np.maximum((ab ** 2).sum(axis=1), 1e-300)
    t = np.clip(((pts[:, None, :] - a[None]) * ab[None]).sum(axis=2) / den[None], 0.0, 1.0)
    proj = a[None] + t[..., None] * ab[None]
    return np.sqrt(((pts[:, None, :] - proj) ** 2).sum(axis=2))


def dist_to_polyline(pts, poly, closed=True, block=512, cap=None) -> np.ndarray:
    """Distance of each point of ``pts`` (n, 2) to the polyline ``poly`` (closed or open).

    Evaluated in blocks of ``block`` points so that the memory stays small.  With ``cap``, a
    distance above ``cap`` is returned as inf (the others exactly), and only the segments whose
    box widened by ``cap`` holds a point are measured: for the tests "within cap" of the tracer,
    far fewer pairs than every point with every segment.
    """
    pts = np.asarray(pts, float).reshape(-1, 2)
    poly = np.asarray(poly, float).reshape(-1, 2)
    if len(poly) == 0:
        return np.full(len(pts), np.inf)
    if len(poly) == 1:
        d = np.hypot(*(pts - poly[0]).T)
        return d if cap is None else np.where(d <= cap, d, np.inf)
    a = poly if closed else poly[:-1]
    b = np.roll(poly, -1, axis=0) if closed else poly[1:]
    if cap is not None:
        out = _capped_distances(pts, a, b, float(cap))
        if out is not None:
            return out
    out = np.empty(len(pts))
    for k in range(0, len(pts), block):
        out[k:k + block] = segment_distances(pts[k:k + block], a, b).min(axis=1)
    return out if cap is None else np.where(out <= cap, out, np.inf)


def _capped_distances(pts, a, b, r, most=4_000_000):
    """:func:`dist_to_polyline` with a cap r, by a sweep in x: the point-segment pairs whose x
    ranges, the segment's widened by r, overlap, then their y ranges; None when there would be
    more than ``most`` pairs (the caller measures every pair)."""
    lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
    order = np.argsort(lo[:, 0], kind="stable")
    los = lo[order, 0]
    span = float(np.max(hi[:, 0] - lo[:, 0]))
    # a segment whose widened x range holds px starts in [px - span, px]
    start = np.searchsorted(los, pts[:, 0] - span, side="left")
    cnt = np.searchsorted(los, pts[:, 0], side="right") - start
    total = int(cnt.sum())
    if total > most:
        return None
    out = np.full(len(pts), np.inf)
    if total == 0:
        return out
    pi = np.repeat(np.arange(len(pts)), cnt)
    sj = order[np.repeat(start, cnt) + np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt)]
    p = pts[pi]
    keep = (p[:, 0] <= hi[sj, 0]) & (p[:, 1] >= lo[sj, 1]) & (p[:, 1] <= hi[sj, 1])
    pi, sj, p = pi[keep], sj[keep], p[keep]
    ab = b[sj] - a[sj]
    ap = p - a[sj]
    # as segment_distances, pair by pair
    t = np.clip((ap * ab).sum(axis=1) / np.maximum((ab ** 2).sum(axis=1), 1e-300), 0.0, 1.0)
    d = np.sqrt(((p - (a[sj] + t[:, None] * ab)) ** 2).sum(axis=1))
    np.minimum.at(out, pi, d)
    out[out > r] = np.inf
    return out
