"""Bifurcation points (2.2.6, 3.3, step (vi) of 4.2.9): the corners where the active set
changes, located by the least squares (3.22)/(3.23), inserted in order and labelled (4.2.5).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import unit
from ..problems import bifurcation_family, bifurcation_weights
from .state import _Pt


class BifurcationMixin:
    """Bifurcation points: a part of :class:`~casws.tracing.tracer.Tracer` (its state is the tracer's)."""

    def insert_bifurcations(self, pts, closed=True):
        """Step (vi) of 4.2.9: locate the corners where the active set changes, insert in order.

        With ``closed`` False, ``pts`` is an open chain: its last and first points are not
        neighbours.
        """
        out = [pts[0]]
        n = len(pts)
        dof = self.m.dof
        legs = [leg.name for leg in self.m.legs]
        for i in range(1, n + 1 if closed else n):
            a, b = pts[i - 1], pts[i % n]
            # an open chain's ends have no outer neighbour (a zero step: no turn to test)
            prev = pts[i - 2].u if closed or i >= 2 else a.u
            nxt = pts[(i + 1) % n].u if closed or i + 1 < n else b.u
            if (a.pi or b.pi or a.bif or b.bif or set(a.active) == set(b.active) or not (a.active and b.active)
                    or (self.smooth_change is not None and self.smooth_change(a.active, b.active))):
                if i < n:
                    out.append(b)
                continue
            union = tuple(sorted(set(a.active) | set(b.active)))
            cands = []
            if len(union) >= dof:
                from itertools import combinations
                cands = [(c, None) for c in combinations(union, dof)]
            elif len(union) == dof - 1:
                # (3.23): two active constraints and a leg collinear with P; the collinear leg is
                # the one whose limit is alone on one side of the corner.
                lone = [x for x in (a.active, b.active) if len(x) == 1]
                lone_legs = [x[0].split(".")[0] for x in lone if x[0].split(".")[0] in legs]
                others = [c.split(".")[0] for c in union if c.split(".")[0] in legs]
                for leg in dict.fromkeys(lone_legs + others):
                    cands.append((union, leg))
            best = None
            for names, col in cands:
                # one problem for every active set (weights as parameters): one kernel per trace
                bp = bifurcation_family(self.m)
                # the mean orientation on the circle (a and b may lie either side of +-pi)
                wm = None if a.w is None else a.w + 0.5 * math.remainder(b.w - a.w, 2 * math.pi)
                x0 = self.x_of(0.5 * (a.u + b.u), wm)
                r = self.solve(bp, x0, bp.pack(**bifurcation_weights(self.m, tuple(names), col)), "bifurcation")
                if not r.success or r.f > 1e-14:
                    continue
                u, w = self.uw_of(r.x)
                # feasible and between the neighbours
                mm = self.min_margins(u[None], [0.0 if w is None else w])[0]
                if mm < -1e-7:
                    continue
                da, db = np.hypot(*(u - a.u)), np.hypot(*(u - b.u))
                if not self._between(u, a.u, b.u, prev, nxt):
                    continue
                if best is None or da + db < best[0]:
                    best = (da + db, u, w, names)
            if best is not None:
                _, u, w, names = best
                out.append(_Pt(u, w, tuple(names), unit(a.s1 + b.s1), bif=True, label=self.label(names)))
            elif self.m.has_w and len(a.active) >= dof - 1 and len(b.active) >= dof - 1:
                # No corner in x-y-phi: the two paths may cross only in the x-y plane, at two
                # orientations, a P-I point (4.2.6) between neighbours on different paths.
                pi = self._pi_between(a, b, prev, nxt)
                if pi is not None:
                    out.append(pi)
            if i < n:
                out.append(b)
        return out

    def _between(self, u, a, b, prev, nxt):
        """A corner found by a least squares belongs between neighbours a and b: within two
        spacings of both, and inserting it does not make the boundary turn back on itself
        (a turn of more than 120 degrees at a or at b)."""
        dab = float(np.hypot(*(b - a)))
        if max(np.hypot(*(u - a)), np.hypot(*(u - b))) > 2.0 * max(dab, self.l):
            return False
        for p, q, r in ((prev, a, u), (u, b, nxt)):
            d1, d2 = q - p, r - q
            n1, n2 = float(np.hypot(*d1)), float(np.hypot(*d2))
            if n1 > 1e-12 * self.L and n2 > 1e-12 * self.L and float(np.dot(d1, d2)) < -0.5 * n1 * n2:
                return False
        return True

    def label(self, active):
        """The (X1X2X3) label of 4.2.5: 0 at a minimum length, 1 at a maximum, - otherwise."""
        s = ""
        for leg in self.m.legs:
            s += "1" if f"{leg.name}.max" in active else "0" if f"{leg.name}.min" in active else "-"
        return f"({s})"
