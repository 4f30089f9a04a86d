"""A cusp-tipped void whose tip runs out through a mouth narrower than the resolution.

The constructed case: the square [-4, 4]^2 less a wedge-shaped void, half-width
h / 4 + 0.05 (tip - x) for -3 < x < tip, whose tip, h / 2 wide, opens into a funnel to the
square's side (the void is a pocket of the outside through a mouth narrower than the
resolution, as where a cusp of the workspace nearly touches another part of it).  The
void's loop was walked with a long chord that cuts across the wedge where it is ten cells
wide.  A re-trace with a shorter chord follows the wedge down to the tip and, where the
chord's circle sees the mouth, goes on through it, up the funnel and round the square: it
never reaches the other side of the wedge, and no re-trace was kept.  The re-trace must
cross the wedge where it becomes narrower than the resolution
(:func:`casws.tracing.walk.walk_across`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pytest

from casws.geometry import inside, unit
from casws.tracing.chord import ChordFollower
from casws.tracing.checks import crossings
from casws.tracing.options import TraceOptions
from casws.tracing.refine import retrace
from casws.tracing.state import TraceLog, TraceLoop, TracePoint

H = 0.02                                      # the resolution of the constructed case


class CuspSlitMembership:
    """The square less the void of half-width ``slit`` / 2 + max(0.05 (tip - x), x - tip) for
    x > -3: the wedge, narrowest at x = tip, then the funnel (at 45 degrees) to the square's
    side.  ``member(x, y, slack)`` by a signed distance (negative in the workspace)."""

    def __init__(self, tip=2.0, slit=0.5 * H):
        self.tip, self.slit = tip, slit

    def sdf(self, x, y):
        half = 0.5 * self.slit + np.maximum(0.05 * (self.tip - x), x - self.tip)
        void = np.maximum(np.abs(y) - half, -3.0 - x) / np.sqrt(2.0)
        box = np.maximum(np.abs(x), np.abs(y)) - 4.0
        return np.maximum(box, -void)

    def member(self, X, Y, slack=0.0):
        X, Y = np.broadcast_arrays(np.asarray(X, float), np.asarray(Y, float))
        return self.sdf(X, Y) <= slack


@dataclass(frozen=True)
class Ctx:
    """What a walk and a re-trace use of :class:`casws.tracing.context.TraceContext`, without
    a model: every sub-problem fails, so the points are placed by exact bisection."""

    membership: object
    chord: float
    options: TraceOptions = field(default_factory=TraceOptions)
    log: TraceLog = field(default_factory=TraceLog)
    h: float = H
    eps: float = 1e-9
    has_w: bool = False
    problems: object = field(default_factory=lambda: SimpleNamespace(ray=None, chord=None))
    runner: object = field(default_factory=lambda: SimpleNamespace(solve=lambda *a: SimpleNamespace(success=False)))

    def x_of(self, *args):
        return None

    def pack(self, *args, **kw):
        return None

    def active_at(self, u, w):
        return ()


def _void_loop(tip):
    """The wedge's loop, clockwise, with the chord across it at x = 0 (ten cells wide)."""
    xs = np.arange(-3.0, 0.01, 0.5)
    half = 0.25 * H + 0.05 * (tip - xs)
    top = list(zip(xs, half))
    bottom = list(zip(xs[::-1], -half[::-1]))
    s_top, s_bottom = unit(np.array([-0.05, -1.0])), unit(np.array([-0.05, 1.0]))
    pts = [TracePoint(u=np.array(p), w=None, active=(), s1=s_top) for p in top]
    pts += [TracePoint(u=np.array(p), w=None, active=(), s1=s_bottom) for p in bottom]
    return TraceLoop(pts, True, 0.5, "void")


def _left_out(mem):
    """The score: points of a grid deep in the void (farther than H from its boundary) that
    the loop leaves outside."""
    g = np.arange(-4.0, 4.0, 0.5 * H)
    X, Y = np.meshgrid(g, g[np.abs(g) < 0.3])
    p = np.column_stack([X.ravel(), Y.ravel()])
    deep = p[(mem.sdf(p[:, 0], p[:, 1]) > H) & (p[:, 0] < mem.tip)]

    def score(cand):
        return int((~inside(np.array([q.u for q in cand]), deep)).sum())
    return score


@pytest.mark.parametrize("tip", [1.83, 1.95, 2.1])         # where the walks pass through the mouth
def test_retrace_follows_a_cusp_tip_to_the_resolution(tip):
    mem = CuspSlitMembership(tip)
    loop = _void_loop(tip)
    score = _left_out(mem)
    assert score(loop.points) > 100
    i0 = 5                                     # the top point at x = -0.5
    assert retrace(Ctx(mem, loop.chord), ChordFollower(), loop, i0, i0 + 3, score)
    xy = loop.xy
    # down the wedge to where it is less than 1.5 H wide (H / 2 + 0.1 (tip - x) = 1.5 H at
    # x = tip - 0.2), not round the square
    assert xy[:, 0].max() > tip - 0.2
    assert np.abs(xy).max() < 3.5
    assert score(loop.points) == 0
    assert not crossings([loop])

