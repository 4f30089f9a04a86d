"""Voids (2.2.7, 4.2.7): found by rays from the radiating point and by infeasible samples
inside a traced component, traced, and cleared where an outer boundary runs past one.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import dist_to_polyline, segment_distances, shoelace, winding


class VoidsMixin:
    """Voids: a part of :class:`~casws.tracing.tracer.Tracer` (its state is the tracer's)."""

    def _find_voids(self, comp, u0, w0, loops):
        """Voids of a component by rays cold-started at the radiating point (2.2.7)."""
        outer = np.array([p.u for p in loops[-1][2]])
        known = [np.array([p.u for p in lp]) for c, k, lp, _ in loops if c == comp and k == "void"]
        for th in np.arange(0, 2 * math.pi, math.radians(10)):
            s = np.array([math.cos(th), math.sin(th)])
            r, ub, wb = self.ray_point(u0, w0, s)
            if not r.success:
                continue
            if dist_to_polyline(ub[None], outer)[0] < 2 * self.l:
                continue
            if winding(outer, ub[None])[0] <= 0:
                continue
            if any(dist_to_polyline(ub[None], v)[0] < 2 * self.l for v in known):
                continue
            if not self.on_boundary(ub, s):
                continue
            if len(known) >= self.opts.max_voids:
                break
            self.log(f"  void found at ({ub[0]:.4g}, {ub[1]:.4g})")
            pts, closed = self.trace_void(ub, wb, self.model_active(r), s)
            if len(pts) >= 3 and shoelace(np.array([p.u for p in pts])) < 0:
                loops.append((comp, "void", pts, closed))
                known.append(np.array([p.u for p in pts]))

    def _voids_from_samples(self, bad, loops):
        """Infeasible samples well inside a traced outer boundary mark voids not yet traced."""
        for _ in range(self.opts.max_voids):
            if len(bad) == 0:
                return
            w = np.zeros(len(bad), dtype=int)
            near = np.zeros(len(bad), dtype=bool)
            for _, _, lp, _ in loops:
                xy = np.array([p.u for p in lp])
                w += winding(xy, bad)
                near |= dist_to_polyline(bad, xy) < max(2 * self.l, self.sample_spacing)
            idx = np.flatnonzero((w > 0) & ~near)
            if len(idx) == 0:
                return
            uv = bad[idx[0]]
            comp = self._component_of(uv, loops)
            # nearest feasible point along a ray from inside the void: the minimizing problem (2.2.7)
            s = np.array([1.0, 0.0])
            _, wg = self.best_phi(uv[None])
            found = False
            for th in np.arange(0, 2 * math.pi, math.pi / 4):
                s = np.array([math.cos(th), math.sin(th)])
                r, ub, wb = self.ray_point(uv, None if not self.m.has_w else float(wg[0]), s, sense=-1.0)
                if r.success and self.on_boundary(ub, -s):
                    found = True
                    break
            if not found:
                self.missing.append(f"void near ({uv[0]:.4g}, {uv[1]:.4g}) could not be traced")
                bad = np.delete(bad, idx[0], axis=0)
                continue
            self.log(f"  void found from a sample at ({uv[0]:.4g}, {uv[1]:.4g})")
            pts, closed = self.trace_void(ub, wb, self.model_active(r), -s)
            if len(pts) >= 3 and shoelace(np.array([p.u for p in pts])) < 0:
                loops.append((comp, "void", pts, closed))
            else:
                self.missing.append(f"void near ({uv[0]:.4g}, {uv[1]:.4g}) could not be traced")
                bad = np.delete(bad, idx[0], axis=0)

    def _void_winding(self, vpts, loops, comp):
        """Winding number, about most of a void's hole (probes just right of its segments), of
        the outer boundary of its component (1: inside it, 0: outside, < 0: run around twice)."""
        xy = np.array([p.u for p in vpts])
        d = np.roll(xy, -1, axis=0) - xy
        probe = xy + 0.5 * d + 0.25 * np.column_stack([d[:, 1], -d[:, 0]])    # right of the segment: the hole
        wn = np.zeros(len(xy), dtype=int)
        for c, k, lp, _ in loops:
            if c == comp and k == "outer":
                wn += winding(np.array([p.u for p in lp]), probe)
        return int(np.median(wn))

    def _void_inside(self, vpts, loops, comp):
        """True when a void lies inside the outer boundary of its component."""
        return self._void_winding(vpts, loops, comp) > 0

    def _component_of(self, u, loops):
        for c, k, lp, _ in loops:
            if k == "outer" and winding(np.array([p.u for p in lp]), u[None])[0] > 0:
                return c
        return 0

    def _clear_voids(self, loops, k):
        """Re-trace the stretches of the outer boundary loops[k] whose chords pass closer to a
        void of the same component than twice their length (see :meth:`_refine_loops`);
        voids the boundary comes to run around are dropped.  Returns True if it changed."""
        comp = loops[k][0]
        changed = False
        for _ in range(self.opts.max_voids):
            voids = [(j, np.array([p.u for p in lp])) for j, (c, kd, lp, _) in enumerate(loops)
                     if c == comp and kd == "void"]
            pts = loops[k][2]
            xy = np.array([p.u for p in pts])
            n = len(xy)
            if not voids or n < 3:
                break
            seg = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)
            close = np.flatnonzero(self._clearance(xy, range(n), [v for _, v in voids]) < 2.0 * seg)
            if len(close) == 0:
                break
            # the run of consecutive close chords through the first one, and one chord beyond each end
            i0, i1 = int(close[0]), int(close[0])
            while (i1 + 1) % n in close and i1 - i0 < n - 2:
                i1 += 1
            while (i0 - 1) % n in close and i1 - i0 < n - 2:
                i0 -= 1
            i0 -= 1
            i1 += 2
            if i0 < 0:
                i0, i1 = i0 + n, i1 + n

            def accept(cand, idx, lh):
                others = [lp for lp in loops if lp[2] is not pts]
                trial = others + [(comp, "outer", cand, True)]
                left = [v for j, v in voids if self._void_inside(loops[j][2], trial, comp)]
                if any(self._void_winding(loops[j][2], trial, comp) < 0 for j, _ in voids):
                    return False                          # ran around a void twice
                return bool(not left or self._clearance(np.array([p.u for p in cand]), idx, left).min() >= 2 * lh)

            res = self._retrace(pts, i0, i1, accept)
            if res is None:
                self.missing.append(f"the boundary near ({xy[close[0]][0]:.4g}, {xy[close[0]][1]:.4g}) passes within "
                                    f"two chords of a void, and no chord down to l/{2 ** self.REFINE_HALVINGS} "
                                    f"resolves whether a slit joins them")
                break
            loops[k] = (comp, loops[k][1], res[0], loops[k][3])
            changed = True
            loops[:] = [lp for j, lp in enumerate(loops) if not (lp[1] == "void" and lp[0] == comp
                                                                  and not self._void_inside(lp[2], loops, comp))]
            k = next(j for j, lp in enumerate(loops) if lp[2] is res[0])
            # done when every chord keeps two chords from what is left of the voids; else the
            # next pass takes the next stretch
            nxy = np.array([p.u for p in res[0]])
            left = [np.array([p.u for p in lp]) for c, kd, lp, _ in loops if c == comp and kd == "void"]
            if np.all(self._clearance(nxy, range(len(nxy)), left) >= 2 * np.hypot(*(np.roll(nxy, -1, axis=0) - nxy).T)):
                break
        return changed

    def _clearance(self, xy, idx, voids):
        """Distance of each segment xy[i] -> xy[i+1] (i in idx) of a closed loop to the void polylines."""
        n = len(xy)
        idx = np.asarray(idx, int) % n
        out = np.full(len(idx), np.inf)
        a, b = xy[idx], xy[(idx + 1) % n]
        for v in voids:
            v = np.asarray(v, float).reshape(-1, 2)
            ends = dist_to_polyline(xy, v)                           # the segments' ends to the void
            d = np.minimum(ends[idx], ends[(idx + 1) % n])
            for k in range(0, len(idx), 512):                       # the void's points to the segments
                sl = slice(k, k + 512)
                d[sl] = np.minimum(d[sl], segment_distances(v, a[sl], b[sl]).min(axis=0))
            out = np.minimum(out, d)
        return out
