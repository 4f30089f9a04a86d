"""Exact scans: the first point along a path where the membership changes.

The chord step scans a circle, the ray step a ray; both hand the bracket
found here to their sub-problem as its start, so that the NLP places the
point the exact membership says comes first, not another local solution.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["first_switch"]


def first_switch(member, path, t0, t1, n, want, refine=(64,), portions=(0.35, 1.0), from_start=False,
                 guess=None):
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
    guess : float, optional
        Where the switch is expected (with ``portions=(1.0,)``, one pass): the pass also
        samples the 16 points about it at the spacing of the first refinement, and a switch
        bracketed there skips that refinement's call.

    Returns
    -------
    (ta, tb) or None
        ``member(path(ta)) != want`` and ``member(path(tb)) == want``, ``tb - ta`` at most
        the first pass's spacing divided by the product of ``refine``; None when there is
        no such switch.
    """
    ts = np.linspace(t0, t1, n + 1)
    if guess is not None:
        return _guessed(member, path, ts, want, refine, from_start, guess)
    vals = np.zeros(0, bool)
    done = 0
    hit = None
    for frac in portions:
        stop = min(n + 1, max(done + 1, int(math.ceil(frac * (n + 1)))))
        v = member(path(ts[done:stop]))
        if from_start and done == 0 and v[0] == want:
            return None
        vals = np.concatenate([vals, v])
        hit = _first_hit(vals, want)
        done = stop
        if hit is not None or done >= n + 1:
            break
    if hit is None:
        return None
    return _refined(member, path, ts[hit - 1], ts[hit], want, refine)


def _first_hit(v, want):
    """The index of the first sample that is ``want`` after one that is not, or None."""
    other = np.flatnonzero(v != want)
    if len(other) == 0:
        return None
    after = np.flatnonzero(v[other[0] + 1:] == want)
    return int(other[0] + 1 + after[0]) if len(after) else None


def _guessed(member, path, ts, want, refine, from_start, guess):
    """:func:`first_switch` in one pass over ``ts`` and the window about ``guess``."""
    fine = (ts[-1] - ts[0]) / (len(ts) - 1) / refine[0] if refine else 0.0
    win = guess + fine * np.arange(-8, 9)
    t = np.union1d(ts, win[(win > ts[0]) & (win < ts[-1])])
    v = member(path(t))
    if from_start and v[0] == want:
        return None
    hit = _first_hit(v, want)
    if hit is None:
        return None
    ta, tb = t[hit - 1], t[hit]
    return _refined(member, path, ta, tb, want, refine[1:] if refine and tb - ta <= 1.000001 * fine else refine)


def _refined(member, path, ta, tb, want, refine):
    """The bracket (ta, tb) of :func:`first_switch` after its refinements."""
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
