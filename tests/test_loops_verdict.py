"""casws.tracing.loops.unexplained_verdict: crossings no loop explains are missing, unless they
are the whole boundary of a feature smaller than the guarantee (then a limitation)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from casws.tracing.loops import unexplained_verdict
from casws.tracing.options import GUARANTEE_CELLS
from casws.tracing.seeds import crossing_groups
from casws.tracing.state import TracePoint, TraceLoop


class _Cr:
    """Crossings at the given midpoints, none explained (what unexplained_verdict reads)."""

    def __init__(self, mid, h):
        self.mid, self.h = np.asarray(mid, float), h
        self.groups = crossing_groups(self.mid, h)

    def unexplained(self, loops):
        return np.ones(len(self.mid), bool)


def _ring(center, radius, n):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)]


def _loop(xy, chord):
    return TraceLoop([TracePoint(u=np.asarray(p, float), w=None, active=(), s1=np.zeros(2)) for p in xy], True, chord)


def test_small_feature_far_from_loops_is_a_limitation_large_one_is_missing():
    h = 0.01
    outer = _loop(_ring((0, 0), 1.0, 400), chord=0.02)
    small = _ring((0.3, 0.2), 1.2 * h, 8)                      # a void of 2.4 h across
    large = _ring((-0.3, -0.2), 0.5 * GUARANTEE_CELLS * h, 60)  # one of 6 h across: not small
    ctx = SimpleNamespace()
    missing, notes = unexplained_verdict(ctx, _Cr(small, h), [outer])
    assert missing == [] and len(notes) == 1 and "smaller than the guarantee" in notes[0]
    missing, notes = unexplained_verdict(ctx, _Cr(large, h), [outer])
    assert len(missing) == 1 and "lie on no traced loop" in missing[0] and notes == []
    # both: the small one is a limitation, the large one still missing
    missing, notes = unexplained_verdict(ctx, _Cr(np.vstack([small, large]), h), [outer])
    assert len(missing) == 1 and len(notes) == 1 and f"{len(large)} boundary crossings" in missing[0]
