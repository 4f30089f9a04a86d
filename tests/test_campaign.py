"""The random-design campaign of issue 12: the generator, the comparison with the exact grid, and a
dozen generated designs traced by the whole ``python -m casws.trace`` process against the grid.

The designs in tests/designs/ were written by ``scripts/random_designs.py --seed 1 --n 100 --pick
16 18 36 44 45 55 63 69 71 72 74`` (eleven of the baseline campaign's 100, picked to cover every
family, several components, voids, a cusp-tipped void and a thin wedge, and the ways today's tracer
fails) plus CuikSuite's PlanarParallel example; tests/designs/designs.json is the generator's
manifest for them, so that ``python scripts/campaign.py tests/designs`` runs the same set.
Designs that today's tracer gets wrong are marked xfail (strict): when one starts passing, the
mark must go.  The file's time is mostly the dozen traces (today 2-5 s of CPU each, CuikSuite's
example stopped at the 10 s CPU limit) and their reference grids (n = 200), run two designs at a
time in worker processes (the design_runs fixture).
"""

from __future__ import annotations

import copy
import json
import math
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))

import campaign  # noqa: E402
import campaign_check as cc  # noqa: E402
import random_designs as rd  # noqa: E402

from casws.grid import grid_workspace  # noqa: E402
from casws.model import load_model, model_from_dict  # noqa: E402
from conftest import validate_json_files  # noqa: E402

DESIGNS = Path(__file__).resolve().parent / "designs"
MANIFEST = json.loads((DESIGNS / "designs.json").read_text())
ENTRIES = {e["name"]: e for e in MANIFEST["designs"]}
#: Reference grid of the traced designs (nodes per axis, tight box); campaign_check.judge doubles
#: it where only the grid-dependent checks fail (at 200 nodes the grid does not resolve the neck
#: between the middle lobes of CuikSuite's example).
GRID_N = 200
#: CPU seconds a design's whole trace process may take here (the issue's targets: 2 s median, the
#: CuikSuite example 5 s), and a wall-clock bound for a loaded machine.
TRACE_CPU_LIMIT, TRACE_TIMEOUT = 10.0, 60.0


# ------------------------------------------------------------------ the generator
def test_committed_designs_are_the_generator_s():
    """Each committed random design is what draw(seed, index, family, attempt) writes, and a valid model."""
    seed = MANIFEST["seed"]
    fams = set()
    for e in MANIFEST["designs"]:
        text = (DESIGNS / e["file"]).read_text()
        model = model_from_dict(yaml.safe_load(text), source=e["file"])
        fams.add(e["family"])
        assert f"family {e['family']}" in model.description
        if e["family"] == "cuik":
            assert text == rd.CUIK_TEXT
            continue
        index = int(e["name"].split("-")[1])
        data, info = rd.draw(seed, index, e["family"], e["attempt"])
        assert rd.to_yaml(data) == text, e["name"]
        assert info["family"] == e["family"]
    assert fams == set(rd.FAMILIES) | {"cuik"}


def test_family_features():
    """joints: asymmetric limits, some one-sided; orientation: limits; points: offset platform points."""
    seed, n = 1, 40
    for i in range(n):
        fam = rd.FAMILIES[i % 4]
        data, _ = rd.draw(seed, i, fam)
        assert ("joint_limits" in data) == (fam == "joints")
        assert ("orientation" in data) == (fam == "orientation")
        for lim in data.get("joint_limits", []):
            assert "min" in lim or "max" in lim
            if "min" in lim and "max" in lim:
                lo, hi = (float(lim[k][:-3]) for k in ("min", "max"))
                assert lo < hi and abs(lo + hi) > 1e-4        # asymmetric
        for leg in data["legs"]:
            assert 1.05 * (1 - 1e-9) <= leg["max"] / leg["min"] <= 10 * (1 + 1e-9)
        if fam == "points":
            pts = np.array(list(data["platform"].values()))
            size = max(np.ptp(pts[:, 0]), np.ptp(pts[:, 1]))
            assert np.hypot(*pts.mean(axis=0)) > 0.2 * size   # the joints are not centred on the working point


def test_singularity_family():
    """A singularity design is its base family's draw with kappa.min: the nominal pose keeps its margin
    (both aspects, or the aspect of kappa's sign there), and the campaign traces it in the constant and
    total classes only."""
    seed = 5
    for i in range(6):
        data, info = rd.draw(seed, i, "singularity")
        base, _ = rd.draw(seed, i, rd.SINGULAR_BASES[i % 3])
        assert info["base_family"] == rd.SINGULAR_BASES[i % 3]
        assert {k: v for k, v in data.items() if k not in ("name", "description", "singularity")} == \
            {k: v for k, v in base.items() if k not in ("name", "description")}
        model = model_from_dict(data)
        x, y, phi = info["nominal_pose"]
        pose = model.pose(x, y, phi)
        assert pose["constraints"]["kappa.min"] >= 0 and pose["kappa"] == pytest.approx(info["kappa_nominal"])
        sign = data["singularity"].get("sign")
        assert sign is None or (sign == "positive") == (pose["kappa"] > 0)
    entry = {"name": "d", "family": "singularity", "file": "d.yaml",
             "classes": {"phi": 0.1, "inclusive": [0, 0.2], "total": [0, 0.3]}}
    jobs = campaign.jobs({"designs": [entry]}, Path("."), maximal=True, classes=False)
    assert [j["workspace"] for j in jobs] == ["constant", "total"]


def test_screen_rejects_empty_and_negligible(tmp_path):
    base = yaml.safe_load(rd.CUIK_TEXT)
    far = copy.deepcopy(base)
    far["base"]["E"] = [20, 0]                                # l3 cannot reach: empty
    assert "empty" in rd.screen(model_from_dict(far))
    thin = {"name": "thin", "base": {"C": [-1, 0], "D": [1, 0]}, "platform": {"A": [0, 0]},
            "legs": [{"name": "l1", "base": "C", "platform": "A", "min": 1.4142, "max": 1.41425},
                     {"name": "l2", "base": "D", "platform": "A", "min": 1.4142, "max": 1.41425}]}
    assert "below" in rd.screen(model_from_dict(thin))       # two thin annuli crossing: a speck
    assert rd.screen(model_from_dict(base)) is None


def test_generate_writes_manifest(tmp_path):
    man = rd.generate(3, 1, tmp_path, with_cuik=False)
    (e,) = man["designs"]
    model = load_model(tmp_path / e["file"])
    assert e["family"] == "legs" and model.name == e["name"]
    spec = e["classes"]
    assert -math.pi <= spec["phi"] <= math.pi
    for w in ("inclusive", "total"):
        lo, hi = spec[w]
        assert math.radians(5) - 1e-9 <= hi - lo <= math.radians(60) + 1e-9 or lo == -math.pi or hi == math.pi
    assert spec["coarse_members"]["constant"] > 0
    assert json.loads((tmp_path / "designs.json").read_text())["designs"][0]["name"] == e["name"]


# ------------------------------------------------------------------ the checks
@pytest.fixture(scope="module")
def cuik():
    """CuikSuite's example, its reference grid (n = 200) and a faithful stand-in for a trace (grid n = 300)."""
    model = load_model(DESIGNS / "cuik-planar-parallel.yaml")
    ref = cc.reference(model, n=200)
    ws = grid_workspace(model, n=300, bbox="tight").to_workspace(model)
    return model, ref, ws


def _judge(model, ws, ref):
    cmp = cc.compare(model, ws, ref)
    return cmp, cc.verdict(0, True, True, cmp["failed"])


def test_faithful_workspace_is_correct(cuik):
    model, ref, ws = cuik
    cmp, v = _judge(model, ws, ref)
    assert v == "correct", cmp["failed"]
    assert abs(cmp["area_rel"]) < 1e-3 and abs(ref.area / 4.1611 - 1) < 5e-4     # the exact area of the issue
    assert (cmp["grid_components"], cmp["grid_voids"]) == (3, 0)
    assert cmp["points"]["bad"] == 0 and cmp["points"]["n"] == sum(len(lp.points) for lp in ws.loops)


def test_missing_component_is_wrong(cuik):
    model, ref, ws = cuik
    small = min(ws.components, key=lambda c: sum(abs(lp.signed_area) for lp in ws.loops if lp.component == c))
    bad = copy.deepcopy(ws)
    bad.loops = [lp for lp in bad.loops if lp.component != small]
    cmp, v = _judge(model, bad, ref)
    assert v == "WRONG"
    assert any(f.startswith("counts:") for f in cmp["failed"]) and any(f.startswith("area:") for f in cmp["failed"])


def test_area_two_percent_off_is_wrong(cuik):
    model, ref, ws = cuik
    bad = copy.deepcopy(ws)
    for lp in bad.loops:                                      # each loop scaled about its centroid: +2% area
        c = lp.xy.mean(axis=0)
        for p in lp.points:
            p.x, p.y = (np.array([p.x, p.y]) - c) * math.sqrt(1.02) + c
    cmp, v = _judge(model, bad, ref)
    assert v == "WRONG" and 0.015 < cmp["area_rel"] < 0.025
    assert any(f.startswith("area:") for f in cmp["failed"])


def test_point_off_the_boundary_is_wrong(cuik):
    """One point moved 1e-4 D inward (a member, but no non-member within 1e-6 D): only the points check fails."""
    model, ref, ws = cuik
    bad = copy.deepcopy(ws)
    lp = max(bad.loops, key=lambda lp: len(lp.points))
    k = len(lp.points) // 3
    xy = lp.xy
    t = xy[k + 1] - xy[k - 1]
    inward = np.array([-t[1], t[0]]) / np.hypot(*t)           # members on the left of an outer loop
    D = cc.diameter(np.vstack([l["points"] for l in ref.loops]))
    lp.points[k].x, lp.points[k].y = xy[k] + 1e-4 * D * inward
    cmp, v = _judge(model, bad, ref)
    assert v == "WRONG"
    assert [f.split(":")[0] for f in cmp["failed"]] == ["points"]
    assert cmp["points"]["bad"] == 1 and cmp["points"]["inside"] == 1


def test_crossing_loop_is_wrong(cuik):
    model, ref, ws = cuik
    bad = copy.deepcopy(ws)
    lp = max(bad.loops, key=lambda lp: len(lp.points))
    k = len(lp.points) // 2
    lp.points[k], lp.points[k + 1] = lp.points[k + 1], lp.points[k]   # a bow tie
    cmp, v = _judge(model, bad, ref)
    assert v == "WRONG" and any(f.startswith("loops:") for f in cmp["failed"])


def test_crossings_closed_forms():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert cc.crossings([square]) == []
    bow = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float)
    assert len(cc.crossings([bow])) == 1
    touching = square + [1, 0]                                # shares an edge and corners: no proper crossing
    assert cc.crossings([square, touching]) == []
    assert len(cc.crossings([square, square + [0.5, 0.5]])) == 2


def test_verdicts():
    assert cc.verdict(0, True, True, []) == "correct"
    assert cc.verdict(1, True, False, ["area: off"]) == "incomplete"
    assert cc.verdict(0, True, True, ["area: off"]) == "WRONG"
    assert cc.verdict(None, False, False, [], timed_out=True) == "timeout"
    assert cc.verdict(1, False, False, []) == "error"            # trace failed, no JSON
    assert cc.verdict(-11, True, True, []) == "error"
    assert cc.verdict(0, True, False, []) == "error"             # exit status and result disagree
    assert cc.verdict(0, True, True, ["counts: off"], limited=True) == "limited"
    assert cc.verdict(1, True, False, ["counts: off"], limited=True) == "incomplete"


def test_only_a_count_the_limitations_name_is_explained():
    """A void the grid sees as a pocket (1 void against 0) is explained by one note that a slit
    may join it to the outside; two differences need two notes; any other failure is not."""
    cmp = {"components": 1, "grid_components": 1, "voids": 1, "grid_voids": 0, "failed": ["counts: 1 void, 0"]}
    note = "a void of component 0 comes within the resolution of its outer boundary near (1, 2): ..."
    assert cc.explained(cmp, [note])
    assert not cc.explained(cmp, [])
    assert not cc.explained(cmp, ["an unrelated limitation"])
    assert not cc.explained({**cmp, "components": 2}, [note])                 # two differences, one note
    assert cc.explained({**cmp, "components": 2}, [note, note.replace("(1, 2)", "(3, 4)")])
    assert not cc.explained({**cmp, "failed": ["counts: x", "area: off by 1%"]}, [note])
    assert not cc.explained({**cmp, "failed": []}, [note])


def _discs(c1, c2, r=1.0):
    def member(X, Y):
        X, Y = np.asarray(X, float), np.asarray(Y, float)
        return (np.hypot(X - c1[0], Y - c1[1]) <= r) | (np.hypot(X - c2[0], Y - c2[1]) <= r)
    return member


def test_zoom_contact_and_gap():
    """Two unit discs touching at the origin meet (a contact point joins members); 0.002 apart (4 nodes of
    the first zoom grid) they do not; the non-members beside the contact never meet through it."""
    a1, a2 = np.array([-0.01, 0.003]), np.array([0.01, -0.002])
    h = 0.004 * cc.ZOOM_SPACING                              # the first zoom grid of a reference cell of 0.004
    touch = _discs((-1, 0), (1, 0))
    assert cc.zoom(touch, True, a1, a2, h, 1e-12, reach=0.006)[0] == "connected"
    gap = _discs((-1.001, 0), (1.001, 0))
    out, g, _ = cc.zoom(gap, True, a1, a2, h, 1e-12, reach=0.006)
    assert out == "separated" and 0.002 <= g < 0.002 + 3 * h
    b1, b2 = np.array([0.0, 0.01]), np.array([0.0, -0.01])
    assert cc.zoom(touch, False, b1, b2, h, 1e-12, reach=0.006)[0] == "separated"


def test_grid_counts_contact_rule(cuik):
    """With a node row on the line of the middle lobes' contact (odd n), the grid alone splits CuikSuite's
    middle component in two; the zoom at the site joins them again (three components, as in the issue)."""
    model, _, _ = cuik
    g = cc.reference(model, n=101)
    D = cc.diameter(np.vstack([lp["points"] for lp in g.loops]))
    topo = cc.grid_counts(cc.member_function(model), g, D)
    assert topo["raw"] == [4, 0]
    assert (topo["components"], topo["voids"]) == (3, 0)
    assert any(s["effect"].startswith("merged") for s in topo["sites"])


# ------------------------------------------------------------------ the designs
def _xfail(reason):
    return pytest.mark.xfail(strict=True, reason=f"issue 12: {reason}")


#: The committed designs: CuikSuite's example; two legs-only designs (rd1-072: two components); a joints
#: design; two with a void (rd1-074's with two cusp-like tips); and six that today's tracer fails.
NAMES = ["cuik-planar-parallel", "rd1-016-legs", "rd1-072-legs", "rd1-045-joints", "rd1-063-points",
         "rd1-074-orientation", "rd1-069-joints", "rd1-044-legs", "rd1-071-points", "rd1-018-orientation",
         "rd1-055-points", "rd1-036-legs"]
#: What today's tracer (chord, LFOPC) gets wrong (scripts/BENCHMARKS.md, the baseline campaign).
XFAIL = {}           # design -> why it fails (strict xfail); none fail since the classification tracer
CASES = [pytest.param(n, marks=_xfail(XFAIL[n])) if n in XFAIL else n for n in NAMES]


def test_cases_cover_the_designs():
    assert sorted(NAMES) == sorted(ENTRIES) and set(XFAIL) <= set(NAMES)


@pytest.fixture(scope="module")
def design_runs(request, tmp_path_factory):
    """``design_runs[name] -> (future of campaign.run_job's row, its folder)`` for the designs that
    test_design_against_grid will check, run two at a time in worker processes (spawned: the
    trace processes and the grid checks of two designs overlap on two cores)."""
    names = [item.callspec.params["name"] for item in request.session.items
             if item.module is request.module and getattr(item, "originalname", "") == "test_design_against_grid"]
    pool = ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"))
    runs = {}
    for name in names:
        e = ENTRIES[name]
        job = {"design": name, "family": e["family"], "file": str(DESIGNS / e["file"]), "workspace": "maximal",
               "phi": None, "phi_range": None}
        folder = tmp_path_factory.mktemp(name)
        # builds="kill": the suite does not wait for the kernels' background builds
        runs[name] = (pool.submit(campaign.run_job, job, "chord", "lfopc", TRACE_TIMEOUT, GRID_N, folder,
                                  cpu_limit=TRACE_CPU_LIMIT, builds="kill"), folder)
    yield runs
    pool.shutdown(cancel_futures=True)


@pytest.mark.parametrize("name", CASES)
def test_design_against_grid(name, design_runs):
    """The whole ``python -m casws.trace`` (chord, LFOPC) of a design, complete and correct against the grid."""
    future, folder = design_runs[name]
    row = future.result()
    validate_json_files(folder)            # what the trace wrote follows its schema
    what = row["missing"] if row["verdict"] == "incomplete" else (row["failed"] or [row["note"]])
    assert row["verdict"] == "correct", f"{row['verdict']} after {row['seconds']:.1f} s: {what}"


def test_points_check_of_a_workspace_far_smaller_than_its_design():
    """A two-leg design whose workspace (the intersection of two thin annuli, closed form) is
    2e-4 across beside coordinates of 1: points exactly on the circle |P| = l1.min pass the
    points check (the checks' membership slack is at most 1e-8 D, not casws's TOL of 1e-9 of
    the length scale, which would put the nearest non-member beyond the radius 1e-6 D), and a
    point 1e-5 D inward still fails."""
    model = model_from_dict({
        "name": "tiny-two-leg", "base": {"A": [0.0, 0.0], "B": [1.0, 0.0]}, "platform": {"P": [0.0, 0.0]},
        "legs": [{"name": "l1", "base": "A", "platform": "P", "min": 1.0, "max": 1.0001},
                 {"name": "l2", "base": "B", "platform": "P", "min": 1.0, "max": 1.0001}]})
    D = 2e-4
    assert cc.membership_tol(model, D) == pytest.approx(0.01 * cc.POINT_TOL * D)
    # on |P| = 1 between the two circles of leg 2: |P - B| in (1, 1.0001)
    th = np.linspace(math.pi / 3 + 1e-5, math.pi / 3 + 1e-4, 7)
    pts = np.column_stack([np.cos(th), np.sin(th)])
    assert np.all((np.hypot(pts[:, 0] - 1.0, pts[:, 1]) > 1.0) & (np.hypot(pts[:, 0] - 1.0, pts[:, 1]) < 1.0001))
    tight = cc.member_function(model, tol=cc.membership_tol(model, D))
    assert cc.check_points(tight, pts, D)["bad"] == 0
    loose = cc.member_function(model)                      # casws's TOL: the widening decides
    assert cc.check_points(loose, pts, D)["inside"] == len(pts)
    inward = pts * (1.0 + 1e-5 * D)
    assert cc.check_points(tight, inward, D)["inside"] == len(pts)


@pytest.mark.parametrize("builds", ["wait", "kill"])
def test_run_process_waits_for_or_kills_what_the_run_left(builds):
    """campaign.run_process: a command that leaves a process behind (as a trace leaves its build
    process, found by the tag in its environment), here one that sleeps 1.5 s. ``wait``: the call
    returns after it ended (``build_wait`` >= 1 s), not counted in ``seconds``; ``kill``: at once,
    the process killed."""
    code = ("import subprocess, sys; subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(1.5)'], "
            "start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)")
    row = campaign.run_process([sys.executable, "-c", code], timeout=30, builds=builds)
    assert row["status"] == 0 and row["seconds"] < 1.0
    if builds == "wait":
        assert row["build_wait"] >= 1.0 and row["left"] == 0
    else:
        assert row["build_wait"] < 0.5 and row["left"] == 1
