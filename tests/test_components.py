"""casws.tracing.components: loops closer than the resolution are reported as limitations
(components that may touch, a void that a slit may join to the outside, voids that may be one),
loops farther apart are not; a void outside every outer loop is dropped when thin, else missing."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from casws.tracing.components import near_contacts
from casws.tracing.state import TraceLoop, TracePoint


class _NoCrossings:
    """No crossings of the classification: only the loops themselves are compared."""

    def __init__(self, h):
        self.h, self.mid, self.groups = h, np.zeros((0, 2)), np.zeros(0, int)

    def near(self, xy, closed=True, sel=None):
        return np.zeros(0, bool)


def _loop(center, radius, kind, component, n=200):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) * (1 if kind == "outer" else -1)
    xy = np.c_[center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)]
    pts = [TracePoint(u=p, w=None, active=(), s1=np.zeros(2)) for p in xy]
    return TraceLoop(pts, True, 0.05, kind=kind, component=component)


def test_void_near_its_outer_boundary_is_a_limitation_far_is_not():
    h = 0.02                                            # 3 cells: 0.06
    outer = _loop((0, 0), 1.0, "outer", 0)
    near = _loop((0.65, 0), 0.3, "void", 0)             # a wall of 0.05 to the outside
    far = _loop((0.45, 0), 0.3, "void", 0)              # a wall of 0.25
    notes = near_contacts(_NoCrossings(h), [outer, near])
    assert len(notes) == 1 and "slit narrower than the resolution" in notes[0]
    x, y = map(float, notes[0].split("near (")[1].split(")")[0].split(", "))
    assert abs(x - 0.975) < 0.01 and abs(y) < 0.02     # midway across the wall
    assert near_contacts(_NoCrossings(h), [outer, far]) == []


def test_voids_near_each_other_and_components_near_each_other():
    h = 0.02
    outer = _loop((0, 0), 1.0, "outer", 0)
    v1, v2 = _loop((-0.31, 0), 0.3, "void", 0), _loop((0.31, 0), 0.3, "void", 0)    # 0.02 apart
    notes = near_contacts(_NoCrossings(h), [outer, v1, v2])
    assert len(notes) == 1 and "they may be one void" in notes[0]
    a, b = _loop((0, 0), 1.0, "outer", 0), _loop((2.05, 0), 1.0, "outer", 1)       # 0.05 apart
    notes = near_contacts(_NoCrossings(h), [a, b])
    assert len(notes) == 1 and "components 0 and 1" in notes[0] and "may touch" in notes[0]
    c = _loop((2.5, 0), 1.0, "outer", 1)                                          # 0.5 apart
    assert near_contacts(_NoCrossings(h), [a, c]) == []


def test_a_void_outside_every_outer_loop_is_dropped_when_thin_else_missing():
    """A void must be a hole of a component.  components() gives one in no outer loop the
    component -1; stray_voids drops it when its inscribed disc (at most 4 |area| / perimeter
    across) is below the guarantee of 6 cells, and reports it missing otherwise."""
    from casws.tracing.components import components, stray_voids
    h = 0.01
    outer = _loop((0, 0), 1.0, "outer", -1)
    sliver = _loop((3, 0), 0.02, "void", -1)               # 4 A / P = 0.02 < 0.06
    big = _loop((-3, 0), 0.5, "void", -1)                  # 4 A / P = 0.5
    inner = _loop((0, 0), 0.3, "void", -1)
    loops = [outer, sliver, big, inner]
    components(SimpleNamespace(classification=SimpleNamespace(h=h)), loops)
    assert [lp.component for lp in loops] == [0, -1, -1, 0]
    keep, notes, missing = stray_voids(h, loops)
    assert keep == [outer, big, inner]
    assert len(notes) == 1 and "outside every outer loop near (3.02, 0)" in notes[0] and "dropped" in notes[0]
    assert len(missing) == 1 and "near (-2.5, 0)" in missing[0]
