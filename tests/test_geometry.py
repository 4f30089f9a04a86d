"""casws.geometry against hand calculations (exact in binary floating point unless a tolerance is given)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from casws.geometry import crosses, dist_to_polyline, line_params, rotate, segment_distances, shoelace, unit, winding

SQUARE = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])      # counter-clockwise, area 4


def test_shoelace_signed_area():
    assert shoelace(SQUARE) == 4.0
    assert shoelace(SQUARE[::-1]) == -4.0
    assert shoelace(SQUARE[:2]) == 0.0 and shoelace(np.zeros((0, 2))) == 0.0
    # a regular 12-gon of circumradius 1: area 3
    a = 2 * np.pi * np.arange(12) / 12
    assert shoelace(np.column_stack([np.cos(a), np.sin(a)])) == pytest.approx(3.0, rel=1e-14)


def test_winding_inside_outside_and_orientation():
    pts = np.array([[1.0, 1.0], [3.0, 1.0], [1.0, -0.5], [1.0, 1.5]])
    assert winding(SQUARE, pts).tolist() == [1, 0, 0, 1]
    assert winding(SQUARE[::-1], pts).tolist() == [-1, 0, 0, -1]
    # a point level with a vertex: the half-open rule counts the crossing once
    tri = np.array([[0.0, 0.0], [4.0, 1.0], [0.0, 2.0]])
    assert winding(tri, [[1.0, 1.0], [5.0, 1.0], [-1.0, 1.0]]).tolist() == [1, 0, 0]
    # a loop run round twice
    assert winding(np.vstack([SQUARE, SQUARE]), [[1.0, 1.0]])[0] == 2


def test_winding_matches_even_odd_on_a_simple_polygon():
    # a star-shaped (simple, non-convex) polygon: winding != 0 exactly where a ray to +x
    # crosses its edges an odd number of times
    a = 2 * np.pi * np.arange(14) / 14
    r = np.where(np.arange(14) % 2 == 0, 1.0, 0.4)
    poly = np.column_stack([r * np.cos(a), r * np.sin(a)])
    g = np.stack(np.meshgrid(np.linspace(-1.1, 1.1, 41), np.linspace(-1.1, 1.1, 37)), -1).reshape(-1, 2)
    px, py = poly[:, 0], poly[:, 1]
    qx, qy = np.roll(px, -1), np.roll(py, -1)
    cross = (py[None] > g[:, 1:]) != (qy[None] > g[:, 1:])
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = px[None] + (g[:, 1:] - py[None]) * (qx - px)[None] / (qy - py)[None]
    odd = np.count_nonzero(cross & (g[:, :1] < xint), axis=1) % 2 == 1
    w = winding(poly, g)
    assert set(w.tolist()) == {0, 1} and np.array_equal(w != 0, odd) and odd.sum() > 100


def test_line_params_and_crosses():
    # x-axis from (0, 0) and the vertical through x = 1 from (1, -1): t = 1/4 along (4, 0), u = 1/2
    den, t, u = line_params(np.array([0.0, 0.0]), np.array([4.0, 0.0]), np.array([1.0, -1.0]), np.array([0.0, 2.0]))
    assert (float(den), float(t), float(u)) == (8.0, 0.25, 0.5)
    den, _, _ = line_params([0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [2.0, 2.0])
    assert float(den) == 0.0                                            # parallel
    segs = np.array([[[1.0, -1.0], [1.0, 1.0]], [[5.0, -1.0], [5.0, 1.0]]])
    a, b = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    assert crosses(a, b, segs) and not crosses(a, b, segs[1:]) and not crosses(a, b, segs[:0])
    # touching at an end is not a crossing
    assert not crosses(a, b, np.array([[[4.0, 0.0], [4.0, 1.0]]]))
    # broadcast over pairs: (2, 1) against (1, 3)
    den, t, u = line_params(np.zeros((2, 1, 2)), np.array([[[1.0, 0.0]], [[0.0, 1.0]]]),
                            np.array([[[0.5, -1.0], [2.0, 0.5], [-1.0, 0.5]]]), np.array([[[0.0, 2.0], [-4.0, 0.0], [4.0, 0.0]]]))
    assert den.shape == (2, 3) and t[0, 0] == 0.5 and u[0, 0] == 0.5 and t[1, 1] == 0.5 and u[1, 1] == 0.5


def test_distances():
    d = segment_distances([[0.0, 1.0], [3.0, 4.0], [-3.0, -4.0]], [[0.0, 0.0]], [[2.0, 0.0]])
    assert d[:, 0].tolist() == pytest.approx([1.0, math.hypot(1.0, 4.0), 5.0], rel=1e-15)
    assert dist_to_polyline([[1.0, 1.0], [1.0, 3.0]], SQUARE).tolist() == [1.0, 1.0]
    # the open polyline lacks the closing edge x = 0
    assert dist_to_polyline([[-1.0, 1.0]], SQUARE, closed=False)[0] == pytest.approx(math.sqrt(2.0), rel=1e-15)
    assert dist_to_polyline([[-1.0, 1.0]], SQUARE)[0] == 1.0
    assert np.isinf(dist_to_polyline([[0.0, 0.0]], np.zeros((0, 2)))[0])


def test_rotate_and_unit():
    assert rotate(np.array([1.0, 0.0]), math.pi / 2) == pytest.approx([0.0, 1.0], abs=1e-16)
    assert unit(np.array([3.0, 4.0])).tolist() == [0.6, 0.8]
    assert unit(np.zeros(2)).tolist() == [0.0, 0.0]


def test_inside_is_the_even_odd_rule_of_winding():
    """inside() (sorted bands of y) against winding() (every edge for every point) on random star
    polygons, both orientations, with points at the heights of the vertices (where the half-open
    rule matters); a point on the boundary itself may go either way."""
    from casws.geometry import inside
    rng = np.random.default_rng(5)
    for n in (3, 7, 60, 400):
        ang = np.sort(rng.uniform(0, 2 * math.pi, n))
        r = rng.uniform(0.3, 1.0, n)
        xy = np.c_[r * np.cos(ang), r * np.sin(ang)]
        pts = np.vstack([rng.uniform(-1.1, 1.1, (3000, 2)),
                         np.c_[rng.uniform(-1.1, 1.1, n), xy[:, 1]]])     # at the heights of the vertices
        for poly in (xy, xy[::-1]):
            assert np.array_equal(inside(poly, pts), winding(poly, pts) != 0)
    # a square: the half-open rule puts the lower-left edges in, the upper-right ones out
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    got = inside(sq, [[0.5, 0.5], [1.5, 0.5], [0.5, -0.5], [0.5, 0.0], [0.5, 1.0]])
    assert got.tolist() == [True, False, False, True, False]
    assert inside(sq[:2], [[0.5, 0.5]]).tolist() == [False] and inside(sq, np.zeros((0, 2))).size == 0


def test_perimeter():
    from casws.geometry import perimeter
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert perimeter(sq) == 4.0 and perimeter(sq, closed=False) == 3.0
    assert perimeter(sq[:1]) == 0.0


def test_capped_distance_is_the_distance_within_the_cap():
    """dist_to_polyline with a cap: the exact distance where it is at most the cap, inf beyond,
    on random polylines (one with a segment much longer than the others, which widens the
    sweep), open and closed; against the distance to every segment."""
    rng = np.random.default_rng(7)
    for k in range(60):
        m = int(rng.integers(2, 200))
        th = np.sort(rng.uniform(0.0, 2.0 * math.pi, m))
        rad = 1.0 + 0.3 * rng.standard_normal(m)
        poly = np.c_[rad * np.cos(th), rad * np.sin(th)]
        if k % 5 == 0:
            poly[int(rng.integers(0, m))] += 5.0
        pts = rng.uniform(-1.6, 1.6, (int(rng.integers(1, 300)), 2))
        for closed in (True, False):
            cap = float(rng.uniform(1e-3, 0.5))
            full = dist_to_polyline(pts, poly, closed)
            capped = dist_to_polyline(pts, poly, closed, cap=cap)
            assert np.array_equal(capped, np.where(full <= cap, full, np.inf))
    # a point on the polyline, one at the cap, one just beyond it
    d = dist_to_polyline([[1.0, 0.0], [1.0, -0.5], [1.0, -0.5 - 1e-9]], SQUARE, cap=0.5)
    assert d[0] == 0.0 and d[1] == 0.5 and np.isinf(d[2])
