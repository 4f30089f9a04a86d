"""The chord method (4.2.9): problem (b) step by step round a boundary, until closure (4.11)."""

from __future__ import annotations

import math

import numpy as np

from ..geometry import line_params, rotate, unit
from .state import _Pt


class ChordMixin:
    """The chord method: a part of :class:`~casws.tracing.tracer.Tracer` (its state is the tracer's)."""

    def _solve_chord(self, pt: _Pt, x0, direction, phi_sign):
        """One problem (b); with a redundancy modification (5.9), polished with the plain
        omega afterwards so that the reach is not traded against phi.  ``r.f`` is omega."""
        p0 = self.chord.pack(ub=pt.u, s1=pt.s1, l=self.l, direction=direction, phi_sign=0.0)
        if phi_sign:
            p1 = self.chord.pack(ub=pt.u, s1=pt.s1, l=self.l, direction=direction, phi_sign=phi_sign)
            r = self.solve(self.chord, x0, p1, "chord", self._chord_overrides)
            if r.success:
                r2 = self.solve(self.chord, r.x, p0, "chord", self._chord_overrides)
                return r2 if r2.success else r2
            return r
        return self.solve(self.chord, x0, p0, "chord", self._chord_overrides)

    def _point_of(self, pt: _Pt, r, direction):
        u, w = self.uw_of(r.x)
        # (4.10) / (4.13): the new reference vector is perpendicular to s2 and points out.
        s1 = rotate(unit(u - pt.u), -direction * math.pi / 2)
        return _Pt(u, w, self.model_active(r), s1)

    def _arc_check(self, pt: _Pt, omega, direction, k=12):
        """Feasible points on the circle before the found one (omega' < omega)?

        Problem (b) asks for the *first* feasible point counter-clockwise from
        s1, over every orientation; a local solve can stop at a later one (on
        another bifurcation path, e.g. past a P-I point).  Samples of the arc,
        each tried at many orientations, say whether an earlier feasible point
        exists; returns the earliest as (u, phi), or None.
        """
        if omega <= 1e-6:
            return None
        ang = omega * np.arange(1, k) / k
        c, s = np.cos(direction * ang), np.sin(direction * ang)
        d = np.column_stack([c * pt.s1[0] - s * pt.s1[1], s * pt.s1[0] + c * pt.s1[1]])
        pts = pt.u + self.l * d
        best, ph = self.best_phi(pts)
        ok = np.flatnonzero(best >= 0)
        if len(ok) == 0:
            return None
        i = int(ok[0])
        return pts[i], (float(ph[i]) if self.m.has_w else None)

    def chord_step(self, pt: _Pt, direction: float, phi_sign: float):
        """Problem (b) from pt: the next boundary point on the circle of radius l, or None."""
        tangent = rotate(pt.s1, direction * math.pi / 2)
        best = None
        # Start on the circle where the boundary most likely continues (along the previous
        # chord, i.e. perpendicular to s1) with the previous orientation; other starts only
        # when that fails or lands on an unlikely angle.  A ring of further starts reaches
        # the feasible arc past sharp corners.
        starts = [(0.0, 0.0), (0.0, 0.4), (0.0, -0.4)] + [(a, 0.0) for a in
                                                          (0.6, -0.6, 1.2, 1.8, 2.4, 3.0, -2.4, -1.8, -1.2)]
        if pt.w is not None:
            starts += [(a, dp) for a in (0.6, 1.2, 1.8, 2.4) for dp in (0.8, -0.8)]
        for ang, dphi in starts:
            d = rotate(tangent, direction * ang)
            w0 = None if pt.w is None else pt.w + dphi
            r = self._solve_chord(pt, self.x_of(pt.u + self.l * d, w0), direction, phi_sign)
            if r.success:
                if best is None or r.f < best[1] - 1e-9:
                    best = (self._point_of(pt, r, direction), r.f)
                if ang == 0.0 and dphi == 0.0 and 0.05 < r.f < 1.5 * math.pi:
                    break
        if best is None:
            return None
        for _ in range(3):       # the first feasible point over every orientation
            earlier = self._arc_check(pt, best[1], direction)
            if earlier is None:
                break
            r = self._solve_chord(pt, self.x_of(*earlier), direction, phi_sign)
            if not (r.success and r.f < best[1] - 1e-9):
                break
            best = (self._point_of(pt, r, direction), r.f)
            best[0].switched = True
        return best[0]

    def chord_loop(self, start: _Pt, direction=1.0, phi_sign=0.0, stop=None, max_steps=None, end=None):
        """Chord-trace from ``start`` (4.2.9).

        Forward mode (``stop`` None): until closure (4.11) or K_max, handling P-I
        points by :meth:`_jump`; with ``end`` (a point on the boundary ahead), until
        a point within l of it instead of closure (a local re-trace; ``closed``
        then says that ``end`` was reached).  Backward mode: until the segment just
        traced crosses the polyline ``stop``; returns the crossing too.

        Returns
        -------
        (points, closed, crossing)
        """
        pts = [start]
        if max_steps:
            kmax = max_steps
        else:
            # K_max (4.2.9), and at most four times the perimeter of the reach box in chords: a
            # loop longer than that is cycling (e.g. after a P-I jump that missed its branch).
            lo, hi = self.bbox()
            kmax = min(self.opts.k_max, int(8 * float(np.sum(hi - lo)) / self.l) + 100)
        l = self.l
        jumped = False
        for k in range(kmax):
            cur = pts[-1]
            ps = phi_sign if self.redundant(cur.active) else 0.0
            new = self.chord_step(cur, direction, ps)
            if new is None:
                if stop is None:
                    self.missing.append(f"chord step failed near ({cur.u[0]:.4g}, {cur.u[1]:.4g})")
                return pts, False, None
            if stop is not None:
                hit = self._crossing(cur.u, new.u, stop)
                if hit is not None:
                    return pts, False, hit
                pts.append(new)
                continue
            if not self.on_boundary(new.u, new.s1):
                # The path went into the workspace past a P-I point (4.2.6).
                res = self._jump(pts, new, direction, phi_sign)
                if res is None:
                    self.missing.append(f"lost the boundary near ({new.u[0]:.4g}, {new.u[1]:.4g})")
                    return pts, False, None
                pts = res
                jumped = True
                continue
            if new.switched and len(pts) >= 2:
                # The first feasible point lies on another path: the two paths cross at a P-I
                # point (4.2.6) that may lie behind cur, less than the check depth inside.
                pts = self._pi_behind(pts, new)
            if end is not None:
                if float(np.hypot(*(new.u - end))) <= l:
                    # not past the end point, nor so near it that the last chord is a sliver
                    if float(np.dot(new.u - end, end - cur.u)) < 0.0 and np.hypot(*(new.u - end)) > 0.25 * l:
                        pts.append(new)
                    return pts, True, None
            elif len(pts) > 2:
                d0 = float(np.hypot(*(new.u - pts[0].u)))
                d1 = float(np.hypot(*(new.u - pts[1].u)))
                close = (d0 <= l and d1 <= l) or (jumped and d0 <= l)    # termination (4.11)
                close = close or (d0 <= l and self._crossing(cur.u, new.u, [p.u for p in pts[:3]]) is not None)
                if close:
                    # keep the new point only if it is not past the start (an overshoot would
                    # make the closing segment run backwards)
                    if float(np.dot(new.u - pts[0].u, pts[1].u - pts[0].u)) <= 0.0:
                        pts.append(new)
                    return pts, True, None
            pts.append(new)
            if len(pts) % 250 == 0:
                self.log(f"  {len(pts)} boundary points")
        self.missing.append(f"chord trace did not close within K_max = {kmax} steps")
        return pts, False, None

    @staticmethod
    def _crossing(a, b, poly):
        """First crossing of segment ab with the open polyline ``poly``: (j, point) or None."""
        if len(poly) < 2:
            return None
        q = np.asarray(poly, float)
        den, t, s = line_params(a, b - a, q[:-1], q[1:] - q[:-1])
        # segments that meet ab (ends included), ahead of a; the nearest, the first on a tie
        hit = np.flatnonzero(~(np.abs(den) < 1e-300) & (t >= 0.0) & (t <= 1.0) & (s >= 0.0) & (s <= 1.0) & (t > 1e-9))
        if len(hit) == 0:
            return None
        j = int(hit[np.argmin(t[hit])])
        return j, a + t[j] * (b - a)
