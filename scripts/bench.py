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
[--grids 25 50 100 200 400] [--ref 800] [--out bench.json]``, or
``python scripts/bench.py --summary bench.json`` for the summary of an earlier run.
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
from casws.model import planar_model_files
from casws.report import _densify, directed_hausdorff

ROOT = Path(__file__).resolve().parent.parent


def accuracy(loops, ref_loops, area, ref_area, diam):
    step = 0.002 * diam
    h1 = directed_hausdorff(_densify(loops, step), ref_loops)
    h2 = directed_hausdorff(_densify(ref_loops, step), loops)
    return {"area_err": abs(area / ref_area - 1.0), "hausdorff": max(h1, h2) / diam}


def matched_ratio(row, grids) -> dict:
    """The grid's time at ``row``'s Hausdorff accuracy over ``row``'s time.

    Log-log interpolation between the two grid resolutions that bracket the
    accuracy.  When the traced boundary is finer than the finest grid tried,
    the finest grid's time gives a lower bound (``bound`` True); when it is
    coarser than the coarsest, the coarsest grid's time is used.
    """
    h, tgrid, bound = row["hausdorff"], None, False
    for a, b in zip(grids, grids[1:]):
        if a["hausdorff"] >= h >= b["hausdorff"] and a["hausdorff"] > b["hausdorff"]:
            f = (math.log(a["hausdorff"]) - math.log(h)) / (math.log(a["hausdorff"]) - math.log(b["hausdorff"]))
            tgrid = math.exp(math.log(a["seconds"]) + f * (math.log(b["seconds"]) - math.log(a["seconds"])))
            break
    if tgrid is None:
        finest = min(grids, key=lambda g: g["hausdorff"])
        if h < finest["hausdorff"]:
            tgrid, bound = finest["seconds"], True
        else:
            tgrid = grids[0]["seconds"]
    return {"ratio": tgrid / row["seconds"], "grid_seconds": tgrid, "bound": bound}


def summarize(out) -> None:
    """Print one line per model for the headline method (chord, LFOPC) and store the summary."""
    print(f"\n{'model':24s} {'chord/lfopc s':>13s} {'area err':>9s} {'Hausdorff':>10s} {'ratio':>8s}")
    ratios, bounds = [], 0
    for m in out["models"]:
        r = next(r for r in m["rows"] if r["method"] == "chord/lfopc")
        q = m["matched_accuracy_ratio"]["chord/lfopc"]
        ratios.append(q["ratio"])
        bounds += q["bound"]
        print(f"{m['model']:24s} {r['seconds']:13.3f} {r['area_err']:9.2e} {r['hausdorff']:10.2e} "
              f"{('>=' if q['bound'] else '  ') + format(q['ratio'], '.2f'):>8s}"
              + ("" if r["complete"] else "  (incomplete)"))
    if ratios:
        out["summary"] = {"chord_lfopc_ratio_median": float(np.median(ratios)), "ratio_min": min(ratios),
                          "ratio_max": max(ratios), "models": len(ratios), "lower_bounds": bounds,
                          "chord_lfopc_seconds_median": float(np.median(
                              [next(r for r in m["rows"] if r["method"] == "chord/lfopc")["seconds"]
                               for m in out["models"]]))}
        print(f"matched-accuracy ratio grid / chord-lfopc over {len(ratios)} models: median "
              f"{np.median(ratios):.2f}, range {min(ratios):.2f}-{max(ratios):.2f} ({bounds} of them lower "
              f"bounds: the chord method finer than the finest grid)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=["all"], help="model stems, or all (the default)")
    ap.add_argument("--grids", nargs="*", type=int, default=[25, 50, 100, 200, 400])
    ap.add_argument("--ref", type=int, default=800)
    ap.add_argument("--out", default="bench.json")
    ap.add_argument("--summary", metavar="JSON", help="print the summary of an earlier run's JSON and stop")
    args = ap.parse_args(argv)
    if args.summary:
        out = json.loads(Path(args.summary).read_text())
        for m in out["models"]:      # an earlier format kept plain numbers
            grids = [r for r in m["rows"] if r["method"].startswith("grid/")]
            m["matched_accuracy_ratio"] = {r["method"]: matched_ratio(r, grids) for r in m["rows"]
                                           if r["method"].startswith("chord/")}
        summarize(out)
        return 0
    stems = [p.stem for p in planar_model_files(ROOT / "models")] if args.models == ["all"] else args.models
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
            if r["method"].startswith("chord/"):
                ratios[r["method"]] = matched_ratio(r, grids)
                q = ratios[r["method"]]
                print(f"{stem:24s} matched-accuracy ratio grid/{r['method']}: {'>= ' if q['bound'] else ''}"
                      f"{q['ratio']:.2f} (grid {q['grid_seconds']:.3f} s at Hausdorff {r['hausdorff']:.2e})")
        out["models"].append({"model": stem, "reference": {"n": args.ref, "area": ref.area}, "rows": rows,
                              "matched_accuracy_ratio": ratios})
    summarize(out)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
