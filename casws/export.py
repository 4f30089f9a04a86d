"""Exports of a traced workspace for other tools: CSV, GeoJSON, SVG, PDF and DXF.

``python -m casws.export RESULT.json --to FILE [--to FILE ...]`` converts a
``casws.result/1`` file already written; ``python -m casws.trace ...
--export FILE`` (repeatable) exports the result it traced.  The format is
chosen by the extension:

* ``.csv``: one row per boundary point: ``loop, component, kind, closed,
  point, x, y, phi, legs, active, label, bifurcation, pi_point`` (``legs`` and
  ``active`` space-separated, numbers in full precision);
* ``.geojson``: a FeatureCollection with one Feature per component, a
  Polygon whose holes are the component's voids (RFC 7946 ring orientation:
  exterior counter-clockwise, holes clockwise; rings closed), with the
  properties ``model``, ``workspace`` (the class), ``orientation``,
  ``method``, ``solver``, ``component``, ``area`` (the component's, voids
  subtracted) and ``complete`` (the result's).  A loop the trace could not
  close is a LineString Feature with ``"closed": false``; the singular loci
  (``--singular-loci``) are LineString Features with ``"kind": "singular_locus"``,
  the largest disc (``--largest-disc``) a Polygon of 360 sides with ``"kind":
  "largest_disc"`` and its centre and radius.  Coordinates are the model's x
  and y, not longitude and latitude;
* ``.svg``, ``.pdf``: the figure of ``python -m casws.trace --plot``, as
  vector graphics (its title, also in the file's metadata, gives the area);
* ``.dxf``: for CAD, one polyline per loop (closed when the loop is), on the
  layers ``outer`` and ``void``, the singular loci on ``singular_loci`` and the
  largest disc as a circle on ``largest_disc``; needs ezdxf (``pip install
  'casws[dxf]'``), imported only for a ``.dxf`` export.
"""

from __future__ import annotations

import csv
import importlib.util
import io
import sys
from pathlib import Path

from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings
from .fileio import atomic_path, write_json, write_text
from .geometry import shoelace, winding

__all__ = ["FORMATS", "check_export_path", "export", "csv_text", "geojson", "write_dxf", "main"]

FORMATS = (".csv", ".geojson", ".svg", ".pdf", ".dxf")
CSV_COLUMNS = ("loop", "component", "kind", "closed", "point", "x", "y", "phi", "legs", "active", "label",
               "bifurcation", "pi_point")


def check_export_path(path) -> Path:
    """``path`` as a Path when casws can export to it (a known extension, ezdxf there for .dxf).

    Raises
    ------
    ValueError
        Naming the path and what is wrong (before any work is done).
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise ValueError(f"--export {path}: unknown format {ext or '(no extension)'!r} "
                         f"(known: {', '.join(FORMATS)})")
    if ext == ".dxf" and importlib.util.find_spec("ezdxf") is None:
        raise ValueError(f"--export {path}: a .dxf export needs ezdxf: pip install 'casws[dxf]'")
    if not path.parent.is_dir():
        raise ValueError(f"--export {path}: no folder {path.parent}")
    return path


def export(ws, path) -> Path:
    """Write the workspace ``ws`` (a :class:`casws.Workspace`) to ``path`` in the format of its
    extension (module docstring), atomically; returns the path."""
    path = check_export_path(path)
    ext = path.suffix.lower()
    if ext == ".csv":
        write_text(path, csv_text(ws))
    elif ext == ".geojson":
        write_json(path, geojson(ws))
    elif ext == ".dxf":
        write_dxf(ws, path)
    else:
        ws.save_plot(path)                        # .svg, .pdf: vector graphics
    return path


def _num(v) -> str:
    return "" if v is None else repr(float(v))


def csv_text(ws) -> str:
    """The CSV export: a header and one row per boundary point, loop by loop."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for i, lp in enumerate(ws.loops):
        for j, p in enumerate(lp.points):
            w.writerow([i, lp.component, lp.kind, str(lp.closed).lower(), j, _num(p.x), _num(p.y), _num(p.phi),
                        " ".join(_num(v) for v in p.legs), " ".join(p.active), p.label or "",
                        str(bool(p.bifurcation)).lower(), str(bool(p.pi_point)).lower()])
    return buf.getvalue()


def _ring(xy, ccw: bool) -> list:
    """A closed GeoJSON ring (first position repeated last) turning counter-clockwise or clockwise."""
    pts = [[float(x), float(y)] for x, y in xy]
    if (shoelace(xy) > 0) != ccw:
        pts.reverse()
    return pts + pts[:1]


def geojson(ws) -> dict:
    """The GeoJSON export (RFC 7946): a FeatureCollection, one Polygon (or MultiPolygon) per
    component, its voids as holes; loops that are not closed as LineStrings."""
    common = {"model": ws.model, "workspace": ws.workspace, "orientation": ws.orientation, "method": ws.method,
              "solver": ws.solver, "complete": ws.complete}
    features, loose = [], [lp for lp in ws.loops if not lp.closed and lp.points]
    for comp in sorted({lp.component for lp in ws.loops}):
        loops = [lp for lp in ws.loops if lp.component == comp and lp.closed and len(lp.points) >= 3]
        outers = [lp for lp in loops if lp.kind == "outer"]
        polygons = [[_ring(lp.xy, True)] for lp in outers]
        area = sum(shoelace(lp.xy) for lp in outers)
        for lp in loops:
            if lp.kind != "void":
                continue
            # the hole of the outer loop around it (a component has one outer loop, unless superposed)
            k = next((k for k, o in enumerate(outers) if winding(o.xy, lp.xy[:1])[0] != 0), None)
            if k is None:
                loose.append(lp)          # no closed outer loop around it: an incomplete result
            else:
                polygons[k].append(_ring(lp.xy, False))
                area += shoelace(lp.xy)
        if polygons:
            geometry = ({"type": "Polygon", "coordinates": polygons[0]} if len(polygons) == 1
                        else {"type": "MultiPolygon", "coordinates": polygons})
            features.append({"type": "Feature", "geometry": geometry,
                             "properties": {**common, "component": comp, "area": area}})
    for lp in loose:
        coords = [[float(p.x), float(p.y)] for p in lp.points]
        features.append({"type": "Feature",
                         "geometry": {"type": "LineString", "coordinates": coords + coords[:1] * lp.closed},
                         "properties": {**common, "component": lp.component, "kind": lp.kind,
                                        "loop": ws.loops.index(lp), "closed": lp.closed}})
    for k, curve in enumerate(ws.singular_loci or []):
        coords = [[float(p["x"]), float(p["y"])] for p in curve["points"]]
        features.append({"type": "Feature",
                         "geometry": {"type": "LineString", "coordinates": coords + coords[:1] * curve["closed"]},
                         "properties": {**common, "kind": "singular_locus", "locus": k, "closed": curve["closed"]}})
    if ws.disc:
        import math
        (cx, cy), r = ws.disc["center"], ws.disc["radius"]
        ring = [[cx + r * math.cos(2 * math.pi * j / 360), cy + r * math.sin(2 * math.pi * j / 360)] for j in range(360)]
        features.append({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring + ring[:1]]},
                         "properties": {**common, "kind": "largest_disc", "center": [cx, cy], "radius": r,
                                        "active": list(ws.disc["active"])}})
    return {"type": "FeatureCollection", "features": features,
            "casws": {"schema": "casws.result/1", "model": ws.model, "workspace": ws.workspace,
                      "area": ws.area, "complete": ws.complete, "missing": list(ws.missing)}}


def write_dxf(ws, path) -> None:
    """The DXF export: one LWPOLYLINE per loop (closed when the loop is) on the layers ``outer``
    and ``void`` (ezdxf)."""
    import ezdxf                                  # the optional extra, only for a .dxf export
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 0                   # unitless: the model's length unit
    msp = doc.modelspace()
    doc.layers.add("outer", color=5)
    doc.layers.add("void", color=1)
    for lp in ws.loops:
        if lp.points:
            msp.add_lwpolyline([(float(p.x), float(p.y)) for p in lp.points], format="xy", close=bool(lp.closed),
                               dxfattribs={"layer": lp.kind})
    if ws.singular_loci:
        doc.layers.add("singular_loci", color=6)
        for curve in ws.singular_loci:
            msp.add_lwpolyline([(float(p["x"]), float(p["y"])) for p in curve["points"]], format="xy",
                               close=bool(curve["closed"]), dxfattribs={"layer": "singular_loci"})
    if ws.disc:
        doc.layers.add("largest_disc", color=3)
        msp.add_circle(tuple(map(float, ws.disc["center"])), float(ws.disc["radius"]),
                       dxfattribs={"layer": "largest_disc"})
    with atomic_path(path) as tmp:
        doc.saveas(tmp)


# ------------------------------------------------------------ command line
def main(argv=None) -> int:
    """``python -m casws.export RESULT.json --to FILE [--to FILE ...]``; 0 when written, 2 on bad input."""
    with one_line_warnings():
        ap = ArgumentParser(prog="python -m casws.export",
                            description="Export a casws.result/1 file to CSV, GeoJSON, SVG, PDF or DXF "
                                        "(by the extension of each --to).")
        ap.add_argument("result", help="a casws.result/1 JSON file (python -m casws.trace --out)")
        ap.add_argument("--to", action="append", required=True, metavar="FILE",
                        help=f"output file, repeatable; the format by its extension ({', '.join(FORMATS)})")
        args = ap.parse_args(sys.argv[1:] if argv is None else argv)
        from .result import Workspace
        try:
            paths = [check_export_path(p) for p in args.to]
            ws = Workspace.from_json(args.result)
        except (ModelError, ValueError) as exc:
            return cli_error(exc)
        for path in paths:
            export(ws, path)
            print(f"wrote {path}")
        if not ws.complete:
            print(f"casws: warning: {args.result} is an incomplete result (complete: false), and so are the exports",
                  file=sys.stderr)
        return 0


if __name__ == "__main__":
    sys.exit(main())
