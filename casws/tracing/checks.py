"""Checks of traced loops: segments that do not follow the boundary, self-crossings, overlapping
components, and feasible samples that no traced component covers.
"""

from __future__ import annotations

import numpy as np

from ..geometry import crosses, dist_to_polyline, segment_distances, winding


class ChecksMixin:
    """Checks of traced loops: a part of :class:`~casws.tracing.tracer.Tracer` (its state is the tracer's)."""

    def _segment_check(self, ws):
        """Check that each boundary segment of the result follows the boundary.

        Segments shorter than a quarter of the shortest chord used are not
        checked (near corners the inserted bifurcation points make short ones).
        Returns the bad segments as (a, b) pairs.
        """
        bad = []
        for lp in ws.loops:
            if len(lp.xy) < 3 or not lp.closed:
                continue
            phis = [p.phi for p in lp.points] if self.m.has_w else None
            xy = lp.xy
            bad += [(xy[i], xy[(i + 1) % len(xy)]) for i in self._bad_segments(xy, phis, 0.25 * self._lmin)]
        return bad

    def _bad_segments(self, xy, phis, lmin, idx=None):
        """Indices i of the segments xy[i] -> xy[i+1] of a closed loop that do not follow the boundary.

        At the middle of each segment longer than ``lmin`` (only those in
        ``idx``, if given), a point a little inside (left of the segment, a
        quarter of its length) must be reachable and a point as far outside
        must not.  A segment across a missed section (a pocket the trace jumped
        over, a bulge it cut off) fails one of the two tests.
        """
        xy = np.asarray(xy, float)
        n = len(xy)
        a, b = xy, np.roll(xy, -1, axis=0)
        d = b - a
        ln = np.hypot(d[:, 0], d[:, 1])
        sel = np.flatnonzero(ln > lmin)
        if idx is not None:
            sel = np.intersect1d(sel, np.asarray(idx, int) % n)
        if len(sel) == 0:
            return []
        nrm = np.column_stack([-d[sel, 1], d[sel, 0]]) / ln[sel, None]     # left normal: inside
        mid = 0.5 * (a[sel] + b[sel])
        off = 0.25 * ln[sel, None]
        inner, _ = self.best_phi(mid + off * nrm)
        outer, _ = self.best_phi(mid - off * nrm)
        bad = []
        for k in np.flatnonzero((inner < 0) | (outer >= -self._phi_tol())):
            i = sel[k]
            # Refine the doubtful ones with the full orientation search, at a quarter and at
            # a twentieth of the segment: near a corner or in a cusp thinner than a quarter
            # segment one offset may cross the boundary; a missed section fails both.
            hint = None
            if phis is not None:
                pa, pb = phis[i], phis[(i + 1) % n]
                hint = [pa, pb, 0.5 * (pa + pb)]        # the orientations at the ends
            # lazily: the first reachable point inside, the first unreachable one outside decide
            inside = any(self.reachable(mid[k] + f * ln[i] * nrm[k], hint)[0] for f in (0.25, 0.05, 0.01))
            if not inside or all(self.reachable(mid[k] - f * ln[i] * nrm[k], hint)[0] for f in (0.25, 0.05)):
                # A loop that passes through a pinch (two parts of the workspace touching at
                # a point, e.g. tangent leg circles) runs by this segment a second time there.
                others = np.delete(np.arange(n), [(i - 1) % n, i, (i + 1) % n])
                if len(others) and segment_distances(mid[k], a[others], b[others]).min() <= 0.1 * ln[i]:
                    continue
                bad.append(int(i))
        return bad

    #: Largest distance, as a fraction of the loop's extent, by which the boundary may stray
    #: from the middle of a traced segment (issue 4 allows 1% of the diameter anywhere).
    RAY_TOL = 1e-3

    def _coarse_segments(self, xy, phis, idx):
        """Indices i in ``idx`` of segments xy[i] -> xy[i+1] whose middle is farther than
        ``RAY_TOL`` of the extent from the boundary: the point that far inside (left) is not
        reachable, or the point that far outside is.  Only segments longer than four times
        that distance are tested (shorter ones cannot stray farther than the check of
        :meth:`_bad_segments` allows)."""
        idx = np.asarray(idx, int)
        if len(idx) == 0:
            return []
        tol = self.RAY_TOL * float(np.max(np.ptp(xy, axis=0)))
        d = np.roll(xy, -1, axis=0)[idx] - xy[idx]
        ln = np.hypot(d[:, 0], d[:, 1])
        keep = ln > 4.0 * tol
        idx, d, ln = idx[keep], d[keep], ln[keep]
        if len(idx) == 0:
            return []
        nrm = np.column_stack([-d[:, 1], d[:, 0]]) / ln[:, None]          # left normal: inside
        mid = xy[idx] + 0.5 * d
        inner, _ = self.best_phi(mid + tol * nrm)
        outer, _ = self.best_phi(mid - tol * nrm)
        bad = []
        for k in np.flatnonzero((inner < 0) | (outer >= -self._phi_tol())):
            hint = None if phis is None else [phis[idx[k]], phis[(idx[k] + 1) % len(xy)]]
            if not self.reachable(mid[k] + tol * nrm[k], hint)[0] or self.reachable(mid[k] - tol * nrm[k], hint)[0]:
                bad.append(int(idx[k]))
        return bad

    @staticmethod
    def _self_crossing(xy, idx):
        """True if a segment xy[i] -> xy[i+1] (i in idx) of a closed loop crosses a
        non-adjacent segment of the loop."""
        n = len(xy)
        a, b = xy, np.roll(xy, -1, axis=0)
        for i in np.asarray(idx, int) % n:
            j = np.delete(np.arange(n), [(i - 1) % n, i, (i + 1) % n])
            if crosses(a[i], b[i], np.stack([a[j], b[j]], axis=1)):
                return True
        return False

    def _overlapping(self, ws):
        """Pairs of components whose outer loops overlap: a point of one lies inside the other,
        farther than a tenth of a chord from its boundary.  Components are disjoint (2.7), so
        the areas of overlapping loops would be counted twice."""
        outer = [lp for lp in ws.loops if lp.kind == "outer" and len(lp.points) >= 3]
        pairs = []
        for a in outer:
            for b in outer:
                if a.component >= b.component:
                    continue
                for p, q in ((a, b), (b, a)):
                    inside = winding(q.xy, p.xy) > 0
                    if inside.any() and (dist_to_polyline(p.xy[inside], q.xy) > 0.1 * self.l).any():
                        pairs.append((a.component, b.component))
                        break
        return pairs

    def _uncovered(self, pts, loops):
        """Indices of points outside every traced region and away from every traced loop."""
        if len(pts) == 0:
            return np.zeros(0, dtype=int)
        w = np.zeros(len(pts), dtype=int)
        near = np.zeros(len(pts), dtype=bool)
        for _, _, lp, closed in loops:
            xy = np.array([p.u for p in lp])
            w += winding(xy, pts)
            near |= dist_to_polyline(pts, xy) < max(self.l, 0.5 * self.sample_spacing)
        return np.flatnonzero((w <= 0) & ~near)
