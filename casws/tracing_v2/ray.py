"""The modified ray method's step: problem (i) on rays from a radiating point (2.2.3, 2.2.8).

Rays leave the current radiating point at increments delta (the option
``ray_step``) about it, each solved by problem (i) from the exact exit of the
ray (:func:`.scan.first_switch`: the first point where the ray leaves the
workspace).  Seen from a radiating point on its left, the boundary runs
counter-clockwise, outer loops and voids alike, so the next ray is always
the last one turned by +delta.  The radiating point is kept while its rays
continue the boundary; a jump (step (iv) of 2.2.8: a step longer than twice
the chord l) or a failed ray is a missed section, remapped (step (v)) from a
new radiating point on the inward normal of the last point, as (2.15) puts it
on the normal of a missed section: at the distance l / delta that spaces the
rays about l apart on the boundary, or nearer where the workspace is thinner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .chord import redundant
from .placement import bisect_point, place
from .scan import first_switch, rot, unit
from .state import TracePoint
from .walk import Follower

__all__ = ["RayFollower"]


@dataclass(frozen=True)
class RayState:
    """The radiating point the rays come from, and the last spacing (for the jump rule)."""

    u0: np.ndarray
    spacing: float


class RayFollower(Follower):
    """Problem (i) on the next ray from the radiating point."""

    name = "ray"

    def start(self, ctx, first: TracePoint):
        return self._radiating(ctx, first, ctx.chord)

    def _radiating(self, ctx, pt: TracePoint, spacing):
        """A radiating point on the inward normal of ``pt``, from which the segment to ``pt`` lies
        in the workspace: at l / delta (rays about l apart on the boundary), or at half the
        workspace's depth there when that is less; None when the normal leaves at once."""
        delta = math.radians(ctx.options.ray_step)
        mem = ctx.membership
        inward = -unit(pt.s1)
        start = pt.u + 1e-6 * ctx.chord * inward
        reach = ctx.chord / delta

        def path(t):
            return start[None, :] + np.asarray(t, float)[:, None] * inward[None, :]

        n = int(min(256, max(16, math.ceil(reach / max(ctx.h, 1e-300)))))
        br = first_switch(lambda p: mem.member(p[:, 0], p[:, 1]), path, 0.0, reach, n, False, refine=(8,))
        depth = reach if br is None else br[0]
        d = min(reach, 0.5 * depth)
        if d <= 1e-3 * ctx.chord:
            return None
        return RayState(path(np.array([d]))[0], spacing)

    def step(self, ctx, cur: TracePoint, state):
        delta = math.radians(ctx.options.ray_step)
        # the next ray; then a quarter of the increment (a jump seen from the same point);
        # then a new radiating point (a section the first one does not see), as step (v) of 2.2.8
        for fresh, frac in ((False, 1.0), (False, 0.25), (True, 1.0), (True, 0.25)):
            if fresh or state is None:
                state = self._radiating(ctx, cur, state.spacing if state else ctx.chord)
                if state is None:
                    return None, None
            pt = self._ray(ctx, cur, state.u0, frac * delta)
            if pt is None:
                continue
            step = float(np.hypot(*(pt.u - cur.u)))
            expected = float(np.hypot(*(cur.u - state.u0))) * frac * delta
            if step <= 2.0 * max(state.spacing, expected, 0.25 * ctx.chord):      # the jump rule (iv)
                return pt, RayState(state.u0, max(step, 1e-3 * ctx.chord))
        return None, state

    def _ray(self, ctx, cur: TracePoint, u0, delta):
        a = cur.u - u0
        th = math.atan2(a[1], a[0]) + delta
        s = np.array([math.cos(th), math.sin(th)])
        mem = ctx.membership
        reach = 4.0 * max(float(np.hypot(*a)), ctx.chord)

        def path(t):
            return u0[None, :] + np.asarray(t, float)[:, None] * s[None, :]

        def member(p):
            return mem.member(p[:, 0], p[:, 1])

        n = int(min(256, max(32, math.ceil(reach / max(ctx.h, 1e-300)))))
        br = first_switch(member, path, 0.0, reach, n, False)
        if br is None:
            return None
        t_in, t_out = br
        u_in = path(np.array([t_in]))[0]
        prob = ctx.problems.ray
        ps = 1.0 if redundant(ctx, cur.active) else 0.0

        def s1_new(u):
            return rot(unit(u - cur.u), -math.pi / 2)       # perpendicular to the new segment, outwards

        def on_ray(u):
            t = float(np.dot(u - u0, s))
            slack = (t_out - t_in) + 1e-7 * ctx.L            # the bracket, and the solver's tolerance
            return t_in - slack <= t <= t_out + slack

        pt = place(ctx, prob, "ray", u_in, {"u0": u0, "s": s, "phi_sign": ps}, s1_new, on_ray)
        if pt is None:
            pt = bisect_point(ctx, path, t_out, t_in, s1_new)
        return pt
