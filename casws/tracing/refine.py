"""Local refinement: stretches of a loop re-traced with shorter chords (4.2.4), and the tips
of corners that a chord cuts off.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .state import _Pt


class RefineMixin:
    """Local refinement: a part of :class:`~casws.tracing.tracer.Tracer` (its state is the tracer's)."""

    #: Most halvings of the chord length in a local re-trace: down to l / 64.
    REFINE_HALVINGS = 6

    def _refine_loops(self, loops):
        """Re-trace with shorter chords where the chord l is too long for the boundary, in place.

        The thesis notes (4.2.4) that too long a chord misses whole sections of
        the boundary.  Two signs of it are handled locally, by re-tracing the
        stretch between two traced points with the chord halved (l/2, l/4, ...,
        at most ``REFINE_HALVINGS`` times) until the new stretch is acceptable,
        and splicing it in:

        * outer-boundary chords closer to a void than twice their length (a
          slit narrower than a chord, jumped over, makes a part of the outer
          boundary look like a void).  Accepted when the stretch either keeps
          two chords from the void (a true void) or runs once around it (the
          "void" is then dropped); still unresolved at l / 64, it is reported
          missing;
        * a segment that fails the segment check (it jumps over a pocket or
          cuts off a bulge).

        A re-traced stretch is accepted only if it passes the segment check
        and does not cross the rest of its loop.  Bifurcation points are
        inserted (again) on the loops that changed.
        """
        for kind in ("outer", "void"):
            for k in range(len(loops)):
                if k >= len(loops) or loops[k][1] != kind or not loops[k][3] or len(loops[k][2]) < 3:
                    continue
                changed = self._clear_voids(loops, k) if kind == "outer" else False
                comp, knd, pts, closed = loops[k]
                phis = [p.w for p in pts] if self.m.has_w else None
                for i in sorted(self._bad_segments(np.array([p.u for p in pts]), phis, 0.25 * self.l), reverse=True):
                    res = self._retrace(pts, i, i + 1)
                    if res is not None:
                        pts, changed = res[0], True
                if changed:
                    loops[k] = (comp, knd, self.insert_bifurcations(pts), closed)
        # The segment check of run() tests every segment longer than a quarter of the shortest
        # chord used anywhere: corners cut at that scale get their tips (:meth:`_tips`).
        for k, (comp, knd, pts, closed) in enumerate(loops):
            if closed and len(pts) >= 3:
                loops[k] = (comp, knd, self._tips(pts, range(len(pts)), 0.25 * self._lmin)[0], closed)

    def _trace_between(self, a: _Pt, b: _Pt, l, budget):
        """The points strictly between boundary points a and b, chord-traced with chord l
        (counter-clockwise, at most ``budget`` steps); None if b is not reached."""
        l0, nmiss = self.l, len(self.missing)
        self.l = l
        if self.solver.name == "lfopc":
            # LFOPC scales f by DELTA / |grad f| = (l/L)^2 (times a constant), and its gradient
            # test is absolute: with a shorter chord it stops short on a path where phi moves
            # much for little omega.  Its tolerance follows that scale.
            self._chord_overrides = {"eps_g": self.solver.opts["eps_g"] * (l / l0) ** 2}
        try:
            # at most 600 steps per attempt: short chords are slow, and a stretch that needs more
            # is better reported unresolved than traced for minutes
            steps = min(self.opts.k_max, int(budget / l) + 100, 600)
            sub, reached, _ = self.chord_loop(replace(a), 1.0, 0.0, max_steps=steps, end=b.u)
        finally:
            self.l = l0
            self._chord_overrides = {}
            del self.missing[nmiss:]          # a failed attempt is not a result: the checks decide
        return sub[1:] if reached else None

    def _retrace(self, pts, i0, i1, accept=None):
        """Re-trace the stretch of a closed loop between pts[i0] and pts[i1] (indices taken
        modulo the length, i0 < i1) with chords l/2, l/4, ...

        Returns ``(new_pts, lh)`` for the first chord lh whose stretch passes the
        segment check, does not cross the rest of the loop and satisfies
        ``accept(new_pts, stretch_indices, lh)``; None if none does.  The new
        loop may start elsewhere than ``pts`` (a stretch through the start is
        rotated first).
        """
        n = len(pts)
        if i1 >= n:                                    # rotate so that the stretch does not wrap
            pts = pts[i0:] + pts[:i0]
            i0, i1 = 0, i1 - i0
        a, b = pts[i0], pts[i1 % n]
        xy = np.array([p.u for p in pts] + [pts[0].u])
        # At most twice the perimeter, and thirty times the stretch's span: a slit re-traced at a
        # short chord runs in and out, but a re-trace that wanders for longer is lost (at l/64 the
        # whole perimeter would be thousands of slow steps).
        span = max(float(np.hypot(*(b.u - a.u))), self.l)
        budget = min(2.0 * float(np.hypot(*np.diff(xy, axis=0).T).sum()), 30.0 * span)
        for h in range(1, self.REFINE_HALVINGS + 1):
            lh = self.l / 2 ** h
            sub = self._trace_between(a, b, lh, budget)
            if sub is None:
                continue
            # its corners first: a chord across one (a slit's sharp tip) would fail the check
            sub = self.insert_bifurcations([a] + sub + [b], closed=False)[1:-1]
            cand = pts[:i0 + 1] + sub + pts[i1:] if i1 < n else pts[:i0 + 1] + sub
            idx = np.arange(i0, i0 + len(sub) + 1)
            cand, idx, bad = self._tips(cand, idx, 0.25 * lh)
            cxy = np.array([p.u for p in cand])
            if bad is None:                    # (else _tips checked these very points)
                bad = self._bad_segments(cxy, [p.w for p in cand] if self.m.has_w else None, 0.25 * lh, idx=idx)
            if bad or self._self_crossing(cxy, idx):
                continue
            if accept is not None and not accept(cand, idx, lh):
                continue
            self.log(f"  boundary from ({a.u[0]:.4g}, {a.u[1]:.4g}) to ({b.u[0]:.4g}, {b.u[1]:.4g}) re-traced "
                     f"with l = {lh:.4g}: {len(sub)} points")
            self._lmin = min(self._lmin, lh)
            return cand, lh
        return None

    def _tips(self, pts, idx, lmin, rounds=3):
        """Tips put on the segments pts[i] -> pts[i+1] (i in idx) that cut one off.

        A corner where the active set does not change (the tip of a slit's wall, where
        the feasible orientation window closes and the projection of one bifurcation
        path turns back) has no bifurcation point, and a chord always cuts it off, by
        nearly the chord's length.  Its tip is the feasible point nearest a target
        outside the segment (the nearest-feasible problem, started in the part cut
        off).  Returns the points, the indices of the segments now in the stretch, and
        the bad segments among them (:meth:`_bad_segments` at ``lmin``) when the last
        round checked the points returned, else None.
        """
        idx = list(idx)                        # contiguous: the segments of one stretch
        bad = None
        for _ in range(rounds if idx else 0):
            xy = np.array([p.u for p in pts])
            phis = [p.w for p in pts] if self.m.has_w else None
            bad = self._bad_segments(xy, phis, lmin, idx=idx)
            added = 0
            for i in sorted(bad, reverse=True):
                tip = self._tip(pts[i], pts[(i + 1) % len(pts)])
                if tip is not None:
                    pts = pts[:i + 1] + [tip] + pts[i + 1:]
                    added += 1
            if not added:
                break
            bad = None                         # the points changed: not checked yet
            idx = list(range(idx[0], idx[-1] + added + 1))
        return pts, idx, bad

    def _tip(self, a: _Pt, b: _Pt):
        """The boundary point nearest a target a segment's length outside ab's middle, when
        ab cuts off a part of the workspace (a point a quarter of its length outside is
        reachable) and the point lies beside ab, outside it; else None."""
        d = b.u - a.u
        ln = float(np.hypot(*d))
        if ln <= 1e-12 * self.L:
            return None
        out = np.array([d[1], -d[0]]) / ln                 # right of ab: outside
        mid = 0.5 * (a.u + b.u)
        hint = None if a.w is None else [a.w, b.w]
        ok, w0 = self.reachable(mid + 0.25 * ln * out, hint)
        target = mid + ln * out
        if not ok or self.reachable(target, hint)[0]:
            return None
        r = self.solve(self.nearest, self.x_of(mid + 0.25 * ln * out, w0), self.nearest.pack(ut=target), "tip")
        if not r.success:
            return None
        # the nearest feasible point to an unreachable target is on the boundary
        u, w = self.uw_of(r.x)
        t = float(np.dot(u - a.u, d)) / ln ** 2
        if not (0.0 < t < 1.0 and float(np.dot(u - mid, out)) > 0.25 * ln and self.reachable(u, w)[0]):
            return None
        return _Pt(u, w, self.model_active(r), out)
