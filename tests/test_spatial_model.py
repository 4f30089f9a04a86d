"""The spatial model format (casws.spatial.model), its graphs (casws.spatial.manipulator) and
the dispatch of casws.model, checked against hand calculations on the Nategh-Agheli hexapod.

At the home pose P = (0, 0, Z), R = I, leg i is ``(p_i - b_i) + (0, 0, Z)``, so its length is
``sqrt(|p_i - b_i|^2 + Z^2)`` with the joints' numbers as the issue gives them.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import casws
from casws.errors import ModelError
from casws.model import load_model, main, model_from_dict
from casws.spatial.manipulator import SpatialManipulator

MODELS = Path(__file__).resolve().parents[1] / "models"
EXACT = 1e-9          # a few float operations on numbers of order 1e3 (lengths), 1e-12 for angles
BASE = [(305.4001, 111.1565), (-56.4357, 320.0625), (-248.9644, 208.9060), (-248.9644, -208.9060),
        (-56.4357, -320.0625), (305.4001, -111.1565)]
PLATFORM = [(92.1597, 84.4488), (27.055, 122.037), (-119.2146, 37.5882), (-119.2146, -37.5882),
            (27.055, -122.037), (92.1597, -84.4488)]

GOOD = """\
name: spatial-test
base: {B1: [1, 0, 0], B2: [-0.5, 0.866, 0], B3: [-0.5, -0.866, 0]}
platform: {P1: [0.5, 0, 0], P2: [-0.25, 0.433, 0], P3: [-0.25, -0.433, 0]}
legs:
  - {name: l1, base: B1, platform: P1, min: 1, max: 2}
  - {name: l2, base: B2, platform: P2, min: 1, max: 2}
  - {name: l3, base: B3, platform: P3, min: 1, max: 2}
joint_limits:
  - {leg: l1, at: base, axis: [0, 0, 1], max: 45deg}
leg_diameter: 0.1
orientation: {roll: [-30deg, 30deg], yaw: [-pi/4, pi/4]}
"""


def load(stem):
    return load_model(MODELS / f"{stem}.yaml")


def home_length(i, z):
    (bx, by), (px, py) = BASE[i], PLATFORM[i]
    return math.sqrt((px - bx) ** 2 + (py - by) ** 2 + z * z)


def rot(roll, pitch, yaw):
    """Rz(yaw) Ry(pitch) Rx(roll) by matrix products (independent of casws.spatial.kinematics)."""
    c, s = math.cos, math.sin
    rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
    ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
    rz = np.array([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]])
    return rz @ ry @ rx


# ------------------------------------------------------------------ loading
@pytest.mark.parametrize("stem", ["nategh_agheli_hexapod", "nategh_agheli_cones", "nategh_agheli_interference"])
def test_spatial_models_load(stem):
    m = casws.load_model(MODELS / f"{stem}.yaml")
    assert isinstance(m, SpatialManipulator)
    assert [leg.name for leg in m.legs] == [f"l{i}" for i in range(1, 7)]
    for i, leg in enumerate(m.legs):
        assert leg.base_xyz == (*BASE[i], 0.0) and leg.platform_xyz == (*PLATFORM[i], 0.0)
        assert (leg.min, leg.max) == (604.8652, 1100.0)
    assert m.length_scale == pytest.approx(1100 - 604.8652, abs=EXACT)
    assert "Nategh" in m.description or "nategh" in m.description
    text = m.summary()
    assert m.name in text and all(n in text for n in m.constraint_names)


def test_design_models_numbers():
    cones, inter = load("nategh_agheli_cones"), load("nategh_agheli_interference")
    assert [c.name for c in cones.cones] == [f"cone{i}.base" for i in range(1, 7)] + \
        [f"cone{i}.platform" for i in range(1, 7)]
    for c in cones.cones:
        assert c.max == pytest.approx(math.radians(30 if c.at == "base" else 40), abs=1e-15)
        assert math.fsum(a * a for a in c.axis) == pytest.approx(1.0, abs=1e-15)     # normalized
    assert inter.leg_diameter == 65.0 and len(inter.pairs) == 15
    assert inter.constraint_names[12:27] == tuple(f"clear{i}_{j}" for i in range(1, 7) for j in range(i + 1, 7))


def test_home_pose_by_hand():
    """Legs sqrt(|p_i - b_i|^2 + 800^2); the margins of l_i.min, l_i.max; the cones (the base
    axes are the home directions rounded to 4 digits: within 1e-3 rad of 30deg; a platform cone
    is 40deg - atan(|p_i - b_i| / 800)); clear1_2 = |P1 - P2| - 65 (the legs converge upwards, so
    their closest points are the platform joints)."""
    m = load("nategh_agheli_cones")
    rep = m.pose(0, 0, 800)
    for i in range(6):
        v = home_length(i, 800.0)
        assert rep["legs"][f"l{i + 1}"] == pytest.approx(v, abs=EXACT)
        assert rep["constraints"][f"l{i + 1}.min"] == pytest.approx(v - 604.8652, abs=EXACT)
        assert rep["constraints"][f"l{i + 1}.max"] == pytest.approx(1100 - v, abs=EXACT)
        assert rep["constraints"][f"cone{i + 1}.base"] == pytest.approx(math.radians(30), abs=1e-3)
        horiz = math.dist(BASE[i], PLATFORM[i])
        assert rep["constraints"][f"cone{i + 1}.platform"] == pytest.approx(
            math.radians(40) - math.atan2(horiz, 800), abs=1e-12)
    assert rep["feasible"] is True
    inter = load("nategh_agheli_interference").margins_at(0, 0, 800, 0, 0, 0)
    assert inter["clear1_2"] == pytest.approx(math.dist(PLATFORM[0], PLATFORM[1]) - 65, abs=EXACT)


def test_rotation_order_and_joints():
    """R = Rz(yaw) Ry(pitch) Rx(roll): the Function against matrix products; roll 90deg alone
    takes the platform's y axis to z, so P1 = (92.1597, 84.4488, 0) goes to (92.1597, 0, 84.4488)."""
    m = load("nategh_agheli_hexapod")
    for pose in [(0, 0, 800, 0.3, -0.2, 1.1), (10, -20, 700, -1.0, 0.5, -2.0)]:
        R = np.asarray(m.functions["rotation"](np.array(pose, float)))
        assert R == pytest.approx(rot(*pose[3:]), abs=1e-15)
        pts = np.asarray(m.functions["joints"](np.array(pose, float)))
        expected = np.array(pose[:3])[:, None] + rot(*pose[3:]) @ np.array([(*p, 0.0) for p in PLATFORM]).T
        assert pts == pytest.approx(expected, abs=1e-10)
    pts = np.asarray(m.functions["joints"](np.array([0, 0, 0, math.pi / 2, 0, 0])))
    assert pts[:, 0] == pytest.approx([92.1597, 0.0, 84.4488], abs=1e-12)


def test_functions_are_named():
    m = load("nategh_agheli_interference")
    f = m.functions
    assert sorted(f) == ["ik", "joints", "legs", "margins", "plane_rows", "rotation", "rows"]
    for name, F in f.items():
        assert F.name() == name
        assert F.name_in() == (["pose", "sep"] if name == "plane_rows" else ["pose"])
    assert f["margins"].size1_out(0) == len(m.constraint_names) == 6 * 2 + 15
    assert m.row_names == m.constraint_names          # no cone and no orientation limit: the same rows
    assert f["plane_rows"].size1_out(0) == len(m.plane_row_names) == 12 + 15 * 5
    assert m.plane_row_names[12:17] == ("clear1_2.b1", "clear1_2.p1", "clear1_2.b2", "clear1_2.p2", "clear1_2.n")
    pose = np.array([20.0, -30.0, 700.0, 0.1, -0.05, 0.2])
    assert np.asarray(f["rows"](pose)).ravel() == pytest.approx(np.asarray(f["margins"](pose)).ravel(), abs=1e-9)


def test_immutable():
    m = load("nategh_agheli_hexapod")
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.name = "other"
    with pytest.raises(TypeError):
        m.base["B1"] = (0.0, 0.0, 0.0)


def test_constraint_names_of_every_family(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text(GOOD)
    m = load_model(path)
    assert m.constraint_names == ("l1.min", "l1.max", "l2.min", "l2.max", "l3.min", "l3.max", "cone1.base",
                                  "clear1_2", "clear1_3", "clear2_3", "roll.min", "roll.max", "yaw.min", "yaw.max")
    assert m.constraint_units == ("length",) * 6 + ("angle",) + ("length",) * 3 + ("angle",) * 4
    assert m.orientation == {"roll": pytest.approx((-math.pi / 6, math.pi / 6)), "yaw": (-math.pi / 4, math.pi / 4)}
    # roll.min at roll = -0.1: -0.1 + pi/6; yaw.max at yaw 0.2: pi/4 - 0.2
    mg = m.margins_at(0, 0, 1.5, -0.1, 0.0, 0.2)
    assert mg["roll.min"] == pytest.approx(math.pi / 6 - 0.1, abs=1e-15)
    assert mg["yaw.max"] == pytest.approx(math.pi / 4 - 0.2, abs=1e-15)


# ------------------------------------------------------------------- errors
def variant(tmp_path, old, new):
    assert GOOD.count(old) == 1, old
    path = tmp_path / "bad.yaml"
    path.write_text(GOOD.replace(old, new))
    return path


BAD = [
    ("mixed-2-and-3", "P1: [0.5, 0, 0]", "P1: [0.5, 0]", "platform.P1", "[x, y, z] of three finite numbers"),
    ("four-numbers", "P1: [0.5, 0, 0]", "P1: [0.5, 0, 0, 0]", "platform.P1", "of three finite numbers"),
    ("coordinate-word", "B1: [1, 0, 0]", "B1: [1, abc, 0]", "base.B1[1]", "must be a number"),
    ("two-legs", "  - {name: l3, base: B3, platform: P3, min: 1, max: 2}\n", "", "legs", "at least 3 legs"),
    ("triangle", "platform: {P1: [0.5, 0, 0], P2: [-0.25, 0.433, 0], P3: [-0.25, -0.433, 0]}",
     "platform: {P1: [0.5, 0, 0], P2: [-0.25, 0.433, 0], P3: [-0.25, -0.433, 0]}\ntriangle: {r1: 1, r3: 1, mu: 60deg}",
     "triangle", "unknown key"),
    ("cone-axis-zero", "axis: [0, 0, 1]", "axis: [0, 0, 0]", "joint_limits[0].axis", "nonzero"),
    ("cone-axis-two", "axis: [0, 0, 1]", "axis: [0, 1]", "joint_limits[0].axis", "three finite numbers"),
    ("cone-max-zero", "max: 45deg", "max: 0", "joint_limits[0].max", "(0, 180deg)"),
    ("cone-max-180", "max: 45deg", "max: 180deg", "joint_limits[0].max", "(0, 180deg)"),
    ("cone-at", "at: base", "at: middle", "joint_limits[0].at", "'base' or 'platform'"),
    ("cone-leg", "{leg: l1, at", "{leg: l9, at", "joint_limits[0].leg", "undefined leg 'l9'"),
    ("cone-min", "max: 45deg}", "max: 45deg, min: 0}", "joint_limits[0].min", "unknown key"),
    ("cone-no-axis", "axis: [0, 0, 1], ", "", "joint_limits[0].axis", "missing required key"),
    ("cone-duplicate", "  - {leg: l1, at: base, axis: [0, 0, 1], max: 45deg}\n",
     "  - {leg: l1, at: base, axis: [0, 0, 1], max: 45deg}\n  - {leg: l1, at: base, axis: [1, 0, 1], max: 5deg}\n",
     "joint_limits[1]", "duplicate limit"),
    ("diameter-negative", "leg_diameter: 0.1", "leg_diameter: -0.1", "leg_diameter", "positive"),
    ("diameter-word", "leg_diameter: 0.1", "leg_diameter: wide", "leg_diameter", "must be a number"),
    ("orientation-key", "yaw: [-pi/4, pi/4]", "spin: [-pi/4, pi/4]", "orientation.spin", "unknown key"),
    ("orientation-order", "roll: [-30deg, 30deg]", "roll: [30deg, -30deg]", "orientation.roll", "min must be less"),
    ("orientation-range", "roll: [-30deg, 30deg]", "roll: [-30deg, 200deg]", "orientation.roll[1]", "[-180deg, 180deg]"),
    ("orientation-scalar", "roll: [-30deg, 30deg]", "roll: 5", "orientation.roll", "must be [min, max]"),
    ("leg-reserved-cone", "name: l3", "name: cone2", "legs[2].name", "reserved"),
    ("leg-reserved-clear", "name: l3", "name: clear1_2", "legs[2].name", "reserved"),
    ("leg-reserved-roll", "name: l3", "name: roll", "legs[2].name", "reserved"),
    ("leg-reserved-planar", "name: l3", "name: xi1", "legs[2].name", "reserved"),
    ("leg-min-above-max", "min: 1, max: 2}\n  - {name: l3", "min: 3, max: 2}\n  - {name: l3", "legs[1]",
     "min must be less than max"),
    ("unknown-top", "leg_diameter: 0.1", "leg_diameter: 0.1\nspeed: 3", "speed", "unknown key"),
]


@pytest.mark.parametrize("old, new, key, fragment", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_malformed_spatial_model_is_one_line(tmp_path, capsys, old, new, key, fragment):
    path = variant(tmp_path, old, new)
    with pytest.raises(ModelError) as info:
        load_model(path)
    assert info.value.keypath == key and fragment in info.value.what, str(info.value)
    assert main([str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith(f"casws: error: {path}: {key}: ") and fragment in err


def test_mixed_planar_majority_names_the_odd_joint():
    """Mostly two coordinates: the three-coordinate joint is the error, in planar words."""
    data = {"name": "x", "base": {"A": [0, 0], "B": [1, 0, 0]}, "platform": {"C": [0, 0]},
            "legs": [{"name": "l1", "base": "A", "platform": "C", "min": 1, "max": 2}]}
    with pytest.raises(ModelError, match=r"base\.B: must be a point \[x, y\] of two finite numbers.*do not mix"):
        model_from_dict(data, "d")


@pytest.mark.parametrize("command", ["grid", "crosscheck"])
def test_planar_commands_refuse_spatial_models_in_one_line(command, capsys, tmp_path):
    import importlib
    mod = importlib.import_module(f"casws.{command}")
    assert mod.main([str(MODELS / "nategh_agheli_hexapod.yaml"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "base: three coordinates per joint make a spatial model" in err


def test_trace_asks_a_spatial_model_for_its_plane(capsys, tmp_path):
    """casws.trace traces spatial models one plane at a time: without --z or --position, one line."""
    from casws.trace import main
    assert main([str(MODELS / "nategh_agheli_hexapod.yaml"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a spatial model" in err and "--z Z" in err and "--position X Y Z" in err


# ---------------------------------------------------------------- --pose
def test_pose_cli_json(capsys):
    """--pose X Y Z ROLL PITCH YAW: the home legs by hand; roll -10deg (a negative expression)."""
    path = str(MODELS / "nategh_agheli_hexapod.yaml")
    assert main([path, "--pose", "0", "0", "800", "0", "0", "0"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert set(rep) == {"legs", "constraints", "feasible"}
    assert [rep["legs"][f"l{i + 1}"] for i in range(6)] == pytest.approx([home_length(i, 800) for i in range(6)],
                                                                        abs=EXACT)
    assert main([path, "--pose", "0", "0", "800", "-10deg", "0", "0"]) == 0
    rep = json.loads(capsys.readouterr().out)
    # leg 1 at roll -10deg: J = (92.1597, 84.4488 cos, -84.4488 sin(10deg) ... ) + (0, 0, 800)
    a = math.radians(-10)
    j = np.array([92.1597, 84.4488 * math.cos(a), 800 + 84.4488 * math.sin(a)])
    assert rep["legs"]["l1"] == pytest.approx(float(np.linalg.norm(j - [305.4001, 111.1565, 0])), abs=EXACT)


@pytest.mark.parametrize("pose, fragment", [(("0", "0", "800"), "takes 6 values for this model, got 3"),
                                            (("0", "0", "800", "0", "0", "x"), "YAW: must be a number")])
def test_pose_cli_errors(capsys, pose, fragment):
    assert main([str(MODELS / "nategh_agheli_hexapod.yaml"), "--pose", *pose]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("casws: error: --pose: ") and fragment in err
