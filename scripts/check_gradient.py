"""Check the exact area gradient against central differences of exact-grid areas.

For one model (optionally moved to another design point with ``--at``), traces the workspace
by each method and solver, computes ``Workspace.area_gradient`` for the keys, and compares it
with :func:`casws.gradient_check.grid_gradient` (central differences of grid areas on a shared box).
Prints a table and writes JSON.

Usage::

    python scripts/check_gradient.py models/haug_standard.yaml --keys l1.max,l2.min,base.E.x \\
        [--at xi1.min==-45deg ...] [--grid 600] [--step 0.01] [--methods chord,ray] \\
        [--solvers lfopc,ipopt] [--workspace CLASS --phi PHI --phi-range MIN MAX] [--out check.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import yaml

import casws
from casws.design import Design, leaf, parse_value, resolve_key, set_leaf
from casws.errors import protect_negative_values
from casws.expr import parse_number
from casws.gradient_check import grid_gradient
from casws.workspaces import CLASS_OPTIONS, add_class_arguments, class_arguments


def design_at(path, keys, at):
    """The design of the model file with the ``--at KEY=VALUE`` leaves set first."""
    data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    for text in at:
        key, _, spec = text.partition("=")
        p = resolve_key(data, key, path)
        set_leaf(data, p, parse_value(spec, parse_number(leaf(data, p)), key, path)[0])
    return Design(data, keys, source=str(path))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--keys", required=True, help="comma-separated design parameters")
    ap.add_argument("--at", action="append", default=[], metavar="KEY=VALUE",
                    help="move the design point first (value syntax of casws.sweep: -10%%, =VALUE)")
    ap.add_argument("--grid", type=int, default=600, help="grid nodes per axis (default 600)")
    ap.add_argument("--step", type=float, default=1e-2, help="relative step of the differences (default 0.01)")
    ap.add_argument("--methods", default="chord,ray")
    ap.add_argument("--solvers", default="lfopc,ipopt")
    ap.add_argument("--out", default=None, help="write the rows as JSON here")
    add_class_arguments(ap)
    args = ap.parse_args(protect_negative_values(sys.argv[1:] if argv is None else argv, CLASS_OPTIONS))
    workspace, phi, phi_range = class_arguments(args)
    warnings.simplefilter("ignore")          # triangle r2 mismatch warnings of the stepped designs
    design = design_at(args.model, [k.strip() for k in args.keys.split(",")], args.at)
    cls = dict(workspace=workspace, phi=phi, phi_range=phi_range)
    runs = {}
    for method in args.methods.split(","):
        for solver in args.solvers.split(","):
            t = time.perf_counter()
            ws = casws.trace_workspace(design.model, method, solver, **cls)
            t_trace = time.perf_counter() - t
            t = time.perf_counter()
            g = ws.area_gradient(design, details=True)
            runs[f"{method}/{solver}"] = {"gradient": g.gradient, "stats": g.stats, "area": ws.area,
                                          "complete": ws.complete, "trace_seconds": t_trace,
                                          "gradient_seconds": time.perf_counter() - t}
            print(f"{method}/{solver}: area {ws.area:.8g}, complete {ws.complete}, trace {t_trace:.2f} s, "
                  f"gradient {runs[f'{method}/{solver}']['gradient_seconds']:.3f} s, {g.stats}", flush=True)
    t = time.perf_counter()
    fd = grid_gradient(design, n=args.grid, rel_step=args.step, **cls)
    print(f"grid differences: n = {args.grid}, relative step {args.step:g}, {time.perf_counter() - t:.1f} s")
    head = f"{'key':14s} {'h':>9s} {'grid FD':>12s} " + " ".join(f"{r:>24s}" for r in runs)
    print(head)
    rows, worst = [], 0.0
    for key in design.keys:
        f = fd[key]["fd"]
        cells = []
        row = {"key": key, "h": fd[key]["h"], "fd": f}
        for r, run in runs.items():
            v = run["gradient"][key]
            rel = (v - f) / abs(f) if f != 0 else float("nan")
            row[r] = {"gradient": v, "rel": rel}
            worst = max(worst, abs(rel)) if f != 0 else worst
            cells.append(f"{v:12.6g} ({rel:+.1e})" if f != 0 else f"{v:12.6g} (abs {v - f:+.1e})")
        rows.append(row)
        print(f"{key:14s} {fd[key]['h']:9.3g} {f:12.6g} " + " ".join(f"{c:>24s}" for c in cells))
    print(f"largest relative difference: {worst:.2e}")
    if args.out:
        Path(args.out).write_text(json.dumps({"model": args.model, "at": args.at, "grid": args.grid,
                                              "step": args.step, "workspace": workspace, "phi": phi,
                                              "phi_range": phi_range, "runs": runs, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
