"""Time the report's workspace classes on every model with an orientation coordinate.

Per model: the report's PHI* and range (``casws.report.class_choice``, timed), then per class
(constant, inclusive, total, dextrous) the grid of the class (n x n, tight box, exact
membership) and the chord trace with LFOPC: wall and CPU seconds of each (CPU: this process only, not the
background compilers; the machine is shared), complete, area, the relative area
difference and the components and voids of both.  In one process, the models one after
the other, the way ``casws.report`` runs one model.  Prints a table and writes JSON.

Usage: ``python scripts/bench_classes.py [--models STEM ...] [--grid 150] [--bisections 20] [--out bench_classes.json]``
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import casws
from casws.model import planar_model_files
from casws.grid import grid_workspace
from casws.report import CLASS_BISECTIONS, class_choice, class_grid_n

ROOT = Path(__file__).resolve().parent.parent


def bench_model(path, grid_n, bisections=CLASS_BISECTIONS):
    """The rows of one model (one per class), [] without an orientation coordinate."""
    model = casws.load_model(path)
    if not model.has_w:
        return []
    t = time.process_time()
    phi, rng = class_choice(model)
    t_choice = time.process_time() - t
    rows = []
    for kind, kw in (("constant", {"phi": phi}), ("inclusive", {"phi_range": rng}), ("total", {"phi_range": rng}),
                     ("dextrous", {})):
        t, c = time.perf_counter(), time.process_time()
        ref = grid_workspace(model, n=grid_n, bbox="tight", workspace=kind, bisections=bisections, **kw)
        t_grid, c_grid = time.perf_counter() - t, time.process_time() - c
        t, c = time.perf_counter(), time.process_time()
        ws = casws.trace_workspace(model, method="chord", solver="lfopc", workspace=kind, **kw)
        t_trace, c_trace = time.perf_counter() - t, time.process_time() - c
        diff = ws.area / ref.area - 1.0 if ref.area else (0.0 if ws.area == 0 else float("inf"))
        rows.append({"model": Path(path).stem, "class": kind, "phi": phi, "phi_range": list(rng),
                     "choice_seconds": t_choice, "grid_seconds": t_grid, "trace_seconds": t_trace,
                     "grid_cpu": c_grid, "trace_cpu": c_trace,
                     "complete": ws.complete, "missing": ws.missing, "area": ws.area, "grid_area": ref.area,
                     "area_diff_rel": diff, "components": ws.n_components, "voids": ws.n_voids,
                     "grid_components": ref.n_components, "grid_voids": ref.n_voids,
                     "subproblems": ws.stats.get("subproblems", 0), "empty": ws.stats.get("empty")})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=None, help="model stems (default: all in models/)")
    ap.add_argument("--grid", type=int, default=class_grid_n(300),
                    help="grid nodes per axis of the reference (default: the report's, %(default)s)")
    ap.add_argument("--bisections", type=int, default=CLASS_BISECTIONS,
                    help="bisections per grid crossing (default: the report's, %(default)s)")
    ap.add_argument("--out", default="bench_classes.json")
    args = ap.parse_args(argv)
    stems = args.models or [p.stem for p in planar_model_files(ROOT / "models")]
    rows = []
    print(f"{'model':28s} {'class':9s} {'choice':>6s} {'grid s':>6s} {'trace s':>7s} {'g cpu':>6s} {'t cpu':>6s} {'diff':>9s} "
          f"{'comp':>5s} {'voids':>5s} complete")
    for stem in stems:
        for r in bench_model(ROOT / "models" / f"{stem}.yaml", args.grid, args.bisections):
            rows.append(r)
            print(f"{stem:28s} {r['class']:9s} {r['choice_seconds']:6.2f} {r['grid_seconds']:6.2f} "
                  f"{r['trace_seconds']:7.2f} {r['grid_cpu']:6.2f} {r['trace_cpu']:6.2f} {r['area_diff_rel']:+9.1e} {r['components']:>2d}/{r['grid_components']:<2d} "
                  f"{r['voids']:>2d}/{r['grid_voids']:<2d} {'yes' if r['complete'] else 'NO: ' + '; '.join(r['missing'])}",
                  flush=True)
        Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")
    bad = [r for r in rows if not r["complete"] or not abs(r["area_diff_rel"]) <= 5e-3]
    per_model = {}
    for r in rows:
        per_model[r["model"]] = per_model.get(r["model"], r["choice_seconds"]) + r["grid_cpu"] + r["trace_cpu"]
    if per_model:
        worst = max(per_model, key=per_model.get)
        print(f"{len(per_model)} models, {len(rows)} classes, {len(bad)} incomplete or off by more than 0.5%; "
              f"CPU {sum(per_model.values()):.1f} s in all, slowest model {worst} {per_model[worst]:.1f} s")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
