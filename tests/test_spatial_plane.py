"""The Plane (casws.spatial.plane): what it bundles, its records, its empty proofs, and the
certified choice of the interference pairs its NLPs carry."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from casws.model import load_model
from casws.spatial.plane import Plane, orientation_plane, slice_plane

MODELS = Path(__file__).resolve().parents[1] / "models"


def load(stem):
    return load_model(MODELS / f"{stem}.yaml")


@pytest.fixture(scope="module")
def hexapod():
    return load("nategh_agheli_hexapod")


def test_slice_plane_attributes(hexapod):
    p = slice_plane(hexapod, 800.0, (0.1, -0.2, 0.3))
    assert isinstance(p, Plane) and p.kind == "slice" and p.n_free == 0
    assert p.coords == ("x", "y") and p.units == ("length", "length")
    assert p.fixed == {"z": 800.0, "orientation": (0.1, -0.2, 0.3)} and p.fixed_values == (800.0, 0.1, -0.2, 0.3)
    assert p.scale == hexapod.length_scale == pytest.approx(1100 - 604.8652)
    assert p.constraint_names == hexapod.constraint_names and p.constraint_units == hexapod.constraint_units
    assert p.pose([12.0, -7.0]) == (12.0, -7.0, 800.0, 0.1, -0.2, 0.3)
    assert p.problems.ray.pdefault["fixed"] == pytest.approx([800.0, 0.1, -0.2, 0.3])
    assert p.pairs == () and p.empty_proof() is None and p.wraps is False
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.scale = 1.0


def test_orientation_plane_attributes(hexapod):
    p = orientation_plane(hexapod, (0.0, 0.0, 1050.0), 0.25)
    assert p.kind == "orientation" and p.coords == ("roll", "pitch") and p.units == ("angle", "angle")
    assert p.fixed == {"position": (0.0, 0.0, 1050.0), "yaw": 0.25}
    assert p.pose([0.1, 0.2]) == (0.0, 0.0, 1050.0, 0.1, 0.2, 0.25)
    assert p.scale == hexapod.angle_scale == 1.0          # min(1, L / 125 mm)
    box = p.bbox()
    assert -1 < box[0] < box[1] < 1 and -1 < box[2] < box[3] < 1 and p.wraps is False   # the legs bound it
    # at z = 1000 they do not: orientations with roll near +-pi (the platform upside down) are
    # reachable; the window of the torus is cut where no member lies, so that they lie whole in it
    p = orientation_plane(hexapod, (10.0, 20.0, 1000.0), 0.25)
    win, box = p.membership.outer_box(), p.bbox(0.0)
    assert p.wraps is False and win[1] - win[0] == pytest.approx(2 * math.pi) == win[3] - win[2]
    assert win[0] < box[0] < box[1] < win[1] and win[2] < box[2] < box[3] < win[3] and box[1] > 3.0
    t = np.linspace(win[2], win[3], 101)
    X, Y = np.meshgrid(np.linspace(win[0], win[1], 101), t)
    assert not p.member(win[0], t).any() and p.member(X, Y)[np.abs(X) > 2.5].any()   # the platform upside down


def test_record_by_hand(hexapod):
    """At the home point of the slice z = 800 the legs are sqrt(|p_i - b_i|^2 + 800^2) and no
    constraint is active; at a ray's end the record's active set is the solver's."""
    from casws.solvers import get_solver
    p = slice_plane(hexapod, 800.0)
    rec = p.record([0.0, 0.0])
    assert set(rec) == {"x", "y", "legs", "active"} and rec["active"] == []
    for leg in hexapod.legs:
        (bx, by, _), (px, py, _) = leg.base_xyz, leg.platform_xyz
        assert rec["legs"][leg.name] == pytest.approx(math.sqrt((px - bx) ** 2 + (py - by) ** 2 + 800 ** 2), abs=1e-9)
    ray = p.problems.ray
    r = get_solver("ipopt").solve(ray, ray.encode([0, 0]), ray.pack(u0=[0, 0], s=[math.cos(0.3), math.sin(0.3)]))
    u = ray.decode_u(r.x)
    assert p.record(u)["active"] == list(p.active_of(r.active)) == ["l4.max"]
    assert p.record(u, active=("l4.max",))["x"] == pytest.approx(u[0])
    o = orientation_plane(hexapod, (0.0, 0.0, 1000.0))
    assert set(o.record([0.1, -0.1])) == {"roll", "pitch", "legs", "active"}


def test_empty_proofs(hexapod, tmp_path):
    """No leg reaches z = 1200 (every leg is shorter than 1100): empty for certain; a yaw outside
    the yaw limits empties every point of the plane."""
    assert "no leg reaches z = 1200" in slice_plane(hexapod, 1200.0).empty_proof()
    text = (MODELS / "nategh_agheli_hexapod.yaml").read_text() + "orientation: {yaw: [-10deg, 10deg]}\n"
    path = tmp_path / "limited.yaml"
    path.write_text(text)
    limited = load_model(path)
    assert "orientation limits" in slice_plane(limited, 800.0, (0, 0, 0.5)).empty_proof()
    assert not slice_plane(limited, 800.0, (0, 0, 0.5)).member(0.0, 0.0)
    assert slice_plane(limited, 800.0, (0, 0, 0.1)).member(0.0, 0.0)
    assert "orientation limits" in orientation_plane(limited, (0, 0, 800), 0.2).empty_proof()


def test_wraps_when_every_orientation_is_reachable(hexapod):
    """At (0, 0, 800) every leg stays within [738, 988] mm whatever R (|P - b_i| = 863 mm, |p_i| =
    125 mm), so the legs alone reach the domain's edges; the cones bound it."""
    assert orientation_plane(hexapod, (0.0, 0.0, 800.0)).wraps is True
    assert orientation_plane(load("nategh_agheli_cones"), (0.0, 0.0, 800.0)).wraps is False


@pytest.mark.parametrize("make, touch", [(lambda m: slice_plane(m, 650.0), True), (lambda m: slice_plane(m, 800.0), False),
                                         (lambda m: orientation_plane(m, (0.0, 0.0, 800.0)), True)],
                         ids=["slice-650", "slice-800", "orientation"])
def test_interfering_pairs_are_certified(make, touch):
    """On a 300 x 300 grid over the plane's box, a pair left out of the NLPs keeps more than D
    apart wherever the other constraints hold; every pair that comes within D there is kept
    (at z = 800 none does: neighbouring legs keep at least 67.7 mm apart); the scales lie in
    [1, 100]."""
    model = load("nategh_agheli_interference")
    p = make(model)
    box = p.bbox()
    X, Y = np.meshgrid(np.linspace(box[0], box[1], 300), np.linspace(box[2], box[3], 300), indexing="ij")
    ms = p.margins(X, Y)
    names = p.constraint_names
    others = np.all([m >= 0 for n, m in zip(names, ms) if not n.startswith("clear")], axis=0)
    assert others.any()
    touching = set()
    for (i, j) in model.pairs:
        m = ms[names.index(f"clear{i + 1}_{j + 1}")][others]
        if (i, j) not in p.pairs:
            assert m.min() > 0, (i, j)
        if m.min() <= 0:
            touching.add((i, j))
    assert bool(touching) == touch and touching <= set(p.pairs)
    assert len(p.clear_scale) == len(p.pairs) and all(1 <= s <= 100 for s in p.clear_scale)


def test_clear_scale_makes_the_row_gradient_about_one():
    """At a ray's end on clear<i>_<j> in the slice z = 650, the row's gradient in the NLP's
    variables (scale |grad_u dist| S / L) lies within a factor 2 of 1."""
    from casws.solvers import get_solver
    p = slice_plane(load("nategh_agheli_interference"), 650.0)
    ray = p.problems.ray
    r = get_solver("ipopt").solve(ray, ray.encode([0, 0]), ray.pack(u0=[0, 0], s=[math.cos(0.2), math.sin(0.2)]))
    (name,) = p.active_of(r.active)
    k = p.pairs.index(tuple(int(c) - 1 for c in name[5:].split("_")))
    u, h = ray.decode_u(r.x), 1e-3
    kk = p.constraint_names.index(name)
    g = [(p.margins(u[0] + h, u[1])[kk] - p.margins(u[0] - h, u[1])[kk]) / (2 * h),
         (p.margins(u[0], u[1] + h)[kk] - p.margins(u[0], u[1] - h)[kk]) / (2 * h)]
    grad = p.clear_scale[k] * float(np.hypot(*g)) * p.scale / p.model.length_scale
    assert 0.5 <= grad <= 2.0
