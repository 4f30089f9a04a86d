"""casws.design: design parameters as CasADi symbols theta of the model's graphs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import casws
from casws.design import Design, parse_value, resolve_key
from casws.errors import ModelError
from casws.model import model_from_dict
from casws.problems import chord_problem, ray_problem

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"


def test_keys_resolve_like_sweep():
    data = yaml.safe_load((MODELS / "haug_standard.yaml").read_text())
    assert resolve_key(data, "l1.max") == ("legs", 0, "max")
    assert resolve_key(data, "xi2.min") == ("joint_limits", 1, "min")
    assert resolve_key(data, "zeta3.max") == ("joint_limits", 5, "max")
    assert resolve_key(data, "base.E.x") == ("base", "E", 0)
    assert resolve_key(data, "platform.B[1]") == ("platform", "B", 1)
    with pytest.raises(ModelError, match="l1.maxx: not a numeric parameter"):
        resolve_key(data, "l1.maxx")
    assert parse_value("-25%", 2.0, "l1.max") == (1.5, "-25%")
    assert parse_value("=sqrt(2)", 2.0, "l1.max")[0] == pytest.approx(math.sqrt(2))
    assert parse_value("=-60deg", 1.0, "xi1.min")[0] == pytest.approx(-math.pi / 3)
    with pytest.raises(ModelError, match="ambiguous value"):
        parse_value("3", 2.0, "l1.max")


def test_declaration_and_errors():
    d = Design.from_file(MODELS / "haug_standard.yaml", ["l1.max", "xi1.min", "base.E.x", "platform.B.y"])
    assert d.keys == ("l1.max", "xi1.min", "base.E.x", "platform.B.y")
    assert [p.kind for p in d.params] == ["leg", "joint_limit", "base", "platform"]
    assert [p.unit for p in d.params] == ["length", "angle", "length", "length"]
    assert d.theta == pytest.approx([2.0, -math.pi / 2, 2.0, 0.0])
    assert d.model.parameters is d and d.model.functions["margins_theta"].name() == "margins_theta"
    src = str(MODELS / "haug_standard.yaml")
    with pytest.raises(ModelError, match="declared twice"):
        Design.from_file(src, ["l1.max", "legs[0].max"])
    with pytest.raises(ModelError, match="declare at least one"):
        Design.from_file(src, [])
    with pytest.raises(ModelError, match="no joint limit on leg"):
        Design.from_file(MODELS / "merlet_M3_centroid.yaml", ["xi1.min"])


def test_graphs_without_parameters_unchanged():
    """A design's traced graphs are those of the model without parameters, byte for byte."""
    for stem, keys in (("haug_standard", ["l1.max", "zeta2.min"]), ("merlet_M3_centroid", ["triangle.r1"]),
                       ("two_leg_L1", ["base.B.x"])):
        plain = casws.load_model(MODELS / f"{stem}.yaml")
        d = Design.from_file(MODELS / f"{stem}.yaml", keys)
        assert set(plain.functions) <= set(d.model.functions)
        assert "margins_theta" not in plain.functions
        for name, f in plain.functions.items():
            assert d.model.functions[name].serialize() == f.serialize(), name
        for build in (ray_problem, chord_problem):
            assert build(d.model).fg.serialize() == build(plain).fg.serialize()


@pytest.mark.parametrize("stem, keys, pose", [
    ("haug_standard", ["l1.max", "l3.min", "xi1.min", "zeta2.max", "base.E.x", "base.C.y", "platform.B.y",
                       "platform.A.x"], (0.3, 1.2, 0.1)),
    ("merlet_M3_centroid", ["triangle.r1", "triangle.r3", "triangle.mu", "base.F.y", "l2.max"], (10.0, 5.0, -0.7)),
])
def test_margin_derivatives_against_numeric_models(stem, keys, pose):
    """dg/dtheta by CasADi against central differences of the margins of the designs at theta +- h
    (each a model validated from its data): agreement to 1e-7 (differences of 1e-6 steps)."""
    d = Design.from_file(MODELS / f"{stem}.yaml", keys)
    u, w = np.array(pose[:2]), np.array(pose[2:])
    g, gu, gw, gt = (np.asarray(v) for v in d.model.functions["margin_derivatives"](u, w, d.theta))
    assert g.ravel() == pytest.approx(np.asarray(d.model.functions["margins"](u, w)).ravel(), abs=1e-14)
    for k in range(d.n):
        h = 1e-6 * max(1.0, abs(d.theta[k]))
        m = []
        for sign in (1, -1):
            th = d.theta.copy()
            th[k] += sign * h
            m.append(np.asarray(d.at(th).model.functions["margins"](u, w)).ravel())
        assert gt[:, k] == pytest.approx((m[0] - m[1]) / (2 * h), abs=1e-7), keys[k]


def test_invalid_designs_and_validity():
    d = Design.from_file(MODELS / "haug_standard.yaml", ["l1.min", "l1.max"])
    bad = np.array([2.1, 2.0])                                  # min > max
    with pytest.raises(ModelError, match="min must be less than max"):
        d.at(bad)
    val = dict(d.validity(bad))
    assert val["legs[0]: min < max"] < 0 and val["legs[0]: min > 0"] > 0
    assert min(v for _, v in d.validity(d.theta)) > 0
    m3 = Design.from_file(MODELS / "merlet_M3_centroid.yaml", ["triangle.r1"])
    # |BC| = sqrt(r1^2 + 25^2 - 25 r1) for mu = 60deg: r1 = 26 gives a mismatch of 4%, rejected
    th = np.array([26.0])
    with pytest.raises(ModelError, match="inconsistent triangle"):
        m3.at(th)
    cons = dict(m3.validity(th))
    assert cons["triangle: r2 consistent (|BC| <= r2 (1 + 1e-2))"] < 0
    assert min(v for _, v in m3.validity(np.array([25.2]))) > 0       # mismatch 0.4%: valid


def test_yaml_round_trip(tmp_path):
    d = Design.from_file(MODELS / "haug_standard.yaml", ["l2.max", "xi1.min", "base.E.x"])
    th = np.array([2.2, math.radians(-70.0), 2.1])
    path = tmp_path / "opt.yaml"
    path.write_text(d.yaml_text(th, name_suffix="-optimized", header="optimized by a test"))
    text = path.read_text()
    assert text.startswith("# optimized by a test\n") and "-70.0" in text
    m = casws.load_model(path)
    ref = d.at(th).model
    assert m.name == "haug-standard-optimized"
    assert m.legs[1].max == pytest.approx(2.2) and m.joint_limits[0].min == pytest.approx(math.radians(-70))
    assert m.base["E"] == pytest.approx(ref.base["E"])
    assert model_from_dict(yaml.safe_load(text)).constraint_names == ref.constraint_names
