"""Projection-intersection (P-I) points (4.2.6): jumping out to the true boundary past one,
tracing back to the crossing, and placing it by the least squares of
:func:`~casws.problems.pi_point_problem`; interior points left by a change of path are pruned.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import dist_to_polyline, unit
from ..problems import pi_point_problem
from .state import _Pt


class PiPointsMixin:
    """P-I points: a part of :class:`~casws.tracing.tracer.Tracer` (its state is the tracer's)."""

    def _jump(self, pts, new: _Pt, direction, phi_sign):
        """After a P-I point: jump out to the true boundary, trace back, intersect.

        Returns the new list of points (old branch up to the P-I point, the
        P-I point, the new branch up to the jump point), or None.
        """
        s = unit(new.s1)
        b0 = self._outwards(_Pt(new.u, new.w, new.active, s), s)   # problem (i) out to the boundary
        if b0 is None:
            return None
        u2 = b0.u
        old = [p.u for p in pts] + [new.u]
        self.log(f"  P-I point near ({new.u[0]:.4g}, {new.u[1]:.4g}); new branch from ({u2[0]:.4g}, {u2[1]:.4g})")
        nmax = int(3 * np.hypot(*(u2 - pts[-1].u)) / self.l) + 60
        back, _, hit = self.chord_loop(b0, -direction, phi_sign, stop=old, max_steps=nmax)
        if hit is None:
            self.missing.append(f"P-I point near ({new.u[0]:.4g}, {new.u[1]:.4g}) not resolved")
            return pts + [b0]
        j, xpt = hit
        j = min(j, len(pts) - 1)
        xpt, wpi = self._refine_pi(np.asarray(xpt, float), pts[j], back[-1])
        act = tuple(sorted(set(pts[j].active) | set(back[-1].active)))
        pi_pt = _Pt(xpt, wpi, act, pts[j].s1, pi=True)
        # The backward branch reversed; outward vectors stay outward in either direction.
        return pts[:j + 1] + [pi_pt] + list(reversed(back))

    def _pi_behind(self, pts, new: _Pt):
        """After a path switch onto ``new``: the P-I point where the last point's path crosses
        new's, by :func:`~casws.problems.pi_point_problem`.  Points past it (inside the
        workspace) are dropped and the P-I point is appended; ``pts`` unchanged if none."""
        cur = pts[-1]
        need = self.m.dof - 1
        if not self.m.has_w or len(cur.active) < need or len(new.active) < need:
            return pts
        sol = self._pi_solve(cur, new)
        if sol is None:
            return pts
        u, w1, _ = sol
        # the segment of the path (the last few chords, or cur -> new) nearest the P-I point
        poly = [p.u for p in pts[-4:]] + [new.u]
        d = [float(dist_to_polyline(u[None], np.array(poly[j:j + 2]), closed=False)[0])
             for j in range(len(poly) - 1)]
        j = int(np.argmin(d))
        if d[j] > 0.25 * self.l:
            return pts
        keep = len(pts) - (len(poly) - 2) + j             # points up to the segment's start
        act = tuple(sorted(set(cur.active) | set(new.active)))
        return pts[:keep] + [_Pt(u, w1, act, pts[keep - 1].s1, pi=True)]

    def _prune_interior(self, pts):
        """Drop points a trace left inside the workspace where it changed paths, and put the
        P-I point (4.2.6) of the two paths in their place.

        A path followed past its crossing with another (a P-I point) runs inside the
        workspace; where the trace then moves onto the other path, the orientation jumps.
        Near every such jump (within four points), a point is interior when a ring of
        radius 1e-3 l about it is reachable all round.  Points on the boundary always
        have unreachable points that close.  Bifurcation and P-I points are kept.
        """
        n = len(pts)
        if not self.m.has_w or n < 6:
            return pts
        jumps = [i for i in range(n) if abs(math.remainder(pts[(i + 1) % n].w - pts[i].w, 2 * math.pi)) > 0.3]
        cand = sorted({(i + k) % n for i in jumps for k in range(-3, 5)})
        ang = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        ring = 1e-3 * self.l * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        interior = set()
        for i in cand:
            p = pts[i]
            if p.pi or p.bif:
                continue
            if all(self.reachable(p.u + d, p.w)[0] for d in ring):
                interior.add(i)
        if not interior or len(interior) > n // 3:
            return pts
        self.log(f"  {len(interior)} interior points past a change of path dropped")
        out = []
        for i in range(n):
            if i in interior:
                continue
            out.append(pts[i])
            j = (i + 1) % n
            if j not in interior:
                continue
            while j in interior:
                j = (j + 1) % n
            a, b = pts[i], pts[j]
            sol = self._pi_solve(a, b) if min(len(a.active), len(b.active)) >= self.m.dof - 1 else None
            if sol is not None and float(dist_to_polyline(sol[0][None], np.array([a.u, b.u]), closed=False)[0]) \
                    <= self.l:
                act = tuple(sorted(set(a.active) | set(b.active)))
                out.append(_Pt(sol[0], sol[1], act, unit(a.s1 + b.s1), pi=True))
        return out

    def _refine_pi(self, xpt, a: _Pt, b: _Pt):
        """The P-I point from the crossing of two chord polylines, refined by the least
        squares of :func:`~casws.problems.pi_point_problem` when both branches are
        curves of two active constraints; returns (u, phi on the old branch)."""
        need = self.m.dof - 1
        if self.m.has_w and len(a.active) >= need and len(b.active) >= need:
            pp = pi_point_problem(self.m, tuple(a.active[:need]), tuple(b.active[:need]))
            x0 = np.concatenate([xpt / self.L, [a.w, b.w]])
            r = self.solve(pp, x0, pp.pack(), "pi_point")
            u = pp.decode_u(r.x)
            if r.success and r.f < 1e-14 and np.hypot(*(u - xpt)) < 2 * self.l:
                return u, float(r.x[2])
        ok, w = self.reachable(xpt, a.w)
        return xpt, (w if ok else a.w)

    def _pi_solve(self, a: _Pt, b: _Pt):
        """The P-I point of a's and b's paths by :func:`~casws.problems.pi_point_problem`, from
        their midpoint: (u, phi on a's path, phi on b's), or None (no crossing, one configuration
        or infeasible)."""
        need = self.m.dof - 1
        pp = pi_point_problem(self.m, tuple(a.active[:need]), tuple(b.active[:need]))
        r = self.solve(pp, np.concatenate([0.5 * (a.u + b.u) / self.L, [a.w, b.w]]), pp.pack(), "pi_point")
        if not r.success or r.f > 1e-14:
            return None
        u = pp.decode_u(r.x)
        w1, w2 = float(r.x[2]), float(r.x[3])
        if abs(math.remainder(w1 - w2, 2 * math.pi)) < 1e-3:
            return None                                   # one configuration: not a P-I point
        if min(self.min_margins(np.vstack([u, u]), [w1, w2])) < -1e-7:
            return None
        return u, w1, w2

    def _pi_between(self, a: _Pt, b: _Pt, prev, nxt):
        sol = self._pi_solve(a, b)
        if sol is None:
            return None
        u, w1, _ = sol
        if not self._between(u, a.u, b.u, prev, nxt):
            return None
        return _Pt(u, w1, tuple(sorted(set(a.active) | set(b.active))), unit(a.s1 + b.s1), pi=True)
