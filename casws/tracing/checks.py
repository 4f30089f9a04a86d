"""The checks a trace must pass before it is called complete.

* Every crossing of the classification lies near a traced loop (the driver's
  stopping rule, :mod:`.tracer`).
* The lattice: every leaf centre of the classification whose membership is
  known lies inside the traced region exactly when it is a member, unless it
  is within the tolerance of a traced loop (:func:`lattice_mismatches`).  With
  the crossings, this is what makes a missed component, a missed void, a
  skipped slit, a cut-off tip or a loop traced twice visible, down to the
  resolution.
* The traced boundary lies in the band: a point sampled on a segment that lies
  in a certified cell, farther than the tolerance from its border, is off the
  boundary (:func:`segments_off_band`).
* Every loop is a simple polygon and no two loops cross (:func:`crossings`).
* Every traced void is a bounded region of non-members: no certified path of
  non-member cells of the classification joins its interior to the outside
  (:mod:`.pockets`; a pocket traced as a void passes the lattice check).
"""

from __future__ import annotations

import numpy as np

from ..geometry import inside, line_params, segment_ends

from .classify import BAND

__all__ = ["winding_of", "lattice_mismatches", "segments_off_band", "crossings"]


def winding_of(loops, pts) -> np.ndarray:
    """Winding number of the traced loops about each point: outer loops count +1, voids -1
    (their orientation), so members are 1 and the rest 0."""
    pts = np.asarray(pts, float).reshape(-1, 2)
    w = np.zeros(len(pts), dtype=int)
    for lp in loops:
        xy = lp.xy
        if len(xy) < 3:
            continue
        w += np.where(inside(xy, pts), 1 if lp.kind == "outer" else -1, 0)
    return w


def lattice_mismatches(cls, membership, loops, tol) -> np.ndarray:
    """The leaf centres whose membership the traced region contradicts where the contradiction
    is resolved: a member outside the traced region whose disc of radius ``tol`` is in the
    workspace, or a non-member inside it whose disc of radius ``tol`` is outside (the slack
    tests of :class:`~casws.membership.Membership`).  A part of the workspace or of its
    outside narrower than the resolution (a cusp, a neck, a contact) contradicts nothing.

    Returns
    -------
    (n, 2) ndarray
    """
    c = cls.centres()
    w = winding_of(loops, c)
    bad = np.flatnonzero((w == 1) != cls.member)
    if len(bad) == 0:
        return np.zeros((0, 2))
    p = c[bad]
    mem = cls.member[bad]
    sure = np.zeros(len(bad), bool)
    if mem.any():
        sure[mem] = membership.member(p[mem, 0], p[mem, 1], slack=-tol)
    if (~mem).any():
        sure[~mem] = ~membership.member(p[~mem, 0], p[~mem, 1], slack=tol)
    return p[sure]


def segments_off_band(cls, loop, tol):
    """Indices of the loop's segments that leave the band: a point sampled on them (every half
    cell) lies in a certified cell farther than ``tol`` inside it."""
    xy = loop.xy
    n = len(xy)
    if n < 2:
        return []
    a = xy
    b = segment_ends(xy, loop.closed)
    ln = np.hypot(*(b - a).T)
    k = np.maximum(1, np.ceil(ln / (0.5 * cls.h)).astype(int))
    seg = np.repeat(np.arange(n), k)
    t = np.concatenate([(np.arange(m) + 0.5) / m for m in k])
    p = a[seg] + t[:, None] * (b - a)[seg]
    leaf = cls.locate(p)
    ok = leaf >= 0
    cert = np.zeros(len(p), bool)
    cert[ok] = cls.status[leaf[ok]] != BAND
    if not cert.any():
        return []
    # how deep inside its certified cell each such sample lies
    li = leaf[cert]
    s = cls.sides(li)
    c = cls.centres(li)
    depth = 0.5 * s - np.max(np.abs(p[cert] - c), axis=1)
    bad = seg[cert][depth > tol]
    return sorted(set(bad.tolist()))


def crossings(loops):
    """Pairs of crossing segments: ``(i, a, j, b)`` for segment a of loop i and segment b of
    loop j (i == j: the loop crosses itself; neighbouring segments are not pairs)."""
    P, Q, loop, seg, size = [], [], [], [], []
    for i, lp in enumerate(loops):
        xy = lp.xy
        if len(xy) < 3:
            continue
        P.append(xy)
        Q.append(segment_ends(xy, lp.closed))
        loop.append(np.full(len(xy), i))
        seg.append(np.arange(len(xy)))
        size.append(np.full(len(xy), len(xy)))
    if not P:
        return []
    P, Q = np.vstack(P), np.vstack(Q)
    loop, seg, size = np.concatenate(loop), np.concatenate(seg), np.concatenate(size)
    lo, hi = np.minimum(P, Q), np.maximum(P, Q)
    # sweep in x: only segments whose x ranges overlap are compared, all such pairs at once
    order = np.argsort(lo[:, 0], kind="stable")
    n = len(order)
    end = np.searchsorted(lo[order, 0], hi[order, 0], side="right")
    cnt = np.maximum(end - np.arange(n) - 1, 0)
    out = []
    for k0 in range(0, n, 256):                  # blocks of segments bound the pairs' memory
        c = cnt[k0:k0 + 256]
        first = np.repeat(np.arange(k0, k0 + len(c)), c)
        second = first + 1 + np.arange(c.sum()) - np.repeat(np.cumsum(c) - c, c)
        ia, ib = order[first], order[second]
        near = (lo[ib, 1] <= hi[ia, 1]) & (hi[ib, 1] >= lo[ia, 1])
        ia, ib = ia[near], ib[near]
        hit = _proper_cross_many(P[ia], Q[ia], P[ib], Q[ib])
        ia, ib = ia[hit], ib[hit]
        gap = np.abs(seg[ia] - seg[ib])
        keep = (loop[ia] != loop[ib]) | ((gap > 1) & (gap != size[ia] - 1))
        for a, b in zip(ia[keep].tolist(), ib[keep].tolist()):
            x, y = (int(loop[a]), int(seg[a])), (int(loop[b]), int(seg[b]))
            out.append(x + y if x <= y else y + x)
    return out


def _proper_cross_many(p1, p2, q1, q2) -> np.ndarray:
    """Whether segment p1p2 crosses each segment q1[k]q2[k] at interior points of both."""
    den, t, s = line_params(p1, p2 - p1, q1, q2 - q1)
    eps = 1e-9
    return (np.abs(den) > 1e-300) & (t > eps) & (t < 1 - eps) & (s > eps) & (s < 1 - eps)
