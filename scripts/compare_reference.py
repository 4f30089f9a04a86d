"""Trace every model in models/ by each method and solver and judge it against the exact grid.

The model-by-method-by-solver matrix that the test suite leaves to a script: for each
model (or those named), method and solver, the checks of the random-design campaign
(``scripts/campaign_check.py``: area within 0.5%, every point on the boundary within
1e-6 of the diameter, Hausdorff distance within 1% both ways, components and voids as
the grid counts them, loops simple), a verdict (correct, limited, incomplete, WRONG), the
sub-problems and the seconds.  Prints a table and a summary line, writes JSON.

Usage: ``python scripts/compare_reference.py [--models STEM ...] [--methods chord ray]
[--solvers lfopc ipopt] [--grid 400] [--out compare_reference.json]``
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import casws  # noqa: E402
from casws.model import planar_model_files  # noqa: E402
import campaign_check as cc  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=None)
    ap.add_argument("--methods", nargs="*", default=["chord", "ray"])
    ap.add_argument("--solvers", nargs="*", default=["lfopc", "ipopt"])
    ap.add_argument("--grid", type=int, default=400)
    ap.add_argument("--out", default="compare_reference.json")
    args = ap.parse_args(argv)
    stems = args.models or [p.stem for p in planar_model_files(ROOT / "models")]
    rows = []
    for stem in stems:
        model = casws.load_model(ROOT / "models" / f"{stem}.yaml")
        ref = cc.reference(model, n=args.grid)
        for method in args.methods:
            for solver in args.solvers:
                t = time.perf_counter()
                ws = casws.trace_workspace(model, method=method, solver=solver)
                sec = time.perf_counter() - t
                c = cc.compare(model, ws, ref)
                if c["failed"]:             # a finer grid where only the grid-dependent checks fail
                    c, _ = cc.judge(model, ws, n=2 * args.grid)
                v = cc.verdict(0 if ws.complete else 1, True, ws.complete, c["failed"],
                               limited=cc.explained(c, ws.limitations))
                rows.append({"model": stem, "method": method, "solver": solver, "verdict": v, "seconds": sec,
                             "subproblems": ws.stats["subproblems"], "failed_subproblems": ws.stats["failed"],
                             "area": ws.area, "grid_area": ref.area, "area_rel": c["area_rel"],
                             "components": ws.n_components, "grid_components": c["grid_components"],
                             "voids": ws.n_voids, "grid_voids": c["grid_voids"], "failed": c["failed"],
                             "missing": ws.missing, "limitations": ws.limitations})
                print(f"{stem:28s} {method:5s} {solver:5s} {v:10s} area {ws.area:11.5g} grid {ref.area:11.5g} "
                      f"rel {c['area_rel']:+.2e} comp {ws.n_components}/{c['grid_components']} "
                      f"voids {ws.n_voids}/{c['grid_voids']} {sec:6.2f} s  {'; '.join(c['failed'] + ws.missing)[:120]}",
                      flush=True)
    Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")
    counts = {k: sum(r["verdict"] == k for r in rows) for k in ("correct", "limited", "incomplete", "WRONG")}
    worst = max((abs(r["area_rel"]) for r in rows if r["area_rel"] == r["area_rel"]), default=0.0)
    print(f"{len(rows)} traces: {counts['correct']} correct, {counts['limited']} limited, "
          f"{counts['incomplete']} incomplete, "
          f"{counts['WRONG']} WRONG; largest |relative area difference| {worst:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
