"""casws.optimize: specs, regions, the LFOPC black-box entry point, both problems on closed forms, the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import casws
from casws.errors import ModelError
from casws.grid import annuli_area
from casws.optimize import run
from casws.optimize.cli import main
from casws.optimize.evaluate import Evaluator
from casws.optimize.region import load_region, region_from_dict
from casws.optimize.spec import build_spec
from casws.solvers.lfopc.blackbox import kkt, minimize

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
TWO_LEG = str(MODELS / "two_leg_L1.yaml")


# ------------------------------------------------------------------ input
@pytest.mark.parametrize("vary, constraint, objective, what", [
    (["l1.maxx=-10%:+10%"], [], "area", "l1.maxx: not a numeric parameter"),
    (["l1.max=+10%:-10%"], [], "area", "LO must be less than HI"),
    (["l1.max=-10%"], [], "area", "expected KEY=LO:HI"),
    (["l1.max=+5%:+10%"], [], "area", "lies outside"),
    (["l1.max=-10%:+10%"], ["l1.max < 3"], "area", "expected EXPR <= VALUE"),
    (["l1.max=-10%:+10%"], ["l2.max <= 3"], "area", "does not depend on the design parameters"),
    (["l1.max=-10%:+10%"], ["l1.max + foo <= 3"], "area", "'foo' is not a numeric parameter"),
    (["l1.max=-10%:+10%"], [], "volume", "not area, stroke or an expression"),
])
def test_bad_input_is_one_line(vary, constraint, objective, what, tmp_path, capsys):
    with pytest.raises(ModelError, match=what):
        build_spec(TWO_LEG, vary, objective, constraint)
    argv = [TWO_LEG, *sum((["--vary", v] for v in vary), []), *sum((["--constraint", c] for c in constraint), []),
            "--out", str(tmp_path)]
    if objective != "area":
        argv += ["--objective", objective, "--contain", str(tmp_path / "r.yaml")]
        (tmp_path / "r.yaml").write_text("disc: {center: [2, 2.2], radius: 0.4}\n")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("casws: error: ") and err.count("\n") == 1 and what.split(":")[0] in err


@pytest.mark.parametrize("text, what", [
    ("disc: {center: [1, 2], radius: -1}", "disc.radius: must be a positive number"),
    ("disc: {center: [1, 2], radius: 1, r: 2}", "disc.r: unknown key"),
    ("rectangle: {center: [1, 2]}", "rectangle.size: missing required key"),
    ("rectangle: {center: [1], size: [1, 1]}", "rectangle.center: must be a pair"),
    ("polygon: [[0, 0], [1, 1]]", "polygon: must be a list of at least 3"),
    ("polygon: [[0, 0], [4, 3], [4, 0], [0, 3]]", "polygon: is not simple"),
    ("circle: {center: [0, 0]}", "(top level): must be exactly one of"),
    ("disc: {center: [0, 0], center: [1, 1], radius: 1}", "disc.center: duplicate key"),
])
def test_region_errors(text, what, tmp_path, capsys):
    f = tmp_path / "region.yaml"
    f.write_text(text + "\n")
    with pytest.raises(ModelError, match=what.replace("(", r"\(").replace(")", r"\)")):
        load_region(f)
    assert main([TWO_LEG, "--vary", "l1.max=-10%:+10%", "--contain", str(f), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{f}: " in err


def test_region_sampling():
    r = region_from_dict({"polygon": [[0, 0], [0, 3], [4, 3], [4, 0]]})      # clockwise: stored ccw
    assert r.area == pytest.approx(12.0)
    pts = r.test_points(10000)
    assert pts.shape == (10000, 2) and r.contains(pts).all()
    d = region_from_dict({"disc": {"center": [1, 2], "radius": "sqrt(4)"}})
    assert d.area == pytest.approx(4 * math.pi)
    assert np.hypot(*(d.boundary(64) - [1, 2]).T) == pytest.approx(np.full(64, 2.0))
    assert d.contains(d.interior(30)).all() and not d.contains([[3.5, 2.0]])[0]


# ------------------------------------------------------------------ LFOPC on a callable
def test_blackbox_lfopc_backs_off_failed_evaluations():
    """min (x - 2)^2 + (y - 1)^2 s.t. x + y <= 2: (1.5, 0.5).  Evaluations fail beyond x + y = 2.05,
    where the trajectory overshoots the constraint (the penalty allows it): those steps back off
    and are counted, and the run still converges.  Failing already at 2.02, where the phase-0
    penalty minimum itself lies, is reported as a failure, never as a solution."""
    def fun(x, lim=2.05):
        if x[0] + x[1] > lim:
            return None
        return (x[0] - 2) ** 2 + (x[1] - 1) ** 2, np.array([2 * (x[0] - 2), 2 * (x[1] - 1)])
    r = minimize(fun, [0.0, 0.0], g=lambda x: x[0] + x[1], lbg=[-np.inf], ubg=[2.0], names=["sum"],
                 options={"delta": 0.3, "mu0": 10.0, "mu1": 100.0, "eps_g": 1e-4, "f_scale": 1.0})
    assert r.status == "converged" and r.success
    assert r.backoffs > 0 and r.failures == r.backoffs
    assert r.x == pytest.approx([1.5, 0.5], abs=2e-3)
    assert r.active == ("sum",)
    out = kkt(np.array([2 * (r.x[0] - 2), 2 * (r.x[1] - 1)]), np.array([r.x.sum()]), np.array([[1.0, 1.0]]),
              np.array([-np.inf]), np.array([2.0]), tol=1e-6)
    assert out["norm"] < 1e-2 and out["multipliers"][0] == pytest.approx(-1.0, abs=2e-2)
    bad = minimize(lambda x: None, [0.0, 0.0])
    assert bad.status == "evaluation_failed" and not bad.success
    stuck = minimize(lambda x: fun(x, 2.02), [0.0, 0.0], g=lambda x: x[0] + x[1], lbg=[-np.inf], ubg=[2.0],
                     options={"delta": 0.3, "mu0": 10.0, "mu1": 100.0, "eps_g": 1e-4, "f_scale": 1.0})
    assert stuck.status == "evaluation_failed" and not stuck.success and stuck.failures > 8


def test_blackbox_projected_phase_evaluates_feasible_points_only():
    """The same problem with the projected phase instead of the penalty phases: every point
    evaluated satisfies x + y <= 2 (to 1e-12), and the run stops at a KKT point by its own test."""
    seen = []

    def fun(x):
        seen.append(x.copy())
        return (x[0] - 2) ** 2 + (x[1] - 1) ** 2, np.array([2 * (x[0] - 2), 2 * (x[1] - 1)])
    r = minimize(fun, [0.0, 0.0], g=lambda x: x[0] + x[1], lbg=[-np.inf], ubg=[2.0], names=["sum"],
                 options={"delta": 0.3, "f_scale": 1.0}, final="project", penalty_phases=False, kkt_tol=1e-4)
    assert r.status == "converged" and r.success and r.max_violation <= 1e-12
    assert r.x == pytest.approx([1.5, 0.5], abs=1e-4) and r.active == ("sum",)
    assert max(x.sum() for x in seen) <= 2 + 1e-12 and r.evaluations == len(seen) < 60
    assert r.info["projected"]["residual"] <= 1e-4
    capped = minimize(fun, [0.0, 0.0], g=lambda x: x[0] + x[1], lbg=[-np.inf], ubg=[2.0],
                      options={"delta": 0.3, "f_scale": 1.0}, final="project", penalty_phases=False,
                      kkt_tol=1e-4, max_evaluations=3)
    assert capped.status == "max_evaluations" and not capped.success


def test_evaluator_records_invalid_and_failed_designs():
    spec = build_spec(TWO_LEG, ["l1.min=-10%:+60%", "l1.max=-10%:+10%"])
    ev = Evaluator(spec)
    bad = ev(np.array([3.5, 3.2]))                   # min > max: outside the feasible set, not a crash
    assert bad.status == "invalid" and bad.area is None and "min must be less than max" in bad.message
    good = ev(spec.design.theta)
    assert good.ok and good.gradient is not None and ev.count == 2
    assert ev(spec.design.theta) is good             # cached
    rec = bad.record(spec.keys)
    assert rec["status"] == "invalid" and rec["area"] is None and not rec["complete"]


# ------------------------------------------------------------------ the two problems
BUDGET = ["l1.max + l2.max <= 7"]
TWO_LEG_AREA = annuli_area(2.25, 3.5, 2.25, 3.5, 4.0)     # the closed-form optimum, l1.max = l2.max = 3.5


@pytest.fixture(scope="module")
def ipopt_two_leg(tmp_path_factory):
    """IPOPT on max area over l1.max, l2.max within 10% with l1.max + l2.max <= 7 (``(out, dir)``)."""
    out = tmp_path_factory.mktemp("ipopt_two_leg")
    return run(TWO_LEG, ["l1.max=-10%:+10%", "l2.max=-10%:+10%"], constraints=BUDGET, solver="ipopt", out=out), out


@pytest.fixture(scope="module")
def lfopc_two_leg(tmp_path_factory):
    """LFOPC (the default outer solver) on the same problem from l1.max = 3.45, l2.max = 3.55, within
    5% (a start nearer the optimum than the model file's 3.25, 3.75, to keep the test fast)."""
    root = tmp_path_factory.mktemp("lfopc_two_leg")
    model = root / "two_leg.yaml"
    model.write_text(Path(TWO_LEG).read_text().replace("max: 3.25", "max: 3.45").replace("max: 3.75", "max: 3.55"))
    return run(str(model), ["l1.max=-5%:+5%", "l2.max=-5%:+5%"], constraints=BUDGET, out=root / "out")


def test_area_maximization_two_leg_closed_form(ipopt_two_leg):
    """max area over l1.max, l2.max with l1.max + l2.max <= 7: by the closed form the optimum is
    l1.max = l2.max = 3.5 (the arc lengths dA/dl_i.max equal); IPOPT on the traced areas."""
    out, tmp_path = ipopt_two_leg
    d = out.document
    assert out.success and d["status"] == "converged" and d["schema"] == "casws.optimize/1"
    assert d["optimum"]["l1.max"] == pytest.approx(3.5, abs=1e-3)
    assert d["area"] == pytest.approx(TWO_LEG_AREA, rel=2e-4)
    assert d["kkt"]["relative"] < 1e-3 and d["kkt"]["active"] == ["l1.max + l2.max <= 7"]
    assert d["evaluations"] == len(d["iterations"]) <= 20
    assert d["feasibility"]["max_violation"] <= 1e-7
    it = d["iterations"][0]
    assert set(it) >= {"theta", "area", "gradient", "trace_seconds", "complete"}
    doc = json.loads((tmp_path / "optimize.json").read_text())
    assert doc["optimum"] == pytest.approx(d["optimum"])
    m = casws.load_model(tmp_path / "optimized.yaml")
    assert m.legs[0].max == pytest.approx(d["optimum"]["l1.max"]) and (tmp_path / "optimize.png").stat().st_size > 0


def test_lfopc_outer_loop_ends_feasible_on_the_closed_form(lfopc_two_leg):
    """LFOPC's outer result: a converged KKT point (relative projected gradient < 1e-3), feasible
    (every scaled row within FEAS_TOL = 1e-7 of the box; the budget within 1e-7 relative), every
    design it evaluated feasible, at the closed form (l1.max within 2e-3, the area within 2e-4)."""
    d = lfopc_two_leg.document
    assert lfopc_two_leg.success and d["status"] == "converged" and d["kkt"]["relative"] < 1e-3
    assert d["solver"]["name"] == "lfopc" and d["solver"]["status"] == "converged"
    assert d["feasibility"]["max_violation"] <= 1e-7 and d["feasibility"]["end_feasible"]
    assert all(it["theta"]["l1.max"] + it["theta"]["l2.max"] <= 7 * (1 + 1e-7) for it in d["iterations"])
    assert d["optimum"]["l1.max"] == pytest.approx(3.5, abs=2e-3)
    assert d["area"] == pytest.approx(TWO_LEG_AREA, rel=2e-4)
    assert d["evaluations"] <= 16


def test_lfopc_outer_loop_within_ipopt_traces(ipopt_two_leg):
    """From IPOPT's start (the model file, both maxima within 10%): LFOPC (Dynamic-Q) takes at most
    1.5 times IPOPT's traces (5 against 6 measured; the leap-frog outer loop took 2.6 times as
    many on haug_standard), both stop at a KKT point, and the areas agree within 1e-4."""
    ipopt = ipopt_two_leg[0].document
    out = run(TWO_LEG, ["l1.max=-10%:+10%", "l2.max=-10%:+10%"], constraints=BUDGET)
    d = out.document
    assert out.success and d["solver"]["outer"] == "dynamic-q" and d["kkt"]["relative"] < 1e-3
    assert d["evaluations"] <= 1.5 * ipopt["evaluations"]
    assert d["area"] == pytest.approx(ipopt["area"], rel=1e-4)


def test_ipopt_outer_loop_stops_at_the_evaluation_budget(tmp_path):
    """IPOPT's max_iter does not bound the traces (line searches): its callbacks stop it at
    max_evaluations designs, and the result says so and reports the best design evaluated."""
    out = run(TWO_LEG, ["l1.max=-10%:+10%", "l2.max=-10%:+10%"], constraints=BUDGET, solver="ipopt",
              max_evaluations=3)
    d = out.document
    assert not out.success and d["status"] == "not_converged" and "evaluation budget exhausted" in d["message"]
    assert d["evaluations"] <= 3 + 2                     # the start, 3 in the loop, the final design
    assert d["area"] >= d["area_start"] - 1e-12


def test_outer_solvers_agree(ipopt_two_leg, lfopc_two_leg):
    """LFOPC and IPOPT reach the same optimum from different starts: areas within 1e-4 relative,
    designs within 2e-3."""
    a, b = lfopc_two_leg.document, ipopt_two_leg[0].document
    assert a["area"] == pytest.approx(b["area"], rel=1e-4)
    assert [a["optimum"][k] for k in ("l1.max", "l2.max")] == pytest.approx(
        [b["optimum"][k] for k in ("l1.max", "l2.max")], abs=2e-3)


def test_contain_two_leg_closed_form(tmp_path):
    """The least total stroke whose workspace contains a disc of radius r at distance D from both
    bases: each leg's range is exactly [D - r, D + r], stroke 4 r; verified on 10,000 points."""
    region = tmp_path / "disc.yaml"
    region.write_text("disc: {center: [2, 2.2], radius: 0.4}\n")
    keys = ["l1.min", "l1.max", "l2.min", "l2.max"]
    out = run(TWO_LEG, [f"{k}=-20%:+20%" for k in keys], contain=region, solver="ipopt", out=tmp_path)
    d = out.document
    D = math.hypot(2.0, 2.2)
    assert out.success and d["verification"]["inside"] == d["verification"]["test_points"] == 10000
    assert d["objective_value"] == pytest.approx(1.6, abs=1e-6) and d["objective_value"] < d["objective_start"]
    assert [d["optimum"][k] for k in keys] == pytest.approx([D - 0.4, D + 0.4, D - 0.4, D + 0.4], abs=1e-6)
    assert d["verification"]["smallest_margin"] > -1e-8


def test_contain_constant_class_closed_form_lfopc(tmp_path):
    """At a constant orientation phi the workspace of leg-limited small_platform is the
    intersection of three annuli about c_i = base_i - R(phi) a_i, so the least total stroke whose
    workspace contains a disc of radius r about p is 6 r, each leg's range [|p - c_i| - r,
    |p - c_i| + r].  LFOPC, the default, on an NLP of 72 points x 6 constraints (its polish once
    searched millions of active sets on such problems)."""
    phi, p, r = 0.3, np.array([2.0, 1.2]), 0.3
    region = tmp_path / "disc.yaml"
    region.write_text(f"disc: {{center: [{p[0]}, {p[1]}], radius: {r}}}\n")
    keys = [f"{leg}.{side}" for leg in ("l1", "l2", "l3") for side in ("min", "max")]
    out = run(str(MODELS / "small_platform.yaml"), [f"{k}=-50%:+150%" for k in keys], contain=region,
              workspace="constant", phi=phi)
    d = out.document
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    base = np.array([[0, 0], [4, 0], [2, 3.4]])
    plat = np.array([[-math.sqrt(3) / 8, -1 / 8], [math.sqrt(3) / 8, -1 / 8], [0, 1 / 4]])
    D = np.hypot(*(p - (base - plat @ rot.T)).T)
    assert out.success and d["verification"]["inside"] == d["verification"]["test_points"] == 10000
    assert d["objective_value"] == pytest.approx(6 * r, abs=1e-5)
    want = np.column_stack([D - r, D + r]).ravel()
    assert [d["optimum"][k] for k in keys] == pytest.approx(list(want), abs=1e-5)
