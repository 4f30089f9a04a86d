"""The global classification: a quadtree of cells certified inside, outside, or on the boundary.

The box of the legs' reach is cut into square cells.  A cell of half-diagonal r
is certified *outside* when its centre fails the membership test widened by
r, and *inside* when its centre passes the test narrowed by r
(:class:`casws.membership.Membership`, slack); every other cell is cut into
four, down to the finest side h.  The finest undecided cells form a band about
the boundary; their centres get the exact membership test.

The cells' centres, together with their known membership, are the *lattice*
against which a trace is checked (:mod:`casws.tracing.checks`), and the pairs
of neighbouring finest centres of different membership are the *crossings*:
the boundary passes between them, so every crossing must lie near a traced
loop, and a crossing far from every traced loop seeds a new one.

Guarantee.  Every component and every void that contains a disc of diameter
4 h holds a lattice point farther than h from its boundary (a disc of
diameter 4 h contains a finest cell at least h from the boundary, and that
cell is inside or outside a certified cell, or its centre is a finest
lattice point).  A trace that passes the checks therefore has traced it.
h is ``resolution`` times the extent of the cells not certified outside
(an upper bound of the workspace's diameter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Classification", "classify", "OUT", "IN", "BAND"]

OUT, IN, BAND = 0, 1, 2


@dataclass(frozen=True)
class Classification:
    """The leaves of the quadtree and what is known of them.

    Attributes
    ----------
    x0, y0 : float
        Low corner of the level-0 grid.
    s0 : float
        Side of a level-0 cell.
    depth : int
        Level of the finest cells; their side is ``h = s0 / 2**depth``.
    level, ix, iy : ndarray of int
        Per leaf: its level and integer coordinates at that level.
    status : ndarray of int
        ``IN``, ``OUT`` or ``BAND`` (an undecided finest cell).
    member : ndarray of bool
        Exact membership of each leaf's centre.
    evaluations : int
        Membership evaluations spent.
    resolved : bool
        False when the evaluation budget stopped the refinement above ``depth``
        (then some BAND leaves are coarser than h).
    extent : (xmin, xmax, ymin, ymax)
        The box of the leaves not certified outside (empty: NaN).
    """

    x0: float
    y0: float
    s0: float
    depth: int
    level: np.ndarray
    ix: np.ndarray
    iy: np.ndarray
    status: np.ndarray
    member: np.ndarray
    evaluations: int
    resolved: bool
    extent: tuple

    @property
    def h(self) -> float:
        """Side of the finest cells."""
        return self.s0 / 2 ** self.depth

    @property
    def diameter(self) -> float:
        """Diagonal of :attr:`extent` (0 when nothing is left)."""
        x0, x1, y0, y1 = self.extent
        return 0.0 if not np.isfinite(x0) else float(math.hypot(x1 - x0, y1 - y0))

    @property
    def empty(self) -> bool:
        """True when every cell is certified outside: the workspace is empty, proven."""
        return bool(np.all(self.status == OUT))

    def sides(self, idx=None) -> np.ndarray:
        """Side of each leaf (or of the leaves ``idx``)."""
        lv = self.level if idx is None else self.level[idx]
        return self.s0 / 2.0 ** lv

    def centres(self, idx=None) -> np.ndarray:
        """Centres (n, 2) of the leaves (or of the leaves ``idx``)."""
        sl = slice(None) if idx is None else idx
        s = self.sides(idx)
        return np.column_stack([self.x0 + (self.ix[sl] + 0.5) * s, self.y0 + (self.iy[sl] + 0.5) * s])

    def locate(self, pts) -> np.ndarray:
        """Index of the leaf holding each point, -1 outside the level-0 grid."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        out = np.full(len(pts), -1, dtype=np.int64)
        keys = self._keys
        for lv in range(self.depth + 1):
            s = self.s0 / 2.0 ** lv
            i = np.floor((pts[:, 0] - self.x0) / s).astype(np.int64)
            j = np.floor((pts[:, 1] - self.y0) / s).astype(np.int64)
            key = _key(lv, i, j)
            k, kk = keys[lv]
            if len(k) == 0:
                continue
            pos = np.clip(np.searchsorted(k, key), 0, len(k) - 1)
            hit = (k[pos] == key) & (out < 0)
            out[hit] = kk[pos[hit]]
        return out

    @property
    def _keys(self):
        # sorted leaf keys per level, built once (frozen dataclass: cached in __dict__)
        cache = self.__dict__.get("_key_cache")
        if cache is None:
            cache = []
            for lv in range(self.depth + 1):
                sel = np.flatnonzero(self.level == lv)
                key = _key(lv, self.ix[sel], self.iy[sel])
                order = np.argsort(key)
                cache.append((key[order], sel[order]))
            object.__setattr__(self, "_key_cache", cache)
        return cache

    def membership_at(self, pts) -> np.ndarray:
        """Known membership at points that are leaf centres or inside certified leaves:
        1 member, 0 not, -1 unknown (a point of a band leaf other than its centre, or
        outside the grid)."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        leaf = self.locate(pts)
        out = np.full(len(pts), -1, dtype=np.int8)
        ok = leaf >= 0
        st = self.status[leaf[ok]]
        val = np.where(st == IN, 1, np.where(st == OUT, 0, -1)).astype(np.int8)
        band = st == BAND
        if band.any():
            li = leaf[ok][band]
            c = self.centres(li)
            at_c = np.all(np.abs(pts[ok][band] - c) <= 1e-9 * self.h, axis=1)
            val[band] = np.where(at_c, self.member[li].astype(np.int8), -1)
        out[ok] = val
        return out

    def crossings(self):
        """Pairs of neighbouring finest lattice points of different membership.

        Returns
        -------
        (inside, outside) : two (n, 2) arrays
            The member end and the other end of each pair (h apart); the boundary
            passes between them.
        """
        band = np.flatnonzero((self.status == BAND) & (self.level == self.depth))
        if len(band) == 0:
            return np.zeros((0, 2)), np.zeros((0, 2))
        c = self.centres(band)
        mine = self.member[band]
        h = self.h
        ins, outs = [], []
        for d in ((h, 0.0), (0.0, h)):          # each unordered pair once: right and up neighbours
            nb = c + np.array(d)
            m = self.membership_at(nb)
            # a neighbour centre in a coarser band leaf is unknown: not a finest pair
            diff = (m >= 0) & (m != mine.astype(np.int8))
            a, b = c[diff], nb[diff]
            am = mine[diff]
            ins.append(np.where(am[:, None], a, b))
            outs.append(np.where(am[:, None], b, a))
        # a band centre next to a certified cell on the left or below: its pair is found from
        # the certified side only as seen from the band centre (left and down too)
        for d in ((-h, 0.0), (0.0, -h)):
            nb = c + np.array(d)
            leaf = self.locate(nb)
            cert = (leaf >= 0) & (self.status[np.maximum(leaf, 0)] != BAND)
            m = self.membership_at(nb)
            diff = cert & (m >= 0) & (m != mine.astype(np.int8))
            a, b = c[diff], nb[diff]
            am = mine[diff]
            ins.append(np.where(am[:, None], a, b))
            outs.append(np.where(am[:, None], b, a))
        return np.vstack(ins), np.vstack(outs)


def _add(leaves, lv, ix, iy, status, member):
    n = len(ix)
    leaves["level"].append(np.full(n, lv))
    leaves["ix"].append(ix)
    leaves["iy"].append(iy)
    leaves["status"].append(np.full(n, status))
    leaves["member"].append(np.broadcast_to(np.asarray(member, bool), (n,)).copy())


def _key(lv, i, j):
    return (np.int64(lv) << np.int64(58)) | (np.asarray(i, np.int64) << np.int64(29)) | np.asarray(j, np.int64)


def classify(membership, box, resolution=1.25e-3, coarse=32, budget=400_000) -> Classification:
    """Build the classification of ``membership`` over ``box``.

    Parameters
    ----------
    membership : casws.membership.Membership
    box : (xmin, xmax, ymin, ymax)
        A box that holds the workspace (the legs' reach, :func:`casws.grid.default_bbox`).
    resolution : float
        The finest side h as a fraction of the extent of the cells not certified outside.
    coarse : int
        Level-0 cells along the longer side of the box.
    budget : int
        Most membership evaluations; past it the refinement stops (``resolved`` False).

    Returns
    -------
    Classification
    """
    box = _extent(membership, box, coarse)
    evals = coarse * coarse
    if box is None:                           # every cell of the reach certified outside: empty, proven
        return Classification(x0=0.0, y0=0.0, s0=1.0, depth=0, level=np.zeros(0, np.int64),
                              ix=np.zeros(0, np.int64), iy=np.zeros(0, np.int64), status=np.zeros(0, np.int8),
                              member=np.zeros(0, bool), evaluations=evals, resolved=True,
                              extent=(math.nan,) * 4)
    xmin, xmax, ymin, ymax = box
    w, hgt = xmax - xmin, ymax - ymin
    # the finest side h = resolution x the box's diagonal, exactly: s0 = h 2^depth
    h = resolution * math.hypot(w, hgt)
    depth = max(1, math.ceil(math.log2(max(w, hgt) / coarse / h)))
    s0 = h * 2 ** depth
    nx, ny = max(1, math.ceil(w / s0)), max(1, math.ceil(hgt / s0))
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny))
    ix, iy = ix.ravel().astype(np.int64), iy.ravel().astype(np.int64)
    leaves = {"level": [], "ix": [], "iy": [], "status": [], "member": []}
    resolved = True
    lv = 0
    ext = [np.inf, -np.inf, np.inf, -np.inf]
    while len(ix):
        s = s0 / 2.0 ** lv
        cx, cy = xmin + (ix + 0.5) * s, ymin + (iy + 0.5) * s
        if lv >= depth or evals + 3 * len(ix) > budget:
            # The finest level (or the budget's): only the exact test of the centres, which is
            # all the lattice needs; every such cell is a band cell.
            resolved = lv >= depth
            m = membership.member(cx, cy)
            evals += len(ix)
            _add(leaves, lv, ix, iy, BAND, m)
            break
        r = s / math.sqrt(2.0)
        out = ~membership.member(cx, cy, slack=r)
        rest = np.flatnonzero(~out)
        inn = np.zeros(len(ix), bool)
        inn[rest] = membership.member(cx[rest], cy[rest], slack=-r)
        evals += len(ix) + len(rest)
        if rest.size:
            ext = [min(ext[0], float(cx[rest].min() - s / 2)), max(ext[1], float(cx[rest].max() + s / 2)),
                   min(ext[2], float(cy[rest].min() - s / 2)), max(ext[3], float(cy[rest].max() + s / 2))]
        _add(leaves, lv, ix[out], iy[out], OUT, False)
        _add(leaves, lv, ix[inn], iy[inn], IN, True)
        u = np.flatnonzero(~out & ~inn)
        ix = (2 * ix[u][:, None] + np.array([0, 1, 0, 1])[None, :]).ravel()
        iy = (2 * iy[u][:, None] + np.array([0, 0, 1, 1])[None, :]).ravel()
        lv += 1
    depth_final = lv
    cat = {k: np.concatenate(v) if v else np.zeros(0) for k, v in leaves.items()}
    return Classification(x0=xmin, y0=ymin, s0=s0, depth=int(depth_final), level=cat["level"].astype(np.int64),
                          ix=cat["ix"].astype(np.int64), iy=cat["iy"].astype(np.int64),
                          status=cat["status"].astype(np.int8), member=cat["member"].astype(bool),
                          evaluations=int(evals), resolved=resolved,
                          extent=tuple(float(v) for v in ext) if np.isfinite(ext[0]) else (math.nan,) * 4)


def _extent(membership, box, n):
    """The box of the cells of an n x n grid over ``box`` not certified outside, widened by a
    cell; None when every cell is certified outside."""
    xmin, xmax, ymin, ymax = map(float, box)
    sx, sy = (xmax - xmin) / n, (ymax - ymin) / n
    cx, cy = np.meshgrid(xmin + (np.arange(n) + 0.5) * sx, ymin + (np.arange(n) + 0.5) * sy)
    keep = membership.member(cx, cy, slack=0.5 * math.hypot(sx, sy))
    if not keep.any():
        return None
    xs, ys = cx[keep], cy[keep]
    return (float(xs.min() - 1.5 * sx), float(xs.max() + 1.5 * sx), float(ys.min() - 1.5 * sy),
            float(ys.max() + 1.5 * sy))
