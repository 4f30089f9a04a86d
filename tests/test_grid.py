"""The discretization method (casws.grid) against closed forms, dense phi
sampling and the CasADi margins of the model."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from casws.grid import (annuli_area, default_bbox, grid_workspace, lens_area, membership,
                        phi_intervals, shoelace)
from casws.model import load_model, model_from_dict

MODELS = Path(__file__).resolve().parents[1] / "models"


def model(name):
    if name == "haug_tight":
        return haug_tight()
    return load_model(MODELS / f"{name}.yaml")


def haug_tight():
    """haug_standard with tight, asymmetric joint limits that shape the boundary."""
    data = yaml.safe_load((MODELS / "haug_standard.yaml").read_text())
    data["name"] = "haug-tight"
    data["joint_limits"] = [{"leg": leg, "at": at, "min": lo, "max": hi}
                            for leg in ("l1", "l2", "l3")
                            for at, lo, hi in (("platform", "-45deg", "40deg"), ("base", "-50deg", "50deg"))]
    return model_from_dict(data, source="haug_tight (test)")


def model_without(name, *keys, **extra):
    if name == "haug_tight" and keys == ("joint_limits",):
        name = "haug_standard"
    data = yaml.safe_load((MODELS / f"{name}.yaml").read_text())
    for k in keys:
        data.pop(k, None)
    data.update(extra)
    return model_from_dict(data, source=f"{name} (modified)")


# ----------------------------------------------------------- closed forms
def test_lens_area_limits():
    assert lens_area(1.0, 2.0, 3.5) == 0.0
    assert lens_area(1.0, 3.0, 1.0) == pytest.approx(math.pi)
    # two unit discs at distance 1: 2 pi / 3 - sqrt(3) / 2
    assert lens_area(1.0, 1.0, 1.0) == pytest.approx(2 * math.pi / 3 - math.sqrt(3) / 2)
    # the lens by numerical quadrature
    xs = np.linspace(-3, 3, 1201)
    X, Y = np.meshgrid(xs, xs)
    num = np.count_nonzero((X ** 2 + Y ** 2 <= 2.5 ** 2) & ((X - 4) ** 2 + Y ** 2 <= 3.25 ** 2)) * (xs[1] - xs[0]) ** 2
    assert lens_area(2.5, 3.25, 4.0) == pytest.approx(num, rel=5e-3)


@pytest.mark.parametrize("name, n_comp", [("two_leg_L1", 2), ("two_leg_L2", 2), ("two_leg_L3", 1)])
def test_two_leg_area_against_intersecting_annuli(name, n_comp):
    m = model(name)
    l1, l2 = m.legs
    d = math.dist(l1.base_xy, l2.base_xy)
    exact = annuli_area(l1.min, l1.max, l2.min, l2.max, d)
    res = grid_workspace(m, n=200)
    assert res.area == pytest.approx(exact, rel=2e-3)          # measured about 4e-4
    coarse = grid_workspace(m, n=200, refine=False)
    assert abs(res.area - exact) < abs(coarse.area - exact)     # refinement helps
    assert res.n_components == n_comp and res.n_voids == 0
    for lp in res.loops:
        assert lp["closed"] and lp["kind"] == "outer" and shoelace(lp["points"]) > 0
        # every refined vertex lies on the boundary of the annuli
        p = lp["points"]
        r1 = np.hypot(p[:, 0] - l1.base_xy[0], p[:, 1] - l1.base_xy[1])
        r2 = np.hypot(p[:, 0] - l2.base_xy[0], p[:, 1] - l2.base_xy[1])
        dist = np.min(np.abs(np.column_stack([r1 - l1.min, r1 - l1.max, r2 - l2.min, r2 - l2.max])), axis=1)
        assert dist.max() < 1e-8


def test_bbox_clips_the_workspace():
    m = model("two_leg_L3")
    full = grid_workspace(m, n=160)
    b = default_bbox(m)
    upper = grid_workspace(m, n=160, bbox=(b[0], b[1], 0.0, b[3]))
    assert upper.area == pytest.approx(full.area / 2, rel=2e-3)   # symmetric about y = 0


# ---------------------------------------------- membership against sampling
def brute_feasible(m, x, y, phi):
    """Dense-sampling reference, written straight from (3.2)-(3.16), (4.15):
    feasible[k, j] for point k and phi[j]."""
    x, y = np.asarray(x, float)[:, None], np.asarray(y, float)[:, None]
    c, s = np.cos(phi)[None, :], np.sin(phi)[None, :]
    ok = np.ones((x.shape[0], phi.size), bool)
    vec = []
    for leg in m.legs:
        (bx, by), (px, py) = leg.base_xy, leg.platform_xy
        ax, ay = x + px * c - py * s, y + px * s + py * c     # platform joint
        dx, dy = ax - bx, ay - by
        vec.append((dx, dy))
        length = np.sqrt(dx ** 2 + dy ** 2)
        ok &= (length >= leg.min) & (length <= leg.max)
    if m.joint_limits:
        k, j = np.nonzero(ok)                  # angles only where the legs fit
        keep = np.ones(k.size, bool)
        for jl in m.joint_limits:
            dx, dy = vec[jl.leg_index][0][k, j], vec[jl.leg_index][1][k, j]
            nx, ny = (-s[0, j], c[0, j]) if jl.at == "platform" else (0.0, 1.0)
            ang = np.arctan2(nx * dy - ny * dx, nx * dx + ny * dy)
            if jl.min is not None:
                keep &= ang >= jl.min
            if jl.max is not None:
                keep &= ang <= jl.max
        ok[k[~keep], j[~keep]] = False
    if m.orientation:
        ok &= (phi >= m.orientation[0]) & (phi <= m.orientation[1])
    return ok


def tight_box(m):
    res = grid_workspace(m, n=60, refine=False)
    pts = np.vstack([lp["points"] for lp in res.loops])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    w = 0.05 * (hi - lo)
    return lo[0] - w[0], hi[0] + w[0], lo[1] - w[1], hi[1] + w[1]


def dense(m, x, y, nphi=20000):
    phi = np.linspace(-math.pi, math.pi, nphi, endpoint=False)
    return np.concatenate([brute_feasible(m, x[k:k + 50], y[k:k + 50], phi).any(axis=1)
                           for k in range(0, x.size, 50)])


@pytest.mark.parametrize("name", ["haug_standard", "merlet_M3_centroid", "haug_tight"])
def test_membership_against_dense_phi_sampling(name):
    m = model(name)
    # The box of the model without joint limits: for haug it holds all four
    # components of the unlimited platform, of which the limits keep one.
    b = tight_box(model_without(name, "joint_limits"))
    X, Y = np.meshgrid(np.linspace(b[0], b[1], 25), np.linspace(b[2], b[3], 25))
    x, y = X.ravel(), Y.ravel()
    nphi = 20000
    brute = dense(m, x, y, nphi)
    exact = membership(m, x, y)
    assert 30 < exact.sum() < x.size - 30       # the grid sees inside and outside
    # Sampling finding a feasible phi where membership says none: membership wrong.
    assert not np.any(brute & ~exact)
    # Membership may only see more where the feasible phi set is narrower than a sample step.
    for k in np.nonzero(exact & ~brute)[0]:
        width = sum(hi - lo for lo, hi in phi_intervals(m, x[k], y[k]))
        assert width < 2 * (2 * math.pi / nphi), (x[k], y[k], width)
    # The comparison is sensitive to the joint limits on this grid.
    if m.joint_limits:
        loose = membership(model_without(name, "joint_limits"), x, y)
        assert np.count_nonzero(loose & ~exact) > 30


def test_joint_angle_roots_are_needed(monkeypatch):
    """On haug_tight the joint limits bound the phi intervals: leaving out their
    roots as candidates (only leg-length roots and midpoints) loses members.
    Guards the sensitivity of the sampling comparison above."""
    from casws.membership import Membership
    m = haug_tight()
    b = tight_box(m)
    X, Y = np.meshgrid(np.linspace(b[0], b[1], 61), np.linspace(b[2], b[3], 61))
    x, y = X.ravel(), Y.ravel()
    exact = membership(m, x, y)
    coefficients = Membership._coefficients

    def lengths_only(self, xs, ys, lim):          # the leg-length equations come first
        a, b_, c = coefficients(self, xs, ys, lim)
        n = len(lim.hi) + int((lim.lo > 0).sum())
        return a[:, :n], b_[:, :n], c[:, :n]

    monkeypatch.setattr(Membership, "_coefficients", lengths_only)
    crippled = membership(m, x, y)
    assert np.count_nonzero(exact & ~crippled) >= 3
    k = np.nonzero(exact & ~crippled)[0]
    assert dense(m, x[k], y[k]).all()        # sampling confirms the members the crippled test lost


def test_membership_with_orientation_limits():
    m = model_without("merlet_M3_centroid", orientation=["-10deg", "10deg"])
    free = model("merlet_M3_centroid")
    b = tight_box(free)
    X, Y = np.meshgrid(np.linspace(b[0], b[1], 25), np.linspace(b[2], b[3], 25))
    x, y = X.ravel(), Y.ravel()
    phi = np.linspace(-math.pi, math.pi, 20000, endpoint=False)
    phi = phi[(phi >= m.orientation[0]) & (phi <= m.orientation[1])]
    brute = brute_feasible(m, x, y, phi).any(axis=1)
    exact = membership(m, x, y)
    assert not np.any(brute & ~exact)
    assert np.count_nonzero(exact & ~brute) <= 2
    assert np.all(~exact | membership(free, x, y))                # a subset
    assert 0 < exact.sum() < membership(free, x, y).sum()
    for k in np.nonzero(exact)[0][::7]:
        for lo, hi in phi_intervals(m, x[k], y[k]):
            assert m.orientation[0] - 1e-12 <= lo <= hi <= m.orientation[1] + 1e-12


# ------------------------------------------ against the model's CasADi margins
@pytest.mark.parametrize("name", ["haug_standard", "merlet_M3_centroid", "merlet_M1_C", "haug_nonconvex"])
def test_phi_intervals_against_margins_at(name):
    m = model(name)
    res = grid_workspace(m, n=40, refine=False)
    Y, X = np.meshgrid(res.ys, res.xs, indexing="ij")
    rng = np.random.default_rng(1)
    inside = np.flatnonzero(res.inside)
    outside = np.flatnonzero(~res.inside)
    assert inside.size > 20
    for k in rng.choice(inside, 20, replace=False):
        x, y = X.flat[k], Y.flat[k]
        intervals = phi_intervals(m, x, y)
        assert intervals
        for lo, hi in intervals:
            mid = m.margins_at(x, y, 0.5 * (lo + hi))
            assert min(mid.values()) >= -1e-9, (x, y, lo, hi, mid)
            if hi - lo < 2 * math.pi - 1e-9:
                # an interval ends where a constraint is active
                for end in (lo, hi):
                    assert abs(min(m.margins_at(x, y, end).values())) < 1e-7
    phis = np.linspace(-math.pi, math.pi, 73)
    for k in rng.choice(outside, 10, replace=False):
        x, y = X.flat[k], Y.flat[k]
        assert all(min(m.margins_at(x, y, p).values()) < 0 for p in phis)


@pytest.mark.parametrize("name", ["haug_standard", "merlet_M2_C", "two_leg_L1"])
def test_numpy_margins_match_the_model(name):
    from casws.grid import margins
    m = model(name)
    rng = np.random.default_rng(3)
    b = default_bbox(m)
    for _ in range(25):
        x, y, phi = rng.uniform(b[0], b[1]), rng.uniform(b[2], b[3]), rng.uniform(-math.pi, math.pi)
        ref = m.margins_at(x, y, phi)
        got = [float(v) for v in margins(m, x, y, phi)]
        assert got == pytest.approx(list(ref.values()), abs=1e-12)


# ----------------------------------------------- Haug's standard platform
def test_haug_standard_area_stable_under_refinement():
    m = model("haug_standard")
    a100 = grid_workspace(m, n=100)
    a300 = grid_workspace(m, n=300)
    assert a100.area == pytest.approx(a300.area, rel=5e-3)
    assert a100.n_components == a300.n_components == 1      # the single region of Figure 3-3
    assert a300.n_voids == 0


def test_haug_standard_without_joint_limits_has_four_components():
    m = model_without("haug_standard", "joint_limits")
    res = grid_workspace(m, n=150)
    assert res.n_components == 4 and res.n_voids == 0
    limited = grid_workspace(model("haug_standard"), n=150)
    assert res.area > limited.area


def test_void_loop_is_clockwise_inside_its_component():
    res = grid_workspace(model("merlet_M3_C_fig5-2"), n=120)
    assert res.n_components == 1 and res.n_voids == 1
    outer = [lp for lp in res.loops if lp["kind"] == "outer"][0]
    void = [lp for lp in res.loops if lp["kind"] == "void"][0]
    assert shoelace(outer["points"]) > 0 > shoelace(void["points"])
    assert void["component"] == outer["component"] == 0
    assert res.area == pytest.approx(sum(shoelace(lp["points"]) for lp in res.loops))
    # the void's points are not members, points just inside the outer loop are
    c = void["points"].mean(axis=0)
    assert not membership(model("merlet_M3_C_fig5-2"), c[0], c[1])
    d = res.to_dict()
    assert d["n_voids"] == 1 and len(d["loops"]) == 2


def test_phi_intervals_wrap_around_pi():
    """The standard platform with A and B swapped sits at phi + pi: its feasible
    intervals cross the +-pi cut and come back as one interval with hi > pi."""
    std = model_without("haug_standard", "joint_limits")      # (xi turns with N_U)
    data = yaml.safe_load((MODELS / "haug_standard.yaml").read_text())
    data.pop("joint_limits")
    data["platform"] = {"A": [1, 0], "B": [-1, 0]}
    swapped = model_from_dict(data, source="swapped")
    (lo, hi), = phi_intervals(std, 1.0, 1.3)
    (lo2, hi2), = phi_intervals(swapped, 1.0, 1.3)
    assert lo < 0 < hi
    assert lo2 == pytest.approx(lo + math.pi) and hi2 == pytest.approx(hi + math.pi) and hi2 > math.pi
    assert membership(swapped, 1.0, 1.3)


def test_tight_bbox_and_workspace_json(tmp_path):
    m = model("haug_standard")
    tight = grid_workspace(m, n=120, bbox="tight")
    wide = grid_workspace(m, n=120)
    assert tight.bbox[1] - tight.bbox[0] < wide.bbox[1] - wide.bbox[0]
    assert tight.area == pytest.approx(wide.area, rel=3e-3)
    ws = tight.to_workspace(m)
    assert ws.method == "grid" and ws.area == pytest.approx(tight.area)
    assert ws.n_components == 1 and ws.n_voids == 0
    thr = {n: 1e-5 * (2.0 if u == "length" else 1.0)        # active_tol x the model scale (2 for haug)
           for n, u in zip(m.constraint_names, m.constraint_units)}
    for p in ws.loops[0].points[::5]:
        assert p.phi is not None and p.active            # some constraint is active on the boundary
        mg = m.margins_at(p.x, p.y, p.phi)
        assert min(mg.values()) > -1e-6
        assert {n for n, v in mg.items() if abs(v) <= thr[n] - 1e-9} <= set(p.active)
        assert set(p.active) <= {n for n, v in mg.items() if abs(v) <= thr[n] + 1e-9}
        assert p.legs == pytest.approx(list(m.legs_at(p.x, p.y, p.phi)), abs=1e-12)
    out = tmp_path / "grid.json"
    ws.to_json(out)
    from casws.result import Workspace
    back = Workspace.from_json(out)
    assert back.area == pytest.approx(tight.area) and back.method == "grid"


def test_cli(tmp_path, capsys):
    from casws.grid import main
    out = tmp_path / "r.json"
    assert main([str(MODELS / "two_leg_L3.yaml"), "--grid", "80", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "components: 1" in text and out.exists()
    assert main([str(MODELS / "two_leg_L3.yaml"), "--grid", "1"]) == 2


@pytest.mark.parametrize("centre, n_loops", [(True, 1), (False, 2)])
def test_marching_squares_saddle(centre, n_loops):
    from casws.marching import _march
    field = np.zeros((4, 4), bool)
    field[1, 1] = field[2, 2] = True          # diagonal neighbours: a saddle cell between them
    loops = _march(field, lambda j, i: centre)
    assert len(loops) == n_loops
    assert sum(len(lp) for lp in loops) == 8   # each of the 8 crossing edges used once
    assert len(set(np.concatenate(loops).tolist())) == 8
    # the outer ring of a 3 x 3 block with a hole in the middle: an outer loop and a void
    ring = np.zeros((5, 5), bool)
    ring[1:4, 1:4] = True
    ring[2, 2] = False
    assert len(_march(ring, lambda j, i: True)) == 2


# ----------------------------------------------------------- workspace classes
@pytest.mark.parametrize("name, rng", [("haug_tight", (-0.1, 0.05)), ("merlet_M3_centroid", (0.5, 0.9))])
def test_class_membership_against_dense_phi(name, rng):
    """total = every phi of the range feasible, inclusive = some phi, by 1001 samples of the range:
    the exact test never contradicts the samples in the safe direction (total implies all samples
    feasible, any sample feasible implies inclusive), and disagrees otherwise only at a few points
    where the feasible (or infeasible) phi set is thinner than a sample spacing."""
    from casws.grid import class_membership, feasible_at
    m = model(name)
    lo, hi, ylo, yhi = default_bbox(m)
    rs = np.random.default_rng(6)
    x, y = rs.uniform(lo, hi, 1500), rs.uniform(ylo, yhi, 1500)
    ph = np.linspace(rng[0], rng[1], 1001)
    dense = feasible_at(m, x[:, None], y[:, None], ph[None, :])
    total = class_membership(m, x, y, "total", phi_range=rng)
    inclusive = class_membership(m, x, y, "inclusive", phi_range=rng)
    assert np.all(~total | dense.all(axis=1)) and np.all(~dense.any(axis=1) | inclusive)
    assert (dense.all(axis=1) & ~total).sum() <= 3 and (inclusive & ~dense.any(axis=1)).sum() <= 3
    assert 0 < total.sum() < inclusive.sum() < membership(m, x, y).sum() + 1
    c = class_membership(m, x, y, "constant", phi=0.5 * (rng[0] + rng[1]))
    assert np.all(~total | c) and np.all(~c | inclusive)
