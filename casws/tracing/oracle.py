"""The feasibility oracle: min scaled margins over many (u, phi) at once, reachability of a
working point over every orientation, and the feasible-sample search over the legs' reach.

Every boundary check of the tracer asks :meth:`OracleMixin.reachable`; the margins come from
one CasADi Function of the model mapped over fixed batch sizes (:func:`_minmargin_map`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from ..compiled import compiled
from ..geometry import unit
from ..model import Manipulator


@lru_cache(maxsize=None)
def _minmargin_map(model: Manipulator, b: int):
    """Min scaled margin over the constraints (lengths divided by L), mapped over b points:
    ``f(U (2, b), W (nw, b)) -> [m (b,)]`` on numpy arrays, built once per model and batch
    size (like the problems, :mod:`casws.problems`)."""
    u, w = model.symbols()
    gscale = np.array([model.length_scale if un == "length" else 1.0 for un in model.constraint_units])
    mm = ca.mmin(model.margin_expr(u, w) / ca.DM(gscale))
    # The feasibility oracle is evaluated ~10^5 times per trace: compiled once, from the
    # disk cache in later runs, and in this run as soon as the background build lands
    # (built at once, not after the delay: a small build that lands within a short run).
    # (swap=True: called on numpy arrays through the Function's buffer, casws.fastcall.)
    return compiled(ca.Function(f"minmargin_{b}", [u, w], [mm], ["u", "w"], ["m"]).map(b, "serial"),
                    swap=True, soon=True)


class OracleMixin:
    """The feasibility oracle: a part of :class:`~casws.tracing.tracer.Tracer` (its state is the tracer's)."""

    _BATCHES = (16, 128, 1024)

    def _minmargin(self, n):
        """The feasibility oracle for a batch of at least min(n, 1024) points (three fixed
        batch sizes): :func:`_minmargin_map`, shared by every tracer of the model."""
        b = next((b for b in self._BATCHES if b >= n), self._BATCHES[-1])
        return _minmargin_map(self.m, b), b

    def min_margins(self, U, W):
        """Min scaled margin at many (u, phi) pairs: U (n, 2), W (n,) (ignored without w).

        Points that no leg can reach at any orientation (|P - b_i| outside
        [l_min - |p_i|, l_max + |p_i|], the triangle inequality on (4.15)) are
        not evaluated: their value is a negative lower bound.
        """
        U = np.asarray(U, float).reshape(-1, 2)
        W = np.asarray(W, float).reshape(-1) if self.m.has_w else np.zeros(len(U))
        out = np.full(len(U), -1.0)
        q = np.hypot(U[:, None, 0] - self._bxy[None, :, 0], U[:, None, 1] - self._bxy[None, :, 1])
        maybe = np.flatnonzero(np.all((q >= self._reach_lo) & (q <= self._reach_hi), axis=1))
        k = 0
        while k < len(maybe):
            f, B = self._minmargin(len(maybe) - k)
            idx = maybe[k:k + B]
            n = len(idx)
            Ub = np.zeros((2, B))
            Ub[:, :n] = U[idx].T
            Ub[:, n:] = U[idx[0]][:, None]
            Wb = np.zeros((self.m.nw, B))
            if self.m.has_w:
                Wb[0, :n] = W[idx]
            out[idx] = f(Ub, Wb)[0][:n]
            k += B
        return out

    def _phi_span(self):
        """(lo, hi) of the sampled orientations: the orientation limits (2.3) within [-pi, pi]."""
        lim = self.m.orientation
        return (-math.pi, math.pi) if lim is None else (max(-math.pi, lim[0]), min(math.pi, lim[1]))

    def phis(self):
        # Within the orientation limits: outside them every sample is infeasible, and a narrow
        # range (an inclusive class of 20 degrees) would get a sixth of the samples.
        lo, hi = self._phi_span()
        k = self.opts.phi_samples
        return lo + (np.arange(k) + 0.5) * ((hi - lo) / k)

    def best_phi(self, pts):
        """For each point, the sampled orientation with the largest min margin."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        if not self.m.has_w:
            return self.min_margins(pts, np.zeros(len(pts))), np.full(len(pts), np.nan)
        ph = self.phis()
        U = np.repeat(pts, len(ph), axis=0)
        W = np.tile(ph, len(pts))
        mm = self.min_margins(U, W).reshape(len(pts), len(ph))
        k = mm.argmax(axis=1)
        return mm[np.arange(len(pts)), k], ph[k]

    def reachable(self, u, hint_w=None):
        """(True, phi) if a configuration with working point u satisfies every constraint.

        Tries ``phi_samples`` orientations, then refines tenfold, twice, around
        the best one and the best three local maxima of the samples (a feasible
        orientation window narrower than the sample spacing is still found when
        a sample near it is close to feasible, even if another orientation
        range has a better sample), and up to ``REACH_ROUNDS`` times while the
        best margin is close enough to zero for a finer window to exist.
        """
        u = np.asarray(u, float)
        if not self.m.has_w:
            return bool(self.min_margins(u[None], [0.0])[0] >= 0), None
        ph = self.phis()
        if hint_w is not None:
            ph = np.append(ph, np.asarray(hint_w, float).reshape(-1))
        mm = self.min_margins(np.repeat(u[None], len(ph), axis=0), ph)
        k = int(np.argmax(mm))
        if mm[k] >= 0:
            return True, float(ph[k])
        K = self.opts.phi_samples
        lo, hi = self._phi_span()
        step = (hi - lo) / K
        if self._lengths_only and mm[:K].max() < -self._phi_tol():
            # no orientation between the samples can reach zero: a proof when every constraint
            # is a leg length (the bound of _phi_tol holds everywhere, feasible or not)
            return False, float(ph[k])
        reg = mm[:K]
        peaks = np.flatnonzero((reg >= np.roll(reg, 1)) & (reg >= np.roll(reg, -1)))
        cen = np.unique(np.append(peaks[np.argsort(reg[peaks])[::-1][:3]], k))
        phc, val = ph[cen].astype(float), mm[cen].astype(float)
        lip = 2.0 * self._phi_tol() / step          # bound on |d margin / d phi| (scaled)
        for rnd in range(self.REACH_ROUNDS):
            # Past the second round, only while the best margin is within what the next
            # rounds could still gain (|d margin / d phi| times twice the window searched):
            # windows of 1e-5 rad occur where two length limits nearly meet (a slit's mouth).
            if rnd >= 2 and val.max() < -lip * 2.0 * step:
                break
            loc = phc[:, None] + np.linspace(-step, step, 21)[None, :]
            m2 = self.min_margins(np.repeat(u[None], loc.size, axis=0), loc.ravel()).reshape(loc.shape)
            j = np.argmax(m2, axis=1)
            better = m2[np.arange(len(j)), j] > val
            phc = np.where(better, loc[np.arange(len(j)), j], phc)
            val = np.where(better, m2[np.arange(len(j)), j], val)
            if val.max() >= 0:
                return True, float(phc[np.argmax(val)])
            step /= 10
        return False, float(phc[np.argmax(val)])

    #: Most rounds of the orientation refinement in :meth:`reachable` (each tenfold finer):
    #: feasible windows down to about 2 pi / phi_samples / 10^5 (5e-7 rad by default) are found.
    REACH_ROUNDS = 6

    def _phi_tol(self):
        """How far below zero the best sampled margin of a point may be while the point is
        reachable in an orientation window between the samples: a margin rises by at most
        its phi-derivative times half the sample spacing.  The derivative of a leg length
        |P - b_i + R(phi) p_i| is at most |p_i| (|p_i| / L scaled); that of a joint angle
        or of phi itself is below 1 + |p_i| / l_i."""
        if not self.m.has_w:
            return 0.0
        pn = [math.hypot(*leg.platform_xy) for leg in self.m.legs]
        if self._lengths_only:
            lip = max(pn) / self.L
        else:
            lip = 1.0 + max(p / max(leg.min, 1e-3 * self.L) for p, leg in zip(pn, self.m.legs))
        lo, hi = self._phi_span()
        return lip * 0.5 * (hi - lo) / self.opts.phi_samples

    def bbox(self):
        """Box holding every reachable working point: |P - b_i| <= l_max_i + |p_i| for each leg."""
        lo, hi = np.full(2, -np.inf), np.full(2, np.inf)
        for leg in self.m.legs:
            r = leg.max + math.hypot(*leg.platform_xy)
            lo = np.maximum(lo, np.array(leg.base_xy) - r)
            hi = np.minimum(hi, np.array(leg.base_xy) + r)
        return lo, hi

    def feasible_samples(self):
        lo, hi = self.bbox()
        n = self.opts.samples
        xs = np.linspace(lo[0], hi[0], n + 2)[1:-1]
        ys = np.linspace(lo[1], hi[1], n + 2)[1:-1]
        X, Y = np.meshgrid(xs, ys)
        pts = np.column_stack([X.ravel(), Y.ravel()])
        best, ph = self.best_phi(pts)
        self.sample_spacing = float(max((hi - lo) / (n + 1)))
        feas = best >= 0
        self._samples = (pts, feas, ph, best)
        return self._samples

    def _sample_labels(self):
        """The 4-connected components of the feasible samples: (labels (n, n) with -1 where
        infeasible, the low corner of the sample box, the spacing), or (None, None, None)."""
        if getattr(self, "_labels", None) is None:
            if getattr(self, "_samples", None) is None:
                return None, None, None
            n = self.opts.samples
            feas = self._samples[1].reshape(n, n)                       # [iy, ix]
            lab = np.full((n, n), -1)
            c = 0
            for start in zip(*np.nonzero(feas)):
                if lab[start] >= 0:
                    continue
                lab[start] = c
                stack = [start]
                while stack:
                    a, b = stack.pop()
                    for e in ((a + 1, b), (a - 1, b), (a, b + 1), (a, b - 1)):
                        if 0 <= e[0] < n and 0 <= e[1] < n and feas[e] and lab[e] < 0:
                            lab[e] = c
                            stack.append(e)
                c += 1
            lo, hi = self.bbox()
            self._labels = (lab, lo, (hi - lo) / (n + 1))               # as in feasible_samples
        return self._labels

    def _sample_label(self, u):
        """The component label of the feasible samples around u (its 3 x 3 neighbourhood),
        or None when there is none or more than one."""
        labels, lo, dx = self._sample_labels()
        if labels is None:
            return None
        k = np.rint((np.asarray(u, float) - lo) / dx - 1).astype(int)
        near = labels[max(k[1] - 1, 0):max(k[1] + 2, 0), max(k[0] - 1, 0):max(k[0] + 2, 0)]
        found = set(near[near >= 0].tolist())
        return found.pop() if len(found) == 1 else None

    def on_boundary(self, u, s1, w=None):
        """True when no configuration reaches a point a little outside u along s1."""
        eps = self.opts.check_eps * self.l
        ok, _ = self.reachable(u + eps * unit(s1))
        return not ok
