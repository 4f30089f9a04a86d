"""Exact scans: the first point along a path where the membership changes.

The chord step scans a circle, the ray step a ray; both hand the bracket
found here to their sub-problem as its start, so that the NLP places the
point the exact membership says comes first, not another local solution.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["first_switch"]


def first_switch(member, path, t0, t1, n, want, refine=(64,), portions=(0.35, 1.0), from_start=False):
    """The first parameter in (t0, t1] where ``member(path(t))`` becomes ``want``, after a sample
    that is not ``want``.

    Parameters
    ----------
    member : callable (m, 2) -> (m,) bool
    path : callable (m,) -> (m, 2)
    t0, t1 : float
    n : int
        Samples of the first pass (t0 included); evaluated in ``portions`` (fractions
        of the range, in order), so that a switch found early costs little.
    want : bool
    refine : tuple of int
        Samples of each refinement of the bracket.
    from_start : bool
        None unless the sample at t0 is not ``want``: the switch sought is the path's first
        one from its start.

    Returns
    -------
    (ta, tb) or None
        ``member(path(ta)) != want`` and ``member(path(tb)) == want``, ``tb - ta`` the
        first pass's spacing divided by the product of ``refine``; None when there is
        no such switch.
    """
    ts = np.linspace(t0, t1, n + 1)
    vals = np.zeros(0, bool)
    done = 0
    seen = False                     # a sample that is not `want` came before
    hit = None
    for frac in portions:
        stop = min(n + 1, max(done + 1, int(math.ceil(frac * (n + 1)))))
        v = member(path(ts[done:stop]))
        if from_start and done == 0 and v[0] == want:
            return None
        vals = np.concatenate([vals, v])
        for k in range(done, stop):
            if vals[k] == want:
                if seen:
                    hit = k
                    break
            else:
                seen = True
        done = stop
        if hit is not None or done >= n + 1:
            break
    if hit is None:
        return None
    ta, tb = ts[hit - 1], ts[hit]
    for m in refine:
        sub = np.linspace(ta, tb, m + 1)[1:-1]
        v = member(path(sub))
        j = np.flatnonzero(v == want)
        if len(j):
            k = int(j[0])
            ta, tb = (sub[k - 1] if k > 0 else ta), sub[k]
        else:
            ta = sub[-1]
    return float(ta), float(tb)
