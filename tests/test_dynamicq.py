"""The outer loop's Dynamic-Q (casws.solvers.lfopc.dynamicq): successive quadratic models with a
BFGS metric, minimized by LFOPC on the exact constraints, accepted by their gradients alone.

Analytic problems, no traces: a convex quadratic with condition 100 under a linear and a
nonlinear row and a box (the reference by IPOPT to 1e-12), the same with jumps of its value, and
a region where the objective cannot be evaluated.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from casws.solvers.lfopc.blackbox import minimize
from casws.solvers.lfopc.dynamicq import damped_bfgs, minimize_q
from casws.solvers.lfopc.projected import kkt

H = np.diag([1.0, 4.0, 25.0, 100.0])
C = np.array([0.9, 0.8, 0.7, 0.6])
LBG, UBG = [-np.inf, -np.inf], [2.0, 0.5]
KW = dict(g=lambda x: ca.vertcat(x[0] + x[1] + x[2] + x[3], x[0] ** 2 + x[1] ** 2), lbg=LBG, ubg=UBG,
          names=["sum", "disc"], lbx=np.zeros(4), ubx=np.ones(4), kkt_tol=1e-6)


def quadratic(x, jump=0.0):
    """1/2 (x - c)' H (x - c), plus ``jump`` times a staircase of x[0] (steps every 1e-3) that
    the gradient does not see, as a traced area's value jumps and its exact gradient does not."""
    return 0.5 * (x - C) @ H @ (x - C) + jump * np.floor(1e3 * x[0]), H @ (x - C)


@pytest.fixture(scope="module")
def reference():
    x = ca.SX.sym("x", 4)
    S = ca.nlpsol("s", "ipopt", {"x": x, "f": 0.5 * ca.mtimes([(x - C).T, H, (x - C)]), "g": KW["g"](x)},
                  {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12}, "print_time": False})
    return np.asarray(S(x0=np.full(4, 0.1), lbx=0, ubx=1, lbg=LBG, ubg=UBG)["x"]).ravel()


def test_damped_bfgs_secant_and_positive_definite():
    """Where s'y >= 0.2 s'Bs the update satisfies the secant equation B+ s = y exactly (1e-12);
    where the curvature along s is negative it is damped and B+ stays symmetric positive definite
    with s'B+ s = 0.2 s'Bs."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4))
    B = A @ A.T + 4 * np.eye(4)
    s = rng.normal(size=4)
    y = B @ s * 1.7
    B1 = damped_bfgs(B, s, y)
    assert np.max(np.abs(B1 @ s - y)) < 1e-12 and np.allclose(B1, B1.T, atol=1e-12)
    B2 = damped_bfgs(B, s, -y)
    assert np.allclose(B2, B2.T, atol=1e-12) and np.linalg.eigvalsh(B2).min() > 0
    assert float(s @ B2 @ s) == pytest.approx(0.2 * float(s @ B @ s), rel=1e-10)


def test_dynamic_q_quadratic_far_fewer_evaluations(reference):
    """From x = 0.1: the KKT point of the reference within 1e-7, its active set ``sum``, in at most
    25 evaluations (20 measured), where the projected leap-frog phase on the same problem takes at
    least three times as many (92 measured) to the same point within 1e-6."""
    r = minimize_q(quadratic, np.full(4, 0.1), **KW)
    assert r.status == "converged" and r.success and r.active == ("sum",)
    assert np.max(np.abs(r.x - reference)) < 1e-7 and r.max_violation <= 1e-9
    assert r.evaluations <= 25 and r.failures == 0
    out = kkt(quadratic(r.x)[1], np.array([r.x.sum(), r.x[0] ** 2 + r.x[1] ** 2, *r.x]),
              np.vstack([np.ones(4), [2 * r.x[0], 2 * r.x[1], 0, 0], np.eye(4)]),
              np.array([-np.inf, -np.inf, 0, 0, 0, 0]), np.array([2.0, 0.5, 1, 1, 1, 1]), tol=1e-8)
    assert out["norm"] <= 1e-6
    leap = minimize(quadratic, np.full(4, 0.1), options={"delta": 0.1, "f_scale": 1.0, "max_iter": 2000},
                    final="project", penalty_phases=False, max_evaluations=1000, **KW)
    assert leap.status == "converged" and np.max(np.abs(leap.x - reference)) < 1e-6
    assert leap.evaluations >= 3 * r.evaluations


def test_dynamic_q_is_not_misled_by_jumps_of_the_value(reference):
    """The value jumps by 1e-4 every 1e-3 of x[0] (more than the model's predicted decrease near
    the end): the acceptance by the gradients reaches the same point (1e-7) in as many evaluations."""
    r = minimize_q(lambda x: quadratic(x, 1e-4), np.full(4, 0.1), **KW)
    plain = minimize_q(quadratic, np.full(4, 0.1), **KW)
    assert r.status == "converged" and np.max(np.abs(r.x - reference)) < 1e-7
    assert r.evaluations == plain.evaluations


def test_dynamic_q_backs_off_failed_evaluations():
    """min (x - 2)^2 + (y - 1)^2 s.t. x + y <= 2 from the origin, with move limits up to the whole
    box [-3, 3]^2 and no evaluation within 0.2 of (1, 0.5), where the first step lands: the failed
    steps are counted and halve the move limit, and the run still ends at (1.5, 0.5) (1e-8).
    Where nothing but the start can be evaluated it stops after max_backoff + 1 failures."""
    def fun(x):
        if np.hypot(x[0] - 1.0, x[1] - 0.5) < 0.2:
            return None
        return (x[0] - 2) ** 2 + (x[1] - 1) ** 2, np.array([2 * (x[0] - 2), 2 * (x[1] - 1)])
    kw = dict(g=lambda x: x[0] + x[1], lbg=[-np.inf], ubg=[2.0], names=["sum"], lbx=np.full(2, -3.0),
              ubx=np.full(2, 3.0), kkt_tol=1e-8, delta=1.0)
    r = minimize_q(fun, [0.0, 0.0], **kw)
    assert r.status == "converged" and r.x == pytest.approx([1.5, 0.5], abs=1e-8) and r.active == ("sum",)
    assert r.failures == r.backoffs > 0
    first = {"n": 0}

    def only_start(x):
        first["n"] += 1
        return fun(x) if first["n"] == 1 else None
    stuck = minimize_q(only_start, [0.0, 0.0], **kw, max_backoff=4)
    assert stuck.status == "evaluation_failed" and not stuck.success and stuck.failures == 5
