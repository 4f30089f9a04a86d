"""The spatial judge itself (tests/spatial_reference.py, scripts/spatial_designs.py) on the
orientation planes of the unseen seed 16180 where it, not the trace, was wrong: a corner of
the members narrower than the boundary test's circle of 16 points, small components a few
scan lines high, and horns that marching squares cuts into pieces.  The designs are copies of
``scripts/random_designs.py --seed 16180`` (tests/designs/spatial/); each plane is the
design's orientation workspace at its nominal position and yaw."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))

import spatial_designs as sd  # noqa: E402
import spatial_reference as ref  # noqa: E402

from casws.marching import boundary_loops  # noqa: E402
from casws.model import load_model  # noqa: E402

DESIGNS = REPO / "tests" / "designs" / "spatial"
PLANES = {
    "rd16180-005-spatial-interference": {"position": [45.824634989472486, 11.164636965502067, 710.2587563149247],
                                         "yaw": -0.033723551925326764},
    "rd16180-006-spatial": {"position": [15.929267102836642, 3.935828337775582, 223.561988970259],
                            "yaw": 0.02658340834363362},
    "rd16180-008-spatial-interference": {"position": [-89.3288061134153, -115.76338192591037, 3334.866096638777],
                                         "yaw": 0.046189278810813084},
    "rd16180-020-spatial-interference": {"position": [-13.675859716794152, 3.133210189723766, 480.5702112145329],
                                         "yaw": 0.03726526009711873},
}


def _plane(name):
    model = load_model(DESIGNS / f"{name}.yaml")
    return model, sd.plane_of(model, PLANES[name])


def test_boundary_test_finds_a_narrow_corner():
    """rd16180-008: a traced corner where clear2_3 and clear2_4 meet at about 15 degrees.  Both
    reference margins are 0 there to rounding (|m| < 1e-15); every point of the circle of
    16 about it at 1e-6 D is outside, yet a member lies on that circle (found by the dense
    circle: at 1e-6 D the wedge holds members), so on_boundary holds; a point 1e-3 D off
    along the wedge's bisector outward still fails."""
    model, p = _plane("rd16180-008-spatial-interference")
    D = 5.4305                                          # the grid's diameter of the plane's boundary
    u = np.array([-1.6081746031401, 0.8815248643497116])
    ms = ref.reference_margins(model, ref.plane_pose(p.kind, p.fixed_values, [u[0]], [u[1]]))
    names = model.constraint_names
    L = model.length_scale
    for n in ("clear2_3", "clear2_4"):
        assert abs(float(ms[names.index(n)][0]) / L) < 1e-15
    t = np.arange(16) * np.pi / 8
    ring = u + 1e-6 * D * np.column_stack([np.cos(t), np.sin(t)])
    assert not ref.members(model, p.kind, p.fixed_values, ring[:, 0], ring[:, 1]).any()
    th = np.linspace(0, 2 * np.pi, 4096, endpoint=False)
    circle = u + 1e-6 * D * np.column_stack([np.cos(th), np.sin(th)])
    inside = ref.members(model, p.kind, p.fixed_values, circle[:, 0], circle[:, 1])
    assert 0 < inside.mean() < 30 / 360                 # a wedge of members, narrower than 30 degrees
    assert ref.on_boundary(model, p.kind, p.fixed_values, u[None], 1e-6 * D)[0]
    away = u - 1e-3 * D * (circle[inside].mean(axis=0) - u) / np.linalg.norm(circle[inside].mean(axis=0) - u)
    assert not ref.on_boundary(model, p.kind, p.fixed_values, away[None], 1e-6 * D)[0]


def test_scan_area_of_small_components():
    """rd16180-020: six components, four of them a few of the 100 scan lines high.  The
    unrefined midpoint rule errs by over 1%; with the refined bands the area is within 0.1%
    of 1.3008 (800 unrefined lines: 1.30073; 200 refined: 1.30089)."""
    model, p = _plane("rd16180-020-spatial-interference")
    box = p.bbox(0.05)
    plain, _ = ref.scan_plane(model, p.kind, p.fixed_values, box, 100, 200, refine=1)
    area, pts = ref.scan_plane(model, p.kind, p.fixed_values, box, 100, 200)
    assert abs(plain - 1.3008) / 1.3008 > 1e-2
    assert abs(area - 1.3008) / 1.3008 < 1e-3
    assert ref.on_boundary(model, p.kind, p.fixed_values, pts[::25], 1e-9).all()


@pytest.mark.parametrize("name, rows, raw, joined", [
    ("rd16180-006-spatial", 150, 4, 3),               # a corner's tip cut off as a speck
    ("rd16180-005-spatial-interference", 100, 4, 2),  # a horn cut into three, necks of about 5e-3
])
def test_marching_pieces_joined(name, rows, raw, joined):
    """The judge's marching squares (``rows`` nodes a side on the plane's box) cut a thin horn
    or corner into ``raw`` loops; a finer grid of the exact membership joins the pieces into
    ``joined`` components (the traced count, checked on grids of 400 and 600 nodes a side
    zoomed on the horn), and keeps apart those the plane keeps apart (rd16180-005's
    component near (0.25, -1.74), 1.2 away from the rest)."""
    model, p = _plane(name)
    box = p.bbox(0.05)
    xs, ys = np.linspace(box[0], box[1], rows), np.linspace(box[2], box[3], rows)
    X, Y = np.meshgrid(xs, ys)

    def member(A, B):
        return ref.members(model, p.kind, p.fixed_values, np.ravel(A), np.ravel(B)).reshape(np.shape(A))
    loops, _ = boundary_loops(box, xs, ys, member(X, Y), member, True, 30)
    assert sum(1 for g in loops if g["kind"] == "outer") == raw
    assert sd._joined_counts(loops, member, (xs[1] - xs[0], ys[1] - ys[0])) == (joined, 0)


def test_orientation_window_holds_no_copy():
    """rd14142-011 (seed 14142): the pitch window is a whole period, [-2.258, 4.025], with
    members 0.17 above its lower edge; the classification's box, a cell and a half beyond the
    members, reached their copies 2 pi up, and the trace followed one it could not close
    (incomplete).  The plane's membership is the window's: the copy's point (-0.393, 4.199),
    a member of the torus by the reference, is none of the plane, its image 2 pi down is; no
    classified member cell lies beyond the window."""
    from casws.tracing.classify import classify
    model = load_model(DESIGNS / "rd14142-011-spatial-interference.yaml")
    p = sd.plane_of(model, {"position": [-40.56852721075277, 2.251925670099754, 462.813506167089],
                            "yaw": -0.09974605198974472})
    r0, r1, p0, p1 = p.membership.outer_box()
    assert p1 - p0 == pytest.approx(2 * np.pi) and p0 < -2.25 and p1 > 4.0
    u = np.array([0.0, -1.95 + 2 * np.pi])
    assert ref.members(model, p.kind, p.fixed_values, [u[0]], [u[1]])[0] and u[1] > p1
    assert not p.member(u[0], u[1]) and p.member(u[0], u[1] - 2 * np.pi)
    assert not p.member(u[0], u[1], slack=0.1) and p.member(u[0], p1 + 0.05, slack=0.1) == p.member(u[0], p1 - 0.05)
    cls = classify(p.membership, p.bbox(), resolution=1.25e-3)
    h = cls.s0 / 2.0 ** cls.level
    cy = cls.y0 + (cls.iy + 0.5) * h
    assert cls.extent[3] > p1                          # the classification's box reaches past the window
    assert np.all(cy[cls.member] <= p1) and np.all(cy[cls.member] >= p0)
