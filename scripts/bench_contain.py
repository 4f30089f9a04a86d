"""The geometry for a prescribed workspace: discs and rectangles placed in a model's workspace.

For each model and workspace class (maximal; constant at PHI), the start design's workspace of
that class is traced, and its deepest point c (the point of a 160 x 160 grid inside the trace
farthest from the traced boundary, at clearance d) places two regions: the disc of radius d / 2
about c, and the rectangle of aspect 3:2 about c inscribed in that disc.  Each is then the
region of ``casws.optimize`` (objective the total stroke, the six leg limits free within
+-25%), and the table gives the stroke before and after, the test points inside by exact
membership, the smallest margin, the optimizer's status and the wall time.

Usage::

    python scripts/bench_contain.py [--models merlet_M3_centroid] [--phi 0] [--solver lfopc]
        [--out bench_contain.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import casws
from casws.geometry import dist_to_polyline
from casws.optimize import run

ROOT = Path(__file__).resolve().parent.parent
VARY = [f"{leg}.{side}=-25%:+25%" for leg in ("l1", "l2", "l3") for side in ("min", "max")]


def regions(ws, n=160):
    """``{"disc": ..., "rectangle": ...}`` about the deepest point of the traced workspace ``ws``."""
    xy = np.vstack([lp.xy for lp in ws.loops if lp.closed])
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    pts = pts[ws.contains(pts)]
    d = np.min([dist_to_polyline(pts, lp.xy) for lp in ws.loops if lp.closed], axis=0)
    k = int(np.argmax(d))
    c, r = [float(v) for v in pts[k]], 0.5 * float(d[k])
    w, h = 2 * r * 3 / math.sqrt(13), 2 * r * 2 / math.sqrt(13)     # corners on the disc
    return {"disc": {"center": c, "radius": r}, "rectangle": {"center": c, "size": [w, h]}}


def one(model, kind, region, workspace, phi, solver, tmp):
    """Run casws.optimize on one region; the table row."""
    path = Path(tmp) / f"{kind}-{workspace}.yaml"
    path.write_text(json.dumps({kind: region}))          # JSON is YAML
    t0 = time.perf_counter()
    opt = run(model, VARY, "stroke", contain=str(path), workspace=workspace,
              phi=phi if workspace == "constant" else None, solver=solver, progress=True)
    doc = opt.document
    v = doc["verification"]
    return {"model": Path(model).stem, "workspace": workspace, "phi": phi if workspace == "constant" else None,
            "region": {kind: region}, "stroke_start": doc["objective_start"], "stroke": doc["objective_value"],
            "inside": v.get("inside"), "test_points": v.get("test_points"),
            "smallest_margin": v.get("smallest_margin"), "margin_constraint": v.get("smallest_margin_constraint"),
            "status": doc["status"], "success": opt.success, "seconds": time.perf_counter() - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=["merlet_M3_centroid"])
    ap.add_argument("--phi", type=float, default=0.0, help="the constant class's orientation (rad)")
    ap.add_argument("--solver", default="lfopc", choices=("lfopc", "ipopt"))
    ap.add_argument("--out", default="bench_contain.json")
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for stem in a.models:
            model = str(ROOT / "models" / f"{stem}.yaml")
            for workspace in ("maximal", "constant"):
                cls = {"workspace": workspace, **({"phi": a.phi} if workspace == "constant" else {})}
                ws = casws.trace_workspace(casws.load_model(model), "chord", "lfopc", **cls)
                for kind, region in regions(ws).items():
                    rows.append(one(model, kind, region, workspace, a.phi, a.solver, tmp))
                    r = rows[-1]
                    print(f"{r['model']} {workspace} {kind}: stroke {r['stroke_start']:.6g} -> {r['stroke']:.6g}, "
                          f"{r['inside']} of {r['test_points']} inside, smallest margin {r['smallest_margin']:.3g} "
                          f"({r['margin_constraint']}), {r['status']}, {r['seconds']:.1f} s", flush=True)
    Path(a.out).write_text(json.dumps(rows, indent=1))
    print("| model | class | region | stroke | test points inside | smallest margin | status | wall |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        cls = r["workspace"] + ("" if r["phi"] is None else f" phi = {r['phi']:g}")
        kind, reg = next(iter(r["region"].items()))
        size = f"r {reg['radius']:.4g}" if kind == "disc" else f"{reg['size'][0]:.4g} x {reg['size'][1]:.4g}"
        print(f"| {r['model']} | {cls} | {kind} {size} at ({reg['center'][0]:.4g}, {reg['center'][1]:.4g}) | "
              f"{r['stroke_start']:.6g} -> {r['stroke']:.6g} | {r['inside']} / {r['test_points']} | "
              f"{r['smallest_margin']:.3g} | {r['status']} | {r['seconds']:.0f} s |")
    return 0 if all(r["success"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
