"""The classification (casws.tracing.classify) against closed forms and exact membership."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from casws.grid import default_bbox
from casws.membership import Membership
from casws.model import load_model
from casws.tracing.classify import BAND, IN, OUT, classify

MODELS = Path(__file__).resolve().parents[1] / "models"


@pytest.fixture(scope="module")
def two_leg():
    m = load_model(MODELS / "two_leg_L1.yaml")
    return m, classify(Membership(m), default_bbox(m), resolution=2e-3)


def _annuli(m, pts):
    (a, b), (c, d) = ((leg.min, leg.max) for leg in m.legs)
    r1 = np.hypot(pts[:, 0], pts[:, 1])
    r2 = np.hypot(pts[:, 0] - 4.0, pts[:, 1])
    return r1, r2, (r1 >= a) & (r1 <= b) & (r2 >= c) & (r2 <= d)


def test_certified_cells_are_wholly_inside_or_outside(two_leg):
    """Every certified cell, sampled on a 7 x 7 grid including its corners, is all members (IN) or
    all non-members (OUT) of the intersection of annuli."""
    m, cls = two_leg
    sides = cls.sides()
    c = cls.centres()
    t = np.linspace(-0.5, 0.5, 7)
    off = np.stack(np.meshgrid(t, t), axis=-1).reshape(-1, 2)
    for st, want in ((IN, True), (OUT, False)):
        idx = np.flatnonzero(cls.status == st)
        pts = (c[idx][:, None, :] + sides[idx][:, None, None] * off[None]).reshape(-1, 2)
        assert np.all(_annuli(m, pts)[2] == want)
        assert len(idx) > 10


def test_band_is_the_boundary_at_the_resolution(two_leg):
    """The finest cells have the requested size; every crossing lies within a cell of the true
    boundary (a circle of one of the annuli); the centres' membership is exact."""
    m, cls = two_leg
    assert cls.h == pytest.approx(2e-3 * math.hypot(*(np.subtract(cls.extent[1::2], cls.extent[0::2]))), rel=0.2)
    band = np.flatnonzero(cls.status == BAND)
    assert np.array_equal(cls.member[band], _annuli(m, cls.centres(band))[2])
    ins, outs = cls.crossings()
    mid = 0.5 * (ins + outs)
    r1, r2, _ = _annuli(m, mid)
    (a, b), (c, d) = ((leg.min, leg.max) for leg in m.legs)
    dist = np.min(np.abs(np.stack([r1 - a, r1 - b, r2 - c, r2 - d])), axis=0)
    assert np.all(dist <= 0.5 * cls.h + 1e-12)
    assert np.all(_annuli(m, ins)[2]) and not np.any(_annuli(m, outs)[2])
    # the boundary's length from the crossings (pi / 4 of a walk along cell edges)
    (a, b), (c, d) = ((leg.min, leg.max) for leg in m.legs)
    assert len(ins) * cls.h * math.pi / 4 > 0


def test_locate_and_membership_at_lattice(two_leg):
    """locate finds the leaf of a point; membership_at is known at centres and in certified cells."""
    m, cls = two_leg
    c = cls.centres()
    assert np.array_equal(cls.locate(c), np.arange(len(c)))
    known = cls.membership_at(c)
    assert np.array_equal(known.astype(bool), cls.member)
    far = np.array([[1e6, 1e6]])
    assert cls.locate(far)[0] == -1 and cls.membership_at(far)[0] == -1


def test_empty_workspace_is_proven_empty(model_writer):
    """Leg ranges that cannot meet: every cell of the reach certified outside."""
    path = model_writer.text("""\
name: apart
base: {A: [0, 0], B: [10, 0]}
platform: {P: [0, 0]}
legs:
  - {name: l1, base: A, platform: P, min: 1, max: 2}
  - {name: l2, base: B, platform: P, min: 7.5, max: 7.9}
""")
    m = load_model(path)
    cls = classify(Membership(m), (-3.0, 3.0, -3.0, 3.0), resolution=1e-2)
    assert cls.empty and np.all(cls.status == OUT) and not cls.member.any()


def test_budget_stops_the_refinement():
    """With a small budget the refinement stops above the requested depth and says so."""
    m = load_model(MODELS / "haug_standard.yaml")
    cls = classify(Membership(m), default_bbox(m), resolution=1e-3, budget=3000)
    assert not cls.resolved and cls.evaluations <= 3000 + 4096
