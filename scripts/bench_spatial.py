"""The Nategh-Agheli hexapod's planes against the independent reference (issue 24, "How it is
judged"): slices at several heights and orientations, with and without a leg diameter or cones,
and orientation workspaces at two positions, by both methods and solvers.

Each plane is traced in this process (its time is the trace's, the kernels compiled) and judged
by tests/spatial_reference.py: complete, the area within 0.5% of the scan-line grid's, every
point within 1e-6 D of the boundary, the grid's boundary within 1% D of the traced loops.

    python scripts/bench_spatial.py [--methods chord,ray] [--solvers lfopc,ipopt] [--rows 300]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from spatial_reference import judge  # noqa: E402

HEX = "nategh_agheli_hexapod"
CASES = ([(HEX, {"z": z}) for z in (300.0, 580.0, 600.0, 650.0, 800.0, 1000.0, 1070.0)]
         + [(HEX, {"z": 750.0, "orientation": (0.1, -0.05, 0.2)}), (HEX, {"z": 900.0, "orientation": (0.0, 0.25, 0.0)}),
            (HEX, {"z": 650.0, "orientation": (0.0, 0.0, 0.5)}),
            ("nategh_agheli_interference", {"z": 650.0}),
            ("nategh_agheli_interference", {"z": 700.0, "orientation": (0.0, 0.0, 0.3)}),
            ("nategh_agheli_cones", {"z": 650.0}), ("nategh_agheli_cones", {"z": 900.0, "orientation": (0.0, 0.1, 0.0)}),
            (HEX, {"position": (0.0, 0.0, 1000.0)}), (HEX, {"position": (0.0, 150.0, 1000.0), "yaw": 0.3}),
            ("nategh_agheli_interference", {"position": (0.0, 0.0, 800.0)}),
            ("nategh_agheli_cones", {"position": (0.0, 0.0, 800.0), "yaw": 0.1})])


def main(argv=None) -> int:
    import casws
    from casws.tracing import spatial_plane
    ap = argparse.ArgumentParser()
    ap.add_argument("--methods", default="chord,ray")
    ap.add_argument("--solvers", default="lfopc,ipopt")
    ap.add_argument("--rows", type=int, default=300)
    args = ap.parse_args(argv)
    print("| model | plane | method/solver | seconds | sub-problems | components, voids | area rel. error | "
          "points off | coverage / D | verdict |\n|---|---|---|---|---|---|---|---|---|---|")
    bad = 0
    for stem, plane in CASES:
        model = casws.load_model(ROOT / "models" / f"{stem}.yaml")
        pl = spatial_plane(model, **plane)
        rows = args.rows if not model.pairs else args.rows // 2
        for method in args.methods.split(","):
            for solver in args.solvers.split(","):
                t0 = time.perf_counter()
                ws = casws.trace_workspace(model, method=method, solver=solver, **plane)
                dt = time.perf_counter() - t0
                j = judge(ws, model, pl.kind, pl.fixed_values, pl.bbox(0.05), rows=rows, samples=2 * rows)
                bad += not j["ok"]
                print(f"| {stem[14:] or 'hexapod'} | {ws.workspace_title} | {method}/{solver} | {dt:.2f} | "
                      f"{ws.stats['subproblems']} | {ws.n_components}, {ws.n_voids} | {j['area_error']:.1e} | "
                      f"{j['off']} of {j['points']} | {j['coverage']:.1e} | {'ok' if j['ok'] else 'FAIL'} |", flush=True)
    print(f"{bad} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
