"""Parts narrower than a step's scan, followed with a fine chord (casws.tracing.thin).

The designs in tests/thin/ are from campaigns on seeds the tracer was not tuned on
(``scripts/random_designs.py --seed 777`` design 71, ``--seed 4242`` design 27, ``--seed 31337``
designs 12 and 20).  Before the fine walks the first two traces said complete and were wrong:
design 71's outer loop stepped twice over a
wall about half a cell wide (1.5e-5, h = 2.8e-5) between a pocket and the outside, so the void
behind it was taken for a pocket (1 void in the grid, none traced, the wall 1.7% of the diameter
from the trace); design 27's constant workspace at phi = 2.6228 rad lost the last 4.5e-3 of a
crescent's tip (5.8% of the diameter), cut where it was a cell wide.  The other two were
incomplete: design 12's void narrows to a neck of the outside narrower than the scan, which its
loop jumped and crossed itself; design 20 has a void 1.6 cells across, round which the walk went
for ever, since it never got the closing tolerance away from its start.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from casws.model import load_model
from casws.tracing import trace_workspace
from casws.tracing.state import TracePoint
from casws.tracing.thin import _cut
from casws.tracing.walk import _once_round

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import campaign_check as cc  # noqa: E402

THIN = Path(__file__).resolve().parent / "thin"


def _pt(x, y):
    return TracePoint(u=np.array([x, y], float), w=None, active=(), s1=np.array([0.0, -1.0]))


def test_cut_ends_the_walk_before_it_passes_the_point():
    # a walk along y = 0 in steps of 1 that went one step past the loop's point (4.3, 0.1)
    walked = [_pt(x, 0.0) for x in range(7)]
    out = _cut(walked, np.array([4.3, 0.1]), 1.0)
    assert [p.u[0] for p in out] == [0.0, 1.0, 2.0, 3.0, 4.0]       # then the loop's point
    # near the start (within two chords) it does not cut: a walk has to leave first
    out = _cut(walked, np.array([0.5, 0.1]), 1.0)
    assert len(out) == 6


def _judged(path, **kw):
    model = load_model(path)
    ws = trace_workspace(model, "chord", "lfopc", **kw)
    workspace = kw.get("workspace", "maximal")
    cmp, _ = cc.judge(model, ws, workspace, kw.get("phi"), None, n=400)
    return ws, cmp


def test_a_wall_between_a_pocket_and_the_outside_makes_a_void():
    ws, cmp = _judged(THIN / "rd777-071-points.yaml")
    assert ws.complete, ws.missing
    assert (ws.n_components, ws.n_voids) == (1, 1)
    assert (cmp["grid_components"], cmp["grid_voids"]) == (1, 1)
    assert cmp["failed"] == [], cmp["failed"]
    assert abs(cmp["area_rel"]) < 5e-3 and cmp["hausdorff_grid_to_traced"] < 0.01


def test_the_tip_of_a_thin_crescent_is_followed_to_its_end():
    ws, cmp = _judged(THIN / "rd4242-027-points.yaml", workspace="constant", phi=2.622842566341208)
    assert ws.complete, ws.missing
    assert cmp["failed"] == [], cmp["failed"]
    # the tip's end, about (-0.05937, 0.02265), is on the trace to a chord of half a cell
    tip = np.array([-0.05937, 0.02265])
    d = min(float(np.min(np.hypot(*(lp.xy - tip).T))) for lp in ws.loops)
    assert d < 1e-4
    assert cmp["hausdorff_grid_to_traced"] < 0.01
    assert not any("does not follow" in m for m in ws.limitations)


@pytest.mark.parametrize("name", ["rd777-071-points"])
def test_the_ray_method_follows_the_wall_too(name):
    model = load_model(THIN / f"{name}.yaml")
    ws = trace_workspace(model, "ray", "lfopc")
    assert ws.complete, ws.missing
    cmp, _ = cc.judge(model, ws, n=400)
    assert cmp["failed"] == [], cmp["failed"]


def test_once_round_drops_the_points_past_the_start():
    # 1.3 turns round the unit circle in 6 steps of 1.36 rad: the last points overlap the first
    ang = 1.36 * np.arange(7)
    pts = [_pt(np.cos(a), np.sin(a)) for a in ang]
    out = _once_round(pts)
    assert 3 <= len(out) < len(pts)
    span = 1.36 * (len(out) - 1)
    assert span < 2 * np.pi                            # at most once round
    from casws.tracing.checks import crossings
    from casws.tracing.state import TraceLoop
    assert crossings([TraceLoop(out, True, 1.0)]) == []


@pytest.mark.parametrize("name, voids", [("rd31337-012-legs", 1), ("rd31337-020-legs", 2)])
def test_a_neck_of_a_void_and_a_void_of_two_cells(name, voids):
    ws, cmp = _judged(THIN / f"{name}.yaml")
    assert ws.complete, ws.missing
    assert (ws.n_components, ws.n_voids) == (1, voids)
    assert cmp["failed"] == [], cmp["failed"]


def test_a_seed_on_a_fragment_of_a_thin_tail_walks_the_whole_loop():
    """``--seed 4711`` design 3 of the wide-platform family, constant class at 76.28 deg: a crescent
    whose tail is thinner than the cells, so that the classification splits its boundary into
    runs of a few crossings.  The first seed lay on such a fragment: its walk, given the fragment's
    short chord and step budget, stopped after 74 steps (incomplete).  Walked again with the
    trace's chord, the loop closes: one component, its area within 0.1% of a grid of 800 nodes
    on the tight box (0.482141 against 0.482142 at n = 400; that grid sees the tail in three
    pieces, and any grid specks near the needle's end)."""
    from casws.grid import grid_workspace
    model = load_model(THIN / "rd4711-003-wide-platform.yaml")
    phi = 1.3313167904694438
    ws = trace_workspace(model, "chord", "lfopc", workspace="constant", phi=phi)
    assert ws.complete, ws.missing
    assert (ws.n_components, ws.n_voids) == (1, 0)
    ref = grid_workspace(model, n=800, bbox="tight", workspace="constant", phi=phi)
    assert abs(ws.area - ref.area) <= 1e-3 * ref.area
    # the tail ends in a needle, which every grid cuts into specks near its end (n = 1600 on a box
    # 0.08 across: the needle's last point at y = -0.57111); the trace reaches it within 1e-3 D
    y_end = min(float(lp.xy[:, 1].min()) for lp in ws.loops)
    assert abs(y_end - (-0.57111)) < 1e-3 * 1.8
