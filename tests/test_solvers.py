"""The two solver backends on NLPs with known optima, and their failure modes.

Every test asserts the optimum to a stated tolerance and that LFOPC and IPOPT
agree; LFOPC's phase-2 handling is checked in both of its cases.
"""

import math

import casadi as ca
import numpy as np
import pytest

from casws import compiled as comp
from casws.nlp import Problem
from casws.solvers import available_solvers, get_solver
from casws.solvers.lfopc import library as lib_mod
from casws.solvers.lfopc import solver as solver_mod
from casws.solvers.lfopc.polish import multipliers
from casws.solvers.lfopc.step import NPOps, lfop_step

AGREE = 1e-6     # |x_lfopc - x_ipopt| (max norm), NLP units: the issue's 1e-6 agreement


def _can_compile():
    return not comp.unavailable()


def _both(lfopc, ipopt, case, **kw):
    a = lfopc.solve(case.problem, case.x0, **kw)
    b = ipopt.solve(case.problem, case.x0)
    return a, b


@pytest.mark.parametrize("name", ["rosenbrock", "hs6", "hs7", "hs21", "hs35", "hs71"])
def test_known_optimum(name, nlp_suite, lfopc, ipopt):
    case = nlp_suite[name]
    a, b = _both(lfopc, ipopt, case)
    for r in (a, b):
        assert r.success, (r.solver, r.status, r.message)
        assert r.status == "converged"
        assert np.max(np.abs(r.x - case.x_star)) <= case.tol_x, (r.solver, r.x)
        assert abs(r.f - case.f_star) <= case.tol_f, (r.solver, r.f)
        assert r.max_violation <= 1e-8
        assert r.iterations > 0 and r.n_grad > 0
    assert np.max(np.abs(a.x - b.x)) <= AGREE
    if case.active is not None:
        assert set(a.active) == set(case.active) == set(b.active)


def test_phase2_pinned(nlp_suite, lfopc, ipopt):
    """Two active inequalities fix both variables: phase 2 (B.7) drops f."""
    case = nlp_suite["pinned"]
    a, b = _both(lfopc, ipopt, case)
    assert a.success and b.success
    assert a.info["pinned"] is True
    assert a.info["phase2"] == "pinned"
    assert [ph["phase"] for ph in a.info["phases"]] == [0, 1, 2]
    assert a.info["phases"][2]["iterations"] > 0
    assert set(a.info["active_lfopc"]) == {"disk", "cap"}
    assert np.max(np.abs(a.x - case.x_star)) <= case.tol_x
    assert abs(a.f - case.f_star) <= case.tol_f
    assert set(a.active) == set(case.active) == set(b.active)
    assert np.max(np.abs(a.x - b.x)) <= AGREE


@pytest.mark.parametrize("mode", ["skip", "keep_f"])
def test_phase2_not_pinned(mode, nlp_suite, ipopt):
    """One active inequality for two variables: phase 2 keeps f or is skipped."""
    case = nlp_suite["unpinned"]
    solver = get_solver("lfopc", phase2_unpinned=mode)
    a, b = _both(solver, ipopt, case)
    assert a.success and b.success
    assert a.info["pinned"] is False
    if mode == "skip":
        assert a.info["phase2"].startswith("skipped")
        assert [ph["phase"] for ph in a.info["phases"]] == [0, 1]
    else:
        assert a.info["phase2"] == "keep_f"
        assert [ph["phase"] for ph in a.info["phases"]] == [0, 1, 2]
    # The KKT polish took the point from x*(mu1) (O(1/mu1) off) to x*.
    rounds = a.info["polish"]["rounds"]
    assert rounds[-1]["pinned"] is False and rounds[-1]["newton_converged"]
    assert np.max(np.abs(a.x - case.x_star)) <= case.tol_x
    assert abs(a.f - case.f_star) <= case.tol_f
    assert a.active == ("disk",) == b.active
    assert np.max(np.abs(a.x - b.x)) <= AGREE


def test_unknown_solver_lists_known_names():
    with pytest.raises(ValueError) as err:
        get_solver("snopt")
    assert "lfopc" in str(err.value) and "ipopt" in str(err.value)
    assert set(available_solvers()) >= {"lfopc", "ipopt"}


def test_iteration_cap_is_a_failed_result(nlp_suite):
    case = nlp_suite["rosenbrock"]
    r = get_solver("lfopc", max_iter=2, retry=False).solve(case.problem, case.x0)
    assert not r.success
    assert r.status == "max_iter"
    assert "max_iter" in r.message and r.iterations == 2
    r = get_solver("lfopc", max_iter=2).solve(case.problem, case.x0)      # the retry fails too
    assert not r.success and r.status == "max_iter"
    assert r.info["retry"]["first_status"] == "max_iter" and r.iterations == 4
    r = get_solver("ipopt", max_iter=2).solve(case.problem, case.x0)
    assert not r.success and r.status != "converged" and r.message


def test_infeasible_problem_is_a_failed_result(lfopc, ipopt):
    x = ca.SX.sym("x", 2)
    prob = Problem.from_expressions("infeasible", x, x[0] + x[1], g=[x[0] ** 2 + x[1] ** 2, x[0]],
                                    lbg=[-np.inf, 2], ubg=[1, np.inf], names=("disk", "right"))
    for s in (lfopc, ipopt):
        r = s.solve(prob, np.zeros(2))
        assert not r.success, s.name
        assert r.status != "converged" and r.message
        assert r.max_violation > 0.1


def test_nonfinite_gradient_is_a_failed_result(lfopc, ipopt):
    x = ca.SX.sym("x", 1)
    prob = Problem.from_expressions("nan", x, ca.sqrt(x[0]) - x[0] ** 2)
    for s in (lfopc, ipopt):
        r = s.solve(prob, np.array([-1.0]))
        assert not r.success, s.name
        assert r.message


def test_regimes_follow_the_same_trajectory(nlp_suite):
    """Python reference, CasADi VM and compiled C run the identical method."""
    case = nlp_suite["pinned"]
    out = {}
    for regime in ("python", "casadi", "compiled"):
        if regime == "compiled" and not _can_compile():
            continue
        r = get_solver("lfopc", regime=regime, warm_dt=False).solve(case.problem, case.x0)
        assert r.success and r.info["regime"] == regime
        out[regime] = r
    ref = out["python"]
    for r in out.values():
        assert [ph["iterations"] for ph in r.info["phases"]] == [ph["iterations"] for ph in ref.info["phases"]]
        assert np.max(np.abs(r.x - ref.x)) <= 1e-12


def test_compiled_kernel_is_cached_on_disk(monkeypatch, tmp_path, nlp_suite):
    if not _can_compile():
        pytest.skip("no C compiler, or CASWS_NO_COMPILE set")
    monkeypatch.setenv("CASWS_CACHE", str(tmp_path))
    monkeypatch.setattr(comp, "_BUILDS", {})
    case = nlp_suite["hs6"]
    r = get_solver("lfopc", regime="compiled").solve(case.problem, case.x0)
    assert r.success and r.info["regime"] == "compiled"
    libs = list(tmp_path.glob("lfopc_*.so"))
    assert len(libs) == 1
    # A new process (empty memory cache) loads the library without compiling.
    monkeypatch.setattr(comp, "_BUILDS", {})

    def no_compiler(*a, **k):
        raise AssertionError("compiled again although the library is cached")
    monkeypatch.setattr(comp, "start_build", no_compiler)
    monkeypatch.setattr(comp.subprocess, "Popen", no_compiler)
    r2 = get_solver("lfopc").solve(case.problem, case.x0)
    assert r2.info["regime"] == "compiled" and r2.success
    assert np.max(np.abs(r2.x - r.x)) <= 1e-12


def test_prepare_builds_at_O0_first_then_O1(monkeypatch, tmp_path, nlp_suite):
    """prepare() starts the quick -O0 build at once; once it is loaded, the -O1
    build for later runs follows, and both give the same solution."""
    if not _can_compile():
        pytest.skip("no C compiler, or CASWS_NO_COMPILE set")
    monkeypatch.setenv("CASWS_CACHE", str(tmp_path))
    monkeypatch.setattr(comp, "_BUILDS", {})
    case = nlp_suite["hs71"]
    s = get_solver("lfopc")
    s.prepare([case.problem])
    lib = s._entry(case.problem).library
    assert isinstance(lib.pending, comp.Build) and lib.pending.flags == lib_mod.QUICK == ("-O0",)
    assert lib.pending.poll(wait=True)
    r0 = s.solve(case.problem, case.x0)
    assert r0.success and r0.info["regime"] == "compiled" and lib.flags == ("-O0",)
    assert isinstance(lib.pending, comp.Build) and lib.pending.flags == lib_mod.FINAL == ("-O1",)
    assert lib.pending.poll(wait=True)
    r1 = s.solve(case.problem, case.x0)
    assert r1.success and lib.pending is None and lib.flags == ("-O1",)
    assert len(list(tmp_path.glob("lfopc_*.so"))) == 2
    assert np.max(np.abs(r1.x - r0.x)) <= 1e-12
    # A new process prefers the -O1 library and builds nothing.
    monkeypatch.setattr(comp, "_BUILDS", {})
    s2 = get_solver("lfopc")
    s2.prepare([case.problem])
    e2 = s2._entry(case.problem)
    assert e2.kernel.regime == "compiled" and e2.library.pending is None
    assert e2.library.flags == ("-O1",)


def test_no_background_compile_waits_for_the_O1_library_even_with_a_quick_build_queued(
        monkeypatch, fresh_queue, nlp_suite):
    """``background_compile=False`` means compiled -O1 code from the first solve: a -O0 build that
    another solver queued (held back, build delay) is not taken for it."""
    if not _can_compile():
        pytest.skip("no C compiler, or CASWS_NO_COMPILE set")
    monkeypatch.setenv("CASWS_BUILD_DELAY", "600")
    monkeypatch.setattr(comp, "_BUILDS", {})
    case = nlp_suite["hs21"]
    s = get_solver("lfopc")
    s.prepare([case.problem])
    assert s._entry(case.problem).library.pending.flags == ("-O0",)
    s2 = get_solver("lfopc", background_compile=False)
    r = s2.solve(case.problem, case.x0)
    assert r.success and r.info["regime"] == "compiled"
    e2 = s2._entry(case.problem)
    assert e2.library.pending is None and e2.library.flags == ("-O1",)
    assert np.max(np.abs(r.x - case.x_star)) <= case.tol_x


def test_delta_option_per_solver_call_and_problem(nlp_suite):
    case = nlp_suite["hs7"]
    s = get_solver("lfopc", delta=0.2)
    assert s.solve(case.problem, case.x0).info["delta"] == 0.2
    r = s.solve(case.problem, case.x0, delta=0.05)
    assert r.info["delta"] == 0.05 and r.success
    assert np.max(np.abs(r.x - case.x_star)) <= case.tol_x
    with pytest.raises(TypeError):
        s.solve(case.problem, case.x0, not_an_option=1)
    x = ca.SX.sym("x", 2)
    prob = Problem.from_expressions("meta", x, ca.sumsqr(x - 1), meta={"lfopc_delta": 0.3})
    r = get_solver("lfopc").solve(prob, np.zeros(2))
    assert r.info["delta"] == 0.3 and r.success
    assert np.max(np.abs(r.x - 1)) <= 1e-8


def test_step_never_exceeds_delta():
    """(B.5): every leap-frog step has ||v dt|| <= DELTA (checked on the reference step)."""
    x = ca.SX.sym("x", 2)
    prob = Problem.from_expressions("far", x, ca.sumsqr(x))
    x0 = np.array([10.0, 0.0])
    r = get_solver("lfopc", delta=0.5).solve(prob, x0)
    assert r.success and np.max(np.abs(r.x)) <= 1e-8
    assert r.iterations >= 20            # 10 units at <= 0.5 per step
    # Walk the numpy instance of the step and measure every move of x.
    W, n = NPOps, 2
    state = [x0.copy(), np.zeros(n), np.zeros(n), x0.copy(), np.zeros(n), 0.5, 1.0, 0.0, 0.0, 0.0, 1.0,
             0.0, 0.0, 0.0]
    opts = [0.5, 1e-5, 1e-13, 10000, 3, 1e-3]
    moves = []
    while not state[11]:
        prev = state[0].copy()
        state, _ = lfop_step(W, n, state, opts, lambda z: (-2 * z, None))
        moves.append(np.linalg.norm(state[0] - prev))
    assert max(moves) <= 0.5 + 1e-12
    assert np.linalg.norm(state[0]) <= 1e-5


def _first_exit(u0, s, circles):
    """Closed form: the first t > 0 at which u0 + t s leaves the intersection of annuli.

    ``circles`` holds ``(centre, r_min, r_max)``; returns ``(t, name)`` of the
    circle crossed, or None when the ray re-enters the set later (then a local
    solver may stop at either exit).
    """
    roots = []
    for c, rmin, rmax, names in circles:
        d = u0 - c
        for r, nm in ((rmin, names[0]), (rmax, names[1])):
            b, cc = np.dot(d, s), np.dot(d, d) - r * r
            disc = b * b - cc
            if disc > 0:
                roots += [(t, nm) for t in (-b - np.sqrt(disc), -b + np.sqrt(disc)) if t > 0]
    roots.sort()

    def feasible(t):
        u = u0 + t * s
        return all(rmin <= np.linalg.norm(u - c) <= rmax for c, rmin, rmax, _ in circles)
    exits = [(t, nm) for (t, nm), nxt in zip(roots, roots[1:] + [(np.inf, "")])
             if not feasible(t + 1e-9) or not feasible(0.5 * (t + min(nxt[0], t + 1.0)))]
    later = [t for t, _ in roots if t > exits[0][0] + 1e-9 and feasible(t + 1e-9)]
    return None if later else exits[0]


def test_two_leg_ray_points_are_circle_intersections(lfopc, ipopt):
    """Ray problems of the two-leg manipulator: the boundary point is where the
    ray crosses a leg-limit circle (closed form), one active constraint plus
    the line equality pin both variables."""
    from casws.model import load_model
    from casws.problems import decode_u, encode, ray_problem
    from pathlib import Path

    m = load_model(Path(__file__).resolve().parents[1] / "models" / "two_leg_L1.yaml")
    prob = ray_problem(m)
    circles = [(np.array([0.0, 0.0]), 2.25, 3.25, ("l1.min", "l1.max")),
               (np.array([4.0, 0.0]), 2.25, 3.75, ("l2.min", "l2.max"))]
    u0 = np.array([2.0, 1.8])                     # inside the upper component
    exact, found = [], {"lfopc": [], "ipopt": []}
    start = encode(m, u0)
    for deg in range(0, 360, 15):
        s = np.array([np.cos(np.radians(deg)), np.sin(np.radians(deg))])
        ref = _first_exit(u0, s, circles)
        if ref is None:
            continue
        t, name = ref
        p = prob.pack(u0=u0, s=s)
        for solver in (lfopc, ipopt):
            r = solver.solve(prob, start, p)
            assert r.success, (solver.name, deg, r.message)
            assert name in r.active, (solver.name, deg, r.active)
            found[solver.name].append(decode_u(m, r.x))
        exact.append(u0 + t * s)
    exact = np.array(exact)
    assert len(exact) >= 12
    size = np.linalg.norm(exact.max(axis=0) - exact.min(axis=0))   # workspace size (bounding box diagonal)
    a, b = np.array(found["lfopc"]), np.array(found["ipopt"])
    assert np.max(np.linalg.norm(a - exact, axis=1)) <= 1e-8 * size
    assert np.max(np.linalg.norm(b - exact, axis=1)) <= 1e-7 * size
    assert np.max(np.linalg.norm(a - b, axis=1)) <= 1e-6 * size


def test_chord_step_near_a_corner(lfopc, ipopt):
    """Problem (b) of haug_standard from a trace, started outside the workspace
    next to a corner where l1.min, l2.max and l3.min nearly meet.  The feasible
    arc of the circle is omega in [2.79, 4.6]; an unscaled objective (gradient
    1/radius) lets the penalty minimum sit in the infeasible corner at omega =
    1.43, or cycle round the circle (4.2.8).  Both backends must find omega*."""
    from casws.model import load_model
    from casws.problems import chord_problem
    from pathlib import Path

    m = load_model(Path(__file__).resolve().parents[1] / "models" / "haug_standard.yaml")
    prob = chord_problem(m)
    # the start (x / L, y / L, phi) of the trace, in the problem's decision vector
    x0 = prob.encode(np.array([0.7372093158355609, 1.6817640903073205]) * m.length_scale, [-0.226637287536304])
    p = prob.pack(ub=[0.47442751139606487, 1.0981735749133748], s1=[-0.9778694639094424, 0.2092159447878184],
                  l=0.03172706138037811, direction=1.0, phi_sign=0.0)
    a = lfopc.solve(prob, x0, p)
    b = ipopt.solve(prob, x0, p)
    assert a.success and b.success, (a.message, b.message)
    assert a.info["delta"] == pytest.approx(0.03172706138037811 / m.length_scale)
    assert a.info["f_scale"] < 1
    assert abs(a.f - 2.7906563410) <= 1e-8 and abs(b.f - a.f) <= 1e-8
    assert set(a.active) == set(b.active) == {"l1.min", "l3.min"}
    assert np.max(np.abs(a.x - b.x)) <= AGREE


@pytest.mark.parametrize("name", ["pinned", "unpinned", "hs71", "rosenbrock"])
def test_python_polish_matches_the_compiled_one(name, nlp_suite, monkeypatch):
    """The compiled polish (Gauss-Newton / augmented-Lagrangian Newton) and the
    Python active-set polish it falls back on reach the same point."""
    case = nlp_suite[name]
    fast = get_solver("lfopc").solve(case.problem, case.x0)
    monkeypatch.setattr(solver_mod, "verify", lambda *a, **k: (False, {"failed": "forced"}))
    slow = get_solver("lfopc").solve(case.problem, case.x0)
    assert fast.success and slow.success
    assert "method" in fast.info["polish"]["rounds"][-1]
    assert "method" not in slow.info["polish"]["rounds"][-1]
    assert np.max(np.abs(fast.x - slow.x)) <= 1e-10
    assert np.max(np.abs(slow.x - case.x_star)) <= case.tol_x


def test_multipliers_solve_only_well_conditioned_square_systems():
    """The square-solve shortcut of _verify gives lstsq's answer, also for a degenerate
    constraint gradient (a column ~0, where a plain solve would give a huge multiplier)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        A, b = rng.normal(size=(3, 3)), rng.normal(size=3)
        assert np.allclose(multipliers(A, b), np.linalg.lstsq(A, b, rcond=None)[0], rtol=1e-9, atol=1e-12)
    A, b = np.diag([1.0, 1e-17]), np.array([1.0, 1.0])
    lam = multipliers(A, b)
    assert np.allclose(lam, np.linalg.lstsq(A, b, rcond=None)[0]) and abs(lam[1]) < 1.0
    A = np.array([[1.0, 1.0], [0.0, 1e-9]])          # nearly parallel columns
    assert np.allclose(multipliers(A, b), np.linalg.lstsq(A, b, rcond=None)[0])
    assert multipliers(np.zeros((3, 0)), np.ones(3)).shape == (0,)


@pytest.mark.parametrize("k", [1.0, 20.0, 200.0])
def test_lfopc_row_weights_make_a_stiff_row_as_easy_as_a_unit_one(k):
    """min (x - 2)^2 + (y - 1)^2 s.t. k (1 - x) >= 0: the optimum (1, 1) whatever k.  The
    penalty's curvature along the row is 2 mu k^2; without the row weights beta = 1 / k^2
    (lfopc.phases.row_weights) LFOPC ran to max_iter for k = 20 and stopped at x = 0.60.  With
    them it takes the same steps for every k."""
    import casadi as ca
    from casws.nlp import Problem
    x = ca.SX.sym("x", 2)
    prob = Problem(kind="stiff", nlp={"x": x, "p": ca.SX(0, 1), "f": (x[0] - 2) ** 2 + (x[1] - 1) ** 2,
                                      "g": ca.vertcat(k * (1 - x[0]), x[1] + 5)},
                   lbg=np.array([0.0, 0.0]), ubg=np.array([np.inf, np.inf]), names=("stiff", "loose"))
    r = get_solver("lfopc").solve(prob, np.array([0.0, 0.0]))
    assert r.success and np.allclose(r.x, [1.0, 1.0], atol=1e-9)
    assert r.iterations < 1000


def test_row_weights():
    from casws.solvers.lfopc.phases import row_weights
    J = np.array([[3.0, 4.0], [0.5, 0.0], [np.nan, 1.0], [0.0, 0.0]])
    assert row_weights(J) == pytest.approx([1 / 25, 1.0, 1.0, 1.0])


SMALL_PLATFORM = """name: small-platform
description: seed 5551221 design 072 of scripts/random_designs.py, a platform 3.6 across on legs of strokes 32-45
base:
  B1: [20.7372837513, 1.73847148273]
  B2: [-29.96415624, 0.8695421803]
  B3: [10.1558275764, -43.2243906667]
triangle: {r1: 3.62590853337, r2: 4.02290604138, r3: 3.29714244188, mu: 70.87281715deg, working_point: C}
legs:
- {name: l1, base: B1, platform: B, min: 31.3165715725, max: 76.8943724036}
- {name: l2, base: B2, platform: C, min: 27.3198909605, max: 59.2856574989}
- {name: l3, base: B3, platform: A, min: 6.10409346658, max: 47.0193455587}
"""


def test_small_platform_ray_is_not_flat_in_phi(model_writer):
    """A ray problem of a design whose platform is small next to its legs' strokes, from a
    trace (the ray leaves the workspace where l3.min binds, phi free).  With phi itself a
    decision variable, its direction was nearly flat: LFOPC ran 20,000 steps to max_iter and
    its retry 3,200 more.  In units of W = L / lever arm (about 9.8 here) it takes a few
    hundred, and both backends find the trace's point."""
    from casws.model import load_model
    from casws.problems import orientation_scale, ray_problem
    from casws.solvers import get_solver
    m = load_model(model_writer.text(SMALL_PLATFORM))
    arm = max(math.hypot(*leg.platform_xy) for leg in m.legs)
    assert orientation_scale(m) == pytest.approx(m.length_scale / arm, rel=1e-12)
    assert 9.0 < orientation_scale(m) < 11.0
    prob = ray_problem(m)
    p = prob.pack(u0=[9.676555312196154, -40.00302299131016], s=[0.8034989589278885, -0.5953061590491058])
    x0 = prob.encode([10.23712253357991, -40.41834290646731], [-2.4833140821088353])
    assert x0[2] == pytest.approx(-2.4833140821088353 / orientation_scale(m), rel=1e-12)
    a = get_solver("lfopc").solve(prob, x0, p)           # fresh solvers: no warm time step
    b = get_solver("ipopt").solve(prob, x0, p)
    assert a.success and b.success, (a.message, b.message)
    assert a.iterations <= 2000 and "retry" not in a.info
    assert set(a.active) == set(b.active) == {"l3.min"}
    assert np.max(np.abs(a.x - b.x)) <= AGREE
    # the boundary point of the trace, 5e-4 from the start and 20 degrees of phi away
    assert np.max(np.abs(prob.decode_u(a.x) - [10.237507749026472, -40.41862830960985])) <= 1e-6 * m.length_scale
    assert prob.decode_w(a.x)[0] == pytest.approx(-2.836863695579588, abs=1e-6)
