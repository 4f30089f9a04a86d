"""A traced void must be a bounded region of non-members (casws.tracing.pockets).

The constructed case: the disc of radius 3 less the disc of radius 1 and a slit of width w
from it up to the outside (x in (-w/2, w/2), y > 0).  The wrong trace of such a workspace
(the one the modified ray method gave merlet_M4_centroid) is two circles: the outer loop
cutting across the slit's mouth, the void's loop across its inner end.  Every lattice point
lies on the right side of it to the resolution, so only connectivity can tell it is wrong.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from casws.result import winding
from casws.tracing import trace_workspace
from casws.tracing.checks import lattice_mismatches
from casws.tracing.classify import classify
from casws.tracing.pockets import certified_outside, open_messages, open_voids
from casws.tracing.state import TraceLoop, TracePoint

from conftest import MODELS


class SlitMembership:
    """Membership of the disc of radius 3 less the unit disc and a slit of width ``w``;
    ``wall`` closes the slit with a member wall of that thickness at y = 2.  Slack is exact
    for the signed distance (a lower bound of the distance to the boundary, so the slack
    tests stay conservative)."""

    def __init__(self, w, wall=0.0):
        self.w, self.wall = w, wall

    def sdf(self, x, y):
        r = np.hypot(x, y)
        slit = np.maximum(np.abs(x) - 0.5 * self.w, -y)              # the slit: < 0 inside
        if self.wall:
            slit = np.maximum(slit, 0.5 * self.wall - np.abs(y - 2.0))
        hole = np.minimum(r - 1.0, slit)
        return np.maximum(r - 3.0, -hole)

    def member(self, X, Y, slack=0.0):
        X, Y = np.broadcast_arrays(np.asarray(X, float), np.asarray(Y, float))
        return self.sdf(X, Y) <= slack


def _circle(radius, n, ccw):
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    t = t if ccw else t[::-1]
    xy = radius * np.column_stack([np.cos(t + 0.5 * np.pi), np.sin(t + 0.5 * np.pi)])
    pts = [TracePoint(u=p, w=None, active=(), s1=p / radius) for p in xy]
    return TraceLoop(pts, True, 0.6, "outer" if ccw else "void")


def _ctx(mem):
    cls = classify(mem, (-4.0, 4.0, -4.0, 4.0), resolution=2e-3)
    return SimpleNamespace(classification=cls, membership=mem)


def _two_circles():
    return [_circle(3.0, 40, True), _circle(1.0, 20, False)]


def test_slit_void_passes_the_lattice_check():
    # why the old checks called it complete: the two chords hide the slit from the lattice
    ctx = _ctx(SlitMembership(0.03))
    cls = ctx.classification
    assert 0.03 < 2 * cls.h
    assert len(lattice_mismatches(cls, ctx.membership, _two_circles(), cls.h)) == 0


@pytest.mark.parametrize("w", [0.03, 0.1, 0.5])
def test_void_joined_to_the_outside_is_open(w):
    ctx = _ctx(SlitMembership(w))
    (op,) = open_voids(ctx, _two_circles())
    assert op.void == 1
    assert np.hypot(*op.inside) < 1.0 - 2 * ctx.classification.h
    assert abs(op.mouth[0]) < 0.3 and 2.9 < op.mouth[1] < 3.0       # the outer loop's chord over the slit
    ok, _ = certified_outside(ctx.membership, op.path, ctx.classification.h)
    assert ok
    assert ctx.membership.member(op.path[:, 0], op.path[:, 1]).sum() == 0
    (msg,), notes = open_messages(ctx, _two_circles())
    assert "no void" in msg and "slit near" in msg and not notes


@pytest.mark.parametrize("mem", [SlitMembership(0.0), SlitMembership(0.1, wall=5e-4)], ids=["closed", "wall"])
def test_bounded_void_is_not_open(mem):
    # a wall far thinner than a cell joins the band leaves on either side in the graph; the
    # certification of the path finds the member on it
    ctx = _ctx(mem)
    if mem.wall:
        assert mem.wall < 0.05 * ctx.classification.h
    assert [op for op in open_voids(ctx, _two_circles()) if op.certified] == []
    missing, notes = open_messages(ctx, _two_circles())
    assert missing == []
    assert len(notes) == (1 if mem.wall else 0)          # the wall: undecided, a limitation


def test_certified_outside_finds_a_member():
    mem = SlitMembership(0.1)
    ok, k = certified_outside(mem, np.array([[0.0, 3.5], [0.0, 2.0], [0.5, 1.5], [0.0, 0.0]]), 0.05)
    assert not ok and k == 1                      # (0, 2) -> (0.5, 1.5) leaves the slit


def test_merlet_M4_centroid_pocket_is_entered(grid_reference):
    # With a chord of 0.5 the outer loop jumped the slit (0.06 wide) that joins the disc about
    # D to the outside and the disc was traced as a void, the trace called complete (the
    # modified ray method did the same with the default chord, in about a minute: this is the
    # fast case of the same fault).  Now the void is found open and the outer loop re-traced
    # round the disc.
    ws = trace_workspace(MODELS / "merlet_M4_centroid.yaml", method="chord", solver="lfopc", chord_length=0.5)
    assert not (ws.complete and ws.n_voids), "a void joined to the outside, called complete"
    assert ws.complete, ws.missing
    assert ws.n_voids == 0 and ws.n_components == 1
    (outer,) = ws.loops
    assert winding(outer.xy, np.zeros((1, 2)))[0] == 0            # D, no member, is outside the loop
    assert ws.area == pytest.approx(grid_reference("merlet_M4_centroid").area, rel=5e-3)


#: merlet_M3_centroid with leg limits near the area optimum of scripts/bench_optimize.py: a pocket
#: of the outside joined to it by a slit whose mouth (about 0.02) is narrower than the shortest
#: chord (0.5 h, h = 0.078), around (8.51, 3.74).
M3_SLIT = {"l1.min": 2.5, "l1.max": 10, "l2.min": 6.25, "l2.max": 25.1015, "l3.min": 10.4263, "l3.max": 25.0748}


def test_slit_narrower_than_the_chord_is_neither_crossed_nor_hidden():
    """The chord trace is a simple loop that runs into the pocket (densify once put a point on
    the slit's other wall, and the loop crossed itself); its area is the grid's to 0.1%.  The
    modified ray method closes the mouth (a void), and the result says a slit narrower than the
    resolution may join that void to the outside, where the mouth is."""
    from casws.design import Design
    from casws.grid import grid_workspace
    from casws.tracing.checks import crossings
    d = Design.from_file(MODELS / "merlet_M3_centroid.yaml", list(M3_SLIT))
    model = d.at(np.array(list(M3_SLIT.values()), float)).model
    grid = grid_workspace(model, n=300, bbox="tight")
    chord = trace_workspace(model, "chord", "lfopc")
    assert chord.complete, chord.missing
    assert chord.n_components == 1 and chord.n_voids == 0
    assert crossings([SimpleNamespace(xy=lp.xy, closed=True) for lp in chord.loops]) == []
    assert chord.area == pytest.approx(grid.area, rel=1e-3)
    ray = trace_workspace(model, "ray", "lfopc")
    assert ray.complete and ray.area == pytest.approx(grid.area, rel=1e-3)
    if ray.n_voids:
        (note,) = [m for m in ray.limitations if "slit narrower than the resolution" in m]
        x, y = (float(v) for v in note.split("near (")[1].split(")")[0].split(","))
        assert np.hypot(x - 8.51, y - 3.74) < 0.15
