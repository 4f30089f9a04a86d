"""The speed of issue 25: the in-process trace against the exact 400 x 400 grid, and the whole process.

In-process (the default).  For every model of the set (``models/merlet_*.yaml``, CuikSuite's
example ``tests/designs/cuik-planar-parallel.yaml``, and the designs of every ``--designs DIR``
written by ``scripts/random_designs.py``; a design of the ``singularity`` family in its constant
and total classes, as the campaign traces it, every other one in its maximal workspace) the trace
(chord, LFOPC) and ``casws.grid.grid_workspace(model, n=400)`` of the same class are timed back to
back in this one process, ``--repeat`` times, after a warm-up pass over the whole set and the
background kernel builds it started (kernels warm).  The table gives the medians of both and their
ratio (trace / grid); the summary the median trace, the median and the worst ratio.  On a shared
machine only the ratios within one run mean anything.

Whole process (``--whole``).  For the random designs of the ``--designs`` directories (at most
``--limit`` of them), ``python -m casws.trace DESIGN.yaml --quiet --out X.json --plot X.png`` (the
class as above) and ``python -c "import numpy, casadi"``, alternately, ``--repeat`` times each, after
one warm-up run of each design: the median wall time per design, the median over the designs, and
that median over the median import time.

The waits for background builds watch the whole kernel cache: where other runs share it (their
queued builds never end while they run), give this one a cache of its own and build in the
foreground, ``CASWS_CACHE=/tmp/bench-cache python scripts/bench_speed.py --build ...``.

Usage: ``python scripts/bench_speed.py [--designs DIR ...] [--repeat 3] [--no-models] [--only SUBSTR ...]
[--out bench_speed.json]``; ``python scripts/bench_speed.py --whole --designs DIR [--limit 10] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_cli import wait_builds  # noqa: E402


def cases(designs, models=True, only=None) -> list:
    """``(name, file, workspace, phi, phi_range)`` of every trace of the set."""
    out = []
    if models:
        for f in sorted((ROOT / "models").glob("merlet_*.yaml")):
            out.append((f.stem, str(f), "maximal", None, None))
        out.append(("cuik-planar-parallel", str(ROOT / "tests" / "designs" / "cuik-planar-parallel.yaml"),
                    "maximal", None, None))
    for d in designs:
        manifest = json.loads((Path(d) / "designs.json").read_text())
        for e in manifest["designs"]:
            f = str(Path(d) / e["file"])
            if e["family"] == "singularity":
                spec = e["classes"]
                out.append((e["name"] + ":constant", f, "constant", spec["phi"], None))
                out.append((e["name"] + ":total", f, "total", None, tuple(spec["total"])))
            elif e["family"] != "cuik" or not models:
                out.append((e["name"], f, "maximal", None, None))
    if only:
        out = [c for c in out if any(s in c[0] for s in only)]
    return out


def _cache() -> Path:
    from casws.compiled import cache_dir
    return Path(cache_dir())


def trace_once(model, ws, phi, rng, **options):
    import casws
    t = time.perf_counter()
    w = casws.trace_workspace(model, workspace=ws, phi=phi, phi_range=rng, **options)
    return time.perf_counter() - t, w


def build_kernels(todo, models) -> None:
    """Trace every case with LFOPC's regime "compiled": each kernel's library is built here, at
    normal priority, and waited for (on a busy machine the idle-priority background builds of
    regime "auto" may wait for minutes), so that the timed traces load them."""
    for name, _, ws, phi, rng in todo:
        trace_once(models[name], ws, phi, rng, solver_options={"regime": "compiled"})


def grid_once(model, ws, phi, rng):
    from casws.grid import grid_workspace
    t = time.perf_counter()
    g = grid_workspace(model, n=400, workspace=ws, phi=phi, phi_range=rng)
    return time.perf_counter() - t, g


def in_process(args) -> dict:
    import casws
    todo = cases(args.designs, not args.no_models, args.only)
    models = {c[0]: casws.load_model(c[1]) for c in todo}
    if args.build:
        build_kernels(todo, models)
    for name, _, ws, phi, rng in todo:                # warm-up: kernels, and their builds
        trace_once(models[name], ws, phi, rng)
    wait_builds(_cache())
    for name, _, ws, phi, rng in todo:                # the libraries built meanwhile, loaded
        trace_once(models[name], ws, phi, rng)
    wait_builds(_cache())
    rows = []
    print(f"{'model':34s} {'trace s':>8s} {'grid s':>8s} {'ratio':>6s}  complete  area diff", flush=True)
    for name, _, ws, phi, rng in todo:
        m = models[name]
        tt, tg, w, g = [], [], None, None
        for _ in range(args.repeat):
            t, w = trace_once(m, ws, phi, rng)
            tt.append(t)
            t, g = grid_once(m, ws, phi, rng)
            tg.append(t)
        row = {"model": name, "workspace": ws, "trace_s": statistics.median(tt), "grid_s": statistics.median(tg),
               "trace_all": tt, "grid_all": tg, "complete": bool(w.complete),
               "area": float(w.area), "grid_area": float(g.area)}
        row["ratio"] = row["trace_s"] / row["grid_s"]
        rows.append(row)
        diff = abs(row["area"] / row["grid_area"] - 1.0) if row["grid_area"] > 0 else abs(row["area"])
        print(f"{name:34s} {row['trace_s']:8.3f} {row['grid_s']:8.3f} {row['ratio']:6.2f}  "
              f"{str(row['complete']):8s}  {diff:.1e}", flush=True)
    summary = {"median_trace_s": statistics.median(r["trace_s"] for r in rows),
               "median_ratio": statistics.median(r["ratio"] for r in rows),
               "max_ratio": max(r["ratio"] for r in rows),
               "worst": max(rows, key=lambda r: r["ratio"])["model"]}
    print(f"\nmedian trace {summary['median_trace_s']:.3f} s; ratio median {summary['median_ratio']:.2f}, "
          f"max {summary['max_ratio']:.2f} ({summary['worst']}); {len(rows)} traces, "
          f"{args.repeat} repeats, load {os.getloadavg()[0]:.1f}")
    return {"rows": rows, "summary": summary}


def _run(cmd, env) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, env=env, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def whole(args) -> dict:
    todo = [c for c in cases(args.designs, False, args.only)][:args.limit]
    env = dict(os.environ)
    imp = [sys.executable, "-c", "import numpy, casadi"]
    rows, imports = [], []
    with tempfile.TemporaryDirectory() as tmp:
        def trace_cmd(c):
            name, f, ws, phi, rng = c
            cmd = [sys.executable, "-m", "casws.trace", f, "--quiet", "--out", f"{tmp}/x.json",
                   "--plot", f"{tmp}/x.png"]
            if ws != "maximal":
                cmd += ["--workspace", ws]
            if phi is not None:
                cmd += ["--phi", repr(phi)]
            if rng is not None:
                cmd += ["--phi-range", repr(rng[0]), repr(rng[1])]
            return cmd

        if args.build:
            import casws
            build_kernels(todo, {c[0]: casws.load_model(c[1]) for c in todo})
        for c in todo:                                # warm-up: kernels, and their builds
            _run(trace_cmd(c), env)
        wait_builds(_cache())
        print(f"{'design':34s} {'whole s':>8s} {'import s':>9s}", flush=True)
        for c in todo:
            tw, ti = [], []
            for _ in range(args.repeat):
                ti.append(_run(imp, env))
                tw.append(_run(trace_cmd(c), env))
            imports += ti
            rows.append({"design": c[0], "whole_s": statistics.median(tw), "import_s": statistics.median(ti),
                         "whole_all": tw})
            print(f"{c[0]:34s} {rows[-1]['whole_s']:8.3f} {rows[-1]['import_s']:9.3f}", flush=True)
    med, mi = statistics.median(r["whole_s"] for r in rows), statistics.median(imports)
    summary = {"median_whole_s": med, "median_import_s": mi, "whole_over_import": med / mi}
    print(f"\nwhole-process median {med:.3f} s over {len(rows)} designs; import numpy, casadi {mi:.3f} s; "
          f"ratio {med / mi:.2f}; load {os.getloadavg()[0]:.1f}")
    return {"rows": rows, "summary": summary}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", nargs="*", default=[], help="directories of scripts/random_designs.py")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-models", action="store_true", help="leave the Merlet models and CuikSuite's out")
    ap.add_argument("--only", nargs="+", metavar="SUBSTR", help="only the cases whose names contain one of these")
    ap.add_argument("--whole", action="store_true", help="whole processes instead of in-process traces")
    ap.add_argument("--limit", type=int, default=10, help="--whole: at most this many designs (default 10)")
    ap.add_argument("--build", action="store_true",
                    help="build every kernel first, in the foreground (a busy machine starves the background builds)")
    ap.add_argument("--out", help="JSON of the rows and the summary")
    args = ap.parse_args(argv)
    out = whole(args) if args.whole else in_process(args)
    out["argv"] = sys.argv[1:]
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
