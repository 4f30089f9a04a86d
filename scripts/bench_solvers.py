#!/usr/bin/env python3
"""Benchmark the LFOPC and IPOPT backends on the ray sub-problems of real models.

For each model the script finds a radiating point (the least squares (2.12)
started from the most comfortably feasible grid sample), sweeps a ray
around it at ``--step`` degrees (problem (i)/(a), 2.2.3), each sub-problem
started from the previous solution, and records that sequence of
sub-problems (start, parameters).  Both backends then solve the very same
sequence from identical starts, ``--repeat`` times; per sub-problem the
fastest repeat counts (the machine may be shared).  Printed and written as
JSON (``--out``): per backend the median, p90 and total seconds per
sub-problem, iterations, evaluations, failures, the set-up time of the first
call (building the solver, compiling), and the largest disagreement between
the backends in u relative to the workspace size (and in phi).

With ``--trace`` the sub-problems of real traces (``casws.tracing``,
recorded in the order the tracer solved them: radiating point, rays,
chords, bifurcation points) are replayed instead, per kind and overall.

Usage::

    python scripts/bench_solvers.py [--models haug_standard merlet_M3_centroid]
        [--step 5] [--repeat 5] [--trace] [--max-sub 2000] [--out bench_solvers.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from casws.model import load_model  # noqa: E402
from casws import problems as P  # noqa: E402
from casws.solvers import get_solver  # noqa: E402


def _encode(prob, model, u, w):
    if hasattr(prob, "encode"):
        return prob.encode(u, None if w is None else [w])
    return P.encode(model, u, w)


def _decode_u(prob, model, x):
    if hasattr(prob, "decode_u"):
        return np.asarray(prob.decode_u(x), float)
    return P.decode_u(model, x)


def radiating_point(model, ipopt):
    """A point inside the workspace: (2.12) from the best grid sample, else that sample."""
    base = np.array([leg_base for leg_base in _base_points(model)])
    reach = max(leg.max for leg in model.legs)
    lo, hi = base.min(axis=0) - reach, base.max(axis=0) + reach
    phis = [float(model.w_bar[0])] if model.has_w else [0.0]
    if model.has_w:
        phis += list(np.linspace(-np.pi, np.pi, 13)[:-1])
    best, best_m = None, -np.inf
    f = model.functions["margins"]
    L = model.length_scale
    units = np.array([L if u == "length" else 1.0 for u in model.constraint_units])
    for x in np.linspace(lo[0], hi[0], 61):
        for y in np.linspace(lo[1], hi[1], 61):
            for phi in phis:
                args = (np.array([x, y]), np.array([phi])) if model.has_w else (np.array([x, y]),)
                m = np.asarray(f(*args)).reshape(-1) / units
                if m.min() > best_m:
                    best, best_m = (np.array([x, y]), phi), m.min()
    u, phi = best
    rp = P.radiating_problem(model)
    pr = rp.pack(w=[phi]) if model.has_w else rp.pack()
    r = ipopt.solve(rp, u / L, pr)
    if r.success:
        u2 = r.x * L
        args = (u2, np.array([phi])) if model.has_w else (u2,)
        if np.asarray(f(*args)).min() > 0:
            u = u2
    return u, (phi if model.has_w else None)


def _base_points(model):
    return [np.asarray(leg.base_xy, float) for leg in model.legs]


def record_sweep(model, prob, u0, w0, step_deg, ref):
    """The sequence (x0, p) of the ray sweep, warm-started along the sweep by ``ref``."""
    x = _encode(prob, model, u0, w0)
    seq = []
    for deg in np.arange(0.0, 360.0, step_deg):
        t = np.radians(deg)
        p = prob.pack(u0=u0, s=[np.cos(t), np.sin(t)], sense=1.0, phi_sign=0.0)
        seq.append((x.copy(), p))
        r = ref.solve(prob, x, p)
        if r.success:
            x = r.x
    return seq


def run(solver, prob, seq):
    out = []
    for x0, p in seq:
        r = solver.solve(prob, x0, p)
        out.append(r)
    return out


def compare(a, b, ua, ub, size, kinds):
    """Agreement of the two backends, sub-problem by sub-problem.

    Returns the largest |du| / size over the sub-problems where both reached
    the same local solution (equal f to 1e-6 and |du| <= 1e-3 size), their
    number, and a list of the others (another local optimum, or one backend
    failed) and of any same-solution point off by more than 1e-6 size.
    """
    same, diff = [], []
    for i, (ra, rb) in enumerate(zip(a, b)):
        du = float(np.linalg.norm(ua[i] - ub[i]) / size) if size > 0 else float("nan")
        if ra.success and rb.success and abs(ra.f - rb.f) <= 1e-6 * (1 + abs(rb.f)) and du <= 1e-3:
            same.append(du)
            if du <= 1e-6:
                continue
        diff.append({"index": i, "kind": kinds[i], "du_rel": du, "lfopc": [bool(ra.success), ra.status, float(ra.f),
                                                                           list(ra.active)],
                     "ipopt": [bool(rb.success), rb.status, float(rb.f), list(rb.active)]})
    return (max(same) if same else float("nan")), len(same), diff


def summarize(times, results):
    t = np.asarray(times)
    return {
        "median_s": float(np.median(t)), "p90_s": float(np.percentile(t, 90)), "total_s": float(t.sum()),
        "mean_s": float(t.mean()), "n": int(len(t)),
        "iterations_median": float(np.median([r.iterations for r in results])),
        "iterations_total": int(sum(r.iterations for r in results)),
        "n_f_total": int(sum(r.n_f for r in results)), "n_grad_total": int(sum(r.n_grad for r in results)),
        "failures": int(sum(not r.success for r in results)),
        "failure_status": sorted({r.status for r in results if not r.success}),
    }


def bench_model(name, step, repeat):
    model = load_model(ROOT / "models" / f"{name}.yaml")
    prob = P.ray_problem(model)
    ref = get_solver("ipopt")
    u0, w0 = radiating_point(model, ref)
    seq = record_sweep(model, prob, u0, w0, step, ref)

    solvers = {}
    setup = {}
    # Set-up: the first call of a fresh backend on this problem (nlpsol
    # construction for IPOPT; kernel construction and compilation, or the
    # disk-cache load, for LFOPC).  LFOPC waits for gcc here so that the
    # timed runs are all in the compiled regime.
    for bname, make in (("lfopc", lambda: get_solver("lfopc", background_compile=False)),
                        ("ipopt", lambda: get_solver("ipopt"))):
        s = make()
        t0 = time.perf_counter()
        s.solve(prob, *seq[0])
        setup[bname] = time.perf_counter() - t0
        solvers[bname] = s

    best = {b: np.full(len(seq), np.inf) for b in solvers}
    results = {}
    for _ in range(repeat):
        for bname, s in solvers.items():
            res = run(s, prob, seq)
            best[bname] = np.minimum(best[bname], [r.seconds for r in res])
            results[bname] = res
    a, b = results["lfopc"], results["ipopt"]
    ua = np.array([_decode_u(prob, model, r.x) for r in a])
    ub = np.array([_decode_u(prob, model, r.x) for r in b])
    ok = np.array([ra.success and rb.success for ra, rb in zip(a, b)])
    pts = ub[ok] if ok.any() else ub
    size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    du = np.linalg.norm(ua - ub, axis=1)[ok] if ok.any() else np.array([np.nan])
    dphi = (np.abs(np.array([r.x[2] for r in a]) - np.array([r.x[2] for r in b]))[ok]
            if model.has_w and ok.any() else np.array([0.0]))
    worst = int(np.flatnonzero(ok)[np.argmax(du)]) if ok.any() else -1
    same_max, n_same, diff = compare(a, b, ua, ub, size, ["ray"] * len(a))
    out = {
        "model": name, "subproblems": len(seq), "step_deg": step, "repeat": repeat,
        "same_solution": n_same, "max_du_rel_same_solution": same_max, "different": diff,
        "radiating_point": [float(v) for v in u0], "phi0": w0, "workspace_size": size,
        "max_du_rel": float(du.max() / size) if size > 0 else float("nan"),
        "max_du": float(du.max()), "max_dphi": float(dphi.max()),
        "worst_angle_deg": float(worst * step) if worst >= 0 else None,
        "active_sets_agree": int(sum(set(ra.active) == set(rb.active) for ra, rb in zip(a, b))),
        "lfopc_regime": sorted({r.info.get("regime", "?") for r in a}),
        "lfopc_phase2": sorted({str(r.info.get("phase2", "?"))[:8] for r in a}),
        "setup_s": setup,
    }
    for bname in solvers:
        out[bname] = summarize(best[bname], results[bname])
    return out


def record_trace(name, record_with, max_sub):
    """The (problem, x0, p, LFOPC per-call options) sequence of a real trace (chord method),
    from the tracer's own record (``TraceOptions.record``)."""
    from casws import tracing
    rec = []
    try:
        tracing.trace_workspace(str(ROOT / "models" / f"{name}.yaml"), method="chord", solver=record_with,
                                record=rec)
    except Exception as exc:  # a trace that stops early still gives sub-problems
        print(f"  (trace stopped: {type(exc).__name__}: {exc})")
    out = [(problem, x0, p, (r.info.get("options") or {}) if record_with == "lfopc" else {})
           for _, problem, x0, p, r in rec[:max_sub]]
    if not out:
        raise SystemExit(f"bench_solvers: the trace of {name} recorded no sub-problem")
    return out


def bench_trace(name, repeat, record_with, max_sub):
    model = load_model(ROOT / "models" / f"{name}.yaml")
    L = model.length_scale
    rec = record_trace(name, record_with, max_sub)
    solvers, setup = {}, {}
    for bname, make in (("lfopc", lambda: get_solver("lfopc", background_compile=False)),
                        ("ipopt", lambda: get_solver("ipopt"))):
        s = make()
        t0 = time.perf_counter()
        for prob in {id(r[0]): r[0] for r in rec}.values():     # build / compile every structure
            s.solve(prob, *next((x0, p) for pr, x0, p, _ in rec if pr is prob))
        setup[bname] = time.perf_counter() - t0
        solvers[bname] = s
    best = {b: np.full(len(rec), np.inf) for b in solvers}
    results = {}
    for _ in range(repeat):
        for bname, s in solvers.items():
            # LFOPC gets the per-call options the tracer gave it (tolerances of local re-traces)
            res = [s.solve(prob, x0, p, **(o if bname == "lfopc" else {})) for prob, x0, p, o in rec]
            best[bname] = np.minimum(best[bname], [r.seconds for r in res])
            results[bname] = res
    a, b = results["lfopc"], results["ipopt"]
    ua = np.array([r.x[:2] * L for r in a])
    ub = np.array([r.x[:2] * L for r in b])
    ok = np.array([ra.success and rb.success for ra, rb in zip(a, b)])
    bpts = np.array([r.x[:2] * L for r, (prob, _, _, _) in zip(b, rec) if r.success and prob.kind in ("ray", "chord")])
    size = float(np.linalg.norm(bpts.max(axis=0) - bpts.min(axis=0))) if len(bpts) else float("nan")
    du = np.linalg.norm(ua - ub, axis=1)[ok] if ok.any() else np.array([np.nan])
    kinds = sorted({prob.kind for prob, _, _, _ in rec})
    same_max, n_same, diff = compare(a, b, ua, ub, size, [prob.kind for prob, _, _, _ in rec])
    for d in diff:   # cold starts explain most: say whether the start was the radiating point itself
        prob, x0, p, _ = rec[d["index"]]
        d["f_at_start"] = float(prob.evaluate(x0, p)[0])
    out = {"model": name, "source": f"trace recorded with {record_with}", "subproblems": len(rec),
           "same_solution": n_same, "max_du_rel_same_solution": same_max, "different": diff,
           "repeat": repeat, "workspace_size": size,
           "max_du_rel": float(du.max() / size) if size > 0 else float("nan"), "max_du": float(du.max()),
           "both_succeeded": int(ok.sum()),
           "active_sets_agree": int(sum(set(ra.active) == set(rb.active) for ra, rb in zip(a, b))),
           "lfopc_regime": sorted({r.info.get("regime", "?") for r in a}), "setup_s": setup, "by_kind": {}}
    for bname in solvers:
        out[bname] = summarize(best[bname], results[bname])
    for kind in kinds:
        sel = [i for i, (prob, _, _, _) in enumerate(rec) if prob.kind == kind]
        out["by_kind"][kind] = {bn: summarize(best[bn][sel], [results[bn][i] for i in sel]) for bn in solvers}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--models", nargs="+", default=["haug_standard", "merlet_M3_centroid"])
    ap.add_argument("--step", type=float, default=5.0, help="ray increment in degrees (default 5)")
    ap.add_argument("--repeat", type=int, default=5, help="timed passes; the fastest per sub-problem counts")
    ap.add_argument("--trace", action="store_true", help="replay the sub-problems of real chord traces")
    ap.add_argument("--record-with", default="lfopc", help="backend that runs the recorded trace (--trace)")
    ap.add_argument("--max-sub", type=int, default=2000, help="most sub-problems recorded per trace (--trace)")
    ap.add_argument("--out", default="bench_solvers.json")
    args = ap.parse_args(argv)
    report = {"python": platform.python_version(), "machine": platform.machine(),
              "command": " ".join(sys.argv), "models": []}
    for name in args.models:
        if args.trace:
            r = bench_trace(name, args.repeat, args.record_with, args.max_sub)
        else:
            r = bench_model(name, args.step, args.repeat)
        report["models"].append(r)
        what = "trace" if args.trace else "ray"
        print(f"{name}: {r['subproblems']} {what} sub-problems, workspace size {r['workspace_size']:.4g}, "
              f"max |du| / size = {r['max_du_rel']:.2e}, max |dphi| = {r.get('max_dphi', float('nan')):.2e}, "
              f"active sets agree {r['active_sets_agree']}/{r['subproblems']}")
        print(f"  same local solution in {r['same_solution']}/{r['subproblems']}: max |du| / size there "
              f"{r['max_du_rel_same_solution']:.2e}; different: "
              + (", ".join(f"#{d['index']} {d['kind']} (f {d['lfopc'][2]:.4g} / {d['ipopt'][2]:.4g}"
                           f"{', ipopt failed' if not d['ipopt'][0] else ''}{', lfopc failed' if not d['lfopc'][0] else ''})"
                           for d in r["different"]) or "none"))
        for b in ("lfopc", "ipopt"):
            s = r[b]
            print(f"  {b:5s}: median {s['median_s'] * 1e3:7.3f} ms  p90 {s['p90_s'] * 1e3:7.3f} ms  "
                  f"total {s['total_s'] * 1e3:8.2f} ms  iterations (median) {s['iterations_median']:6.0f}  "
                  f"n_f {s['n_f_total']:7d}  n_grad {s['n_grad_total']:7d}  failures {s['failures']}"
                  f"  set-up {r['setup_s'][b] * 1e3:.1f} ms")
        for kind, d in r.get("by_kind", {}).items():
            print(f"    {kind:12s} n={d['lfopc']['n']:5d}  median lfopc {d['lfopc']['median_s'] * 1e3:7.3f} ms"
                  f"  ipopt {d['ipopt']['median_s'] * 1e3:7.3f} ms  failures {d['lfopc']['failures']}/"
                  f"{d['ipopt']['failures']}")
        print(f"  lfopc regime {r['lfopc_regime']}, phase 2 {r.get('lfopc_phase2', '-')}; "
              f"median ratio lfopc/ipopt = {r['lfopc']['median_s'] / r['ipopt']['median_s']:.2f}")
    Path(args.out).write_text(json.dumps(report, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
