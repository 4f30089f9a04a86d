"""Voids verified against the classification: a traced void must be a bounded region of non-members.

The lattice check (:mod:`.checks`) compares memberships point by point, so it
cannot see a pocket of the outside traced as a void: where the outer loop and
the void's loop both cut across the slit that joins the pocket to the outside,
every point between the two chords lies within the tolerance of the boundary,
and every point on either side is on the right side.  The topology is decided
by connectivity instead.

The leaves of the classification that are non-members (certified outside, or
band leaves whose centre is not a member) are joined across their shared edges
(4-connected: a diagonal contact joins nothing).  A traced void whose interior
(leaf centres inside its loop, on no traced loop's side of the resolution)
holds a leaf joined to the unbounded outside (the leaves on the border of the
classification's grid) is *open*.  Adjacent band centres that are both
non-members may lie on either side of a member wall thinner than a cell, so
the path of leaf centres is certified by the exact membership before a void is
called open: every piece of it must lie in a disc certified outside (the slack
test of :class:`~casws.membership.Membership`).  A piece that holds a member
cuts that edge of the graph, and another path is sought.  A void that the graph
joins to the outside but no certified path leaves (after :data:`MAX_PATHS`
tries) is undecided at the resolution: a limitation of the result.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..geometry import dist_to_polyline, inside, line_params, segment_ends
from .checks import winding_of
from .classify import BAND, OUT

__all__ = ["Opening", "open_voids", "open_messages", "nonmember_graph", "certified_outside"]

#: Paths tried per void: each failed certification cuts one edge of the graph.
MAX_PATHS = 12

#: The certification halves a piece of a path down to this fraction of a cell, then gives up.
CERTIFY_FLOOR = 2.0 ** -16


@dataclass
class Opening:
    """A traced void joined to the outside.

    Attributes
    ----------
    void : int
        Index of the void in the loops.
    inside : ndarray (2,)
        A non-member in the void's interior.
    path : ndarray (k, 2) or None
        A path from ``inside`` to the unbounded outside, certified to hold no member; None
        when the graph joins the void to the outside but no path could be certified.
    mouth : ndarray (2,)
        Where the path leaves the region the loops trace as the workspace's, or leaves the
        void, the first (the slit).
    crossed : list of (int, int)
        (loop index, segment index) of each traced segment the path crosses, in order.
    """

    void: int
    inside: np.ndarray
    path: np.ndarray | None
    mouth: np.ndarray
    crossed: list

    @property
    def certified(self) -> bool:
        """Whether a path of non-members to the outside is certified (else: undecided)."""
        return self.path is not None


def nonmember_graph(cls):
    """The leaves that are non-members, their 4-adjacency, and those on the grid's border.

    Each leaf looks across the middle of each of its edges, half a finest cell beyond it:
    the leaf found there is a neighbour.  A neighbour at least as large is found this way;
    a smaller one finds the leaf from its own side (its edge lies within the larger leaf's),
    so every pair of leaves sharing an edge is found once or twice.

    Returns
    -------
    free : ndarray of bool
        Per leaf, whether it is a non-member (OUT, or a band leaf whose centre is not a member).
    nbrs : list of sets
        Per leaf, its non-member neighbours (empty for members).
    border : ndarray of bool
        Non-member leaves that touch the border of the grid: the unbounded outside.
    """
    n = len(cls.status)
    free = (cls.status == OUT) | ((cls.status == BAND) & ~cls.member)
    c = cls.centres()
    reach = 0.5 * cls.sides() + 0.5 * cls.h
    nbrs = [set() for _ in range(n)]
    border = np.zeros(n, bool)
    for dx, dy in ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)):
        nb = cls.locate(c + np.column_stack([dx * reach, dy * reach]))
        border |= nb < 0
        ok = np.flatnonzero((nb >= 0) & free)
        ok = ok[free[nb[ok]]]
        for a, b in zip(ok.tolist(), nb[ok].tolist()):
            nbrs[a].add(b)
            nbrs[b].add(a)
    return free, nbrs, border & free


def _bfs(nbrs, sources, cut):
    """Predecessors of a breadth-first search from the ``sources`` (-1: a source, -2: not reached),
    the edges in ``cut`` (frozensets of two leaves) left out."""
    pred = np.full(len(nbrs), -2, dtype=np.int64)
    q = deque()
    for s in sources:
        pred[s] = -1
        q.append(s)
    while q:
        a = q.popleft()
        for b in nbrs[a]:
            if pred[b] == -2 and (not cut or frozenset((a, b)) not in cut):
                pred[b] = a
                q.append(b)
    return pred


def certified_outside(membership, path, h, floor=CERTIFY_FLOOR):
    """Whether every point of the polyline ``path`` is certified a non-member; if not, the index
    of the first segment that holds a member or could not be certified.

    The polyline is cut into pieces no longer than h; a piece whose middle fails the
    membership widened by half its length lies in a disc wholly outside.  Other pieces are
    halved (one slack per length, so each round is one call of the test), down to ``floor``
    cells; a piece whose middle is a member fails at once.

    Returns
    -------
    (ok, k) : (bool, int)
        ``k`` is the failing segment (-1 when ``ok``).
    """
    path = np.asarray(path, float)
    if len(path) < 2:
        return True, -1
    seg = np.diff(path, axis=0)
    ln = np.hypot(seg[:, 0], seg[:, 1])
    m = np.maximum(1, np.ceil(ln / h).astype(int))
    k = np.repeat(np.arange(len(seg)), m)
    t0 = np.concatenate([np.arange(j) / j for j in m])
    a = path[k] + t0[:, None] * seg[k]
    b = a + (1.0 / m[k])[:, None] * seg[k]
    piece = h
    while len(k):
        mid = 0.5 * (a + b)
        half = 0.5 * float(np.hypot(*(b - a).T).max())
        out = ~membership.member(mid[:, 0], mid[:, 1], slack=half * (1.0 + 1e-9) + 1e-15)
        rest = np.flatnonzero(~out)
        if len(rest) == 0:
            return True, -1
        hit = membership.member(mid[rest, 0], mid[rest, 1])
        if hit.any() or piece < floor * h:
            return False, int(k[rest[hit]].min() if hit.any() else k[rest].min())
        a, b, k, mid = a[rest], b[rest], k[rest], mid[rest]
        a, b, k = np.vstack([a, mid]), np.vstack([mid, b]), np.concatenate([k, k])
        piece *= 0.5
    return True, -1


def open_voids(ctx, loops):
    """The traced voids (closed loops of kind ``"void"``) that the classification joins to the
    outside by a certified path of non-members: a list of :class:`Opening`.

    A void's interior is the non-member leaves whose centres lie inside its loop, traced
    as non-members (winding 0), and farther than two cells from every traced loop, so that
    a leaf near the boundary, which a chord may put on either side, decides nothing.
    """
    cls = ctx.classification
    voids = [i for i, lp in enumerate(loops) if lp.kind == "void" and lp.closed and len(lp.points) >= 3]
    if not voids or cls is None or len(cls.status) == 0:
        return []
    free, nbrs, border = nonmember_graph(cls)
    sources = np.flatnonzero(border)
    if len(sources) == 0:
        return []
    c = cls.centres()
    cand = np.flatnonzero(free)
    cand = cand[winding_of(loops, c[cand]) == 0]
    drawn = [lp for lp in loops if len(lp.points) >= 2]
    out = []
    for i in voids:
        within = cand[inside(loops[i].xy, c[cand])] if len(cand) else cand
        if len(within):
            d = np.min([dist_to_polyline(c[within], lp.xy, closed=lp.closed, cap=2.0 * cls.h) for lp in drawn], axis=0)
            within = within[d > 2.0 * cls.h]
        if len(within) == 0:
            continue
        path, start = _certified_path(ctx, nbrs, sources, within, c)
        if start < 0:
            continue                         # the graph does not join it to the outside: bounded
        if path is None:
            out.append(Opening(void=i, inside=c[start].copy(), path=None, mouth=c[start].copy(), crossed=[]))
            continue
        crossed = _crossed(loops, path)
        out.append(Opening(void=i, inside=c[start].copy(), path=path, mouth=_mouth(loops, i, path, crossed),
                           crossed=crossed))
    return out


def _certified_path(ctx, nbrs, sources, inside, c):
    """(points, first leaf) of a certified path from a leaf of ``inside`` to the outside;
    (None, leaf) when the graph joins them but no path is certified, (None, -1) when it does not."""
    cut = set()
    mem = ctx.membership
    h = ctx.classification.h
    first = -1
    for _ in range(MAX_PATHS):
        pred = _bfs(nbrs, sources, cut)
        reached = inside[pred[inside] != -2]
        if len(reached) == 0:
            return None, first
        start = int(reached[0])
        first = start if first < 0 else first
        chain = [start]
        while pred[chain[-1]] >= 0:
            chain.append(int(pred[chain[-1]]))
        ok, k = certified_outside(mem, c[chain], h)
        if ok:
            return c[chain], start
        cut.add(frozenset((chain[k], chain[k + 1])))
    return None, first


def _crossed(loops, path):
    """(loop, segment) of each traced segment the polyline ``path`` crosses, in the path's order."""
    hits = []
    for s in range(len(path) - 1):
        p, q = path[s], path[s + 1]
        found = []
        for i, lp in enumerate(loops):
            xy = lp.xy
            if len(xy) < 2:
                continue
            e = segment_ends(xy, lp.closed)
            den, t, u = line_params(p, q - p, xy, e - xy)
            j = np.flatnonzero((np.abs(den) > 1e-300) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1))
            found += [(float(t[jj]), i, int(jj)) for jj in j]
        hits += [(i, j) for _, i, j in sorted(found)]
    return hits


def _mouth(loops, void, path, crossed):
    """The point of the path where it first crosses a traced segment other than the void's own
    (the chord of the outer loop across the slit); the path's first point outside the void
    when it crosses none."""
    for i, j in crossed:
        if i != void:
            xy = loops[i].xy
            return 0.5 * (xy[j] + xy[(j + 1) % len(xy)])
    within = inside(loops[void].xy, path)
    k = int(np.argmin(within)) if not within.all() else len(path) - 1
    return path[k].copy()


def open_messages(ctx, loops):
    """(missing, limitations) messages of the open voids (:func:`open_voids`).  A certified one
    is no void but a pocket of the outside, which the outer loop must enter through the slit:
    missing.  An undecided one is a limitation."""
    msgs, notes = [], []
    for op in open_voids(ctx, loops):
        (x, y), (mx, my) = op.inside, op.mouth
        if not op.certified:
            notes.append(f"the void traced round ({x:.6g}, {y:.6g}) may be joined to the outside: the "
                         f"classification's non-member cells join it, through a gap or a wall narrower than a "
                         f"cell, but no path of non-members could be certified")
            continue
        msgs.append(f"the void traced round ({x:.6g}, {y:.6g}) is no void: a path of non-members that the "
                    f"classification certifies joins it to the outside through a slit near ({mx:.6g}, {my:.6g}), "
                    f"which the outer loop does not enter")
    return msgs, notes
