"""The modified ray method (2.2.8): problem (i) swept from a radiating point, with the missed
sections remapped from new radiating points (steps (iii)-(v), automated).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import crosses
from .state import _Pt


class RayMixin:
    """The modified ray method: a part of :class:`~casws.tracing.tracer.Tracer` (its state is the tracer's)."""

    def ray_sweep(self, u0, w0, theta0, sweep, delta, sense=1.0, phi_sign=0.0, x0=None, farthest=False):
        """Problem (i) at increments delta from theta0 through ``sweep`` radians (2.2.8 step ii).

        Each problem starts from the previous solution (:meth:`ray_at`).
        Returns a list of _Pt (None where the ray failed).
        """
        n = max(1, int(round(abs(sweep) / delta)))
        step = math.copysign(delta, sweep)
        out = []
        x = self.x_of(u0, w0) if x0 is None else x0
        for k in range(n + (0 if abs(abs(sweep) - 2 * math.pi) < 1e-9 else 1)):
            pt = self.ray_at(u0, w0, theta0 + k * step, x, sense, phi_sign, farthest)
            out.append(pt)
            if pt is not None:
                x = self.x_of(pt.u, pt.w)
        return out

    def ray_at(self, u0, w0, th, x, sense=1.0, phi_sign=0.0, farthest=False):
        """Problem (i) (or the minimizing problem of 2.2.7, ``sense`` -1) on the ray from u0 at
        angle th, started from x; the boundary point as a _Pt, or None when the ray fails.

        With ``farthest``, a solution with reachable points farther out on its
        ray is moved out to the farthest (:meth:`_farthest`).
        """
        s = np.array([math.cos(th), math.sin(th)])
        r, u, w = self.ray_point(u0, w0, s, x0=x, sense=sense)
        ps = phi_sign if (r.success and self.redundant(self.model_active(r))) else 0.0
        if ps:   # (5.8), then polish with the plain objective
            r1, _, _ = self.ray_point(u0, w0, s, x0=r.x, sense=sense, phi_sign=ps)
            if r1.success:
                r2, _, _ = self.ray_point(u0, w0, s, x0=r1.x, sense=sense)
                if r2.success:
                    r = r2
                    u, w = self.uw_of(r.x)
        if not r.success:
            r, u, w = self.ray_point(u0, w0, s, sense=sense)       # cold start from u0
        if not r.success:
            return None
        pt = _Pt(u, w, self.model_active(r), s if sense > 0 else -s, bnd=True)
        if not self.on_boundary(u, pt.s1):
            # a local maximum (minimum) inside the workspace, optimal in (u, phi) but not in u
            # alone: go on along the ray, outwards (towards u0)
            pt2 = self._outwards(pt, pt.s1)
            pt.bnd = False
            if pt2 is not None:
                pt = pt2
                pt.bnd = True         # _outwards stops where on_boundary holds
        e = 1e-3 * self.l
        for _ in range(3):
            # A solution on a path that runs inside the workspace (past a P-I point, 4.2.6): a
            # point just beyond is reachable at another orientation; solve again from there.
            ok, wj = self.reachable(pt.u + e * pt.s1, pt.w)
            if not ok:
                break
            r2, u2, w2 = self.ray_point(u0, w0, s, x0=self.x_of(pt.u + e * pt.s1, wj), sense=sense)
            if not r2.success or float(np.dot(u2 - pt.u, pt.s1)) <= 0.0:
                break
            pt = _Pt(u2, w2, self.model_active(r2), pt.s1)
        if farthest and sense > 0:
            pt2 = self._farthest(u0, w0, pt, s)
            if pt2 is not pt:
                pt2.bnd = None
            pt = pt2
        return pt

    def _farthest(self, u0, w0, pt: _Pt, s):
        """The farthest boundary point of pt's component on the ray from u0 along s.

        Problem (i) asks for the global maximum (2.2.4); a local one, on a void
        (2.2.7) or on a nearer fold of the boundary, has feasible samples of the
        same component (:meth:`_sample_label`) farther out on the ray.  Problem
        (i) is then solved again from the farthest of them.  Samples of another
        component (a separate part of the workspace) are not followed.
        """
        labels, lo, dx = self._sample_labels()
        if labels is None:
            return pt
        lab = self._sample_label(pt.u)
        hi = lo + dx * (labels.shape[0] + 1)
        sph = self._samples[2].reshape(labels.shape)
        for _ in range(4):
            if lab is None:
                return pt
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(s > 0, (hi - pt.u) / s, np.where(s < 0, (lo - pt.u) / s, np.inf))
            h = 0.5 * float(dx.min())
            cand = pt.u + np.arange(2, max(2, int(float(np.min(t)) / h)) + 1)[:, None] * h * s
            k = np.rint((cand - lo) / dx - 1).astype(int)              # nearest sample (ix, iy)
            inside = np.all((k >= 0) & (k < labels.shape[0]), axis=1)
            ok = np.flatnonzero(inside)
            ok = ok[labels[k[ok, 1], k[ok, 0]] == lab]
            if len(ok) == 0:
                return pt
            c = int(ok[-1])
            wc = None if not self.m.has_w else float(sph[k[c, 1], k[c, 0]])
            r, u, w = self.ray_point(u0, w0, s, x0=self.x_of(cand[c], wc))
            if not r.success or float(np.dot(u - pt.u, s)) <= h or not self.reachable(u, w)[0]:
                return pt
            pt = _Pt(u, w, self.model_active(r), s)
            if not self.on_boundary(u, s):
                pt = self._outwards(pt, s) or pt
        return pt

    def _outwards(self, pt: _Pt, s):
        """Problem (i) along s from pt, repeated until no point just beyond is reachable:
        the boundary point farther out along s (None if a solve fails)."""
        eps = self.opts.check_eps * self.l
        u, w, act = pt.u, pt.w, pt.active
        for _ in range(8):
            ok, wj = self.reachable(u + eps * s)
            if not ok:
                return _Pt(u, w, act, s)
            r, u, w = self.ray_point(u, w, s, x0=self.x_of(u + eps * s, wj))
            if not r.success:
                return None
            act = self.model_active(r)
        return None

    #: Most rounds of remapping in the modified ray method (2.2.8 steps (ii)-(v)).
    RAY_ROUNDS = 40

    def ray_loop(self, u0, w0, phi_sign=0.0):
        """The modified ray method (2.2.8) for one component's outer boundary.

        Step (ii) sweeps 2 pi from u0; steps (iv)-(v), done by the user in the
        thesis, are automated by :meth:`_ray_remap`.
        """
        delta = math.radians(self.opts.ray_step)
        raw = self.ray_sweep(u0, w0, 0.0, 2 * math.pi, delta, phi_sign=phi_sign, farthest=True)
        self.radiating.append(tuple(map(float, u0)))
        pts, failed = self._drop_failed(raw)
        pts = self._ray_complete(pts, delta, phi_sign, failed)
        return pts, len(pts) >= 3

    def _ray_complete(self, pts, delta, phi_sign, failed=()):
        """Missed sections remapped (:meth:`_ray_remap`), the bifurcation points located as
        step (ii) asks, and the sections next to them remapped again (between a ray point and
        a corner the boundary may bulge by more than the check allows)."""
        pts = self._ray_remap(pts, delta, phi_sign, failed)
        if len(pts) < 3:
            return pts
        return self._ray_remap(self.insert_bifurcations(pts), delta, phi_sign)

    @staticmethod
    def _drop_failed(raw):
        """The points of a sweep without its failed rays, and the (id, id) pairs of the
        neighbours of each failure: a constraint violation marks a missed section (2.2.5)."""
        pts = [p for p in raw if p is not None]
        failed = set()
        n = len(raw)
        for k, p in enumerate(raw):
            if p is None:
                before = next((raw[(k - j) % n] for j in range(1, n) if raw[(k - j) % n] is not None), None)
                after = next((raw[(k + j) % n] for j in range(1, n) if raw[(k + j) % n] is not None), None)
                if before is not None and after is not None:
                    failed.add((id(before), id(after)))
        return pts, failed

    def _ray_remap(self, pts, delta, phi_sign, suspect=()):
        """Steps (iii)-(v) of 2.2.8 without a user, repeated until nothing is missing.

        A section is taken as missed when the jump rule of step (iv) fires, when a
        ray failed next to it, or when the segment fails the boundary check
        (:meth:`_bad_segments`: a point a little inside is not reachable, or one
        a little outside is) or strays from the boundary by more than
        ``RAY_TOL`` (:meth:`_coarse_segments`).  Each is remapped from a new radiating point
        (:meth:`_remap`) and merged in order (step (iii)).  A section remapped
        without finding anything is not tried again; after ``RAY_ROUNDS``
        rounds the segment check of :meth:`run` decides what is still missing.
        """
        tried = set()            # (id, id) of sections already remapped
        passed = set()           # (id, id) of segments that passed the boundary check
        for _ in range(self.RAY_ROUNDS):
            n = len(pts)
            if n < 3:
                return pts
            key = [(id(pts[i]), id(pts[(i + 1) % n])) for i in range(n)]
            todo = [i for i in range(n) if key[i] not in passed]
            phis = [p.w for p in pts] if self.m.has_w else None
            xy = np.array([p.u for p in pts])
            bad = set(self._bad_segments(xy, phis, 0.25 * self.l, idx=todo))
            bad |= set(self._coarse_segments(xy, phis, [i for i in todo if i not in bad]))
            passed.update(key[i] for i in todo if i not in bad)
            gaps = bad | set(self._missed_sections(pts)) | {i for i in range(n) if key[i] in suspect}
            gaps = sorted((i for i in gaps if key[i] not in tried), reverse=True)
            if not gaps:
                return pts
            for i in gaps:
                tried.add(key[i])
                new = self._remap(pts, i, delta, phi_sign)              # step (v)
                if new:
                    pts = pts[:i + 1] + new + pts[i + 1:]               # step (iii): merge in order
        self.log(f"  modified ray method: sections still missing after {self.RAY_ROUNDS} rounds of remapping")
        return pts

    def _missed_sections(self, pts):
        """Step (iv) of 2.2.8: a jump greater than twice the previous spacing."""
        n = len(pts)
        if n < 4:
            return []
        xy = np.array([p.u for p in pts])
        d = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)          # d[i]: pts[i] -> pts[i+1]
        return [int(i) for i in np.flatnonzero((d > 2.0 * np.roll(d, 1)) & (d > 2.0 * self.l))]

    def _remap(self, pts, i, delta, phi_sign):
        """Remap the section between p = pts[i] and q = pts[i+1] (2.2.5); the new points in order.

        The new radiating point is (2.15) on either side of pq, then nearer to
        pq.  From a feasible radiating point the rays maximize (problem (i)) and
        sweep counter-clockwise from p to q; from an infeasible one (inside a
        pocket of the exterior, or a void) they minimize (2.2.7) and sweep
        clockwise, so that either way the boundary is met with the workspace on
        its left.  Rays are swept from p onwards while they continue p along the
        boundary (:meth:`_chain`), then from q backwards over the angles left; a
        gap remaining between the two chains is remapped in the next round.
        """
        n = len(pts)
        p, q = pts[i], pts[(i + 1) % n]
        uc = 0.5 * (p.u + q.u)                                   # (2.14)
        d = float(np.hypot(*(q.u - p.u)))
        beta = math.atan2(q.u[1] - p.u[1], q.u[0] - p.u[0])
        nrm = np.array([math.sin(beta), -math.cos(beta)])
        xy = np.array([t.u for t in pts])
        others = np.delete(np.stack([xy, np.roll(xy, -1, axis=0)], axis=1), i, axis=0)   # all segments but pq
        for frac in (0.5, 0.25, 0.1):
            for side in (1.0, -1.0):
                u0 = uc + side * frac * d * nrm                  # (2.15) for frac = 1/2, side = +1
                ok, w0 = self.reachable(u0, p.w)
                sense = 1.0 if ok else -1.0
                a0 = math.atan2(p.u[1] - u0[1], p.u[0] - u0[0])
                a1 = math.atan2(q.u[1] - u0[1], q.u[0] - u0[0])
                sweep = (a1 - a0) % (2 * math.pi) if ok else -((a0 - a1) % (2 * math.pi))
                if not 1e-3 < abs(sweep) < 2 * math.pi - 1e-3:
                    continue
                m = max(6, int(math.ceil(abs(sweep) / delta)))
                ang = a0 + sweep * np.arange(1, m) / m           # increments of at most delta
                w0 = w0 if ok else p.w
                fwd, k = self._chain(p, u0, w0, ang, sense, phi_sign, abs(sweep) / m, others)
                back, _ = self._chain(q, u0, w0, ang[k:][::-1], sense, phi_sign, abs(sweep) / m, others)
                chain = fwd + back[::-1]
                if chain:
                    self.radiating.append(tuple(map(float, u0)))
                    return chain
        return []

    def _chain(self, start: _Pt, u0, w0, angles, sense, phi_sign, step, others):
        """Rays from u0 at ``angles`` (in order), each started from the previous solution,
        while they continue ``start`` along the boundary; returns (points, rays used).

        The chain stops at a failed ray (a constraint violation), at a point not
        on the boundary, at a jump (step (iv): longer than twice the previous
        spacing and than four times the ray increment's arc at that distance
        from u0) and at a segment that would cross the boundary traced so far
        (``others``, segments as in :func:`~casws.geometry.crosses`).
        """
        out = []
        last, prev = start.u, 0.0
        x = self.x_of(start.u, start.w)
        for k, th in enumerate(angles):
            t = self.ray_at(u0, w0, th, x, sense, phi_sign)
            if t is None:
                return out, k
            dstep = float(np.hypot(*(t.u - last)))
            if dstep <= 1e-9 * self.L:
                continue
            arc = step * max(np.hypot(*(t.u - u0)), np.hypot(*(last - u0)))
            if dstep > 2.0 * max(prev, 2.0 * arc):
                return out, k
            if not (t.bnd if t.bnd is not None else self.on_boundary(t.u, t.s1)) or crosses(last, t.u, others):
                return out, k
            out.append(t)
            last, prev = t.u, dstep
            x = self.x_of(t.u, t.w)
        return out, len(angles)
