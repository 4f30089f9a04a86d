"""The loop that walks a boundary, shared by the chord and the modified ray method.

A follower supplies one step (from a boundary point to the next); the walk
starts, steps, and closes by the termination rule (4.11), or stops at a point
ahead (a local re-trace).  Variants override the step only, as rockit's
sampling methods override the hooks of one driver.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, replace

import numpy as np

from ..geometry import segment_gap
from .checks import crossings
from .options import StopTrace
from .state import TraceLoop, TracePoint

__all__ = ["Follower", "WalkResult", "walk"]


class Follower(ABC):
    """How the next boundary point is found (chord: problem (b); ray: problem (i))."""

    name = "follower"

    def start(self, ctx, first: TracePoint):
        """The follower's own state at the start of a walk (default: none)."""
        return None

    @abstractmethod
    def step(self, ctx, cur: TracePoint, state):
        """The next boundary point after ``cur`` with the workspace on the left, and the new
        state; ``(None, state)`` when no point is found."""


@dataclass
class WalkResult:
    """The points walked (the start first), whether the loop closed (or reached its end
    point), why not, and the shortest chord a step used."""

    points: list
    closed: bool
    reason: str = ""
    shortest: float = float("inf")


def walk(ctx, follower: Follower, start: TracePoint, max_steps: int, end=None, known=None,
         until=None) -> WalkResult:
    """Walk the boundary from ``start``.

    Without ``end`` the walk runs until the loop closes by (4.11) (:func:`_closes`) or
    until ``max_steps`` (K_max of 4.2.9).  With ``end`` (a point on the boundary ahead)
    it stops at the first point within l of it.  ``known(u) -> bool`` says whether a
    point lies on a loop already traced: three such points in a row stop the walk
    (``reason`` "known"), so that a seed on a traced loop costs three steps, not a loop.
    ``until(cur, new) -> bool``, once the walk is two chords from its start, ends it after
    the step cur -> new when true (``reason`` "until"; :mod:`.thin`); such a walk also stops
    at the end of a tip narrower than its shortest chord (``reason`` "tip").
    """
    pts = [start]
    state = follower.start(ctx, start)
    l = ctx.chord
    on_known = 0
    away = 0.0                   # the farthest the walk has been from its start
    turn = 0.0                   # the walk's total turning, radians
    local = None                 # (shorter-chord context, the point it is used up to a distance from)
    shortest = l
    for _ in range(max_steps):
        cur = pts[-1]
        sctx = ctx
        if local is not None:
            if float(np.hypot(*(cur.u - local[1]))) > 2.0 * l:
                local = None             # past the narrow feature: the walk's own chord again
            else:
                sctx = local[0]
        sctx = _narrowed(ctx, sctx, cur)
        shortest = min(shortest, sctx.chord)
        try:
            new, state = follower.step(sctx, cur, state)
        except StopTrace as exc:
            exc.points = list(pts)         # the partial result keeps the walk so far
            raise
        if new is None:
            if until is not None and len(pts) >= 3:
                return WalkResult(pts, False, "tip", shortest=shortest)     # (as below: a tip's end)
            return WalkResult(pts, False, f"no boundary point found after ({cur.u[0]:.6g}, {cur.u[1]:.6g})",
                              shortest=shortest)
        if len(pts) >= 2 and float(np.hypot(*(new.u - pts[-2].u))) <= 0.1 * sctx.chord:
            # Back to the point before: the last step jumped across a feature narrower than
            # the chord (a tip, a slit) and the walk turned round.  Step again from the point
            # before with half the chord, and keep the shorter chord past the feature.
            shorter = 0.5 * sctx.chord
            if shorter >= min(0.5 * ctx.h, 0.25 * ctx.chord):
                pts.pop()
                local = (replace(ctx, chord=shorter), pts[-1].u.copy())
                shortest = min(shortest, shorter)
                continue
            if until is not None:
                # the end of a tip narrower than the shortest chord: the fine walks of
                # :mod:`.thin` go on from the tip's other side
                return WalkResult(pts, False, "tip", shortest=shortest)
            if end is not None:
                # a re-trace that would turn round and round there: it fails, the stretch stays
                return WalkResult(pts, False, f"turned round at a tip narrower than the shortest chord near "
                                              f"({cur.u[0]:.6g}, {cur.u[1]:.6g})", shortest=shortest)
        if known is not None:
            on_known = on_known + 1 if known(new.u) else 0
            if on_known >= 3:
                return WalkResult(pts + [new], False, "known", shortest=shortest)
        if until is not None and away > 2.0 * l and until(cur.u, new.u):
            return WalkResult(pts + [new], True, "until", shortest=shortest)
        if end is not None:
            res = _at_end(ctx, pts, new, end, away)
            if res is not None:
                res.shortest = shortest
                return res
        elif len(pts) >= 3 and (k := _repeats(pts, new, 1e-3 * sctx.chord)) is not None:
            # the walk found a point it has found before: it runs round a cycle that does not
            # pass its start (a start on a spur of the loop), which is the loop
            return WalkResult(pts[k:], True, shortest=shortest)
        elif len(pts) >= 3 and (away > 2.0 * max(l, 2.0 * ctx.h) or abs(turn) > 1.75 * np.pi):
            # (a walk must have left its start before it can close on it, or, round a loop
            # smaller than that, have turned round once)
            k = _closes(pts, new, l, ctx.h)
            if k is not None:
                loop = pts[k:] if away > 2.0 * max(l, 2.0 * ctx.h) else _once_round(pts[k:])
                return WalkResult(loop, True, shortest=shortest)     # closing segment: cur -> pts[k]
        turn += _turning(pts, new.u)
        pts.append(new)
        away = max(away, float(np.hypot(*(new.u - start.u))))
    return WalkResult(pts, False, f"did not close within {max_steps} steps", shortest=shortest)


def _narrowed(ctx, sctx, cur):
    """The step's context with a shorter chord where a band faces the boundary closer than the chord
    (:mod:`.widths`)."""
    widths = getattr(ctx, "widths", None)
    if widths is None:
        return sctx
    lw = widths.chord(cur.u, sctx.chord)
    return replace(sctx, chord=lw) if lw < sctx.chord else sctx


def _at_end(ctx, pts, new, end, away):
    """A walk towards ``end``: its result once the new point is within l of the end, or when it
    is back at its own start; else None (it goes on)."""
    l, cur = ctx.chord, pts[-1]
    if float(np.hypot(*(new.u - end))) <= l:
        # not past the end point, nor so near it that the last segment is a sliver
        if float(np.dot(new.u - end, end - cur.u)) < 0.0 and np.hypot(*(new.u - end)) > 0.25 * l:
            pts.append(new)
        return WalkResult(pts, True)
    if len(pts) >= 3 and away > 2.0 * max(l, 2.0 * ctx.h) and _closes(pts, new, l, ctx.h) is not None:
        # back at its start: the walk went round a loop that does not pass the end point (a
        # stretch that jumps a neck to another loop); going on would go round again
        u = pts[0].u
        return WalkResult(pts, False, f"went round a loop from ({u[0]:.6g}, {u[1]:.6g}) without reaching its "
                                      f"end point")
    return None


def _once_round(pts) -> list:
    """A walk round a loop smaller than the closing tolerance, less the last points that
    overlap its start: until no two of its segments cross."""
    pts = list(pts)
    while len(pts) > 3 and crossings([TraceLoop(pts, True, 1.0)]):
        pts.pop()
    return pts


def _turning(pts, u) -> float:
    """The signed angle from the walk's last step to the step from its last point to u."""
    if len(pts) < 2:
        return 0.0
    a = pts[-1].u - pts[-2].u
    b = u - pts[-1].u
    return float(np.arctan2(a[0] * b[1] - a[1] * b[0], float(np.dot(a, b))))


def _repeats(pts, new, tol):
    """The index of an earlier point of the walk (not the last two) within ``tol`` of the new
    one, or None."""
    xy = np.array([p.u for p in pts[:-2]])
    d = np.hypot(xy[:, 0] - new.u[0], xy[:, 1] - new.u[1])
    k = int(np.argmin(d))
    return k if d[k] <= tol else None


#: How many of its first segments a walk may close on (a start deep in a cusp is cut off).
CLOSE_SEGMENTS = 4


def _closes(pts, new, l, h):
    """Termination (4.11), exactly: the index k of the first point of the walk at which it
    closes, or None.  The walk closes when its last step, from the last point to the new one,
    comes within the resolution (or a quarter of the step) of one of its first segments, or
    crosses it; the loop then starts at that segment's first point (a start deep in a cusp
    tip, which a chord cuts off, is dropped).  A walk that passes its start on the other side
    of a neck is a neck's width away from it and goes on."""
    cur = pts[-1].u
    step = float(np.hypot(*(new.u - cur)))
    if step <= 0.0 or float(np.hypot(*(pts[0].u - cur))) > 2.0 * max(l, step):
        return None
    tol = max(2.0 * h, 0.25 * step)
    for k in range(min(CLOSE_SEGMENTS, len(pts) - 3)):
        if segment_gap(cur, new.u, pts[k].u, pts[k + 1].u) <= tol:
            return k
    return None
