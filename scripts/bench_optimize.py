"""Area maximization on exact gradients against a derivative-free baseline, from the same start.

For each model: its six leg limits free within +-25% and a stroke budget equal to the nominal
total stroke.  Runs casws.optimize's outer loop with LFOPC and with IPOPT (exact area gradients
from the traces), and the baseline: Nelder-Mead (Lagarias et al.'s coefficients) on the same
traced areas, with the bounds and the stroke budget as a penalty (an invalid or untraceable
design is +inf).  Reports the area reached, the workspace evaluations (traces), the wall time,
the evaluations each method needed to come within 0.5% of the baseline's best, and within 1e-4
of the best area the gradient methods reached (the baseline's "> N" when it never did), and the
two ratios of issue 25: LFOPC's traces over IPOPT's, and the baseline's over each gradient
method's.  ``lfopc-leapfrog`` is the leap-frog outer loop that Dynamic-Q replaced.  Writes JSON.

Usage::

    python scripts/bench_optimize.py [--models haug_standard merlet_M3_centroid] [--baseline-evaluations 400]
        [--max-evaluations 150] [--methods ipopt lfopc nelder-mead lfopc-leapfrog] [--out bench_optimize.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from casws.optimize.evaluate import Evaluator
from casws.optimize.outer import maximize_area
from casws.optimize.spec import build_spec, stroke

ROOT = Path(__file__).resolve().parent.parent
LEGS = ("l1", "l2", "l3")


def spec_of(stem):
    """The benchmark problem of a model: six leg limits +-25%, stroke budget = the nominal stroke."""
    path = ROOT / "models" / f"{stem}.yaml"
    keys = [f"{leg}.{side}" for leg in LEGS for side in ("min", "max")]
    probe = build_spec(path, [f"{k}=-25%:+25%" for k in keys])
    budget = float(probe.function(stroke(probe.design, probe.theta), "stroke")(probe.design.theta))
    cons = " + ".join(f"{leg}.max - {leg}.min" for leg in LEGS) + f" <= {budget!r}"
    return build_spec(path, [f"{k}=-25%:+25%" for k in keys], "area", [cons])


def nelder_mead(f, x0, step, max_evaluations, tol=1e-6):
    """Minimize f from x0 by Nelder-Mead (reflection 1, expansion 2, contraction 1/2, shrink 1/2)."""
    n = len(x0)
    simplex = [np.asarray(x0, float)] + [np.asarray(x0, float) + step * e for e in np.eye(n)]
    values = [f(x) for x in simplex]
    count = n + 1
    while count < max_evaluations:
        order = np.argsort(values)
        simplex, values = [simplex[i] for i in order], [values[i] for i in order]
        if abs(values[-1] - values[0]) <= tol * (abs(values[0]) + 1e-12) and np.isfinite(values[-1]):
            break
        c = np.mean(simplex[:-1], axis=0)
        xr = c + (c - simplex[-1])
        fr = f(xr)
        count += 1
        if values[0] <= fr < values[-2]:
            simplex[-1], values[-1] = xr, fr
            continue
        if fr < values[0]:
            xe = c + 2 * (c - simplex[-1])
            fe = f(xe)
            count += 1
            simplex[-1], values[-1] = (xe, fe) if fe < fr else (xr, fr)
            continue
        xc = c + 0.5 * ((xr if fr < values[-1] else simplex[-1]) - c)
        fc = f(xc)
        count += 1
        if fc < min(fr, values[-1]):
            simplex[-1], values[-1] = xc, fc
            continue
        for i in range(1, n + 1):                       # shrink towards the best
            simplex[i] = simplex[0] + 0.5 * (simplex[i] - simplex[0])
            values[i] = f(simplex[i])
            count += 1
    k = int(np.argmin(values))
    return simplex[k], values[k]


def baseline(spec, max_evaluations, progress):
    """Nelder-Mead on traced areas, in the box-scaled variables, constraints as a penalty."""
    ev = Evaluator(spec, progress=progress)
    span = spec.hi - spec.lo
    cons = [(spec.function(c.expr, "c"), c.lo, c.hi) for c in spec.constraints]
    a0 = None

    def f(x):
        nonlocal a0
        x = np.asarray(x, float)
        theta = spec.lo + span * x
        viol = float(np.sum(np.maximum(0, -x)) + np.sum(np.maximum(0, x - 1)))
        for fn, lo, hi in cons:
            v = float(fn(theta))
            viol += max(0.0, lo - v) + max(0.0, v - hi)
        if viol > 0:
            return 1e3 * viol                           # infeasible: not traced (a trace costs ~s)
        e = ev(theta)
        if not e.ok:
            return np.inf
        a0 = a0 or e.area
        return -e.area / a0
    t = time.perf_counter()
    nelder_mead(f, (spec.design.theta - spec.lo) / span, 0.1, max_evaluations)
    good = [e for e in ev.history if e.ok]
    best = max(good, key=lambda e: e.area)
    return {"method": "nelder-mead (traced areas)", "area": best.area, "evaluations": ev.count,
            "seconds": time.perf_counter() - t, "theta": dict(zip(spec.keys, map(float, best.theta))),
            "areas": [e.area for e in ev.history]}


def gradient_run(spec, solver, max_evaluations, progress, outer=None):
    ev = Evaluator(spec, progress=progress)
    t = time.perf_counter()
    r = maximize_area(spec, ev, solver=solver, max_evaluations=max_evaluations,
                      options={"outer": outer} if outer else None)
    name = f"{solver}{'-' + outer if outer else ''} (exact gradients)"
    return {"method": name, "area": r.best.area, "evaluations": ev.count,
            "seconds": time.perf_counter() - t, "status": r.status, "kkt_relative": r.kkt.get("relative"),
            "theta": dict(zip(spec.keys, map(float, r.theta))), "areas": [e.area for e in ev.history]}


def first_within(areas, target, rel=5e-3):
    """The number of evaluations after which the best area is within ``rel`` of ``target``, or None."""
    best = -np.inf
    for k, a in enumerate(areas):
        best = max(best, a if a is not None else -np.inf)
        if best >= (1 - rel) * target:
            return k + 1
    return None


def _run(method, spec, args, say):
    if method == "nelder-mead":
        return baseline(spec, args.baseline_evaluations, say)
    solver, _, outer = method.partition("-")
    return gradient_run(spec, solver, args.max_evaluations, say, outer or None)


def _table(stem, runs):
    """Print one model's rows and the issue's ratios; the rows for the JSON."""
    # the optimum: the best area a gradient method ended on at a KKT point (a design of larger area
    # that is not one, such as IPOPT's on merlet_M3_centroid, is the trace's jump of a few 1e-5)
    grad = [r for r in runs if r["method"] != "nelder-mead (traced areas)"]
    best = max((r["area"] for r in grad if r.get("status") == "converged"),
               default=max((r["area"] for r in grad), default=None))
    nm = next((r for r in runs if r["method"].startswith("nelder")), None)
    rows = []
    for r in runs:
        r["evaluations_to_baseline_best"] = first_within(r["areas"], nm["area"]) if nm else None
        r["evaluations_to_optimum"] = first_within(r["areas"], best, 1e-4) if best else None
        to_opt = r["evaluations_to_optimum"]
        print(f"{stem:20s} {r['method']:34s} {r.get('status') or '':13s} area {r['area']:.7g}  evaluations "
              f"{r['evaluations']:4d}  to NM's best {r['evaluations_to_baseline_best']}  to 1e-4 of the optimum "
              f"{to_opt if to_opt else '> ' + str(r['evaluations'])}  {r['seconds']:.0f} s", flush=True)
        rows.append({"model": stem, **r})
    by = {r["method"].split(" ")[0]: r for r in runs}
    if "lfopc" in by and "ipopt" in by:
        print(f"{stem:20s} LFOPC / IPOPT traces: {by['lfopc']['evaluations'] / by['ipopt']['evaluations']:.2f}")
    if nm:
        need = nm["evaluations_to_optimum"] or f"> {nm['evaluations']}"
        for k in ("lfopc", "ipopt"):
            if k in by:
                print(f"{stem:20s} Nelder-Mead to 1e-4 of the optimum: {need}; {k} stops after "
                      f"{by[k]['evaluations']}, reaches it after {by[k]['evaluations_to_optimum']}")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=["haug_standard", "merlet_M3_centroid"])
    ap.add_argument("--baseline-evaluations", type=int, default=400)
    ap.add_argument("--max-evaluations", type=int, default=150)
    ap.add_argument("--methods", nargs="+", default=["ipopt", "lfopc", "nelder-mead"],
                    choices=["ipopt", "lfopc", "nelder-mead", "lfopc-leapfrog"])
    ap.add_argument("--out", default="bench_optimize.json")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--report", metavar="JSON", help="print the table of a saved run (its --out) again; run nothing")
    args = ap.parse_args(argv)
    if args.report:
        saved = json.loads(Path(args.report).read_text())
        for stem in dict.fromkeys(r["model"] for r in saved):
            _table(stem, [{k: v for k, v in r.items() if k != "model"} for r in saved if r["model"] == stem])
        return 0
    say = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    rows = []
    for stem in args.models:
        spec = spec_of(stem)
        rows += _table(stem, [_run(m, spec, args, say) for m in args.methods])
    Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
