"""casws.export and ``casws.trace --export``: each format parsed back, its numbers checked.

The workspace is the two-leg manipulator with base joints 0.5 apart and 1 <= l_i <= 3: one
component (the lens of the two discs of radius 3) with one void (the union of the two discs of
radius 1), whose area is the intersection of two annuli (grid.annuli_area, a closed form).
"""

from __future__ import annotations

import csv
import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from casws import export as ex
from casws.grid import annuli_area
from casws.result import Workspace

from conftest import MODELS

REPO_ROOT = MODELS.parent

RING = """\
name: two-leg-ring
description: two legs from base joints 0.5 apart, 1 <= l <= 3 - one component with one void
base: {A: [0, 0], B: [0.5, 0]}
platform: {P: [0, 0]}
legs:
  - {name: l1, base: A, platform: P, min: 1, max: 3}
  - {name: l2, base: B, platform: P, min: 1, max: 3}
"""


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    """The traced ring workspace (a coarse chord: the exports, not the trace, are tested here)."""
    import casws
    path = tmp_path_factory.mktemp("ring") / "ring.yaml"
    path.write_text(RING)
    ws = casws.trace_workspace(str(path), method="chord", solver="lfopc", chord_length=0.2)
    assert ws.complete and ws.n_components == 1 and ws.n_voids == 1
    # the trace itself: the closed form within the chord's sag
    assert ws.area == pytest.approx(annuli_area(1, 3, 1, 3, 0.5), rel=2e-3)
    return ws


@pytest.fixture(scope="module")
def files(ring, tmp_path_factory):
    """Every format written by ``python -m casws.export RESULT.json --to ...`` (in this process)."""
    d = tmp_path_factory.mktemp("exports")
    ring.to_json(d / "ring.json")
    paths = {ext: d / f"ring{ext}" for ext in ex.FORMATS}
    argv = [str(d / "ring.json")] + [a for p in paths.values() for a in ("--to", str(p))]
    assert ex.main(argv) == 0
    return paths


def _points(ws):
    return [p for lp in ws.loops for p in lp.points]


def test_geojson_polygon_with_one_hole(ring, files):
    shapely = pytest.importorskip("shapely")
    from shapely.geometry import shape
    import json
    doc = json.loads(files[".geojson"].read_text())
    assert doc["type"] == "FeatureCollection" and len(doc["features"]) == 1
    feat = doc["features"][0]
    poly = shape(feat["geometry"])
    assert feat["geometry"]["type"] == "Polygon" and poly.is_valid
    assert len(poly.interiors) == 1
    # the polygon's area (outer minus hole) is casws's signed shoelace sum
    assert poly.area == pytest.approx(ring.area, rel=1e-9)
    assert feat["properties"]["area"] == pytest.approx(ring.area, rel=1e-12)
    # RFC 7946 3.1.6: exterior counter-clockwise, holes clockwise; rings closed
    assert poly.exterior.is_ccw and not poly.interiors[0].is_ccw
    for ring_coords in feat["geometry"]["coordinates"]:
        assert ring_coords[0] == ring_coords[-1]
    outer, void = ring.loops[0], ring.loops[1]
    assert len(feat["geometry"]["coordinates"][0]) == len(outer.points) + 1
    assert len(feat["geometry"]["coordinates"][1]) == len(void.points) + 1
    props = feat["properties"]
    assert (props["model"], props["workspace"], props["complete"], props["component"]) == (
        "two-leg-ring", "maximal", True, 0)
    assert shapely.__version__


def test_geojson_ring_orientation_enforced(ring):
    """A loop stored in the opposite turning sense is still written as RFC 7946 asks."""
    from shapely.geometry import shape
    flipped = Workspace.from_dict(ring.to_dict())
    for lp in flipped.loops:
        lp.points.reverse()
    poly = shape(ex.geojson(flipped)["features"][0]["geometry"])
    assert poly.exterior.is_ccw and not poly.interiors[0].is_ccw
    assert poly.area == pytest.approx(abs(ring.loops[0].signed_area) - abs(ring.loops[1].signed_area), rel=1e-9)


def test_csv_one_row_per_point(ring, files):
    with open(files[".csv"], newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == ex.CSV_COLUMNS
    pts = _points(ring)
    assert len(rows) == len(pts) == sum(len(lp.points) for lp in ring.loops)
    for row, p in zip(rows, pts):
        assert (float(row["x"]), float(row["y"])) == (p.x, p.y)        # full precision: exact
        assert row["phi"] == ""                                         # no orientation coordinate
        assert [float(v) for v in row["legs"].split()] == p.legs
        assert row["active"].split() == p.active
        assert row["bifurcation"] == str(p.bifurcation).lower() and row["label"] == (p.label or "")
    kinds = [(r["loop"], r["kind"], r["closed"]) for r in rows]
    assert sorted(set(kinds)) == [("0", "outer", "true"), ("1", "void", "true")]
    # leg lengths are |P - base|: the CSV numbers are the geometry's
    for row in rows[::25]:
        x, y = float(row["x"]), float(row["y"])
        l1, l2 = (float(v) for v in row["legs"].split())
        assert (l1, l2) == pytest.approx((math.hypot(x, y), math.hypot(x - 0.5, y)), abs=1e-7)


def test_dxf_reads_back_as_the_same_closed_polylines(ring, files):
    ezdxf = pytest.importorskip("ezdxf")
    doc = ezdxf.readfile(files[".dxf"])
    polys = list(doc.modelspace().query("LWPOLYLINE"))
    assert len(polys) == len(ring.loops)
    for pl, lp in zip(polys, ring.loops):
        assert pl.dxf.layer == lp.kind and pl.closed is lp.closed
        xy = np.array([v[:2] for v in pl.get_points("xy")])
        np.testing.assert_allclose(xy, lp.xy, rtol=0, atol=1e-12)
    assert {layer.dxf.name for layer in doc.layers} >= {"outer", "void"}


def _svg_path(d):
    return np.array([[float(a), float(b)] for a, b in re.findall(r"[ML]\s*(-?[\d.]+)\s+(-?[\d.]+)", d)])


def test_svg_is_the_figure_in_vector_form(ring, files):
    root = ET.parse(files[".svg"]).getroot()
    assert root.tag.endswith("svg")
    ns = {"s": "http://www.w3.org/2000/svg"}
    for i, lp in enumerate(ring.loops):
        g = root.find(f".//s:g[@id='loop-{i}-{lp.kind}']", ns)
        assert g is not None
        svg = _svg_path(g.find("s:path", ns).get("d"))
        assert len(svg) == len(lp.points) + 1                     # closed: the first point again
        # an axis-aligned scale and shift (y flipped), equal axes: the loop's own points
        A = np.column_stack([lp.xy[:, 0], np.ones(len(lp.points))])
        sx, bx = np.linalg.lstsq(A, svg[:-1, 0], rcond=None)[0]
        A[:, 0] = lp.xy[:, 1]
        sy, by = np.linalg.lstsq(A, svg[:-1, 1], rcond=None)[0]
        assert sx > 0 and sy == pytest.approx(-sx, rel=1e-3)
        resid = np.abs(np.column_stack([sx * lp.xy[:, 0] + bx, sy * lp.xy[:, 1] + by]) - svg[:-1]).max()
        assert resid < 1e-5 * np.ptp(svg[:, 0])                   # the SVG's 6 decimals
    title = root.find(".//s:metadata", ns)
    text = ET.tostring(title, encoding="unicode")
    assert float(re.search(r"area (\S+?)<", text).group(1)) == ring.area


def test_pdf_is_vector_with_the_area_in_its_title(ring, files):
    data = files[".pdf"].read_bytes()
    assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    assert data.count(b"/Type /Page\n") + data.count(b"/Type /Page ") + data.count(b"/Type /Page>") >= 1
    assert b"/Subtype /Image" not in data                         # vector graphics, no raster
    m = re.search(rb"/Title \(((?:\\.|[^\\)])*)\)", data)         # a PDF string: \( and \) escaped
    title = re.sub(rb"\\(.)", rb"\1", m.group(1)).decode()
    assert title.startswith("two-leg-ring (maximal, chord/lfopc): area ")
    assert float(title.rsplit(" ", 1)[1]) == ring.area


def test_export_refuses_unknown_formats_before_work(ring, tmp_path, capsys):
    ring.to_json(tmp_path / "r.json")
    assert ex.main([str(tmp_path / "r.json"), "--to", str(tmp_path / "r.xyz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown format '.xyz'" in err and "(known: .csv, .geojson" in err
    assert not (tmp_path / "r.xyz").exists()


def test_trace_export_option(tmp_path, capsys):
    """``casws.trace --export`` writes every format named (here two), after the result."""
    from casws import trace as trace_cli
    model = tmp_path / "ring.yaml"
    model.write_text(RING)
    outs = [tmp_path / "w.csv", tmp_path / "w.geojson"]
    rc = trace_cli.main([str(model), "--chord-length", "0.4", "--out", str(tmp_path / "w.json"),
                         "--plot", str(tmp_path / "w.png"), "--quiet"] + [a for p in outs for a in ("--export", str(p))])
    assert rc == 0
    ws = Workspace.from_json(tmp_path / "w.json")
    with open(outs[0]) as fh:
        assert sum(1 for _ in fh) == 1 + len(_points(ws))
    assert ex.geojson(ws) == __import__("json").loads(outs[1].read_text())
    # an unknown format or a .dxf without ezdxf: one line, exit 2, before any trace
    assert trace_cli.main([str(model), "--export", str(tmp_path / "w.dwg")]) == 2
    assert "unknown format '.dwg'" in capsys.readouterr().err


def test_dxf_needs_ezdxf_and_imports_it_only_for_dxf(ring, tmp_path, monkeypatch):
    ring.to_json(tmp_path / "r.json")
    code = ("import sys; from casws import export as ex; from casws.result import Workspace; "
            f"ws = Workspace.from_json({str(tmp_path / 'r.json')!r}); "
            f"[ex.export(ws, {str(tmp_path)!r} + '/r' + e) for e in ('.csv', '.geojson', '.svg', '.pdf')]; "
            "print('ezdxf' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO_ROOT)
    assert res.returncode == 0 and res.stdout.strip() == "False", res.stderr
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ezdxf" else real(name, *a))
    with pytest.raises(ValueError, match=r"needs ezdxf: pip install 'casws\[dxf\]'"):
        ex.check_export_path(tmp_path / "r.dxf")
