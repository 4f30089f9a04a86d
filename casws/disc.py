"""The largest disc about a point inside a traced workspace class, from the constraints.

With ``kappa.min`` among the constraints it is Li, Gosselin and Richard's (2006) maximal
singularity-free zone about the point.  Its radius is the distance from the centre c to the
nearest point of the complement of the workspace W, found by an NLP started from the traced
boundary (the points of the loops nearest c, every local minimum of the distance along a loop
that comes within :data:`NEAR` of the least):

* one orientation per point (constant class; the two-leg manipulator) or every orientation of a
  window (total, dextrous): the complement is the union over k and phi of {g_k(u, phi) < 0},
  so the radius is the least over k of ``min |u - c|`` subject to ``g_k(u, phi) <= 0`` (phi
  fixed, or in the window): :func:`casws.problems.violation_problem`, for each constraint
  active at the traced points nearby;
* some orientation (maximal, inclusive): a point is out when no phi satisfies every constraint,
  so the radius is the least over directions s of the exit of the ray from c along s,
  problem (i) (2.2.3), minimized over the direction's angle by Brent's search to
  :data:`ANGLE_TOL` where the exit is smooth in the angle; where the least exit is at a corner
  of the boundary (a bifurcation or P-I point, where the exit has a kink), the traced corner
  placed again by the tracer's least squares (3.22)/(3.23), (4.2.6).

Every NLP solution is a point of the complement's closure (the first case) or an exit checked
on the exact boundary (the second), so each is an upper bound on the radius and the least of
them the radius, which agrees with the traced boundary to within its chords' sagitta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DiscError", "largest_disc", "polish", "NEAR", "ANGLE_TOL"]

#: A local minimum of the distance along a loop within this fraction of the least one (plus a
#: chord) starts an NLP too.
NEAR = 0.05
#: The search on the direction stops at a bracket this wide (radians).
ANGLE_TOL = 1e-10
#: A minimum over the direction is smooth when the exits this far either side (radians) have its
#: active constraints.
SIDE = 1e-6


class DiscError(ValueError):
    """The disc is not defined: the centre lies outside the workspace, or the result has none."""


@dataclass(frozen=True)
class _Start:
    """A traced boundary point near the centre: where an NLP starts."""

    u: np.ndarray
    w: float | None
    active: tuple
    dist: float


def largest_disc(ws, center, model=None, solver=None) -> dict:
    """The largest disc centred at ``center`` inside the workspace class of a traced result.

    Parameters
    ----------
    ws : Workspace
        A complete trace (its class and orientation data are the disc's).
    center : (float, float)
    model : Manipulator, optional
        The result's model (default the one the trace was made with, ``ws.manipulator``).
    solver : str, optional
        ``"lfopc"`` or ``"ipopt"`` (default the trace's).

    Returns
    -------
    dict
        ``{"center": [X, Y], "radius": r, "point": [x, y], "active": [names], "phi": phi or None,
        "refined": bool, "traced_radius": d}``: ``point`` the nearest point of the boundary,
        ``active`` its active constraints; ``refined`` False (with ``message``) when no NLP
        placed it, the radius then being the traced boundary's distance ``traced_radius``.

    Raises
    ------
    DiscError
        A centre outside the workspace, an incomplete or empty result, or no model.
    """
    from .tracing.context import build
    from .tracing.options import TraceOptions
    model = model if model is not None else getattr(ws, "manipulator", None)
    if model is None:
        raise DiscError("the result carries no model: pass the model it was traced from")
    c = np.asarray(center, float).reshape(2)
    if not np.all(np.isfinite(c)):
        raise DiscError(f"the centre must be two finite numbers, got {list(center)!r}")
    o = ws.orientation or {}
    phi = o.get("phi") if ws.workspace == "constant" else None
    rng = tuple(o["phi_range"]) if ws.workspace in ("inclusive", "total") else None
    ctx = build(model, "chord", solver or (ws.solver if ws.solver in ("lfopc", "ipopt") else "lfopc"),
                ws.workspace, phi, rng, TraceOptions(progress=False))
    if not ctx.membership.member(c[0:1], c[1:2])[0]:
        raise DiscError(f"the centre ({c[0]:.6g}, {c[1]:.6g}) is outside the {ws.workspace_title} workspace")
    if not ws.complete or not ws.loops:
        raise DiscError("the disc needs a complete trace with a boundary")
    starts = _starts(ws, c)
    free = ctx.has_w and ctx.membership.quantifier == "some" and not ctx.spec.fixed
    best = _by_rays(ctx, c, starts, ws) if free else _by_violations(ctx, c, starts)
    d0 = starts[0].dist
    out = {"center": [float(c[0]), float(c[1])], "traced_radius": float(d0)}
    if best is None or best[0] > d0 + _sagitta(ws, ctx):
        s0 = starts[0]
        out.update(radius=float(d0), point=[float(t) for t in s0.u], active=list(s0.active), phi=s0.w, refined=False,
                   message="no NLP placed the nearest boundary point; the radius is the traced boundary's distance")
        return out
    r, u, w, active = best
    u, w = polish(ctx, c, u, w, active)
    out.update(radius=float(np.hypot(*(u - c))), point=[float(u[0]), float(u[1])], active=list(active),
               phi=None if w is None else float(w), refined=True)
    return out


def polish(ctx, c, u, w, active, steps=8):
    """The nearest point of a boundary arc to c by Newton's method on its equations, from an NLP's
    solution ``(u, phi)`` with the active constraints ``active`` (the solvers stop at their own
    tolerances, about 1e-10 absolute for IPOPT: relative to a small radius, more than 1e-9).

    Unknowns (x, y), and phi where the class leaves it free (or a total class's worst phi strictly
    inside the window).  Equations: the active margins g_A = 0 and, with fewer of them than
    unknowns, the nearest-point conditions: ``dg/dphi = 0`` (an envelope over phi, or the worst
    phi) and ``(u - c) x grad_u g = 0`` for one constraint, ``(u - c) . t_xy = 0`` with the path's
    tangent ``t = grad g_1 x grad g_2`` for two (phi free).  The point is kept only when the
    residual falls to rounding and the step stays within the solver's accuracy (1e3 ctx.eps):
    otherwise the NLP's point is returned as it is.
    """
    names = list(ctx.model.constraint_names)
    act = tuple(n for n in dict.fromkeys(active) if n in names)
    free = ctx.has_w and w is not None and not (ctx.spec.fixed and ctx.membership.quantifier != "every")
    if free and ctx.membership.quantifier == "every" and not ctx.membership.periodic:
        lo, hi = ctx.membership.window
        free = lo + 1e-9 < w < hi - 1e-9
    F = _equations(ctx.model, act, free)
    if F is None:
        return u, w
    z = np.append(u, [w] if free else [])
    pw = np.array([0.0 if w is None else w])
    start, f0 = z.copy(), None
    for _ in range(steps):
        res, jac = (np.asarray(v, float) for v in F(z, c, pw))
        res = res.reshape(-1)
        f0 = np.abs(res).max() if f0 is None else f0
        if np.abs(res).max() <= 1e-15 * max(1.0, ctx.L):
            break
        try:
            z = z - np.linalg.solve(jac, res)
        except np.linalg.LinAlgError:
            return u, w
    res = np.asarray(F(z, c, pw)[0], float).reshape(-1)
    if not np.all(np.isfinite(z)) or np.abs(res).max() > max(1e-12 * max(1.0, ctx.L), f0) \
            or np.hypot(*(z[:2] - start[:2])) > 1e3 * ctx.eps:
        return u, w
    return z[:2], (float(z[2]) if free else w)


_EQ_CACHE = {}


def _equations(model, act, free):
    """The CasADi Function ``(z, c, w) -> (F, dF/dz)`` of :func:`polish`, or None when the active set
    does not fit (more constraints than unknowns, or none)."""
    key = (id(model), act, free)
    if key in _EQ_CACHE:
        return _EQ_CACHE[key][1]
    import casadi as ca
    n = 3 if free else 2
    k = len(act)
    if not 1 <= k <= n:
        _EQ_CACHE[key] = (model, None)
        return None
    z, c, wp = ca.SX.sym("z", n), ca.SX.sym("c", 2), ca.SX.sym("w", 1)
    u, w = z[0:2], (z[2:3] if free else (wp if model.has_w else ca.SX(0, 1)))
    m = model.margin_expr(u, w)
    names = list(model.constraint_names)
    g = ca.vertcat(*[m[names.index(a)] for a in act])
    eqs = [g]
    if k < n:
        gu = ca.jacobian(g, u)
        d = u - c
        if k == 1:
            eqs.append(d[0] * gu[0, 1] - d[1] * gu[0, 0])          # the normal along u - c
            if free:
                eqs.append(ca.jacobian(g, z)[0, 2])                # an envelope: dg/dphi = 0
        else:                                                      # two constraints, phi free
            J = ca.jacobian(g, z)
            t = ca.cross(J[0, :].T, J[1, :].T)
            eqs.append(d[0] * t[0] + d[1] * t[1])
    F = ca.vertcat(*eqs)
    fn = ca.Function("disc_equations", [z, c, wp], [F, ca.jacobian(F, z)], ["z", "c", "w"], ["F", "J"])
    _EQ_CACHE[key] = (model, fn)
    return fn


def _sagitta(ws, ctx) -> float:
    """How much nearer than the exact boundary the traced polygon can come: a chord's sagitta (a
    chord of length l on an arc of radius R cuts in by l^2 / 8R), bounded by one chord, plus the
    solvers' accuracy."""
    return float(ws.stats.get("chord_length", ctx.chord)) + 10.0 * ctx.eps


def _starts(ws, c) -> list:
    """The traced boundary points nearest c: each loop's local minima of the distance to c within
    :data:`NEAR` of the least (plus a chord), nearest first."""
    from .geometry import segment_distances
    cands = []
    for lp in ws.loops:
        if not lp.closed or len(lp.points) < 2:
            continue
        xy = lp.xy
        d = np.hypot(xy[:, 0] - c[0], xy[:, 1] - c[1])
        prev, nxt = np.roll(d, 1), np.roll(d, -1)
        for k in np.flatnonzero((d <= prev) & (d <= nxt)):
            p = lp.points[k]
            cands.append(_Start(u=xy[k].copy(), w=p.phi, active=tuple(p.active), dist=float(d[k])))
        a, b = xy, np.roll(xy, -1, axis=0)
        seg = segment_distances(c[None, :], a, b)[0]
        k = int(np.argmin(seg))
        t = np.clip(np.dot(c - a[k], b[k] - a[k]) / max(np.dot(b[k] - a[k], b[k] - a[k]), 1e-300), 0.0, 1.0)
        q = a[k] + t * (b[k] - a[k])
        pk = lp.points[k if t < 0.5 else (k + 1) % len(lp.points)]
        cands.append(_Start(u=q, w=pk.phi, active=tuple(set(pk.active) | set(lp.points[(k + 1) % len(xy)].active)),
                            dist=float(seg[k])))
    if not cands:
        raise DiscError("the result has no closed boundary loop")
    cands.sort(key=lambda s: s.dist)
    lim = cands[0].dist * (1.0 + NEAR) + float(ws.stats.get("chord_length", 0.0))
    return [s for s in cands if s.dist <= lim][:12]


# -------------------------------------------------------------- one orientation, or every one
def _by_violations(ctx, c, starts):
    """``(r, u, phi, active)`` of the nearest point where a constraint fails (module docstring), or None."""
    from .problems import violation_problem
    fixed = bool(ctx.spec.fixed and ctx.has_w)
    prob = violation_problem(ctx.model, fixed_w=fixed)
    names = prob.meta["names"]
    window = ctx.membership.window
    win = [window[0] - 1e-9, window[1] + 1e-9] if not ctx.membership.periodic else [-1e3, 1e3]
    best = None
    for st in starts:
        tried = [n for n in st.active if n in names] or list(names)
        for name in dict.fromkeys(tried):
            w0 = st.w if ctx.has_w else None
            values = {"c": c, "select": np.array([1.0 if n == name else 0.0 for n in names])}
            if fixed:
                values["w"] = float(ctx.spec.phi if ctx.spec.phi is not None else w0)
            elif "window" in prob.pindex:
                values["window"] = win
            x0 = prob.encode(st.u, None if fixed or w0 is None else [w0])
            r = ctx.runner.solve(prob, x0, prob.pack(**values), "disc")
            if not r.success:
                continue
            u = prob.decode_u(r.x)
            w = values.get("w") if fixed else (float(prob.decode_w(r.x)[0]) if ctx.has_w else None)
            dist = float(np.hypot(*(u - c)))
            if best is None or dist < best[0]:
                best = (dist, u, w, _active(ctx, u, w, name))
    return best


def _active(ctx, u, w, must):
    """The constraints active at (u, phi), the one the NLP put there first."""
    act = ctx.active_at(u, w)
    return (must,) + tuple(n for n in act if n != must)


# -------------------------------------------------------------- some orientation
def _by_rays(ctx, c, starts, ws):
    """``(r, u, phi, active)`` of the least ray exit from c over the directions, or of the nearest
    traced corner re-solved by its least squares (module docstring), or None."""
    best, seen = None, []
    segs = _Segments(ws)
    for st in starts:
        v = st.u - c
        th = math.atan2(v[1], v[0])
        if not np.hypot(*v) > 0 or any(abs(math.remainder(th - t, 2 * math.pi)) < 1e-6 for t in seen):
            continue
        seen.append(th)
        found = _ray_minimum(ctx, c, th, st, segs)
        if found is not None and (best is None or found[0] < best[0]):
            best = found
    for corner in _corners(ctx, c, ws, starts[-1].dist):
        if best is None or corner[0] < best[0]:
            best = corner
    return best


def _corners(ctx, c, ws, reach):
    """``(r, u, phi, active)`` of every traced corner (a bifurcation or P-I point) within ``reach`` of c,
    placed again by the least squares of the tracer (:mod:`casws.tracing.bifurcation`) between its
    neighbours: where the least exit is at a corner, the exit has a kink there that the search on the
    direction can only approach."""
    from .tracing.bifurcation import _corner
    from .tracing.pi_points import pi_between
    from .tracing.state import TracePoint
    out = []
    for lp in ws.loops:
        n = len(lp.points)
        if not lp.closed or n < 5:
            continue
        pts = [TracePoint(u=np.array([p.x, p.y]), w=p.phi, active=tuple(p.active), s1=np.array([1.0, 0.0]))
               for p in lp.points]
        for k, p in enumerate(lp.points):
            if not (p.bifurcation or p.pi_point) or np.hypot(p.x - c[0], p.y - c[1]) > reach:
                continue
            a, b = pts[k - 1], pts[(k + 1) % n]
            prev, nxt = pts[k - 2].u, pts[(k + 2) % n].u
            pt = (pi_between if p.pi_point else _corner)(ctx, a, b, prev, nxt)
            if pt is not None:
                out.append((float(np.hypot(*(pt.u - c))), pt.u, pt.w, tuple(pt.active)))
    return out


class _Segments:
    """The traced loops' segments, for the traced exit of a ray and its orientation."""

    def __init__(self, ws):
        a, b, w = [], [], []
        for lp in ws.loops:
            if lp.closed and len(lp.points) >= 2:
                xy = lp.xy
                a.append(xy)
                b.append(np.roll(xy, -1, axis=0))
                w.append([0.0 if p.phi is None else p.phi for p in lp.points])
        self.a, self.b = np.vstack(a), np.vstack(b)
        self.w = np.concatenate(w)
        self.w_next = np.concatenate([np.roll(x, -1) for x in w])

    def first_exit(self, c, s):
        """``(u, phi)``: where the ray c + t s first crosses the traced boundary, the orientation of
        the nearer end of that segment; None if it crosses none."""
        from .geometry import line_params
        den, t, v = line_params(c[None, :], s[None, :], self.a, self.b - self.a)
        hit = (den != 0) & (t > 0) & (v >= 0) & (v <= 1)
        if not hit.any():
            return None
        k = np.flatnonzero(hit)[np.argmin(t[hit])]
        return c + t[k] * s, float(self.w[k] if v[k] < 0.5 else self.w_next[k])


def _ray_minimum(ctx, c, theta0, st, segs):
    """The least exit distance over the direction's angle about theta0: a bracket, then Brent's
    search (:func:`_brent`).  Each ray's problem (i) starts at the traced exit with its
    orientation (past a P-I point the exit is on another branch), then at the last exit found."""
    memo = {}
    warm = [(st.u, st.w)]

    def exit_(th):
        if th not in memo:
            memo[th] = solve(th)
        return memo[th][0]

    def solve(th):
        s = np.array([math.cos(th), math.sin(th)])
        prob = ctx.problems.ray
        traced = segs.first_exit(c, s)
        val = (math.inf, None)
        for u0, w0 in ([traced] if traced is not None else []) + [warm[-1]]:
            guess = c + float(np.dot(u0 - c, s)) * s
            r = ctx.runner.solve(prob, ctx.x_of(prob, guess, w0), ctx.pack(prob, w0, u0=c, s=s), "disc")
            if not r.success:
                continue
            pt = ctx.point_of(prob, r, s, kind="disc")
            t = float(np.dot(pt.u - c, s))
            if t > 0 and _exits(ctx, pt.u, s):
                val = (t, pt)
                warm.append((pt.u, pt.w))
                break
        return val

    d = max(st.dist, 1e-300)
    step = min(0.5, 2.0 * max(float(ctx.chord), 1e-12) / d)
    a, m, b = theta0 - step, theta0, theta0 + step
    fa, fm, fb = exit_(a), exit_(m), exit_(b)
    for _ in range(30):                       # a bracket with the least exit inside
        if fm <= fa and fm <= fb:
            break
        if fa < fb:
            a, m, b, fb, fm = a - (m - a), a, m, fm, fa
            fa = exit_(a)
        else:
            a, m, b, fa, fm = m, b, b + (b - m), fm, fb
            fb = exit_(b)
    if not math.isfinite(fm):
        return None
    th, t = _brent(exit_, a, m, b, fm)
    pt = memo[th][1]
    # a smooth minimum has exits of the same constraints either side; a kink (a corner of the
    # boundary, whose other side another branch of phi may reach) is left to _corners
    sides = [solve(th + d)[1] for d in (-SIDE, SIDE)]
    if pt is None or any(q is None or set(q.active) != set(pt.active) or
                         (pt.w is not None and abs(math.remainder(q.w - pt.w, 2 * math.pi)) > 1e-3) for q in sides):
        return None
    return t, pt.u, pt.w, tuple(pt.active)


def _exits(ctx, u, s) -> bool:
    """Whether the ray leaves the workspace at u: u + delta s is not a member, delta = 10 times the
    membership's tolerance (a local solution of problem (i) inside the workspace, where another
    branch of phi goes on, is not an exit)."""
    mem = ctx.membership
    q = u + 10.0 * mem.tol * mem.tol_scale * s
    return not bool(mem.member(q[0:1], q[1:2])[0])


def _brent(f, a, x, b, fx, tol=ANGLE_TOL, most=100):
    """Brent's minimization of f on the bracket [a, b] about x (f(x) = fx below f at a and b):
    parabolic steps where they fall inside and shrink the bracket, golden sections otherwise
    (Brent 1973, ch. 5); stops when the bracket is narrower than about ``tol``.  The values are
    what f keeps (the caller's memo)."""
    g = 0.5 * (3.0 - math.sqrt(5.0))
    w = v = x
    fw = fv = fx
    d = e = 0.0
    for _ in range(most):
        m = 0.5 * (a + b)
        t1 = tol + 1e-12 * abs(x)
        if abs(x - m) <= 2 * t1 - 0.5 * (b - a):
            break
        para = False
        if abs(e) > t1:
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0:
                p = -p
            q = abs(q)
            if abs(p) < abs(0.5 * q * e) and q * (a - x) < p < q * (b - x):
                e, d = d, p / q
                para = True
                if (x + d) - a < 2 * t1 or b - (x + d) < 2 * t1:
                    d = t1 if x < m else -t1
        if not para:
            e = (b - x) if x < m else (a - x)
            d = g * e
        u = x + (d if abs(d) >= t1 else (t1 if d > 0 else -t1))
        fu = f(u)
        if fu <= fx:
            if u < x:
                b = x
            else:
                a = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu
    return x, fx
