"""The singularity-aware workspaces of issue 23 on IBEX's 3-RPR (models/ibex_3rpr.yaml), measured.

Prints, and writes as JSON with ``--out``:

* the traces the issue judges (the constant class at -30 and 0 deg, the total class over several
  ranges about -30 deg), by both methods, against the exact grid of the same class
  (``scripts/campaign_check.judge``: area, every point on the boundary, the grid's boundary
  covered, counts), with the in-process time;
* ``--singular-loci`` at -30 deg: the largest distance of a locus point from the closed-form circle
  of radius sqrt(5/4 - cos(phi + 60deg)), and the largest |kappa| there;
* ``--largest-disc 0 0`` at phi = 0 by both solvers against sqrt(3)/2 - 1/2, and the maximal class's
  disc about three centres by both solvers (their relative difference);
* the area gradient (kappa.min, l1.max, base.C2.y) against central differences of exact grids
  (n = 800) in the constant class at -30 deg.

Usage: ``python scripts/bench_singularity.py [--out bench_singularity.json] [--quick]``
(``--quick``: the judged traces only).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import casws
from casws.design import Design
from casws.gradient_check import grid_gradient
from casws.loci import singular_loci

sys.path.insert(0, str(Path(__file__).resolve().parent))
import campaign_check as cc  # noqa: E402

MODEL = Path(__file__).resolve().parent.parent / "models" / "ibex_3rpr.yaml"
CASES = [("constant", -30.0, None), ("constant", 0.0, None), ("total", None, (-40.0, -20.0)),
         ("total", None, (-50.0, -30.0)), ("total", None, (-35.0, -25.0)), ("total", None, (-20.0, 10.0)),
         ("total", None, (-34.38, -17.19))]


def _class(workspace, phi, rng):
    kw = {"workspace": workspace}
    if phi is not None:
        kw["phi"] = math.radians(phi)
    if rng is not None:
        kw["phi_range"] = tuple(math.radians(t) for t in rng)
    return kw


def traces(model):
    """The judged traces: one row per class and method."""
    rows = []
    for workspace, phi, rng in CASES:
        kw = _class(workspace, phi, rng)
        for method in ("chord", "ray"):
            t0 = time.perf_counter()
            ws = casws.trace_workspace(model, method=method, **kw)
            seconds = time.perf_counter() - t0
            cmp, n = cc.judge(model, ws, workspace, kw.get("phi"), kw.get("phi_range"))
            rows.append({"class": workspace, "phi_deg": phi, "range_deg": rng, "method": method,
                         "complete": ws.complete, "area": ws.area, "grid_area": cmp.get("grid_area"),
                         "components": ws.n_components, "voids": ws.n_voids, "seconds": seconds,
                         "failed": cmp["failed"], "missing": ws.missing[:1], "grid_n": n})
            print(f"{workspace:8s} {phi if phi is not None else rng!s:18s} {method:5s} complete {ws.complete!s:5s} "
                  f"area {ws.area:.6f} grid {cmp.get('grid_area', float('nan')):.6f} {seconds:5.1f} s  "
                  f"failed {cmp['failed'] or '-'}", flush=True)
    return rows


def loci(model):
    phi = -math.pi / 6
    r0 = math.sqrt(1.25 - math.cos(phi + math.pi / 3))
    curves = singular_loci(model, "constant", phi)
    pts = np.array([[p["x"], p["y"]] for c in curves for p in c["points"]])
    kappa = model.replace(singularity=None).functions["kappa"]
    worst = max(abs(float(kappa(p, [phi]))) for p in pts)
    out = {"curves": len(curves), "points": len(pts), "radius_error": float(np.abs(np.hypot(*pts.T) - r0).max()),
           "max_abs_kappa": worst}
    print(f"loci at -30 deg: {out}")
    return out


def discs(model):
    out = {"phi0": {}, "maximal": {}}
    exact = math.sqrt(3) / 2 - 0.5
    for solver in ("lfopc", "ipopt"):
        ws = casws.trace_workspace(model, workspace="constant", phi=0.0, solver=solver)
        d = ws.largest_disc((0.0, 0.0))
        out["phi0"][solver] = {"radius": d["radius"], "rel_error": d["radius"] / exact - 1, "active": d["active"]}
        ws = casws.trace_workspace(model, solver=solver)
        for centre in ((0.0, 0.0), (0.8, -0.3), (0.1, -0.75)):
            d = ws.largest_disc(centre)
            out["maximal"].setdefault(str(centre), {})[solver] = d["radius"]
    for centre, by in out["maximal"].items():
        by["rel_diff"] = by["ipopt"] / by["lfopc"] - 1
    print(f"discs: {json.dumps(out)}")
    return out


def gradient():
    d = Design.from_file(MODEL, ["kappa.min", "l1.max", "base.C2.y"])
    kw = {"workspace": "constant", "phi": -math.pi / 6}
    out = {}
    for method in ("chord", "ray"):
        g = casws.trace_workspace(d.model, method=method, **kw).area_gradient(d)
        out[method] = g
    fd = grid_gradient(d, n=800, **kw)
    out["fd"] = {k: v["fd"] for k, v in fd.items()}
    out["rel"] = {m: {k: out[m][k] / out["fd"][k] - 1 for k in d.keys} for m in ("chord", "ray")}
    print(f"gradient: {json.dumps(out['rel'])}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/bench_singularity.py", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write the measurements as JSON here")
    ap.add_argument("--quick", action="store_true", help="the judged traces only")
    args = ap.parse_args(argv)
    model = casws.load_model(MODEL)
    doc = {"model": str(MODEL), "traces": traces(model)}
    if not args.quick:
        doc.update(loci=loci(model), discs=discs(model), gradient=gradient())
    if args.out:
        Path(args.out).write_text(json.dumps(doc, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
