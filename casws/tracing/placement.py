"""Placing a bracketed boundary point: the sub-problem from the bracket, or exact bisection."""

from __future__ import annotations

import numpy as np

from .state import TracePoint

__all__ = ["place", "place_on_ray", "bisect_point", "bisect_ray", "on_boundary", "snap"]


def place(ctx, problem, kind, u_in, u_out, values, s1_new_fn, bracket_ok, w_prev=None):
    """Solve ``problem`` from ``u_in``, the member end of an exact bracket, and check that its
    solution is the bracketed point (``bracket_ok``: within the bracket, which the exact
    membership found; the solver's success says it is feasible) and a boundary point
    (:func:`on_boundary`: a local solution on a constraint curve inside the workspace is not).

    Parameters
    ----------
    u_out : ndarray
        The other end of the bracket (not a member).
    values : dict
        The problem's parameters; at a fixed orientation ``w`` is added: PHI of the
        constant class, or for the total and dextrous classes the worst orientation at
        ``u_out``, the one that leaves it out (at the worst orientation of ``u_in`` the
        constant workspace may already contain ``u_out``, and its first point on the
        circle lie before the bracket).
    s1_new_fn : callable u -> s1
        The outward reference vector of the new point.
    w_prev : float, optional
        The previous point's orientation: the first start, as the thesis starts each
        problem from the previous solution (4.2.4); then, if that fails, the
        orientation of the class at ``u_in``.  Ignored at a fixed orientation.

    Returns
    -------
    TracePoint or None
        None when the solves failed or found another point (the failures are in the
        runner's counts).
    """
    starts = [w_prev] if (w_prev is not None and ctx.has_w and not ctx.spec.fixed) else []
    starts.append(None)
    for w0 in starts:
        if w0 is None and ctx.has_w:
            if ctx.spec.fixed and ctx.membership.quantifier == "every":
                w0 = float(ctx.membership.worst_phi(u_out[0:1], u_out[1:2])[0][0])
            else:
                w0 = float(ctx.phi_at(u_in[None])[0])
        r = ctx.runner.solve(problem, ctx.x_of(problem, u_in, w0), ctx.pack(problem, w0, **values), kind)
        if not r.success:
            continue
        u = problem.decode_u(r.x)
        if not bracket_ok(u) or not on_boundary(ctx, u, member=False):
            # converged elsewhere, or to a local solution inside the workspace (a constraint
            # curve that another orientation passes): a failure of this sub-problem
            ctx.runner.n_fail += 1
            continue
        return ctx.point_of(problem, r, s1_new_fn(u), w_fixed=w0, kind=kind)
    return None


def place_on_ray(ctx, u0, s, t_in, t_out, s1_new_fn, w_prev=None) -> TracePoint:
    """The boundary point on the ray u0 + t s bracketed by [t_in, t_out] (a member at t_in,
    none at t_out), placed by problem (i) (2.2.3), or by bisection if that fails."""

    def path(t):
        return u0[None, :] + np.asarray(t, float)[:, None] * s[None, :]

    def on_ray(u):
        t = float(np.dot(u - u0, s))
        slack = (t_out - t_in) + ctx.eps
        return t_in - slack <= t <= t_out + slack

    u_in, u_out = path(np.array([t_in]))[0], path(np.array([t_out]))[0]
    pt = place(ctx, ctx.problems.ray, "ray", u_in, u_out, {"u0": u0, "s": s}, s1_new_fn, on_ray, w_prev)
    return pt if pt is not None else bisect_point(ctx, path, t_out, t_in, s1_new_fn)


def bisect_point(ctx, path, t_out, t_in, s1_new_fn, rounds=30) -> TracePoint:
    """The bracketed point by bisection on the exact membership between ``path(t_out)`` (not a
    member) and ``path(t_in)`` (a member); the active set from the margins there."""
    mem = ctx.membership
    for _ in range(rounds):
        tm = 0.5 * (t_out + t_in)
        p = path(np.array([tm]))
        if mem.member(p[:, 0], p[:, 1])[0]:
            t_in = tm
        else:
            t_out = tm
    u = path(np.array([t_in]))[0]
    w = float(ctx.phi_at(u[None])[0]) if ctx.has_w else None
    return TracePoint(u=u, w=w, active=ctx.active_at(u, w), s1=s1_new_fn(u), kind="exact")


#: Directions of the boundary test of :func:`on_boundary`.
_RING = np.stack([np.cos(np.arange(16) * np.pi / 8), np.sin(np.arange(16) * np.pi / 8)], axis=1)


def on_boundary(ctx, u, radius=None, member=True) -> bool:
    """Whether u is a boundary point within ``radius`` (default 5 ``ctx.eps``, the solvers'
    accuracy on an envelope over phi): a member within ``ctx.eps``, with a non-member on the
    circle of that radius about it (a least squares can put a corner where its equations
    hold inside the workspace, an NLP a point on a constraint curve that another orientation
    passes).  ``member`` False leaves out the first test (for an NLP's solution, which its
    solver found feasible)."""
    r = 5.0 * ctx.eps if radius is None else radius
    mem = ctx.membership
    if member and not mem.member(u[0:1], u[1:2], slack=ctx.eps)[0]:
        return False
    ring = u[None, :] + r * _RING
    return not bool(mem.member(ring[:, 0], ring[:, 1]).all())


def snap(ctx, u, s, reach, rounds=40):
    """``u`` moved along the unit vector ``s`` (outward) onto the exact boundary: bisection on
    the membership between u and u + reach s (u a member) or u - reach s and u (u not one), to
    2^-rounds of reach; None when that segment holds no change of the membership.

    For a corner that equations put in place only to about the solver's accuracy on an
    envelope (a crossing of two curves at their neighbours' orientations): its distance to
    the boundary can be far larger than its margins say where the curves cross at a small
    angle."""
    mem = ctx.membership
    ends = np.array([u - reach * s, u, u + reach * s])
    m = mem.member(ends[:, 0], ends[:, 1])
    t_in, t_out = (0.0, reach) if m[1] else (-reach, 0.0)
    if (m[1] and m[2]) or (not m[1] and not m[0]):
        return None
    return u + bisect_ray(mem, u, s, t_in, t_out, rounds)[0] * s


def bisect_ray(mem, u0, s, t_in, t_out, rounds):
    """``(t_in, t_out)`` after ``rounds`` bisections of the membership's change on the ray
    u0 + t s between t_in (a member) and t_out (not one)."""
    for _ in range(rounds):
        tm = 0.5 * (t_in + t_out)
        p = u0 + tm * s
        if mem.member(p[0:1], p[1:2])[0]:
            t_in = tm
        else:
            t_out = tm
    return t_in, t_out
