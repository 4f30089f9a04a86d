"""An independent exact reference for spatial planes, shared by the spatial tests and
scripts/campaign.py: exact membership and a scan-line grid of the plane's area and boundary.

Nothing here uses casws.spatial: R by matrix products, leg lengths by ``numpy.linalg.norm``,
cone angles by ``arccos``, and the distance of two segments by golden-section search over s
of the (convex) distance from the point s of one segment to the other segment, clamped
projection, to 1e-12 of the legs' length.  The model is read only for its numbers (joints,
limits, cones, diameter, orientation limits).

The scan-line grid (:func:`scan_plane`): ``rows`` lines v = const through the centres of
equal bands of the box, each sampled at ``samples`` points; every change of membership
between two samples is bisected to 1e-12 of the box; the area is the sum over the rows of
the inside length times the band's height (the midpoint rule, error O(h^2) where the
boundary is smooth and crosses the rows), and the bisected crossings are the grid's
boundary points.  :func:`judge` compares a traced result with it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["NEAR", "rotations", "segment_distance", "reference_margins", "reference", "plane_pose",
           "scan_plane", "judge", "on_boundary"]

#: Points whose smallest reference margin (lengths / L, angles) is within this of 0 may be
#: decided either way by rounding; they are left out of the agreement counts.
NEAR = 1e-7
_ANGLES = ("roll", "pitch", "yaw")


def rotations(roll, pitch, yaw):
    """R = Rz(yaw) Ry(pitch) Rx(roll), one matrix per point, shape (N, 3, 3)."""
    roll, pitch, yaw = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, float)) for a in (roll, pitch, yaw)))
    one, zero = np.ones_like(roll), np.zeros_like(roll)

    def mat(rows):
        return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)
    c, s = np.cos, np.sin
    rx = mat([(one, zero, zero), (zero, c(roll), -s(roll)), (zero, s(roll), c(roll))])
    ry = mat([(c(pitch), zero, s(pitch)), (zero, one, zero), (-s(pitch), zero, c(pitch))])
    rz = mat([(c(yaw), -s(yaw), zero), (s(yaw), c(yaw), zero), (zero, zero, one)])
    return rz @ ry @ rx


def point_segment_sq(x, a, b):
    """Squared distance from points x (N, 3) to segments a-b (N, 3), clamped projection."""
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", x - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
    r = a + t[:, None] * ab - x
    return np.einsum("ij,ij->i", r, r)


def segment_distance(a0, a1, b0, b1, iterations=48):
    """min over s of the distance from a0 + s (a1 - a0) to segment b0-b1: golden section (the
    squared distance to a convex set, along a line, is convex), then the better end."""
    g = (math.sqrt(5) - 1) / 2
    lo, hi = np.zeros(len(a0)), np.ones(len(a0))
    f = lambda s: point_segment_sq(a0 + s[:, None] * (a1 - a0), b0, b1)        # noqa: E731
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        left = f1 < f2
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
        x2n, x1n = np.where(left, x1, lo + g * (hi - lo)), np.where(left, hi - g * (hi - lo), x2)
        fn = f(np.where(left, x1n, x2n))
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
        x1, x2 = x1n, x2n
    best = np.minimum.reduce([f1, f2, f(np.zeros(len(a0))), f(np.ones(len(a0)))])
    return np.sqrt(best)


def reference_margins(model, pose, pairs_where=None):
    """The margins of model.constraint_names at poses (N, 6), by the means of the module
    docstring; the pairs' distances only where ``pairs_where`` (a mask; default everywhere),
    +inf elsewhere."""
    pose = np.atleast_2d(np.asarray(pose, float))
    R = rotations(pose[:, 3], pose[:, 4], pose[:, 5])
    P = pose[:, :3]
    J = [P + R @ np.array(leg.platform_xyz) for leg in model.legs]
    B = [np.array(leg.base_xyz) for leg in model.legs]
    out = []
    for leg, j, b in zip(model.legs, J, B):
        v = np.linalg.norm(j - b, axis=1)
        out += [v - leg.min, leg.max - v]
    for c in model.cones:
        d = J[c.leg_index] - B[c.leg_index]
        a = R @ np.array(c.axis) if c.at == "platform" else np.broadcast_to(np.array(c.axis), d.shape)
        cos = np.einsum("ij,ij->i", a, d) / np.linalg.norm(d, axis=1)
        out.append(c.max - np.arccos(np.clip(cos, -1, 1)))
    sel = np.ones(len(pose), bool) if pairs_where is None else np.asarray(pairs_where, bool)
    for i, j in model.pairs:
        bi, bj = (np.broadcast_to(B[k], (int(sel.sum()), 3)) for k in (i, j))
        m = np.full(len(pose), np.inf)
        m[sel] = segment_distance(bi, J[i][sel], bj, J[j][sel]) - model.leg_diameter
        out.append(m)
    for name, (lo, hi) in model.orientation.items():
        w = pose[:, 3 + ("roll", "pitch", "yaw").index(name)]
        out += [w - lo, hi - w]
    return out


def reference(model, pose):
    """(member, smallest margin) per pose: lengths over L, angles in radians.  The pairs are
    measured only where every other margin is above -NEAR (elsewhere the point fails anyway,
    by more than NEAR)."""
    L = model.length_scale
    scaled = lambda ms: [m / (L if u == "length" else 1.0) for m, u in zip(ms, model.constraint_units)]  # noqa: E731
    names = model.constraint_names
    first = scaled(reference_margins(model, pose, pairs_where=np.zeros(len(np.atleast_2d(pose)), bool)))
    others = np.min(np.stack([m for m, n in zip(first, names) if not n.startswith("clear")]), axis=0)
    ms = scaled(reference_margins(model, pose, pairs_where=others >= -NEAR)) if model.pairs else first
    low = np.min(np.stack(ms), axis=0)
    return low >= 0, low


def plane_pose(kind, fixed, U, V):
    """Poses (N, 6) of a plane's points: a slice (``fixed`` = (z, roll, pitch, yaw)) has the
    points (x, y); an orientation plane (``fixed`` = (x, y, z, yaw)) the points (roll, pitch)."""
    U, V = np.ravel(np.asarray(U, float)), np.ravel(np.asarray(V, float))
    f = [np.full(U.shape, float(c)) for c in fixed]
    cols = [U, V, f[0], f[1], f[2], f[3]] if kind == "slice" else [f[0], f[1], f[2], U, V, f[3]]
    return np.stack(cols, axis=1)


def members(model, kind, fixed, U, V) -> np.ndarray:
    """The reference membership of the plane's points (U, V)."""
    return reference(model, plane_pose(kind, fixed, U, V))[0]


def scan_plane(model, kind, fixed, box, rows=300, samples=600, rounds=40, refine=16, tol=2e-5):
    """The scan-line grid of the module docstring: ``(area, boundary points (k, 2))``.

    A band is scanned again by ``refine`` rows of equal sub-bands in its place where the
    midpoint rule may err much: where its row's inside runs and a neighbouring row's do not
    pair off one to one by overlap (a component or a horn begins, ends, splits or merges
    between them, where the inside length is no smooth function of v), or where the
    midpoint rule's own error estimate, the band's height times the second difference of
    the rows' inside lengths over 24, exceeds ``tol`` times the area (a horn along the rows,
    a corner).  So small components and thin pieces a few rows high are measured as exactly
    as large ones.
    """
    u0, u1, v0, v1 = box
    hv = (v1 - v0) / rows
    vs = v0 + hv * (np.arange(rows) + 0.5)
    us = np.linspace(u0, u1, samples)
    m, length, pts = _scan_lines(model, kind, fixed, us, vs, rounds)
    redo = np.zeros(rows, bool)
    if refine > 1:
        runs = [_runs(row) for row in m]
        for i in range(rows - 1):
            if not _matched(runs[i], runs[i + 1]):
                redo[i] = redo[i + 1] = True
        redo[0] |= bool(runs[0])
        redo[-1] |= bool(runs[-1])
        padded = np.concatenate([[0.0], length, [0.0]])
        second = np.abs(padded[:-2] - 2 * padded[1:-1] + padded[2:])
        redo |= hv * second / 24 > tol * max(float(np.sum(length) * hv), 1e-300)
    area = float(np.sum(length[~redo]) * hv)
    if redo.any():
        sub = v0 + hv * (np.nonzero(redo)[0][:, None] + (np.arange(refine) + 0.5)[None, :] / refine).ravel()
        _, sub_length, sub_pts = _scan_lines(model, kind, fixed, us, sub, rounds)
        area += float(np.sum(sub_length) * hv / refine)
        pts = np.concatenate([pts, sub_pts])
    return area, pts


def _scan_lines(model, kind, fixed, us, vs, rounds):
    """Membership on the lines v = vs at the samples us, every change bisected: ``(m, inside
    length per line, crossings (k, 2))``."""
    U, V = np.meshgrid(us, vs)
    m = members(model, kind, fixed, U, V).reshape(len(vs), len(us))
    assert not (m[:, 0].any() or m[:, -1].any()), "the box must hold the plane's members"
    r, c = np.nonzero(m[:, 1:] != m[:, :-1])
    lo, hi = us[c], us[c + 1]
    inside_lo = m[r, c]
    for _ in range(rounds):                       # bisect every crossing at once
        mid = 0.5 * (lo + hi)
        mm = members(model, kind, fixed, mid, vs[r])
        go_hi = mm == inside_lo                   # the change lies above mid
        lo, hi = np.where(go_hi, mid, lo), np.where(go_hi, hi, mid)
    x = 0.5 * (lo + hi)
    sign = np.where(inside_lo, 1.0, -1.0)         # a member before the crossing: the row leaves here
    length = np.bincount(r, weights=sign * x, minlength=len(vs))
    return m, length, np.column_stack([x, vs[r]])


def _runs(row) -> list:
    """The runs of True samples of a row: ``[(first, last), ...]`` (sample indices)."""
    d = np.diff(np.concatenate([[0], row.astype(np.int8), [0]]))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1))


def _matched(a, b) -> bool:
    """Whether the runs of two rows pair off one to one, each overlapping (within a sample)
    exactly one run of the other row."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):                        # sorted runs: a one to one overlap pairs them in order
        if x[0] > y[1] + 1 or y[0] > x[1] + 1:
            return False
    over = lambda r, rs: sum(1 for q in rs if r[0] <= q[1] + 1 and q[0] <= r[1] + 1)  # noqa: E731
    return all(over(r, b) == 1 for r in a) and all(over(r, a) == 1 for r in b)


def on_boundary(model, kind, fixed, pts, radius, dense=256, rounds=40) -> np.ndarray:
    """Per point, whether the reference sees both members and non-members within ``radius``
    (the point and points on the circle about it): the point is within ``radius`` of the
    boundary.

    First the point and 16 points on the circle; where those agree, ``dense`` points on the
    circle; where those agree too, the smallest margin along the circle is maximized (all
    non-members; minimized when all members) by golden-section search over the angle about
    each of its 4 best samples, to within ``rounds`` golden steps: a corner of the members
    (or of the non-members) narrower than the circle's samples, where two boundary curves
    meet at a small angle, has its wedge found there.  Those two searches only where the
    point's smallest margin is no farther from 0 than the margin changes over the 16 points
    (elsewhere the boundary is farther than about the radius).
    """
    pts = np.asarray(pts, float).reshape(-1, 2)
    t = np.arange(16) * np.pi / 8
    ring = np.concatenate([np.zeros((1, 2)), radius * np.column_stack([np.cos(t), np.sin(t)])])
    P = (pts[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    m, low = reference(model, plane_pose(kind, fixed, P[:, 0], P[:, 1]))
    m, low = m.reshape(len(pts), len(ring)), low.reshape(len(pts), len(ring))
    out = m.any(axis=1) & ~m.all(axis=1)
    # the search only where the boundary may pass within about the radius: the point's
    # smallest margin no farther from 0 than the margin changes over the circle
    near = np.abs(low[:, 0]) <= np.max(np.abs(low[:, 1:] - low[:, :1]), axis=1)
    for k in np.nonzero(~out & near)[0]:
        out[k] = _circle_sees_other(model, kind, fixed, pts[k], radius, bool(m[k, 0]), dense, rounds)
    return out


def _circle_sees_other(model, kind, fixed, u, radius, inside, dense, rounds) -> bool:
    """Whether some point on the circle of ``radius`` about u has the other membership than
    ``inside`` (:func:`on_boundary`): ``dense`` samples, then golden sections of the signed
    smallest margin about the 4 best."""
    def score(theta):                             # > 0 (or >= 0 for members) where the other side is
        th = np.atleast_1d(theta)
        mem, low = reference(model, plane_pose(kind, fixed, u[0] + radius * np.cos(th), u[1] + radius * np.sin(th)))
        return mem, (-low if inside else low)
    h = 2 * np.pi / dense
    th = np.arange(dense) * h
    mem, f = score(th)
    if np.any(mem != inside):
        return True
    g = (math.sqrt(5) - 1) / 2
    for c in th[np.argsort(-f)[:4]]:
        lo, hi = c - h, c + h
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        (m1,), (f1,) = score(x1)
        (m2,), (f2,) = score(x2)
        for _ in range(rounds):
            if m1 != inside or m2 != inside:
                return True
            if f1 > f2:
                hi, x2, f2, m2 = x2, x1, f1, m1
                x1 = hi - g * (hi - lo)
                (m1,), (f1,) = score(x1)
            else:
                lo, x1, f1, m1 = x1, x2, f2, m2
                x2 = lo + g * (hi - lo)
                (m2,), (f2,) = score(x2)
        if m1 != inside or m2 != inside:
            return True
    return False


def _dist_to_loops(loops, pts):
    """The distance of each point to the nearest segment of the closed polylines ``loops``."""
    best = np.full(len(pts), np.inf)
    for xy in loops:
        a, b = xy, np.roll(xy, -1, axis=0)
        for k in range(0, len(pts), 512):
            p = pts[k:k + 512, None, :]
            ab = b - a
            t = np.clip(np.einsum("pij,ij->pi", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
            d = np.linalg.norm(a + t[..., None] * ab - p, axis=2).min(axis=1)
            best[k:k + 512] = np.minimum(best[k:k + 512], d)
    return best


def judge(ws, model, kind, fixed, box, rows=300, samples=600, point_tol=1e-6) -> dict:
    """A traced plane against the scan-line grid over ``box`` (which must hold every member).

    Returns
    -------
    dict
        ``area`` (the grid's), ``area_error`` (relative), ``diameter`` D (of the grid's boundary
        points), ``off`` (traced points not within ``point_tol`` D of the boundary),
        ``points``, ``coverage`` (the largest distance from a grid boundary point to the traced
        loops, over D), ``ok`` (complete, area within 0.5%, no point off, coverage within 1%).
    """
    area, bnd = scan_plane(model, kind, fixed, box, rows, samples)
    D = float(np.hypot(*(bnd.max(axis=0) - bnd.min(axis=0)))) if len(bnd) else 0.0
    pts = np.array([p.u for lp in ws.loops for p in lp.points]).reshape(-1, 2)
    off = int(np.sum(~on_boundary(model, kind, fixed, pts, point_tol * D))) if len(pts) else 0
    loops = [lp.xy for lp in ws.loops if lp.closed and len(lp.points) >= 2]
    cover = float(np.max(_dist_to_loops(loops, bnd)) / D) if len(bnd) and loops else (0.0 if not len(bnd) else np.inf)
    err = abs(ws.area - area) / area if area > 0 else abs(ws.area)
    return {"area": area, "traced_area": ws.area, "area_error": err, "diameter": D, "off": off, "points": len(pts),
            "coverage": cover, "complete": bool(ws.complete),
            "ok": bool(ws.complete and err <= 5e-3 and off == 0 and cover <= 1e-2)}
