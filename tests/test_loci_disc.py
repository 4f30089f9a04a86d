"""Singular loci (casws.loci) and the largest disc (casws.disc), against closed forms."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import casws
from casws.disc import DiscError, largest_disc
from casws.loci import ON_CURVE, singular_loci
from casws.membership import Membership
from casws.model import load_model, model_from_dict
from casws.trace import main as trace_main
from test_singularity import ibex, random_design

MODELS = Path(__file__).resolve().parents[1] / "models"
IBEX = MODELS / "ibex_3rpr.yaml"


def _xy(curve):
    return np.array([[p["x"], p["y"]] for p in curve["points"]])


# ------------------------------------------------------------------ loci
@pytest.mark.parametrize("deg", [-30.0, -45.0])
def test_ibex_loci_are_the_circle(deg):
    """The loci of IBEX's 3-RPR at constant phi lie on the circle of radius sqrt(5/4 - cos(phi + 60deg))
    (to 1e-12), with |kappa| <= 1e-9, inside the workspace of the legs; where the circle is inside
    that workspace (by 1e-3), a locus point lies within 2 grid spacings; the ends are on its boundary."""
    m = load_model(IBEX)
    phi = math.radians(deg)
    r0 = math.sqrt(1.25 - math.cos(phi + math.pi / 3))
    loci = singular_loci(m, "constant", phi)
    pts = np.vstack([_xy(c) for c in loci])
    assert len(loci) >= 3 and len(pts) > 40
    assert np.abs(np.hypot(pts[:, 0], pts[:, 1]) - r0).max() <= 1e-12
    kappa = m.replace(singularity=None).functions["kappa"]
    assert max(abs(float(kappa(p, [phi]))) for p in pts) <= ON_CURVE
    free = Membership(m.replace(singularity=None), "constant", phi=phi)
    assert free.member(pts[:, 0], pts[:, 1]).all()
    t = np.linspace(-np.pi, np.pi, 3601)
    circle = r0 * np.column_stack([np.cos(t), np.sin(t)])
    deep = free.member(circle[:, 0], circle[:, 1], slack=-1e-3)
    gap = np.min(np.hypot(*(circle[deep][:, None, :] - pts[None]).transpose(2, 0, 1)), axis=1)
    assert deep.sum() > 100 and gap.max() <= 2 * 2.5 / 400
    for c in loci:                                   # each end: a non-member within 1e-9 of it
        assert not c["closed"]
        for end in (_xy(c)[0], _xy(c)[-1]):
            ring = end + 1e-9 * np.column_stack([np.cos(t[::100]), np.sin(t[::100])])
            assert not free.member(ring[:, 0], ring[:, 1]).all()


def test_loci_of_random_designs_are_on_the_curve_and_inside():
    """Random 3-RPR designs at a constant phi: every locus point has |kappa| <= 1e-9 and lies in the
    workspace; a sign change of kappa between neighbours of a 300 x 300 grid of the workspace (both
    members by 1e-3 of its size) lies within 2 spacings of the 400-node contour of a locus."""
    gen = np.random.default_rng(8)
    found = 0
    for _ in range(6):
        m = random_design(gen)
        phi = float(gen.uniform(-math.pi, math.pi))
        free = m.replace(singularity=None)
        mem = Membership(free, "constant", phi=phi)
        loci = singular_loci(m, "constant", phi)
        kappa = free.functions["kappa"].map(1)
        for c in loci:
            xy = _xy(c)
            assert mem.member(xy[:, 0], xy[:, 1]).all()
            assert np.abs([float(kappa(p, [phi])) for p in xy]).max() <= ON_CURVE
        from casws.grid import grid_workspace
        g = grid_workspace(free, n=300, bbox="tight", workspace="constant", phi=phi)
        xs, ys = g.xs, g.ys
        X, Y = np.meshgrid(xs, ys)
        K = np.asarray(free.functions["kappa"].map(X.size)(np.vstack([X.ravel(), Y.ravel()]),
                                                             np.full((1, X.size), phi))).reshape(X.shape)
        size = max(xs[-1] - xs[0], ys[-1] - ys[0])
        deep = mem.member(X, Y, slack=-1e-3 * size)
        cross = deep[:, 1:] & deep[:, :-1] & (np.sign(K[:, 1:]) != np.sign(K[:, :-1]))
        jj, ii = np.nonzero(cross)
        if len(jj) == 0:
            continue
        pts = np.vstack([_xy(c) for c in loci])
        mid = np.column_stack([0.5 * (xs[ii] + xs[ii + 1]), ys[jj]])
        gap = np.min(np.hypot(*(mid[:, None, :] - pts[None]).transpose(2, 0, 1)), axis=1)
        spacing = max(xs[1] - xs[0], ys[1] - ys[0])
        assert gap.max() <= 2 * spacing * 300 / 400 + spacing
        found += len(jj)
    assert found > 20


def test_two_leg_locus_is_the_base_line_between_the_circles():
    """Two legs from (0, 0) and (4, 0), both in [1, 3]: kappa = 0 on the x-axis, inside the workspace
    where |x| and |x - 4| lie in [1, 3]: the segment from x = 1 to x = 3, its ends to the membership's
    tolerance (1e-9 of the largest joint coordinate, 4)."""
    m = model_from_dict({"name": "two", "base": {"A": [0, 0], "B": [4, 0]}, "platform": {"P": [0, 0]},
                         "legs": [{"name": "l1", "base": "A", "platform": "P", "min": 1, "max": 3},
                                  {"name": "l2", "base": "B", "platform": "P", "min": 1, "max": 3}]})
    loci = singular_loci(m, "maximal")
    assert len(loci) == 1
    xy = _xy(loci[0])
    assert np.abs(xy[:, 1]).max() <= 1e-12
    assert xy[:, 0].min() == pytest.approx(1.0, abs=1e-8) and xy[:, 0].max() == pytest.approx(3.0, abs=1e-8)


# ------------------------------------------------------------------ disc
@pytest.mark.parametrize("solver", ["lfopc", "ipopt"])
def test_ibex_disc_at_phi_zero(solver):
    """IBEX at phi = 0 about (0, 0): sqrt(3)/2 - 1/2 (leg 1 at its minimum), to a relative 1e-9."""
    m = load_model(IBEX)
    ws = casws.trace_workspace(m, workspace="constant", phi=0.0, solver=solver)
    d = ws.largest_disc((0.0, 0.0))
    assert d["refined"] and d["radius"] == pytest.approx(math.sqrt(3) / 2 - 0.5, rel=1e-9)
    assert d["active"][0] in ("l1.min", "l2.min", "l3.min")
    assert ws.to_dict()["largest_disc"] == d


def test_two_leg_disc_is_the_nearest_circle():
    """The intersection of annuli about (0, 0) and (4, 0): the largest disc about c has radius
    min_i min(|c - b_i| - l_i^min, l_i^max - |c - b_i|)."""
    m = load_model(MODELS / "two_leg_L1.yaml")
    ws = casws.trace_workspace(m)
    (a, b), (c_, d_) = ((leg.min, leg.max) for leg in m.legs)
    for centre in ((2.0, 2.3), (2.0, -2.0), (1.6, 2.4)):
        r1, r2 = math.hypot(*centre), math.hypot(centre[0] - 4, centre[1])
        exact = min(r1 - a, b - r1, r2 - c_, d_ - r2)
        got = largest_disc(ws, centre, model=m)
        assert got["radius"] == pytest.approx(exact, rel=1e-9)


def test_maximal_disc_solvers_agree_and_the_disc_is_inside():
    """The maximal class (some phi: the least ray exit, Brent on the direction, and the corners) of
    haug_standard: LFOPC and IPOPT give one radius to a relative 1e-9; the circle of 0.999999 r is
    inside by the exact membership, and a non-member lies within 1e-7 of the nearest point."""
    m = load_model(MODELS / "haug_standard.yaml")
    centres = ((1.126, 1.197), (1.094, 1.534), (0.778, 1.309))
    radii = {}
    for solver in ("lfopc", "ipopt"):
        ws = casws.trace_workspace(m, solver=solver)
        for centre in centres:
            d = largest_disc(ws, centre, model=m)
            assert d["refined"]
            radii.setdefault(centre, []).append((d["radius"], np.array(d["point"])))
    mem = Membership(m)
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    for centre, ((r1, p1), (r2, _)) in radii.items():
        assert r2 == pytest.approx(r1, rel=1e-9)
        c = np.array(centre)
        circ = c + 0.999999 * r1 * np.column_stack([np.cos(t), np.sin(t)])
        assert mem.member(circ[:, 0], circ[:, 1]).all()
        ring = p1 + 1e-7 * np.column_stack([np.cos(t), np.sin(t)])        # (a corner's wedge may point aside)
        assert not mem.member(ring[:, 0], ring[:, 1]).all()


def test_disc_centre_outside_is_an_error():
    m = load_model(IBEX)
    ws = casws.trace_workspace(m, workspace="constant", phi=0.0)
    with pytest.raises(DiscError, match="outside"):
        ws.largest_disc((0.9, 0.9))


# ------------------------------------------------------------------ command line
def test_trace_cli_loci_and_disc(tmp_path, capsys):
    out, png = tmp_path / "w.json", tmp_path / "w.png"
    assert trace_main([str(IBEX), "--workspace", "constant", "--phi", "-30deg", "--singular-loci",
                       "--largest-disc", "0", "-0.0", "--out", str(out), "--plot", str(png), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    r0 = math.sqrt(1.25 - math.cos(math.pi / 6))
    pts = np.array([[p["x"], p["y"]] for c in doc["singular_loci"] for p in c["points"]])
    assert np.abs(np.hypot(pts[:, 0], pts[:, 1]) - r0).max() <= 1e-12
    assert doc["largest_disc"]["center"] == [0.0, 0.0] and doc["largest_disc"]["radius"] > 0.1
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("args,what", [
    (["--largest-disc", "0.9", "0.9", "--workspace", "constant", "--phi", "0"], "--largest-disc: the centre (0.9, 0.9) is outside"),
    (["--singular-loci"], "--singular-loci: the loci are curves of one orientation"),
    (["--largest-disc", "0", "abc"], "--largest-disc: Y must be a number"),
    (["--largest-disc", "0", "0", "--method", "grid"], "--largest-disc: needs a traced result"),
])
def test_trace_cli_bad_extras(tmp_path, capsys, args, what):
    assert trace_main([str(IBEX), *args, "--out", str(tmp_path / "w.json"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("casws: error: ") and what in err[0]
    assert not (tmp_path / "w.json").exists()


def test_singular_loci_need_kappa(tmp_path, capsys):
    four = tmp_path / "four.yaml"
    four.write_text("name: four\nbase: {A: [0, 0], B: [4, 0], C: [0, 4]}\nplatform: {P: [0, 0]}\nlegs:\n"
                    + "".join(f"  - {{name: l{i}, base: {b}, platform: P, min: 1, max: 5}}\n" for i, b in enumerate("ABC")))
    assert trace_main([str(four), "--singular-loci", "--quiet", "--out", str(tmp_path / "w.json")]) == 2
    assert "kappa is not defined" in capsys.readouterr().err


def test_exports_carry_the_loci_and_the_disc(tmp_path):
    """GeoJSON: a LineString per locus and the disc's polygon (its vertices at the radius); DXF: the
    layers singular_loci and largest_disc (read back by ezdxf)."""
    from casws.export import export
    ws = casws.trace_workspace(load_model(IBEX), workspace="constant", phi=-math.pi / 6)
    ws.singular_loci = singular_loci(load_model(IBEX), "constant", -math.pi / 6)
    d = ws.largest_disc((0.0, 0.0))
    doc = json.loads(export(ws, tmp_path / "w.geojson").read_text())
    loci = [f for f in doc["features"] if f["properties"].get("kind") == "singular_locus"]
    disc = [f for f in doc["features"] if f["properties"].get("kind") == "largest_disc"]
    assert len(loci) == len(ws.singular_loci) and len(disc) == 1
    ring = np.array(disc[0]["geometry"]["coordinates"][0])
    assert np.allclose(np.hypot(ring[:, 0], ring[:, 1]), d["radius"], rtol=1e-12)
    ezdxf = pytest.importorskip("ezdxf")
    export(ws, tmp_path / "w.dxf")
    msp = ezdxf.readfile(tmp_path / "w.dxf").modelspace()
    assert len(msp.query('LWPOLYLINE[layer=="singular_loci"]')) == len(ws.singular_loci)
    (circle,) = msp.query('CIRCLE[layer=="largest_disc"]')
    assert circle.dxf.radius == pytest.approx(d["radius"], rel=1e-12)
