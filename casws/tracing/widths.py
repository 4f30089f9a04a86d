"""The local width of the workspace and of its gaps, from the classification's crossings.

A step scans its circle of radius l for the first point where it enters the workspace.  Where
two stretches of the boundary face each other across a gap of non-members narrower than l (a
band between two components, as the one the singularity constraint cuts about a singular curve;
a thin void; a slit), that first point can lie across the gap, and the walk steps over it.  The
classification sees such a place: two of its crossings (pairs of neighbouring cell centres of
different membership) with opposite outward normals, the second outward of the first.  (A part
of the workspace thinner than l, a crescent's tip, is left to :mod:`.thin`: there the far side is
the same loop.)

The trace measures the bands the singularity constraint cuts (:func:`kappa_widths`: crossings
whose non-member end is excluded by kappa.min alone): there the band is the feature a designer
asks for, and a walk that steps across it would join the two aspects.  (The other families'
narrow gaps, walls and slits are left to the fine walks of :mod:`.thin`, tuned on them.)

:func:`widths` measures, at every crossing, the distance to the nearest crossing that faces it
across a gap (outward normals at more than 120 degrees, the second within 45 degrees of the
first's outward normal, at least 1.5 cells away: a crossing of the same stretch does not face
it); the walk (:mod:`.walk`) takes a step's chord at most :data:`FRACTION` of the least width
within its reach, and never below a cell.  Away from such places nothing changes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Widths", "widths", "kappa_widths", "FRACTION"]

#: A step's chord is at most this fraction of the width it spans.
FRACTION = 0.6
#: Two crossings face each other when their normals are more than 120 degrees apart and the
#: second lies within 45 degrees of the first's normal line.
_OPPOSITE, _ALONG = -0.5, 0.7071


@dataclass(frozen=True)
class Widths:
    """Crossing midpoints sorted by x and the width at each (inf where nothing faces it)."""

    mid: np.ndarray
    width: np.ndarray
    h: float
    order: np.ndarray = None        # mid[k] is the crossing order[k] of cls.crossings()

    def of_crossings(self) -> np.ndarray:
        """The widths in the order of the classification's crossings."""
        out = np.empty_like(self.width)
        out[self.order] = self.width
        return out

    def chord(self, u, l) -> float:
        """The chord of a step from u whose own chord is l: at most :data:`FRACTION` of the least
        width within 1.5 l of u, at least one cell (and l where nothing is that narrow)."""
        if len(self.mid) == 0:
            return l
        r = 1.5 * l
        lo, hi = np.searchsorted(self.mid[:, 0], [u[0] - r, u[0] + r])
        if hi <= lo:
            return l
        m, w = self.mid[lo:hi], self.width[lo:hi]
        near = np.abs(m[:, 1] - u[1]) <= r
        if not near.any():
            return l
        d = np.hypot(m[near, 0] - u[0], m[near, 1] - u[1])
        least = float(np.min(np.where(d <= r, w[near], np.inf)))
        return float(min(l, max(FRACTION * least, self.h)))


def kappa_widths(cls, membership, reach):
    """The :class:`Widths` of the bands the singularity constraint cuts: of the crossings whose
    non-member end is a member without kappa.min (``membership.without_kappa()``), or None for a
    model without the constraint."""
    if membership.model.singularity is None:
        return None
    ins, outs = cls.crossings()
    eligible = membership.without_kappa().member(outs[:, 0], outs[:, 1]) if len(outs) else np.zeros(0, bool)
    return widths(cls, reach, eligible)


def widths(cls, reach, eligible=None) -> Widths:
    """The :class:`Widths` of a classification's crossings, up to ``reach`` (farther is inf);
    with ``eligible`` (a mask of the crossings), between those only."""
    ins, outs = cls.crossings()
    h = cls.h
    if eligible is not None:
        keep = np.asarray(eligible, bool)
    if len(ins) == 0:
        return Widths(np.zeros((0, 2)), np.zeros(0), h, np.zeros(0, int))
    mid = 0.5 * (ins + outs)
    n = outs - ins
    n = n / np.maximum(np.hypot(n[:, 0], n[:, 1]), 1e-300)[:, None]
    order = np.argsort(mid[:, 0], kind="stable")
    mid, n = mid[order], n[order]
    ok = np.ones(len(mid), bool) if eligible is None else keep[order]
    width = np.full(len(mid), np.inf)
    x = mid[:, 0]
    for a in range(0, len(mid), 256):
        b = min(len(mid), a + 256)
        lo, hi = np.searchsorted(x, [x[a] - reach, x[b - 1] + reach])
        dx = mid[None, lo:hi, 0] - mid[a:b, None, 0]
        dy = mid[None, lo:hi, 1] - mid[a:b, None, 1]
        d = np.hypot(dx, dy)
        along = dx * n[a:b, None, 0] + dy * n[a:b, None, 1]            # > 0: j lies outward of i
        face = ((n[a:b, None, 0] * n[None, lo:hi, 0] + n[a:b, None, 1] * n[None, lo:hi, 1] < _OPPOSITE)
                & (along >= _ALONG * d) & (d >= 1.5 * h) & (d <= reach) & ok[a:b, None] & ok[None, lo:hi])
        width[a:b] = np.min(np.where(face, d, np.inf), axis=1)
    return Widths(mid, width, h, order)
