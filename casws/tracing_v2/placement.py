"""Placing a bracketed boundary point: the sub-problem from the bracket, or exact bisection."""

from __future__ import annotations

import numpy as np

from .state import TracePoint

__all__ = ["place", "bisect_point"]


def place(ctx, problem, kind, u_in, values, s1_new_fn, bracket_ok):
    """Solve ``problem`` from ``u_in``, the member end of an exact bracket, and check that its
    solution is the bracketed point: in the bracket (``bracket_ok``) and a member within the
    solver's feasibility tolerance.

    Parameters
    ----------
    values : dict
        The problem's parameters (``w`` is added at a fixed orientation: the
        orientation of the class at ``u_in``).
    s1_new_fn : callable u -> s1
        The outward reference vector of the new point.

    Returns
    -------
    TracePoint or None
        None when the solve failed or found another point (the failure is in the
        runner's counts).
    """
    w0 = float(ctx.phi_at(u_in[None])[0]) if ctx.has_w else None
    r = ctx.runner.solve(problem, ctx.x_of(problem, u_in, w0), ctx.pack(problem, w0, **values), kind)
    if not r.success:
        return None
    u = problem.decode_u(r.x)
    if not (bracket_ok(u) and ctx.membership.member(u[0:1], u[1:2], slack=1e-7 * ctx.L)[0]):
        ctx.runner.n_fail += 1           # converged elsewhere: a failure of this sub-problem
        return None
    return ctx.point_of(problem, r, s1_new_fn(u), w_fixed=w0, kind=kind)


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
