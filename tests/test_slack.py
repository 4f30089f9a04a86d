"""The tracer's membership slack against the workspace's size (casws.tracing.planar.PlanarPlane.tightened).

``scripts/random_designs.py --seed 4711 --families wide-platform`` design 5 (tests/wide/): a
platform 44 across on strokes of 0.4-14, whose total class over [7.37, 33.72] deg is 0.06
across.  The membership's slack, 1e-9 of the largest joint coordinate (5e-8), left a corner
placed by bisection on it (l1.max at one end of the range, l1.min at the other) 1.3e-6 D
outside the workspace: the campaign's verdict was WRONG.  With the slack at most 1e-8 D, the
corner's margins are within 1e-7 D.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from casws.membership import TOL
from casws.model import load_model
from casws.tracing import trace_workspace
from casws.tracing.planar import SLACK_OF_D, planar_plane

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import campaign_check as cc  # noqa: E402

DESIGN = Path(__file__).resolve().parent / "wide" / "rd4711-005-wide-platform.yaml"
RANGE = (0.12868400974174854, 0.5885515181747979)


def test_tightened_scales_the_slack_with_the_diameter():
    model = load_model(DESIGN)
    plane = planar_plane(model, "total", phi_range=RANGE)
    assert plane.membership.tol == TOL
    small = plane.tightened(0.06)
    assert np.isclose(small.membership.tol * small.membership.tol_scale, SLACK_OF_D * 0.06, rtol=1e-12)
    assert plane.tightened(1e6) is plane                      # never wider than TOL
    assert plane.tightened(0.0) is plane


def test_the_corner_of_a_small_total_class_lies_on_the_boundary():
    model = load_model(DESIGN)
    ws = trace_workspace(model, "chord", "lfopc", workspace="total", phi_range=RANGE)
    assert ws.complete, ws.missing
    cmp, _ = cc.judge(model, ws, "total", None, RANGE, n=400)
    assert cmp["failed"] == [], cmp["failed"]
    xy = np.vstack([lp.xy for lp in ws.loops])
    D = cc.diameter(xy)
    corners = [p for lp in ws.loops for p in lp.points if {"l1.min", "l1.max"} <= set(p.active)]
    assert corners
    legs = model.legs[0]
    phis = np.linspace(*RANGE, 20001)
    for p in corners:
        # l1 over the range by hand: its extremes are the two limits, within 1e-7 D (before,
        # l1.max was exceeded by 3.6e-8 = 4.3e-7 D; a length moves with the point one to one)
        b, q = np.array(legs.base_xy), np.array(legs.platform_xy)
        c, s = np.cos(phis), np.sin(phis)
        l1 = np.hypot(p.x + c * q[0] - s * q[1] - b[0], p.y + s * q[0] + c * q[1] - b[1])
        assert l1.max() <= legs.max + 1e-7 * D and l1.min() >= legs.min - 1e-7 * D
