"""The chord method's step: problem (b) on the circle of radius l about the last point (4.2.4).

Problem (b) asks for the first feasible point counter-clockwise from the
outward reference vector s1, over every orientation.  A local solve can stop
at a later one (on another bifurcation path, past a P-I point, 4.2.6), so the
circle is first scanned with the exact membership (:func:`.scan.first_switch`):
the first point where it enters the workspace, after a point outside it.
Problem (b) is then solved from that point, with s1 turned to the last
sample outside, so that its solution is the entry the scan bracketed.
Scanning from the first sample outside (not from s1 itself) also steps over a
pinch: where another part of the workspace touches the boundary at s1, the
circle starts inside it.

Redundancy (chapter 5).  Where the only active constraint is a length limit of
a leg attached at the working point, phi is not unique along the boundary, and
the thesis makes it so with the modified objectives (5.8)/(5.9).  Here the exact
scan decides the next point in x-y, so a phi left free there steers nothing, and
the plain objective is kept: with phi unlimited, (5.9) is unbounded below.
"""

from __future__ import annotations

import math

import numpy as np

from .placement import bisect_point, place
from ..geometry import angle_ccw, rotate, unit
from .scan import first_switch
from .state import TracePoint
from .walk import Follower

__all__ = ["ChordFollower", "circle_samples"]


def circle_samples(ctx, radius) -> int:
    """Samples of the first scan of a circle: spaced at most about the resolution, 48 to 256."""
    return int(min(256, max(48, math.ceil(2 * math.pi * radius / max(ctx.h, 1e-300)))))


class ChordFollower(Follower):
    """Problem (b) from the last point, started at the exact entry of the circle."""

    name = "chord"

    def step(self, ctx, cur: TracePoint, state):
        l = ctx.chord
        mem = ctx.membership

        def path(th):
            return cur.u + l * rotate(cur.s1, th)

        def member(p):
            return mem.member(p[:, 0], p[:, 1])

        br = first_switch(member, path, 0.0, 2 * math.pi, circle_samples(ctx, l), True)
        if br is None:
            return None, state
        ta, tb = br
        u_in = path(np.array([tb]))[0]
        s1p = rotate(cur.s1, ta)
        prob = ctx.problems.chord

        def s1_new(u):
            return rotate(unit(u - cur.u), -math.pi / 2)       # (4.10): perpendicular to s2, outwards

        def in_bracket(u):
            om = angle_ccw(s1p, u - cur.u)
            om = om - 2 * math.pi if om > math.pi else om      # just before s1': slightly negative
            slack = (tb - ta) + ctx.eps / l                 # the bracket, and the solver's tolerance
            return -slack <= om <= (tb - ta) + slack

        u_out = path(np.array([ta]))[0]
        pt = place(ctx, prob, "chord", u_in, u_out, {"ub": cur.u, "s1": s1p, "l": l}, s1_new, in_bracket, cur.w)
        if pt is None:
            pt = bisect_point(ctx, path, ta, tb, s1_new)
        return pt, state
