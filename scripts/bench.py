"""Benchmark: the optimization approach against the grid a user would otherwise write.

For each model: a fine exact reference (the grid method with exact membership,
``--ref`` nodes per axis, crossings refined by bisection); the time and the
accuracy (area error, and Hausdorff distance in both directions, relative to
the workspace diameter) of the chord and the ray method with each solver and
of the grid method at several resolutions; and the *matched-accuracy ratio*:
the time the grid needs to reach the chord method's boundary accuracy
(Hausdorff distance, interpolated log-log between resolutions) divided by the
chord method's time, measured in the same run.  Prints a table and writes
JSON.

Usage: ``python scripts/bench.py [--models all | STEM ...]
[--grids 25 50 100 200 400] [--ref 800] [--out bench.json]``
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

import casws
from casws.grid import grid_workspace
from casws.report import _densify, directed_hausdorff

ROOT = Path(__file__).resolve().parent.parent


def accuracy(loops, ref_loops, area, ref_area, diam):
    step = 0.002 * diam
    h1 = directed_hausdorff(_densify(loops, step), ref_loops)
    h2 = directed_hausdorff(_densify(ref_loops, step), loops)
    return {"area_err": abs(area / ref_area - 1.0), "hausdorff": max(h1, h2) / diam}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=["all"], help="model stems, or all (the default)")
    ap.add_argument("--grids", nargs="*", type=int, default=[25, 50, 100, 200, 400])
    ap.add_argument("--ref", type=int, default=800)
    ap.add_argument("--out", default="bench.json")
    args = ap.parse_args(argv)
    stems = sorted(p.stem for p in (ROOT / "models").glob("*.yaml")) if args.models == ["all"] else args.models
    out = {"machine": {"platform": platform.platform(), "processor": platform.processor(),
                       "python": platform.python_version()}, "models": []}
    print(f"{'model':24s} {'method':14s} {'seconds':>9s} {'area err':>9s} {'Hausdorff':>10s}")
    for stem in stems:
        model = casws.load_model(ROOT / "models" / f"{stem}.yaml")
        ref = grid_workspace(model, n=args.ref, bbox="tight")
        ref_loops = [(np.asarray(lp["points"]), lp["closed"]) for lp in ref.loops]
        allp = np.vstack([lp[0] for lp in ref_loops])
        diam = float(math.hypot(*(allp.max(axis=0) - allp.min(axis=0))))
        rows = []
        for method in ("chord", "ray"):
            for solver in ("lfopc", "ipopt"):
                casws.trace_workspace(model, method=method, solver=solver)      # warm: compiled kernels
                t = time.perf_counter()
                ws = casws.trace_workspace(model, method=method, solver=solver)
                sec = time.perf_counter() - t
                acc = accuracy([(lp.xy, lp.closed) for lp in ws.loops], ref_loops, ws.area, ref.area, diam)
                rows.append({"method": f"{method}/{solver}", "seconds": sec, "complete": ws.complete, **acc})
        for n in args.grids:
            t = time.perf_counter()
            g = grid_workspace(model, n=n, bbox="tight")
            sec = time.perf_counter() - t
            acc = accuracy([(np.asarray(lp["points"]), lp["closed"]) for lp in g.loops], ref_loops, g.area,
                           ref.area, diam)
            rows.append({"method": f"grid/{n}", "seconds": sec, "complete": True, **acc})
        for r in rows:
            print(f"{stem:24s} {r['method']:14s} {r['seconds']:9.3f} {r['area_err']:9.2e} {r['hausdorff']:10.2e}"
                  + ("" if r["complete"] else "  (incomplete)"))
        grids = [r for r in rows if r["method"].startswith("grid/")]
        ratios = {}
        for r in rows:
            if not r["method"].startswith("chord/"):
                continue
            # grid time at the chord's accuracy: log-log interpolation between resolutions
            h, tgrid = r["hausdorff"], None
            for a, b in zip(grids, grids[1:]):
                if a["hausdorff"] >= h >= b["hausdorff"] and a["hausdorff"] > b["hausdorff"]:
                    f = (math.log(a["hausdorff"]) - math.log(h)) / (math.log(a["hausdorff"]) - math.log(b["hausdorff"]))
                    tgrid = math.exp(math.log(a["seconds"]) + f * (math.log(b["seconds"]) - math.log(a["seconds"])))
                    break
            if tgrid is None and grids and h < grids[-1]["hausdorff"]:
                tgrid = float("nan")      # finer than the finest grid tried
            elif tgrid is None and grids:
                tgrid = grids[0]["seconds"]
            ratios[r["method"]] = tgrid / r["seconds"] if tgrid == tgrid else float("nan")
            print(f"{stem:24s} matched-accuracy ratio grid/{r['method']}: "
                  f"{ratios[r['method']]:.2f} (grid {tgrid:.3f} s at Hausdorff {h:.2e})")
        out["models"].append({"model": stem, "reference": {"n": args.ref, "area": ref.area}, "rows": rows,
                              "matched_accuracy_ratio": ratios})
    # Summary: one line per model for the headline method (chord, LFOPC).
    print(f"\n{'model':24s} {'chord/lfopc s':>13s} {'area err':>9s} {'Hausdorff':>10s} {'ratio':>6s}")
    ratios = []
    for m in out["models"]:
        r = next(r for r in m["rows"] if r["method"] == "chord/lfopc")
        q = m["matched_accuracy_ratio"].get("chord/lfopc", float("nan"))
        ratios += [q] if q == q else []
        print(f"{m['model']:24s} {r['seconds']:13.3f} {r['area_err']:9.2e} {r['hausdorff']:10.2e} {q:6.2f}"
              + ("" if r["complete"] else "  (incomplete)"))
    if ratios:
        out["summary"] = {"chord_lfopc_ratio_median": float(np.median(ratios)), "ratio_min": min(ratios),
                          "ratio_max": max(ratios), "models_with_ratio": len(ratios)}
        print(f"matched-accuracy ratio grid / chord-lfopc over {len(ratios)} models: median "
              f"{np.median(ratios):.2f}, range {min(ratios):.2f}-{max(ratios):.2f}")
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
