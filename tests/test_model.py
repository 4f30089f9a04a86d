"""The model layer: files in models/, the loader and its errors, and the CasADi graphs.

Every number is checked against a value derived by hand from the thesis's
equations, with the tolerance stated next to it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import casws
from casws.errors import ModelError
from casws.model import load_model, main, planar_model_files

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "models"

MODEL_FILES = planar_model_files(MODELS)       # the spatial ones: tests/test_spatial_model.py
HAUG_FILES = sorted(MODELS.glob("haug_*.yaml"))
TWO_LEG_FILES = sorted(MODELS.glob("two_leg_*.yaml"))
MERLET_FILES = sorted(MODELS.glob("merlet_*.yaml"))

EXACT = 1e-12        # abs/rel tolerance for closed-form values (a few float operations)
FD_STEP = 1e-6       # central differences: truncation ~ h^2 ~ 1e-12, rounding ~ eps/h ~ 1e-10
FD_TOL = 1e-7        # ... so agreement to 1e-7 (relative to max(1, |J|)) is a real check


def ids(paths):
    return [p.stem for p in paths]


def load(name):
    return load_model(MODELS / f"{name}.yaml")


def flat(dm):
    return np.asarray(dm, dtype=float).reshape(-1)


def rot(phi):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


# ============================================================ models/ loads
def test_models_directory_is_complete():
    """The thesis's manipulators of issue 2 are all there."""
    names = {p.stem for p in MODEL_FILES}
    expected = {"two_leg_L1", "two_leg_L2", "two_leg_L3", "haug_standard", "haug_nonconvex",
                "merlet_M3_C_fig5-2"}
    expected |= {f"merlet_M{i}_{wp}" for i in range(1, 5) for wp in ("centroid", "C")}
    assert expected <= names
    # 3 x 3 arrangements of Figures 3-3..3-6 around the standard case: 4 figures x 8
    # non-standard designs, of which the 4 single-leg-1 designs are shared by two figures.
    assert len([n for n in names if n.startswith("haug_l")]) == 4 * 8 - 4


@pytest.mark.parametrize("path", MODEL_FILES, ids=ids(MODEL_FILES))
def test_every_model_loads_without_warning(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")        # a triangle mismatch warning would fail here
        m = load_model(path)
    assert m.source == str(path)
    assert len(m.legs) == (2 if path.stem.startswith("two_leg") else 3)
    assert m.has_w == (not path.stem.startswith("two_leg"))
    assert m.dof == (2 if path.stem.startswith("two_leg") else 3)
    # the summary of python -m casws.model names the model and every constraint
    text = m.summary()
    assert m.name in text and all(n in text for n in m.constraint_names)


@pytest.mark.parametrize("name, limits", [
    ("two_leg_L1", [(2.25, 3.25), (2.25, 3.75)]),          # Table 2-1
    ("two_leg_L2", [(2.00, 3.25), (2.00, 3.75)]),
    ("two_leg_L3", [(1.75, 3.25), (1.75, 3.75)]),
    ("haug_standard", [(math.sqrt(2), 2), (math.sqrt(2), 2), (1, math.sqrt(3))]),   # Table 3-2
    ("haug_nonconvex", [(0.75 * math.sqrt(2), 2.5), (0.75 * math.sqrt(2), 2.5), (1, 1.25 * math.sqrt(3))]),
    ("merlet_M1_centroid", [(2, 8), (5, 25), (10, 25)]),
    ("merlet_M4_C", [(2, 8), (5, 25), (10, 25)]),
    ("merlet_M3_C_fig5-2", [(5, 20), (5, 20), (5, 20)]),
])
def test_leg_limits(name, limits):
    m = load(name)
    assert np.array([(leg.min, leg.max) for leg in m.legs]) == pytest.approx(np.array(limits, float), rel=EXACT)


def test_haug_standard_constraints():
    """Section 3.5: xi_i and zeta_i in [-90deg, 90deg] on all three legs, no phi limits."""
    m = load("haug_standard")
    legs = [f"l{i}.{s}" for i in (1, 2, 3) for s in ("min", "max")]
    angles = [f"{a}{i}.{s}" for a in ("xi", "zeta") for i in (1, 2, 3) for s in ("min", "max")]
    assert list(m.constraint_names) == legs + angles
    assert m.orientation is None
    for jl in m.joint_limits:
        assert (jl.min, jl.max) == pytest.approx((-math.pi / 2, math.pi / 2), rel=EXACT)
    nc = load("haug_nonconvex")
    assert [(j.leg, j.at, j.min, j.max) for j in nc.joint_limits] == \
        [(j.leg, j.at, j.min, j.max) for j in m.joint_limits]


def test_variations_script_regenerates_identical_files(tmp_path):
    """scripts/make_variations.py, run into an empty directory holding only the
    standard case, writes byte for byte the files that are in models/."""
    shutil.copy(MODELS / "haug_standard.yaml", tmp_path / "haug_standard.yaml")
    res = subprocess.run([sys.executable, str(REPO / "scripts" / "make_variations.py"), "--models", str(tmp_path)],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    generated = sorted(p.name for p in tmp_path.iterdir() if p.name != "haug_standard.yaml")
    in_repo = sorted(p.name for p in MODELS.iterdir()
                     if (p.name.startswith("haug_") and p.name != "haug_standard.yaml") or p.name == "variations.json")
    assert generated == in_repo
    for name in generated:
        assert (tmp_path / name).read_bytes() == (MODELS / name).read_bytes(), name


def test_variations_are_25_percent_steps():
    """Each variation file changes exactly the limits its name says, by x0.75 (dn) or x1.25 (up)."""
    std = load("haug_standard")
    for path in HAUG_FILES:
        if path.stem in ("haug_standard", "haug_nonconvex"):
            continue
        factors = {}
        for mod in path.stem[len("haug_"):].split("_"):       # e.g. "l1max-up"
            lim, step = mod.split("-")
            factors[(lim[:2], lim[2:])] = {"dn": 0.75, "up": 1.25}[step]
        m = load_model(path)
        for a, b in zip(std.legs, m.legs):
            assert b.min == pytest.approx(a.min * factors.get((a.name, "min"), 1.0), rel=EXACT), path.stem
            assert b.max == pytest.approx(a.max * factors.get((a.name, "max"), 1.0), rel=EXACT), path.stem
        assert m.joint_limits == std.joint_limits


def test_variations_json_grid():
    """Rows top to bottom: y-leg raised, kept, lowered; columns: x-leg lowered, kept, raised."""
    figs = json.loads((MODELS / "variations.json").read_text())
    assert set(figs) == {"3-3", "3-4", "3-5", "3-6", "3-7"}
    assert figs["3-7"] == {"model": "haug_nonconvex"}
    steps = ("-dn", "", "-up")
    for fig, (lim, lx, ly) in {"3-3": ("max", "l1", "l2"), "3-4": ("max", "l1", "l3"),
                               "3-5": ("min", "l1", "l2"), "3-6": ("min", "l1", "l3")}.items():
        grid = figs[fig]["rows_top_to_bottom"]
        for r, sy in enumerate(reversed(steps)):
            for c, sx in enumerate(steps):
                mods = [f"{lx}{lim}{sx}" if sx else "", f"{ly}{lim}{sy}" if sy else ""]
                stem = "haug_" + "_".join(m for m in mods if m) if any(mods) else "haug_standard"
                assert grid[r][c] == stem, (fig, r, c)
                assert (MODELS / f"{stem}.yaml").exists()


# ================================================== inverse kinematics by hand
TWO_LEG_POSES = [(1.0, 2.0), (4.0, 3.0), (0.0, -2.5), (1.8203125, 2.0613), (-1.3, 0.4), (2.0, 0.0)]


@pytest.mark.parametrize("path", TWO_LEG_FILES, ids=ids(TWO_LEG_FILES))
def test_ik_two_leg(path):
    """(2.18): l1 = |P|, l2 = |P - (4, 0)|; phi is ignored."""
    m = load_model(path)
    for x, y in TWO_LEG_POSES:
        expected = [math.hypot(x, y), math.hypot(x - 4.0, y)]
        assert m.legs_at(x, y) == pytest.approx(expected, rel=EXACT, abs=EXACT)
        assert m.legs_at(x, y, 1.234) == pytest.approx(expected, rel=EXACT, abs=EXACT)
    assert m.legs_at(4.0, 3.0) == pytest.approx([5.0, 3.0], rel=EXACT)


HAUG_POSES = [(0.0, 1.0, 0.0), (1.0, math.sqrt(3), 0.0), (0.5, 1.2, 0.3), (-0.4, 1.5, -1.0),
              (2.0, 0.5, 2.5), (1.1, -0.7, -2.9)]


@pytest.mark.parametrize("path", [MODELS / "haug_standard.yaml", MODELS / "haug_nonconvex.yaml",
                                  MODELS / "haug_l1max-up_l2max-dn.yaml"], ids=lambda p: p.stem)
def test_ik_haug(path):
    """(3.3) with r = 1, C = (-1, 0), D = (1, 0), E = (2, 0) (Table 3-1)."""
    m = load_model(path)
    for x, y, phi in HAUG_POSES:
        c, s = math.cos(phi), math.sin(phi)
        expected = [math.hypot(x - c + 1, y - s), math.hypot(x - c - 1, y - s), math.hypot(x + c - 2, y + s)]
        assert m.legs_at(x, y, phi) == pytest.approx(expected, rel=EXACT, abs=EXACT)
    # platform horizontal above the base at P = (0, 1): A = (-1, 1), B = (1, 1)
    assert m.legs_at(0, 1, 0) == pytest.approx([1.0, math.sqrt(5), math.sqrt(2)], rel=EXACT)


# r1, r3, mu (deg), working point, base D, E, F of each triangle model (Tables 4-1, 5-1)
MERLET = {
    "merlet_M1_centroid": (25, 25, 60, "centroid", [(0, 0), (20, 0), (0, 10)]),
    "merlet_M1_C": (25, 25, 60, "C", [(0, 0), (20, 0), (0, 10)]),
    "merlet_M2_centroid": (20.839, 16.549, 52.74, "centroid", [(0, 0), (15.91, 0), (0, 10)]),
    "merlet_M2_C": (20.839, 16.549, 52.74, "C", [(0, 0), (15.91, 0), (0, 10)]),
    "merlet_M3_centroid": (25, 25, 60, "centroid", [(0, 0), (20, 0), (10, 17.23)]),
    "merlet_M3_C": (25, 25, 60, "C", [(0, 0), (20, 0), (10, 17.23)]),
    "merlet_M3_C_fig5-2": (25, 25, 60, "C", [(0, 0), (20, 0), (10, 17.23)]),
    "merlet_M4_centroid": (2, 2, 60, "centroid", [(0, 0), (10, 0), (5, 8.66)]),
    "merlet_M4_C": (2, 2, 60, "C", [(0, 0), (10, 0), (5, 8.66)]),
}
MERLET_POSES = [(10.0, 12.0, 0.0), (5.0, 20.0, 0.4), (12.0, 8.0, -1.2), (-3.0, 2.0, 3.0)]


def test_merlet_table_covers_every_file():
    assert set(MERLET) == {p.stem for p in MERLET_FILES}


@pytest.mark.parametrize("name", sorted(MERLET))
def test_ik_merlet_triangle(name):
    """Vertices by hand: A = (0, 0), B = (r1, 0), C = r3 (cos mu, sin mu), shifted so the
    working point is the origin, rotated by phi and moved to P by (4.15); legs D-A, E-B, F-C
    (4.16)/(5.3)."""
    r1, r3, mu_deg, wp, base = MERLET[name]
    mu = math.radians(mu_deg)
    verts = np.array([[0.0, 0.0], [r1, 0.0], [r3 * math.cos(mu), r3 * math.sin(mu)]])
    origin = verts.mean(axis=0) if wp == "centroid" else verts["ABC".index(wp)]
    local = verts - origin
    m = load(name)
    assert np.array([m.platform[n] for n in "ABC"]) == pytest.approx(local, abs=1e-12)
    for x, y, phi in MERLET_POSES:
        glob = np.array([x, y]) + local @ rot(phi).T
        expected = [float(np.linalg.norm(glob[i] - np.array(base[i]))) for i in range(3)]
        assert m.legs_at(x, y, phi) == pytest.approx(expected, rel=EXACT, abs=EXACT)
        # the joints function gives the same global vertices
        pts = np.asarray(m.functions["joints"]([x, y], [phi]))
        assert pts.T == pytest.approx(glob, abs=1e-11)
    if wp == "C":   # (5.3): l3 = |P - F| does not depend on phi
        assert m.legs_at(3.0, 4.0, 0.0)[2] == pytest.approx(math.hypot(3 - base[2][0], 4 - base[2][1]), rel=EXACT)
        assert m.legs_at(3.0, 4.0, 2.0)[2] == pytest.approx(m.legs_at(3.0, 4.0, 0.0)[2], rel=EXACT)


def test_m2_triangle_side_bc():
    """The thesis's M2 data (r1 = 20.839, r3 = 16.549, mu = 52.74deg) give |BC| = 17.045
    within the loader's warning threshold (relative 1e-3); the closed form is
    |BC|^2 = r1^2 + r3^2 - 2 r1 r3 cos(mu)."""
    for name in ("merlet_M2_C", "merlet_M2_centroid"):
        m = load(name)
        bc = math.dist(m.platform["B"], m.platform["C"])
        assert abs(bc - 17.045) / 17.045 < 1e-3
        closed = math.sqrt(20.839 ** 2 + 16.549 ** 2 - 2 * 20.839 * 16.549 * math.cos(math.radians(52.74)))
        assert bc == pytest.approx(closed, rel=EXACT)
        assert math.dist(m.platform["A"], m.platform["B"]) == pytest.approx(20.839, rel=EXACT)
        assert math.dist(m.platform["C"], m.platform["A"]) == pytest.approx(16.549, rel=EXACT)


def test_triangle_r2_thresholds(model_writer):
    """Mismatch of r2 against |BC| from r1, r3, mu: silent below 1e-3, warning in (1e-3, 1e-2],
    rejection above 1e-2 (relative)."""
    bc = math.sqrt(20.839 ** 2 + 16.549 ** 2 - 2 * 20.839 * 16.549 * math.cos(math.radians(52.74)))
    for rel, outcome in ((5e-4, "ok"), (3e-3, "warn"), (9e-3, "warn"), (1.2e-2, "reject"), (-5e-2, "reject")):
        r2 = bc / (1 + rel)          # relative mismatch |bc - r2| / r2 = |rel|
        path = model_writer.variant("r2: 17.045", f"r2: {r2!r}", base="triangle")
        if outcome == "reject":
            with pytest.raises(ModelError, match=r"triangle\.r2: inconsistent triangle"):
                load_model(path)
            continue
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            load_model(path)
        msgs = [str(w.message) for w in caught]
        if outcome == "ok":
            assert msgs == []
        else:
            assert len(msgs) == 1 and "triangle.r2" in msgs[0] and str(path) in msgs[0]


def test_triangle_without_r2_and_default_working_point(model_writer):
    """r2 is optional (only a check); working_point defaults to the centroid."""
    path = model_writer.variant("r2: 17.045, ", "", base="triangle")
    assert load_model(path).platform == load("merlet_M2_C").platform
    path = model_writer.variant(", working_point: C", "", base="triangle")
    got, ref = load_model(path).platform, load("merlet_M2_centroid").platform
    assert np.array([got[n] for n in "ABC"]) == pytest.approx(np.array([ref[n] for n in "ABC"]), abs=1e-12)


# ===================================================== appendix A, normalized design
def a1(x, y, phi, l):
    """(A.1) as printed."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([l[0] ** 2 - (x - c + 1) ** 2 - (y - s) ** 2,
                     l[1] ** 2 - (x - c - 1) ** 2 - (y - s) ** 2,
                     l[2] ** 2 - (x + c - 2) ** 2 - (y + s) ** 2])


def a3(x, y, phi):
    """The A block of (A.3) as printed (columns x_p, y_p, phi_p)."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([
        [-(x - c + 1), -(y - s), -s * (x - c + 1) + c * (y - s)],
        [-(x - c - 1), -(y - s), -s * (x - c - 1) + c * (y - s)],
        [-(x + c - 2), -(y + s), s * (x + c - 2) - c * (y + s)],
    ])


def a6(x, y, phi):
    """(A.6), both printed forms: the expanded one and the factorised one."""
    c, s = math.cos(phi), math.sin(phi)
    expanded = 2 * s * s - y * y * c - x * s * s + x * y * s + y * s * c - 2 * y * s
    factorised = (s - y) * (2 * s - x * s + y * c)
    return expanded, factorised


@pytest.fixture(scope="module")
def haug():
    return load("haug_standard")


@pytest.fixture(scope="module")
def random_poses():
    rng = np.random.default_rng(20261212)
    return [(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi)) for _ in range(25)]


def test_a1_kinematics(haug, random_poses):
    """Phi(u, v, w) is (A.1): zero at v = ik(u, w), equal to the printed expression at any v."""
    F = haug.functions
    rng = np.random.default_rng(1)
    for x, y, phi in random_poses:
        v = flat(F["ik"]([x, y], [phi]))
        assert flat(F["kinematics"]([x, y], v, [phi])) == pytest.approx(np.zeros(3), abs=1e-12)
        l = rng.uniform(0.5, 3.0, 3)
        assert flat(F["kinematics"]([x, y], l, [phi])) == pytest.approx(a1(x, y, phi, l), rel=1e-12, abs=1e-12)


def test_a3_jacobian_and_det_a(haug, random_poses):
    """A of casws is 1/2 dPhi/d(u, w) = the printed (A.3) block; B = 1/2 dPhi/dv = diag(l).

    The determinant of the (A.3) matrix is exactly 4 times the printed (A.6): (A.6)
    drops a constant factor.  (Row 1 - row 2 of (A.3) is (-2, 0, -2 sin phi), which
    gives one factor 2; expanding the rest gives
    det(A.3) = 4 (sin phi - y)(2 sin phi - x sin phi + y cos phi).)  The zero set, i.e.
    the Type II singularities (A.7)/(A.8), is the same.  casws's det_A is det of (A.3).
    """
    F = haug.functions
    for x, y, phi in random_poses:
        l = np.array([1.1, 1.7, 2.3])
        A, B = (np.asarray(t, float) for t in F["jacobian"]([x, y], l, [phi]))
        assert A == pytest.approx(a3(x, y, phi), rel=1e-12, abs=1e-12)
        assert B == pytest.approx(np.diag(l), abs=1e-12)
        det = float(F["det_A"]([x, y], [phi]))
        expanded, factorised = a6(x, y, phi)
        assert expanded == pytest.approx(factorised, rel=1e-12, abs=1e-12)   # the two printed forms agree
        assert det == pytest.approx(np.linalg.det(a3(x, y, phi)), rel=1e-10, abs=1e-12)
        assert det == pytest.approx(4.0 * factorised, rel=1e-10, abs=1e-12)


def test_det_a_zero_at_singularities(haug):
    """(A.7): platform collinear with leg 3 (tan phi = y / (x - 2)); (A.8): y_A = 0."""
    phi = 0.4
    for t in (0.5, 1.7, -0.8):                    # P on the line through E at angle phi
        x, y = 2 + t * math.cos(phi), t * math.sin(phi)
        assert haug.det_a_at(x, y, phi) == pytest.approx(0.0, abs=1e-12)
    for x in (-1.0, 0.3, 2.2):                    # y_P = sin(phi)  <=>  y_A = 0
        assert haug.det_a_at(x, math.sin(phi), phi) == pytest.approx(0.0, abs=1e-12)
    assert haug.det_a_at(1.0, math.sqrt(3), 0.0) == pytest.approx(4 * (0 - math.sqrt(3)) * math.sqrt(3), rel=EXACT)


def test_det_a_two_leg():
    """Two-leg model: A = 1/2 dPhi/du = [[-x, -y], [-(x - 4), -y]], det A = 4 y."""
    m = load("two_leg_L1")
    for x, y in TWO_LEG_POSES:
        assert m.det_a_at(x, y) == pytest.approx(4.0 * y, rel=EXACT, abs=EXACT)


# ======================================================= Jacobians vs differences
def central_jacobian(fun, x, h=FD_STEP):
    x = np.asarray(x, float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((np.asarray(fun(x + e), float).reshape(-1) - np.asarray(fun(x - e), float).reshape(-1)) / (2 * h))
    return np.column_stack(cols)


def assert_jacobian(J, J_fd):
    J = np.asarray(J, float)
    scale = max(1.0, float(np.abs(J_fd).max()))
    assert np.abs(J - J_fd).max() <= FD_TOL * scale, (J, J_fd)


FD_CASES = [
    ("two_leg_L1", [(1.0, 2.0), (2.5, -1.5), (-0.7, 0.9)]),
    ("haug_standard", [(0.5, 1.2, 0.3), (-0.4, 1.5, -1.0), (1.3, 0.9, 0.7)]),
    ("haug_nonconvex", [(0.2, 1.6, 0.2)]),
    ("merlet_M1_centroid", [(10.0, 12.0, 0.2), (8.0, 15.0, -0.6)]),
    ("merlet_M2_C", [(7.0, 14.0, 0.5)]),
]


@pytest.mark.parametrize("name, poses", FD_CASES, ids=[c[0] for c in FD_CASES])
def test_jacobians_against_finite_differences(name, poses):
    """d(ik)/d(u, w), d(margins)/d(u, w), d(angles)/d(u, w) and d(det_A)/d(u, w) by CasADi AD
    against central differences."""
    import casadi as ca

    m = load(name)
    u, w = m.symbols()
    uw = ca.vertcat(u, w)
    xi, zeta = m.angle_expr(u, w)
    exprs = {"ik": m.ik_expr(u, w), "margins": m.margin_expr(u, w), "angles": ca.vertcat(xi, zeta)}
    if m.has_w:
        exprs["det_A"] = m.det_a_expr(u, w)
    for key, e in exprs.items():
        f = ca.Function("f", [uw], [e])
        jf = ca.Function("jf", [uw], [ca.jacobian(e, uw)])
        for pose in poses:
            z = np.array(pose[: 2 + m.nw], float)
            assert_jacobian(jf(z), central_jacobian(lambda t: f(t), z))


@pytest.mark.parametrize("name, poses", FD_CASES, ids=[c[0] for c in FD_CASES])
def test_jacobian_partition_against_finite_differences(name, poses):
    """[A | B] of (A.2)-(A.4): A = 1/2 dPhi/d(u, w) and B = 1/2 dPhi/dv, against central
    differences of the model's kinematics function."""
    m = load(name)
    F = m.functions
    n = len(m.legs)
    for pose in poses:
        uw = np.array(pose[: 2 + m.nw], float)
        v = np.linspace(1.5, 2.5, n)
        A, B = (np.asarray(t, float) for t in F["jacobian"](uw[:2], v, uw[2:]))
        kin_uw = lambda t: flat(F["kinematics"](t[:2], v, t[2:]))
        kin_v = lambda t: flat(F["kinematics"](uw[:2], t, uw[2:]))
        assert_jacobian(A, 0.5 * central_jacobian(kin_uw, uw))
        assert_jacobian(B, 0.5 * central_jacobian(kin_v, v))
        assert B == pytest.approx(np.diag(v), abs=1e-12)      # Phi_i = v_i^2 - |d_i|^2


def test_manipulator_is_immutable(haug):
    with pytest.raises(AttributeError):
        haug.name = "other"
    assert haug.constraint_units == ("length",) * 6 + ("angle",) * 12


def test_margins_jacobian_matches_functions(haug):
    """The model's named Function 'margins' is the same graph the gradients are taken of."""
    x, y, phi = 0.5, 1.2, 0.3
    margins = haug.margins_at(x, y, phi)
    v = [math.hypot(x - math.cos(phi) + 1, y - math.sin(phi)),
         math.hypot(x - math.cos(phi) - 1, y - math.sin(phi)),
         math.hypot(x + math.cos(phi) - 2, y + math.sin(phi))]
    for i, leg in enumerate(haug.legs):
        assert margins[f"{leg.name}.min"] == pytest.approx(v[i] - leg.min, abs=EXACT)
        assert margins[f"{leg.name}.max"] == pytest.approx(leg.max - v[i], abs=EXACT)


# ============================================================= joint angles
def signed_angle(n, s):
    """(3.11)-(3.14) by hand: arccos of the unit dot product, negative iff n x s < 0."""
    n, s = np.asarray(n, float), np.asarray(s, float)
    ang = math.acos(max(-1.0, min(1.0, float(n @ s) / (np.linalg.norm(n) * np.linalg.norm(s)))))
    cross = n[0] * s[1] - n[1] * s[0]
    return -ang if cross < 0 else ang


def haug_angles_by_hand(x, y, phi):
    A = np.array([x - math.cos(phi), y - math.sin(phi)])
    B = np.array([x + math.cos(phi), y + math.sin(phi)])
    S = [A - (-1, 0), A - (1, 0), B - (2, 0)]                     # (3.8), unnormalized
    nu = (-math.sin(phi), math.cos(phi))                           # (3.9)
    gu = (0.0, 1.0)                                                # (3.10)
    return [signed_angle(nu, s) for s in S], [signed_angle(gu, s) for s in S]


def test_angles_platform_horizontal_above_base(haug):
    """P = (0, 1), phi = 0: A = (-1, 1), B = (1, 1).  S1 = (0, 1): xi1 = zeta1 = 0;
    S2 = (-2, 1): N_U x S2 = +2 > 0, xi2 = +acos(1/sqrt 5); S3 = (-1, 1): xi3 = +pi/4.
    With phi = 0, N_U = G_U so zeta = xi."""
    xi, zeta = (flat(t) for t in haug.functions["angles"]([0, 1], [0]))
    expected = [0.0, math.acos(1 / math.sqrt(5)), math.pi / 4]
    assert xi == pytest.approx(expected, abs=EXACT)
    assert zeta == pytest.approx(expected, abs=EXACT)
    # P = (3, 1): S1 = A - C = (3, 1), G_U x S1 = -3 < 0: a negative angle
    xi, zeta = (flat(t) for t in haug.functions["angles"]([3, 1], [0]))
    assert zeta[0] == pytest.approx(-math.acos(1 / math.sqrt(10)), abs=EXACT)
    # (1, sqrt 3, 0), the (111) point: S1 = (1, sqrt 3)/2 -> -30deg, S2 -> +30deg, S3 = (0, 1) -> 0
    xi, zeta = (flat(t) for t in haug.functions["angles"]([1, math.sqrt(3)], [0]))
    assert xi == pytest.approx([-math.pi / 6, math.pi / 6, 0.0], abs=EXACT)


def test_angles_rotated_platform(haug, random_poses):
    """xi from N_U = (-sin phi, cos phi), zeta from G_U, at random poses, against atan-free hand values."""
    for x, y, phi in random_poses:
        xi_h, zeta_h = haug_angles_by_hand(x, y, phi)
        xi, zeta = (flat(t) for t in haug.functions["angles"]([x, y], [phi]))
        assert xi == pytest.approx(xi_h, abs=1e-9)       # acos loses ~sqrt(eps) only near 0 and pi
        assert zeta == pytest.approx(zeta_h, abs=1e-9)
    # platform turned by 90deg at P = (0, 1): A = P - (cos, sin) = (0, 0), S1 = A - C = (1, 0);
    # N_U = (-1, 0): the angle from (-1, 0) to (1, 0) is pi (N_U x S1 = 0 up to rounding,
    # and pi, not -pi, in (-pi, pi]); G_U x S1 = -1 < 0, so zeta1 = -pi/2
    xi, zeta = (flat(t) for t in haug.functions["angles"]([0, 1], [math.pi / 2]))
    assert xi[0] == pytest.approx(math.pi, abs=EXACT)
    assert zeta[0] == pytest.approx(-math.pi / 2, abs=EXACT)


def test_angles_range_half_open(haug):
    """Angles lie in (-pi, pi]: an anti-parallel pair is +pi, never -pi.  P = (0, -1),
    phi = 0: S1 = A - C = (0, -1), exactly opposite to N_U = G_U = (0, 1)."""
    xi, zeta = (flat(t) for t in haug.functions["angles"]([0, -1], [0]))
    assert xi[0] == math.pi and zeta[0] == math.pi          # exact: atan2 of (+-0, -1)
    # and the margins follow: zeta1 = pi violates zeta1.max = pi/2 by pi/2
    m = haug.margins_at(0, -1, 0)
    assert m["zeta1.max"] == pytest.approx(-math.pi / 2, abs=EXACT)
    assert m["zeta1.min"] == pytest.approx(3 * math.pi / 2, abs=EXACT)
    two = load("two_leg_L1")                                 # P straight below base A
    _, zeta = (flat(t) for t in two.functions["angles"]([0, -1], []))
    assert zeta[0] == math.pi
    rng = np.random.default_rng(7)
    for _ in range(200):
        x, y, phi = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-4, 4)
        xi, zeta = (flat(t) for t in haug.functions["angles"]([x, y], [phi]))
        assert np.all(xi > -math.pi) and np.all(xi <= math.pi)
        assert np.all(zeta > -math.pi) and np.all(zeta <= math.pi)


def test_one_sided_joint_limit(model_writer):
    """A limit with only max has the end of (-pi, pi] as its other side: zeta3.min is the margin
    to the branch cut at -pi, and both margins are continuous across the cut."""
    m = load_model(model_writer.good())
    assert "zeta3.max" in m.constraint_names and "zeta3.min" in m.constraint_names
    assert m.constraint_names[-2:] == ("phi.min", "phi.max")
    margins = m.margins_at(0.0, 1.0, 0.2)
    zeta3 = haug_angles_by_hand(0.0, 1.0, 0.2)[1][2]
    assert margins["zeta3.max"] == pytest.approx(math.pi / 2 - zeta3, abs=1e-9)
    assert margins["zeta3.min"] == pytest.approx(zeta3 + math.pi, abs=1e-9)
    # leg 3 runs from E = (2, 0) to B; with phi = 0, B = P + (1, 0): zeta3 crosses the cut
    # (S_3 pointing straight down) at P = (1, -1); the margins go through it without a jump
    below = [m.margins_at(1.0 + dx, -1.0, 0.0) for dx in (-1e-6, 1e-6)]
    for name in ("zeta3.min", "zeta3.max"):
        assert below[0][name] == pytest.approx(below[1][name], abs=1e-5)
    assert min(below[0]["zeta3.min"], below[0]["zeta3.max"]) == pytest.approx(0.0, abs=1e-5)
    assert margins["phi.min"] == pytest.approx(0.2 + math.pi / 2, abs=EXACT)
    assert margins["phi.max"] == pytest.approx(math.pi / 2 - 0.2, abs=EXACT)


# ======================================================== malformed input
LEGS_BLOCK = """\
legs:
  - {name: l1, base: C, platform: A, min: sqrt(2), max: 2}
  - {name: l2, base: D, platform: A, min: sqrt(2), max: 2}
  - {name: l3, base: E, platform: B, min: 1, max: sqrt(3)}
"""
BASE = "base: {C: [-1, 0], D: [1, 0], E: [2, 0]}"
L3 = "{name: l3, base: E, platform: B, min: 1, max: sqrt(3)}"
JL0 = "{leg: l1, at: platform, min: -90deg, max: 90deg}"
JL1 = "{leg: l3, at: base, max: 90deg}"
TWO_LEG = """\
name: two
base: {A: [0, 0], B: [4, 0]}
platform: {P: [0, 0]}
legs:
  - {name: l1, base: A, platform: P, min: 2.25, max: 3.25}
  - {name: l2, base: B, platform: P, min: 2.25, max: 3.75}
"""

# nine-fold aliases eleven levels deep: 9**12 leaves if anything walked them as a tree
ALIAS_BOMB = "description:\n  a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
    f"  a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n" for i in range(1, 12))

V = "variant"
T = "triangle"
# (id, how to write it, key path, fragment of the message)
BAD = [
    # unreadable or non-YAML file
    ("missing-file", ("path", "does-not-exist.yaml"), "(file)", "cannot read"),
    ("directory", ("path", "."), "(file)", "cannot read"),
    ("not-utf8", ("bytes", b"name: \xff\xfe\n"), "(file)", "cannot read"),
    ("yaml-syntax", ("text", "name: [unclosed\nbase: {\n"), "(file)", "not valid YAML"),
    ("yaml-tab", ("text", "name: x\n\tbase: 1\n"), "(file)", "not valid YAML"),
    ("yaml-python-tag", ("text", "!!python/object/apply:os.system ['true']\n"), "(file)", "not valid YAML"),
    ("yaml-two-documents", ("text", "name: a\n---\nname: b\n"), "(file)", "not valid YAML"),
    ("empty", ("text", ""), "(file)", "is empty"),
    ("yaml-recursive-alias", (V, BASE, "base: &b {C: [-1, 0], D: [1, 0], E: [2, 0], Z: *b}"), "(file)",
     "recursive"),
    ("yaml-alias-bomb", (V, "description: a valid model that malformed-input tests break one piece at a time\n",
                         ALIAS_BOMB), "description", "must be text"),
    ("top-level-list", ("text", "- 1\n- 2\n"), "(top level)", "must be a mapping"),
    ("top-level-scalar", ("text", "hello\n"), "(top level)", "must be a mapping"),
    # hostile files (casws.fileio): bounded reads and parses, never a traceback
    ("deep-flow-5000", ("text", "name: x\nbase: {A: [0, 0]}\nlegs: " + "[" * 5000 + "]" * 5000 + "\n"), "(file)",
     "nested too deeply"),
    ("deep-flow-33", ("text", "name: x\nbase: {A: [0, 0]}\nlegs: " + "[" * 33 + "]" * 33 + "\n"), "(file)",
     "nested too deeply: more than 32 levels"),
    ("deep-block-40", ("text", "".join(" " * i + f"k{i}:\n" for i in range(40)) + " " * 40 + "x: 1\n"), "(file)",
     "nested too deeply"),
    ("deep-in-value", (V, "orientation: [-90deg, 90deg]", "orientation: " + "[" * 40 + "]" * 40), "(file)",
     "nested too deeply"),
    ("too-many-values", (V, "description: a valid model that malformed-input tests break one piece at a time",
                         "description: [" + ", ".join(["1"] * 10_001) + "]"), "(file)", "too many values"),
    ("too-many-aliases", (V, "description: a valid model that malformed-input tests break one piece at a time",
                          "description: [&a 1, " + ", ".join(["*a"] * 10_000) + "]"), "(file)", "too many values"),
    ("too-large-1MB", ("text", "name: x\n#" + "a" * 1_000_000 + "\n"), "(file)",
     "too large: 1,000,010 bytes (the limit is 1,000,000 bytes)"),
    ("too-large-50MB-one-character", ("bytes", b"a" * 50_000_000), "(file)", "too large: 50,000,000 bytes"),
    ("fifo", ("fifo",), "(file)", "not a regular file"),
    ("device", ("path", "/dev/zero"), "(file)", "not a regular file"),
    # missing keys
    ("missing-name", (V, "name: test-good\n", ""), "name", "missing required key"),
    ("missing-base", (V, BASE + "\n", ""), "base", "missing required key"),
    ("missing-legs", (V, LEGS_BLOCK, ""), "legs", "missing required key"),
    ("missing-leg-min", (V, "min: 1, max: sqrt(3)", "max: sqrt(3)"), "legs[2].min", "missing required key"),
    ("missing-leg-name", (V, "name: l3, ", ""), "legs[2].name", "missing required key"),
    ("missing-limit-at", (V, JL1, "{leg: l3, max: 90deg}"), "joint_limits[1].at", "missing required key"),
    ("missing-limit-sides", (V, JL1, "{leg: l3, at: base}"), "joint_limits[1]", "give min, max or both"),
    ("missing-triangle-r1", (T, "r1: 20.839, ", ""), "triangle.r1", "missing required key"),
    ("no-platform", (V, "platform: {A: [-1, 0], B: [1, 0]}\n", ""), "platform", "exactly one of"),
    ("platform-and-triangle", (V, "legs:\n", "triangle: {r1: 1, r3: 1, mu: 60deg}\nlegs:\n"), "platform",
     "exactly one of"),
    # unknown keys
    ("unknown-leg-key-maxx", (V, "min: 1, max: sqrt(3)", "min: 1, maxx: sqrt(3)"), "legs[2].maxx", "unknown key"),
    ("unknown-top-key", (V, "orientation:", "orientaton:"), "orientaton", "unknown key"),
    ("unknown-limit-key", (V, JL1, "{leg: l3, at: base, mxa: 90deg}"), "joint_limits[1].mxa", "unknown key"),
    ("unknown-triangle-key", (T, "mu: 52.74deg", "mu: 52.74deg, r4: 3"), "triangle.r4", "unknown key"),
    # wrong types
    ("name-not-text", (V, "name: test-good", "name: 42"), "name", "letters, digits and '-'"),
    ("description-list", (V, "description: a valid model that malformed-input tests break one piece at a time",
                          "description: [a, b]"), "description", "must be text"),
    ("base-list", (V, BASE, "base: [[-1, 0]]"), "base", "must be a mapping"),
    ("base-empty", (V, BASE, "base: {}"), "base", "at least one joint"),
    ("legs-mapping", (V, LEGS_BLOCK, "legs: {l1: 1}\n"), "legs", "non-empty list"),
    ("legs-empty", (V, LEGS_BLOCK, "legs: []\n"), "legs", "non-empty list"),
    ("leg-not-mapping", (V, L3, "l3"), "legs[2]", "must be a mapping"),
    ("leg-min-list", (V, "min: 1, max: sqrt(3)", "min: [1], max: sqrt(3)"), "legs[2].min", "must be a number"),
    ("leg-min-bool", (V, "min: 1, max: sqrt(3)", "min: true, max: sqrt(3)"), "legs[2].min", "must be a number"),
    ("leg-min-word", (V, "min: 1, max: sqrt(3)", "min: one, max: sqrt(3)"), "legs[2].min", "must be a number"),
    ("leg-min-eval", (V, "min: 1, max: sqrt(3)", "min: \"__import__('os')\", max: sqrt(3)"), "legs[2].min",
     "must be a number"),
    ("leg-base-list", (V, "base: E", "base: [2, 0]"), "legs[2].base", "must be the name of a base joint"),
    ("leg-platform-map", (V, "platform: B,", "platform: {B: 1},"), "legs[2].platform",
     "must be the name of a platform joint"),
    ("leg-name-number", (V, "name: l3", "name: 3"), "legs[2].name", "must be an identifier"),
    ("limits-mapping", (V, "joint_limits:\n  - " + JL0 + "\n  - " + JL1 + "\n", "joint_limits: {a: 1}\n"),
     "joint_limits", "must be a list"),
    ("limit-leg-list", (V, "{leg: l3, at: base", "{leg: [l3], at: base"), "joint_limits[1].leg", "undefined leg"),
    ("limit-at-word", (V, "at: base", "at: middle"), "joint_limits[1].at", "must be 'platform' or 'base'"),
    ("orientation-scalar", (V, "orientation: [-90deg, 90deg]", "orientation: 5"), "orientation", "must be [min, max]"),
    ("orientation-three", (V, "orientation: [-90deg, 90deg]", "orientation: [1, 2, 3]"), "orientation",
     "must be [min, max]"),
    ("orientation-word", (V, "orientation: [-90deg, 90deg]", "orientation: [abc, 90deg]"), "orientation[0]",
     "must be a number"),
    ("triangle-working-point", (T, "working_point: C", "working_point: D"), "triangle.working_point",
     "must be one of"),
    ("triangle-mu-range", (T, "mu: 52.74deg", "mu: 200deg"), "triangle.mu", "(0, 180deg)"),
    ("triangle-r1-negative", (T, "r1: 20.839", "r1: -20.839"), "triangle.r1", "positive"),
    ("triangle-not-mapping", (T, "triangle: {r1: 20.839, r2: 17.045, r3: 16.549, mu: 52.74deg, working_point: C}",
                              "triangle: [1, 2]"), "triangle", "must be a mapping"),
    # points that are not two finite numbers
    ("point-one-number", (V, "C: [-1, 0]", "C: [-1]"), "base.C", "two finite numbers"),
    ("point-three-numbers", (V, "C: [-1, 0]", "C: [-1, 0, 0]"), "base.C", "two finite numbers"),
    ("point-scalar", (V, "C: [-1, 0]", "C: -1"), "base.C", "two finite numbers"),
    ("point-word", (V, "C: [-1, 0]", "C: [a, 0]"), "base.C[0]", "must be a number"),
    ("point-nan", (V, "A: [-1, 0]", "A: [-1, .nan]"), "platform.A[1]", "finite"),
    ("point-inf", (V, "C: [-1, 0]", "C: [.inf, 0]"), "base.C[0]", "finite"),
    # NaN and infinite values
    ("leg-max-inf", (V, "max: sqrt(3)}", "max: .inf}"), "legs[2].max", "finite"),
    ("leg-max-minus-inf", (V, "max: sqrt(3)}", "max: -.inf}"), "legs[2].max", "finite"),
    ("leg-max-nan", (V, "max: sqrt(3)}", "max: .NaN}"), "legs[2].max", "finite"),
    ("leg-max-overflow", (V, "max: sqrt(3)}", "max: 1e999}"), "legs[2].max", "finite"),
    ("leg-max-yaml-float-overflow", (V, "max: sqrt(3)}", "max: 1.0e+999}"), "legs[2].max", "finite"),
    ("leg-max-huge-int", (V, "max: sqrt(3)}", "max: 1" + "0" * 400 + "}"), "legs[2].max", "must be a number"),
    ("limit-min-nan", (V, "min: -90deg, max: 90deg}", "min: .nan, max: 90deg}"), "joint_limits[0].min", "finite"),
    ("orientation-inf", (V, "orientation: [-90deg, 90deg]", "orientation: [-.inf, 90deg]"), "orientation[0]",
     "finite"),
    # min >= max, leg min <= 0, angles out of range
    ("leg-min-above-max", (V, "min: 1, max: sqrt(3)", "min: 2, max: sqrt(3)"), "legs[2]", "min must be less than max"),
    ("leg-min-equals-max", (V, "min: 1, max: sqrt(3)", "min: sqrt(3), max: sqrt(3)"), "legs[2]",
     "min must be less than max"),
    ("limit-min-above-max", (V, JL0, "{leg: l1, at: platform, min: 90deg, max: -90deg}"), "joint_limits[0]",
     "min must be less than max"),
    ("orientation-min-above-max", (V, "orientation: [-90deg, 90deg]", "orientation: [90deg, -90deg]"), "orientation",
     "min must be less than max"),
    ("leg-min-zero", (V, "min: 1, max: sqrt(3)", "min: 0, max: sqrt(3)"), "legs[2].min", "positive"),
    ("leg-min-negative", (V, "min: 1, max: sqrt(3)", "min: -1, max: sqrt(3)"), "legs[2].min",
     "must be a positive number, got -1"),
    ("leg-max-negative", (V, "min: 1, max: sqrt(3)", "min: 1, max: -sqrt(3)"), "legs[2].max", "positive"),
    ("limit-beyond-pi", (V, JL1, "{leg: l3, at: base, max: 200deg}"), "joint_limits[1].max", "[-180deg, 180deg]"),
    # references to undefined joints or legs
    ("undefined-base-joint", (V, "base: E", "base: Z"), "legs[2].base", "undefined base joint 'Z'"),
    ("undefined-platform-joint", (V, "platform: B,", "platform: Q,"), "legs[2].platform",
     "undefined platform joint 'Q'"),
    ("undefined-triangle-vertex", (T, "platform: C", "platform: D"), "legs[2].platform", "undefined platform joint"),
    ("undefined-limit-leg", (V, "{leg: l3, at: base", "{leg: l9, at: base"), "joint_limits[1].leg",
     "undefined leg 'l9'"),
    # duplicate names
    ("duplicate-base-key-flow", (V, BASE, "base: {C: [-1, 0], D: [1, 0], E: [2, 0], C: [0, 0]}"), "base.C",
     "duplicate key 'C'"),
    ("duplicate-base-key-block", (V, BASE, "base:\n  C: [-1, 0]\n  D: [1, 0]\n  E: [2, 0]\n  D: [3, 0]"), "base.D",
     "duplicate key 'D'"),
    ("duplicate-platform-key", (V, "B: [1, 0]}", "B: [1, 0], A: [0, 0]}"), "platform.A", "duplicate key 'A'"),
    ("duplicate-leg-field", (V, "max: sqrt(3)}", "max: sqrt(3), min: 1.1}"), "legs[2].min", "duplicate key 'min'"),
    ("duplicate-top-key", (V, "orientation: [-90deg, 90deg]\n", "orientation: [-90deg, 90deg]\nname: again\n"), "name",
     "duplicate key 'name'"),
    ("duplicate-leg-name", (V, "name: l3", "name: l2"), "legs[2].name", "duplicate leg name 'l2'"),
    ("leg-name-clashes-xi", (V, "name: l3", "name: xi1"), "legs[2].name", "reserved"),
    ("leg-name-clashes-phi", (V, "name: l3", "name: phi"), "legs[2].name", "reserved"),
    ("duplicate-joint-limit", (V, JL1, "{leg: l1, at: platform, max: 45deg}"), "joint_limits[1]", "duplicate limit"),
    ("non-scalar-key", (V, "max: sqrt(3)}", "max: sqrt(3), [a]: 1}"), "legs[2]", "keys must be scalars"),
    # inconsistent triangle (reject above 1e-2 relative)
    ("triangle-inconsistent", (T, "r2: 17.045", "r2: 17.5"), "triangle.r2", "inconsistent triangle"),
    ("triangle-inconsistent-low", (T, "r2: 17.045", "r2: 10"), "triangle.r2", "inconsistent triangle"),
    # bad names
    ("name-space", (V, "name: test-good", "name: test good"), "name", "letters, digits and '-'"),
    ("name-underscore", (V, "name: test-good", "name: test_good"), "name", "letters, digits and '-'"),
    ("name-empty", (V, "name: test-good", "name: ''"), "name", "letters, digits and '-'"),
    ("joint-name-bad", (V, "E: [2, 0]}", "E: [2, 0], E-2: [3, 0]}"), "base.E-2", "identifiers"),
    # features the model does not have
    ("orientation-without-w", ("text", TWO_LEG + "orientation: [0, 1]\n"), "orientation", "no orientation coordinate"),
    ("platform-limit-without-w", ("text", TWO_LEG + "joint_limits:\n  - {leg: l1, at: platform, max: 1}\n"),
     "joint_limits[0].at", "needs a platform orientation"),
]


def write_bad(model_writer, how):
    kind = how[0]
    if kind == "path":
        return model_writer.dir / how[1] if how[1] != "." else model_writer.dir
    if kind == "bytes":
        return model_writer.bytes(how[1])
    if kind == "fifo":
        path = model_writer.dir / "fifo.yaml"
        os.mkfifo(path)                   # opening it to read must not wait for a writer
        return path
    if kind == "text":
        return model_writer.text(how[1])
    return model_writer.variant(how[1], how[2], base="triangle" if kind == T else "platform")


def test_bad_cases_start_from_a_good_model(model_writer):
    """The unmodified models the variants break are valid (so each case tests one thing)."""
    assert len(load_model(model_writer.good()).legs) == 3
    assert load_model(model_writer.good("triangle")).has_w
    assert not load_model(model_writer.text(TWO_LEG)).has_w


@pytest.mark.parametrize("how, keypath, fragment", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_malformed_input_rejected(model_writer, capsys, how, keypath, fragment):
    path = write_bad(model_writer, how)
    # the library: ModelError (a ValueError) naming the file and the key path
    with pytest.raises(ModelError) as info:
        load_model(path)
    err = info.value
    assert isinstance(err, ValueError) and isinstance(err, casws.ModelError)
    assert str(err).startswith(f"{path}: {keypath}: "), str(err)
    assert fragment in str(err)
    assert (err.source, err.keypath) == (str(path), keypath)
    # the command line: one line on stderr, nothing on stdout, exit status 2
    capsys.readouterr()
    status = main([str(path)])
    out, errtext = capsys.readouterr()
    assert status == 2
    assert out == ""
    assert errtext.count("\n") == 1 and errtext.endswith("\n"), errtext
    assert errtext.startswith(f"casws: error: {path}: {keypath}: "), errtext
    assert fragment in errtext and "Traceback" not in errtext


def test_long_message_is_cut_to_one_short_line(model_writer, capsys):
    """A hostile value quoted in the message (800 kB) is cut: the line keeps its start and end."""
    path = model_writer.variant("name: test-good", "name: " + "x_" * 400_000)
    assert main([str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) < 800, len(err)
    assert err.startswith(f"casws: error: {path}: name: must be letters, digits and '-', got 'x_x_")
    assert "(799," in err and "characters cut)" in err


@pytest.mark.parametrize("how, keypath", [
    ((V, "min: 1, max: sqrt(3)", "min: 1, maxx: sqrt(3)"), "legs[2].maxx"),
    ((V, "base: E", "base: [2, 0]"), "legs[2].base"),
])
def test_malformed_input_subprocess(model_writer, how, keypath):
    """The real ``python -m casws.model BAD.yaml``: status 2, one stderr line, no traceback."""
    path = write_bad(model_writer, how)
    res = subprocess.run([sys.executable, "-m", "casws.model", str(path)], capture_output=True, text=True,
                         timeout=60, cwd=REPO)
    assert res.returncode == 2
    assert res.stdout == ""
    assert res.stderr.count("\n") == 1 and res.stderr.startswith(f"casws: error: {path}: {keypath}: "), res.stderr
    assert "Traceback" not in res.stderr


def test_triangle_warning_keeps_loading(model_writer, capsys):
    """Between 1e-3 and 1e-2 relative mismatch the model loads (exit 0) with a warning."""
    path = model_writer.variant("r2: 17.045", "r2: 17.1", base="triangle")
    with pytest.warns(UserWarning, match=r"triangle\.r2"):          # the library warns ...
        load_model(path)
    assert main([str(path)]) == 0
    out = capsys.readouterr()
    assert "model: test-triangle" in out.out
    lines = out.err.strip().splitlines()                               # ... the command line in one line
    assert len(lines) == 1 and lines[0].startswith("casws: warning: ") and "triangle.r2" in lines[0]


@pytest.mark.parametrize("pose, key, fragment", [
    (("1", "abc", "0"), "Y", "must be a number"),
    (("__import__('os')", "0", "0"), "X", "must be a number"),
    (("1e400", "0", "0"), "X", "must be a finite number"),     # would print Infinity, which is not JSON
    (("0", "1", "nan"), "PHI", "must be a number"),
])
def test_pose_argument_errors(capsys, pose, key, fragment):
    status = main([str(MODELS / "haug_standard.yaml"), "--pose", *pose])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"casws: error: --pose: {key}: {fragment}")


# ======================================================== --pose JSON
def run_pose(capsys, path, *pose):
    capsys.readouterr()
    assert main([str(path), "--pose", *map(str, pose)]) == 0
    out, err = capsys.readouterr()
    assert err == ""

    def strict(token):       # NaN / Infinity are not JSON
        raise AssertionError(f"non-JSON constant {token} in --pose output")
    return json.loads(out, parse_constant=strict)


def test_pose_json_haug_bifurcation_point(capsys):
    """(1, sqrt 3, 0) is the (111) bifurcation point of haug_standard: A = (0, sqrt 3), B = (2, sqrt 3),
    legs (2, 2, sqrt 3), every l*.max margin 0; xi = zeta = (-30deg, +30deg, 0); det A = 4 (A.6) = -12;
    kappa = -det A / (rho prod l) = 12 / (1 x 2 x 2 x sqrt 3) = sqrt 3."""
    rep = run_pose(capsys, MODELS / "haug_standard.yaml", 1, "sqrt(3)", 0)
    assert set(rep) == {"legs", "constraints", "feasible", "det_A", "kappa"}
    assert rep["kappa"] == pytest.approx(math.sqrt(3), rel=1e-12)
    m = load("haug_standard")
    assert list(rep["legs"]) == ["l1", "l2", "l3"]
    assert list(rep["constraints"]) == list(m.constraint_names)
    assert [rep["legs"][k] for k in ("l1", "l2", "l3")] == pytest.approx([2, 2, math.sqrt(3)], abs=EXACT)
    c = rep["constraints"]
    for leg in ("l1", "l2", "l3"):
        assert c[f"{leg}.max"] == pytest.approx(0.0, abs=EXACT)
    assert c["l1.min"] == pytest.approx(2 - math.sqrt(2), abs=EXACT)
    assert c["l3.min"] == pytest.approx(math.sqrt(3) - 1, abs=EXACT)
    xi = [-math.pi / 6, math.pi / 6, 0.0]
    for i, a in enumerate(xi, start=1):
        for name in ("xi", "zeta"):
            assert c[f"{name}{i}.min"] == pytest.approx(a + math.pi / 2, abs=EXACT)
            assert c[f"{name}{i}.max"] == pytest.approx(math.pi / 2 - a, abs=EXACT)
    assert rep["feasible"] is True
    assert rep["det_A"] == pytest.approx(-12.0, rel=EXACT)


def test_pose_json_infeasible_and_degrees(capsys):
    """P = (0, 1), phi = 0: l1 = |A - C| = 1 < sqrt 2, so l1.min = 1 - sqrt 2 < 0: infeasible.
    PHI may carry 'deg'."""
    rep = run_pose(capsys, MODELS / "haug_standard.yaml", 0, 1, "0deg")
    assert rep["constraints"]["l1.min"] == pytest.approx(1 - math.sqrt(2), abs=EXACT)
    assert rep["feasible"] is False
    rep = run_pose(capsys, MODELS / "haug_standard.yaml", 0.5, 1.2, "30deg")
    expected = load("haug_standard").legs_at(0.5, 1.2, math.pi / 6)
    assert [rep["legs"][k] for k in ("l1", "l2", "l3")] == pytest.approx(expected, abs=EXACT)


@pytest.mark.parametrize("pose, value", [
    (("0", "1", "-90deg"), (0.0, 1.0, -math.pi / 2)),
    (("0", "-1.5", "-pi/2"), (0.0, -1.5, -math.pi / 2)),
    (("-sqrt(2)", "1", "0"), (-math.sqrt(2), 1.0, 0.0)),
    (("-1", "-2", "-3"), (-1.0, -2.0, -3.0)),
])
def test_pose_negative_expressions(capsys, pose, value):
    """Negative number expressions after --pose are values, not options."""
    rep = run_pose(capsys, MODELS / "haug_standard.yaml", *pose)
    expected = load("haug_standard").legs_at(*value)
    assert [rep["legs"][k] for k in ("l1", "l2", "l3")] == pytest.approx(expected, abs=EXACT)


def test_pose_json_two_leg_ignores_phi(capsys):
    """Without orientation PHI is ignored: (1.5625, y) with |P| = 3.25, |P - B| = 3.75 is the
    (l1.max, l2.max) intersection; det A = 4 y."""
    y = math.sqrt(3.25 ** 2 - 1.5625 ** 2)
    a = run_pose(capsys, MODELS / "two_leg_L1.yaml", 1.5625, repr(y), 0)
    b = run_pose(capsys, MODELS / "two_leg_L1.yaml", 1.5625, repr(y), 2.7)
    assert a == b
    assert list(a["constraints"]) == ["l1.min", "l1.max", "l2.min", "l2.max"]
    assert a["legs"]["l1"] == pytest.approx(3.25, abs=EXACT)
    assert a["legs"]["l2"] == pytest.approx(3.75, abs=EXACT)
    assert a["constraints"]["l1.max"] == pytest.approx(0, abs=EXACT)
    assert a["constraints"]["l2.max"] == pytest.approx(0, abs=EXACT)
    assert a["feasible"] is True
    assert a["det_A"] == pytest.approx(4 * y, rel=EXACT)


def test_summary_command(capsys):
    assert main([str(MODELS / "haug_standard.yaml")]) == 0
    out = capsys.readouterr().out
    assert "haug-standard" in out and "degrees of freedom: 3" in out
    assert "l3: E -> B" in out and "xi1.min" in out and "zeta3.max" in out


def test_command_line_stderr_clean_for_a_good_model():
    """``python -m casws.model GOOD.yaml`` writes nothing to stderr (importing the package must not
    import casws.model first, or runpy warns), and ``import casws`` alone does not import it."""
    res = subprocess.run([sys.executable, "-m", "casws.model", str(MODELS / "haug_standard.yaml")],
                         capture_output=True, text=True, timeout=60, cwd=REPO)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert res.stdout.startswith("model: haug-standard")
    res = subprocess.run([sys.executable, "-c", "import sys, casws; print('casws.model' in sys.modules)"],
                         capture_output=True, text=True, timeout=60, cwd=REPO)
    assert res.stdout.strip() == "False", res.stdout + res.stderr
