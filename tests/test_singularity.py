"""The singularity constraint kappa.min: the index, its model syntax, its exact membership and slack."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from casws.errors import ModelError
from casws.grid import default_bbox
from casws.membership import Membership, class_window
from casws.model import load_model, main as model_main, model_from_dict
from casws.singularity import sample_angles, trig_roots
from test_membership import check_certificates

MODELS = Path(__file__).resolve().parents[1] / "models"
S3 = math.sqrt(3.0)


def ibex(sing=None, **extra):
    """The 3-RPR of IBEX's continuation examples (models/ibex_3rpr.yaml) with another constraint."""
    d = {"name": "ibex", "base": {"C1": [S3 / 2, -0.5], "C2": [0, 1], "C3": [-S3 / 2, -0.5]},
         "platform": {"A1": [0.25 * S3, 0.25], "A2": [-0.25 * S3, 0.25], "A3": [0, -0.5]},
         "legs": [{"name": f"l{i}", "base": f"C{i}", "platform": f"A{i}", "min": 0.5, "max": 1.5} for i in (1, 2, 3)]}
    if sing is not None:
        d["singularity"] = sing
    d.update(extra)
    return model_from_dict(d)


def random_design(rng, sign=None, eps=None, joints=False):
    """A random 3-RPR around a pose it reaches, with a singularity constraint (and joint limits)."""
    size = 10.0 ** rng.uniform(-1, 1)
    base = rng.normal(size=(3, 2)) * size
    plat = rng.normal(size=(3, 2)) * size * rng.uniform(0.1, 0.8)
    pose = np.append(base.mean(0) + rng.normal(size=2) * 0.3 * size, rng.uniform(-math.pi, math.pi))
    c, s = math.cos(pose[2]), math.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    lengths = [np.hypot(*(pose[:2] + R @ p - b)) for b, p in zip(base, plat)]
    d = {"name": "rand", "base": {f"B{i}": list(map(float, b)) for i, b in enumerate(base)},
         "platform": {f"P{i}": list(map(float, p)) for i, p in enumerate(plat)},
         "legs": [{"name": f"l{i}", "base": f"B{i}", "platform": f"P{i}", "min": float(v / rng.uniform(1.1, 2.5)),
                   "max": float(v * rng.uniform(1.1, 2.5))} for i, v in enumerate(lengths)],
         "singularity": {"min": float(rng.uniform(0.02, 0.3) if eps is None else eps)}}
    if sign:
        d["singularity"]["sign"] = sign
    if joints:
        d["joint_limits"] = [{"leg": "l0", "at": "base", "min": "-120deg", "max": "150deg"}]
    return model_from_dict(d)


# ------------------------------------------------------------------ the index
def test_kappa_of_ibex_is_the_closed_form():
    """det [e_i^T, (R p_i) x e_i] = -(3 sqrt 3 / 4) sin(phi + 60deg) (x^2 + y^2 - 5/4 + cos(phi + 60deg))
    (the issue's closed form); kappa is it over rho prod |e_i| (rho = 0.5), with the sign of -det A."""
    m = ibex({"min": 0})
    gen = np.random.default_rng(0)
    for x, y, phi in gen.uniform(-1, 1, (50, 3)) * [1, 1, math.pi]:
        closed = -(3 * S3 / 4) * math.sin(phi + math.pi / 3) * (x * x + y * y - 1.25 + math.cos(phi + math.pi / 3))
        legs = m.legs_at(x, y, phi)
        kappa = m.pose(x, y, phi)["kappa"]
        assert kappa == pytest.approx(closed / (0.5 * np.prod(legs)), rel=1e-10, abs=1e-12)
        assert m.det_a_at(x, y, phi) == pytest.approx(-closed, rel=1e-10, abs=1e-12)


def test_kappa_of_two_legs_is_the_sine_between_them():
    """Two-leg manipulator: kappa = det [u_1^T; u_2^T], the sine of the angle from leg 1 to leg 2."""
    m = load_model(MODELS / "two_leg_L1.yaml")
    data = {"name": "two", "base": {"A": [0, 0], "B": [4, 0]}, "platform": {"P": [0, 0]},
            "legs": [{"name": "l1", "base": "A", "platform": "P", "min": 1, "max": 5},
                     {"name": "l2", "base": "B", "platform": "P", "min": 1, "max": 5}],
            "singularity": {"min": 0.1, "sign": "negative"}}
    m = model_from_dict(data)
    for x, y in ((1.0, 2.0), (3.0, -1.0), (2.0, 0.5)):
        e1, e2 = np.array([x, y]), np.array([x - 4, y])
        sine = (e1[0] * e2[1] - e1[1] * e2[0]) / (np.hypot(*e1) * np.hypot(*e2))
        pose = m.pose(x, y)
        assert pose["kappa"] == pytest.approx(sine, rel=1e-12)
        assert pose["constraints"]["kappa.min"] == pytest.approx(-sine - 0.1, rel=1e-12)


def test_det_is_a_trigonometric_polynomial_of_degree_two():
    """At a fixed point D(phi) has harmonics 0..2 only (so Q = D^2 - t^2 rho^2 prod |e_i|^2 has 0..4):
    the Fourier coefficients of 64 samples above 2 vanish, on random designs."""
    from casws.singularity import KappaFamily
    gen = np.random.default_rng(5)
    for _ in range(10):
        fam = KappaFamily.of(random_design(gen))
        x, y = gen.normal(size=(2, 7))
        ph = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        c, s = np.cos(ph)[None, :, None], np.sin(ph)[None, :, None]
        px, py = fam.pxy[:, 0], fam.pxy[:, 1]
        dx = x[:, None, None] - fam.bxy[:, 0] + c * px - s * py
        dy = y[:, None, None] - fam.bxy[:, 1] + s * px + c * py
        D, P = fam.parts(dx, dy, c, s)
        for f, n in ((D, 2), (D * D - 0.3 * P, 4)):
            h = np.abs(np.fft.rfft(f, axis=1)) / 64
            assert h[:, n + 1:].max() <= 1e-12 * max(1.0, h.max())


def test_trig_roots_find_every_sign_change():
    """Every sign change of 300 random trigonometric polynomials of degree 2 and 4 on a dense grid
    of 20001 orientations lies within 1e-3 of a root found, and |f| at the roots is at most 1e-12."""
    gen = np.random.default_rng(3)
    for n in (2, 4):
        a, b = gen.normal(size=(2, 300, n + 1))
        k = np.arange(n + 1)

        def f(phi):
            return (a[:, None] * np.cos(phi[..., None] * k) + b[:, None] * np.sin(phi[..., None] * k)).sum(-1)
        roots = trig_roots(f(np.broadcast_to(sample_angles(n), (300, 2 * n + 1))), n)
        found = np.isfinite(roots)
        assert np.abs(f(np.where(found, roots, 0.0)))[found].max() <= 1e-12
        dense = np.linspace(-np.pi, np.pi, 20001)
        fd = f(np.broadcast_to(dense, (300, dense.size)))
        rows, cols = np.nonzero(np.sign(fd[:, 1:]) != np.sign(fd[:, :-1]))
        gap = np.abs(np.angle(np.exp(1j * (np.where(found[rows], roots[rows], 0.0) - dense[cols, None]))))
        assert rows.size > 300 and np.where(found[rows], gap, np.inf).min(axis=1).max() <= 1e-3


# ------------------------------------------------------------------ membership
def _dense(model, X, Y, workspace, phi, rng, k=8001):
    """Membership by the model's own CasADi margins at k orientations of the class's window."""
    q, (lo, hi) = class_window(model, workspace, phi, rng)
    phis = np.array([lo]) if q == "fixed" else np.linspace(lo, hi, k)
    f = model.functions["margins"].map(len(phis))
    out = np.zeros(len(X), bool)
    for i, (x, y) in enumerate(zip(X, Y)):
        m = np.asarray(f(np.tile([[x], [y]], len(phis)), phis[None, :])).min(axis=0) >= 0
        out[i] = m.all() if q == "every" else m.any()
    return out


CLASSES = [("maximal", None, None), ("constant", 0.4, None), ("inclusive", None, (-0.6, 0.5)),
           ("total", None, (-0.3, 0.2))]


@pytest.mark.parametrize("workspace,phi,rng,sign", [c + (s,) for c, s in zip(CLASSES * 2, [None, "positive"] * 2 +
                                                                                   ["negative", None] * 2)])
def test_membership_matches_a_dense_phi_scan(workspace, phi, rng, sign):
    """Points not within 1e-4 of the boundary (the slack tests agree there) are members exactly when
    the CasADi margins, kappa's included, hold at some (every) one of 8001 orientations; random
    designs with both aspects or one, and with a joint limit."""
    gen = np.random.default_rng(11)
    compared = 0
    for j in range(3):
        model = random_design(gen, sign=sign, joints=j == 2)
        mem = Membership(model, workspace, phi, rng)
        b = default_bbox(model)
        X, Y = gen.uniform(b[0], b[1], 50), gen.uniform(b[2], b[3], 50)
        r = 1e-4 * max(b[1] - b[0], b[3] - b[2])
        sure = mem.member(X, Y, slack=r) == mem.member(X, Y, slack=-r)
        assert np.array_equal(mem.member(X, Y)[sure], _dense(model, X[sure], Y[sure], workspace, phi, rng))
        compared += sure.sum()
    assert compared > 100


def test_ibex_membership_cuts_out_the_band():
    """IBEX at phi = -30deg with |kappa| >= EPS: a point on the singular circle r = sqrt(5/4 - cos 30deg)
    is out, points 0.1 inside and outside it along the same ray are in where the legs allow."""
    m = ibex({"min": 0.2})
    mem = Membership(m, "constant", phi=-math.pi / 6)
    r0 = math.sqrt(1.25 - math.cos(math.pi / 6))
    ang = math.radians(5.0)                      # the arm towards C1 crosses the circle there
    rr = np.array([r0, r0 - 0.1, r0 + 0.1])
    got = mem.member(rr * math.cos(ang), rr * math.sin(ang))
    free = Membership(ibex(), "constant", phi=-math.pi / 6).member(rr * math.cos(ang), rr * math.sin(ang))
    assert free.all() and list(got) == [False, True, True]


@pytest.mark.parametrize("workspace,phi,rng", CLASSES)
def test_slack_certificates_with_kappa(workspace, phi, rng):
    """A centre that fails the test widened by r has no member within r, one that passes the test
    narrowed by r has only members within r (300 points of each disc): kappa's Lipschitz bound."""
    gen = np.random.default_rng(2)
    models = [random_design(gen, sign=sign, joints=j == 3) for j, sign in enumerate((None, "positive", "negative", None))]
    assert check_certificates(models, workspace, phi, rng, gen, 150, (50, 500)) > 150


def test_both_aspects_at_zero_constrain_nothing():
    """|kappa| >= 0 holds everywhere: the same membership as without the constraint."""
    gen = np.random.default_rng(4)
    m0, m1 = ibex(), ibex({"min": 0})
    X, Y = gen.uniform(-1.5, 1.5, (2, 3000))
    assert np.array_equal(Membership(m0).member(X, Y), Membership(m1).member(X, Y))


def test_one_aspect_and_the_other_split_the_workspace():
    """kappa >= 0 and -kappa >= 0 at a constant phi: members of the model without the constraint are in
    exactly one of them (up to the singular curve, which random points miss)."""
    gen = np.random.default_rng(6)
    X, Y = gen.uniform(-1.5, 1.5, (2, 5000))
    kw = dict(workspace="constant", phi=-math.pi / 6)           # the singular circle crosses the arms
    free = Membership(ibex(), **kw).member(X, Y)
    pos = Membership(ibex({"min": 0, "sign": "positive"}), **kw).member(X, Y)
    neg = Membership(ibex({"min": 0, "sign": "negative"}), **kw).member(X, Y)
    assert np.array_equal(pos | neg, free) and not (pos & neg).any() and pos.sum() > 100 and neg.sum() > 100


# ------------------------------------------------------------------ the model file
@pytest.mark.parametrize("sing,key,what", [
    ({"min": 0.1, "side": "up"}, "singularity.side", "unknown key"),
    ({"min": -0.1}, "singularity.min", "must be a number >= 0"),
    ({"min": 0.1, "sign": "both"}, "singularity.sign", "must be one of positive, negative"),
    ({"sign": "positive"}, "singularity.min", "missing required key"),
    ({"min": "abc"}, "singularity.min", "must be a number"),
    ([0.1], "singularity", "must be a mapping"),
])
def test_bad_singularity_entries(sing, key, what):
    with pytest.raises(ModelError) as exc:
        ibex(sing)
    assert exc.value.keypath == key and what in str(exc.value)


def test_singularity_needs_a_square_matrix():
    """Four legs with an orientation coordinate, or three without, have no square kappa matrix."""
    d = {"name": "four", "base": {"A": [0, 0], "B": [4, 0], "C": [0, 4], "D": [4, 4]}, "platform": {"P": [0, 0]},
         "legs": [{"name": f"l{i}", "base": b, "platform": "P", "min": 1, "max": 5} for i, b in enumerate("ABC")],
         "singularity": {"min": 0.1}}
    with pytest.raises(ModelError, match="two legs on a model with no orientation coordinate; this one has 3"):
        model_from_dict(d)


def test_model_cli_reports_kappa_and_rejects_bad_input(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text((MODELS / "ibex_3rpr.yaml").read_text())
    assert model_main([str(path), "--pose", "0.3", "0.1", "-30deg"]) == 0
    pose = json.loads(capsys.readouterr().out)
    closed = -(3 * S3 / 4) * math.sin(math.pi / 6) * (0.1 - 1.25 + math.cos(math.pi / 6))
    assert pose["kappa"] == pytest.approx(closed / (0.5 * np.prod(list(pose["legs"].values()))), rel=1e-10)
    assert pose["constraints"]["kappa.min"] == pytest.approx(abs(pose["kappa"]) - 0.2, rel=1e-12)
    path.write_text(path.read_text().replace("singularity: {min: 0.2}", "singularity: {min: 0.2, sign: up}"))
    assert model_main([str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"casws: error: {path}: singularity.sign: must be one of positive, negative, got 'up'"]


def test_leg_name_kappa_is_reserved():
    d = {"name": "x", "base": {"A": [0, 0], "B": [4, 0]}, "platform": {"P": [0, 0]},
         "legs": [{"name": "kappa", "base": "A", "platform": "P", "min": 1, "max": 5},
                  {"name": "l2", "base": "B", "platform": "P", "min": 1, "max": 5}]}
    with pytest.raises(ModelError, match="reserved"):
        model_from_dict(d)


# ------------------------------------------------------------------ the gradient
@pytest.mark.parametrize("method", ["chord", "ray"])
def test_area_gradient_with_kappa_active(method):
    """IBEX at phi = -30deg, |kappa| >= 0.2 cutting its three arms: the exact gradient, kappa.min's too,
    within 2% of central differences of exact-grid areas (n = 800)."""
    import casws
    from casws.design import Design
    from casws.gradient_check import grid_gradient
    d = Design.from_file(MODELS / "ibex_3rpr.yaml", ["kappa.min", "l1.max", "base.C2.y"])
    kw = {"workspace": "constant", "phi": -math.pi / 6}
    ws = casws.trace_workspace(d.model, method=method, **kw)
    assert ws.complete and sum("kappa.min" in p.active for lp in ws.loops for p in lp.points) > 20
    g = ws.area_gradient(d)
    fd = grid_gradient(d, n=800, **kw)
    for k in d.keys:
        assert g[k] == pytest.approx(fd[k]["fd"], rel=0.02), k


def test_contain_the_largest_singularity_margin(tmp_path):
    """casws.optimize on a model with kappa.min: the largest EPS whose workspace (IBEX at phi = -30deg)
    still contains the disc of radius 0.1 about the origin is the least |kappa| over the disc, here
    sampled on 21 circles of 3601 points (IPOPT; verified on the 10,000 test points)."""
    from casws.optimize import run
    region = tmp_path / "disc.yaml"
    region.write_text("disc: {center: [0, 0], radius: 0.1}\n")
    out = run(str(MODELS / "ibex_3rpr.yaml"), ["kappa.min=-90%:+2000%"], contain=region, objective="-kappa.min",
              workspace="constant", phi=-math.pi / 6, solver="ipopt", out=tmp_path)
    d = out.document
    kappa = load_model(MODELS / "ibex_3rpr.yaml").functions["kappa"]
    t = np.linspace(0, 2 * np.pi, 3601)
    r = np.repeat(np.linspace(0, 0.1, 21), t.size)
    pts = np.vstack([r * np.tile(np.cos(t), 21), r * np.tile(np.sin(t), 21)])
    least = float(np.abs(np.asarray(kappa.map(pts.shape[1])(pts, np.full((1, pts.shape[1]), -math.pi / 6)))).min())
    assert out.success and d["verification"]["inside"] == d["verification"]["test_points"] == 10000
    assert d["optimum"]["kappa.min"] == pytest.approx(least, rel=1e-7)
