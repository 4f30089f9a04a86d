"""The modified ray method's step: problem (i) on a ray from the radiating point of a section (2.2.5, 2.2.8).

The thesis sweeps rays from one radiating point and remaps every section it
misses from a new radiating point (2.15): half the section's length along its
normal from its middle (2.14).  Here every section is one remap.  The next
boundary point q after p is first found by the exact scan of the circle of
radius l about p (as the chord step, :mod:`.chord`, so that no section is
missed and a pinch is stepped over); the section pq then gets its radiating
point by (2.14)-(2.15), on the workspace's side, and problem (i) on the ray
from it through q places q exactly (2.2.3), started at the exact exit of that
ray (:func:`.scan.first_switch`).  Where the radiating point would lie outside
the workspace, or would not see q (the ray leaves the workspace before q), it
is moved towards the section's middle, by halves.
"""

from __future__ import annotations

import math

import numpy as np

from .chord import circle_samples
from .placement import bisect_point, place
from ..geometry import rotate, unit
from .scan import first_switch
from .state import TracePoint
from .walk import Follower

__all__ = ["RayFollower"]


class RayFollower(Follower):
    """Problem (i) on the ray from the radiating point (2.15) of the section to the next point."""

    name = "ray"

    def step(self, ctx, cur: TracePoint, state):
        l = ctx.chord
        mem = ctx.membership

        def member(p):
            return mem.member(p[:, 0], p[:, 1])

        def arc(th):
            return cur.u + l * rotate(cur.s1, th)

        br = first_switch(member, arc, 0.0, 2 * math.pi, circle_samples(ctx, l), True)
        if br is None:
            return None, state
        q = arc(np.array([br[1]]))[0]                      # the next point, to a bracket's width
        mid = 0.5 * (cur.u + q)                            # (2.14)
        d = float(np.hypot(*(q - cur.u)))
        inward = rotate(unit(q - cur.u), 0.5 * math.pi)        # the workspace lies on the left of pq
        for frac in 0.5 ** np.arange(1, 9):
            u0 = mid + frac * d * inward                   # (2.15) for frac = 1/2
            pt = self._ray(ctx, cur, u0, q, d)
            if pt is not None:
                return pt, state
        # No radiating point off the section sees q (a tip thinner than the section): the ray
        # from the scan's last member across its bracket, which crosses the boundary at q.
        u_in, u_out = q, arc(np.array([br[0]]))[0]
        pt = self._ray(ctx, cur, u_in - (u_out - u_in), q, d, through=u_out)
        return pt, state

    def _ray(self, ctx, cur: TracePoint, u0, q, d, through=None):
        """Problem (i) from u0 along u0 -> q (or u0 -> ``through``), if u0 is a member that sees q
        (the ray's first exit is within a tenth of the section of q); else None."""
        mem = ctx.membership
        s = unit((q if through is None else through) - u0)
        reach = float(np.hypot(*(q - u0))) + 0.5 * d

        def path(t):
            return u0[None, :] + np.asarray(t, float)[:, None] * s[None, :]

        def member(p):
            return mem.member(p[:, 0], p[:, 1])

        n = int(min(256, max(16, math.ceil(reach / max(0.5 * ctx.h, 1e-300)))))
        # one batch: the exit sought is near q, at the ray's far end, past any first portion (and
        # bracketed there to the refinement's spacing, as q is on the circle); u0 itself (the
        # first sample) must be a member
        br = first_switch(member, path, 0.0, reach, n, False, portions=(1.0,), from_start=True,
                          guess=float(np.dot(q - u0, s)))
        if br is None:
            return None
        t_in, t_out = br
        u_in = path(np.array([t_in]))[0]
        if float(np.hypot(*(u_in - q))) > 0.1 * d:
            return None                                    # the ray leaves the workspace before q

        def s1_new(u):
            return rotate(unit(u - cur.u), -math.pi / 2)       # perpendicular to the new segment, outwards

        def on_ray(u):
            t = float(np.dot(u - u0, s))
            slack = (t_out - t_in) + ctx.eps            # the bracket, and the solver's tolerance
            return t_in - slack <= t <= t_out + slack

        prob = ctx.problems.ray
        u_out = path(np.array([t_out]))[0]
        pt = place(ctx, prob, "ray", u_in, u_out, {"u0": u0, "s": s}, s1_new, on_ray, cur.w)
        if pt is None:
            pt = bisect_point(ctx, path, t_out, t_in, s1_new)
        return pt
