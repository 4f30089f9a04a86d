"""``python -m casws.crosscheck``: every sub-problem of a trace through both solvers.

The trace is run once (by default with LFOPC), and every sub-problem it
solved is replayed through LFOPC and IPOPT from the same start and with the
same parameters.  Two solutions *agree* when both succeed, their active sets
are the same and their working points differ by at most 1e-6 of the
workspace diameter.  A sub-problem on which *both* solvers fail (LFOPC's
polish and IPOPT's restoration giving up on the same start) is no
disagreement between them: it is counted and listed apart, as "both
failed".  The least squares of the corners (bifurcation points (3.22)/(3.23),
P-I points (4.2.6)) are judged as the tracer uses them: a solution is a
zero residual (f <= :data:`ZERO`) within two chords of the start (the tracer
inserts a corner only between the neighbours it starts from), anything else
is no corner.  Both
solvers without a solution is "both failed"; both with one, at different
points, is "several solutions" (a least squares whose solution set is not a
point: the active constraints meet along a curve, or the corner has mirror
images, as the three of a symmetric design), listed apart too.  Every
disagreement is listed, never averaged away; the exit status is 0 when
there is none.

Writes ``DIR/crosscheck.json`` (one record per sub-problem), and
``DIR/crosscheck.md`` with a summary table, the boundaries traced by the two
solvers overlaid (``DIR/crosscheck_boundaries.png``) and the distribution of
the differences (``DIR/crosscheck_differences.png``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings
from .fileio import save_figure, write_json, write_text

__all__ = ["crosscheck", "write_report", "main"]

SCHEMA = "casws.crosscheck/1"
AGREE = 1e-6          # |du| at most this fraction of the workspace diameter
#: The residual of a least squares below which the tracer takes its solution for a corner
#: (casws.tracing.bifurcation, casws.tracing.pi_points).
ZERO = 1e-14
#: The sub-problem kinds that are least squares (the tracer's labels).
LEAST_SQUARES = ("bifurcation", "pi_point", "crossing")


def _point(problem, x):
    u = problem.decode_u(x)
    w = problem.decode_w(x)
    return [float(t) for t in u], (None if w is None else [float(t) for t in w])


def crosscheck(model, method: str = "chord", trace_solver: str = "lfopc", solvers=("lfopc", "ipopt")) -> dict:
    """Replay every sub-problem of a trace through both solvers.

    Returns
    -------
    dict
        ``{"model", "method", "trace_solver", "diameter", "subproblems": [...],
        "summary": {...}, "workspaces": {solver: Workspace}}``.
    """
    from .model import Manipulator, load_model
    from .solvers import get_solver
    from .tracing import trace_workspace
    if not isinstance(model, Manipulator):
        model = load_model(model)
    rec = []
    workspaces = {trace_solver: trace_workspace(model, method=method, solver=trace_solver, record=rec)}
    for s in solvers:
        if s not in workspaces:
            workspaces[s] = trace_workspace(model, method=method, solver=s)
    diam = max(ws.diameter for ws in workspaces.values())
    # a corner counts where the tracer would insert it: within two chords of its start (between)
    reach = 2.0 * float(workspaces[trace_solver].options.get("chord_length") or diam)
    backends = {s: get_solver(s) for s in solvers}
    rows = []
    for i, (kind, problem, x0, p, rec_r) in enumerate(rec):
        row = {"index": i, "kind": kind, "start": _point(problem, x0)}
        # per-call options the tracer gave the backend that traced (LFOPC's gradient tolerance on
        # the short chords of a local re-trace): the replay on that backend uses them too
        opts = rec_r.info.get("options") or {}
        res = {}
        for s, b in backends.items():
            t = time.perf_counter()
            r = b.solve(problem, x0, p, **opts) if opts and s == trace_solver else b.solve(problem, x0, p)
            res[s] = r
            u, w = _point(problem, r.x)
            row[s] = {"u": u, "w": w, "f": r.f, "success": r.success, "status": r.status,
                      "max_violation": r.max_violation, "active": list(r.active),
                      "seconds": time.perf_counter() - t}
        rows.append(_verdict(row, problem, kind, *(res[s] for s in solvers), diam, x0, reach))
    n = len(rows)
    agree = sum(r["agree"] for r in rows)
    both = sum(r["both_failed"] for r in rows)
    several = sum(r["several_solutions"] for r in rows)
    summary = {"subproblems": n, "agree": agree, "both_failed": both, "several_solutions": several,
               "disagree": n - agree - both - several,
               "max_du_rel": max((r["du_rel"] for r in rows), default=0.0),
               "max_du_rel_agreeing": max((r["du_rel"] for r in rows if r["agree"]), default=0.0)}
    for s in solvers:
        secs = sorted(r[s]["seconds"] for r in rows)
        summary[s] = {"failed": sum(not r[s]["success"] for r in rows),
                      "median_seconds": secs[n // 2] if n else 0.0, "total_seconds": float(sum(secs)),
                      "area": workspaces[s].area, "complete": workspaces[s].complete}
    return {"model": model.name, "method": method, "trace_solver": trace_solver, "solvers": list(solvers),
            "diameter": diam, "agree_tolerance": AGREE, "subproblems": rows, "summary": summary,
            "workspaces": workspaces}


def _verdict(row, problem, kind, a, b, diam, x0, reach) -> dict:
    """The row with its verdict: ``agree``, ``both_failed``, ``several_solutions`` (module docstring)."""
    du = float(np.hypot(*(problem.decode_u(a.x) - problem.decode_u(b.x))))
    row["du"] = du
    row["du_rel"] = du / diam if diam > 0 else du
    row["same_active"] = set(a.active) == set(b.active)
    if kind in LEAST_SQUARES:
        u0 = problem.decode_u(x0)
        ok_a, ok_b = (bool(r.success and r.f <= ZERO and np.hypot(*(problem.decode_u(r.x) - u0)) <= reach)
                      for r in (a, b))
    else:
        ok_a, ok_b = bool(a.success), bool(b.success)
    row["agree"] = bool(ok_a and ok_b and row["same_active"] and row["du_rel"] <= AGREE)
    row["both_failed"] = not (ok_a or ok_b)
    row["several_solutions"] = bool(kind in LEAST_SQUARES and ok_a and ok_b and not row["agree"])
    return row


def write_report(result: dict, out_dir) -> Path:
    """Write crosscheck.json, crosscheck.md and the two figures into ``out_dir``; returns the .md path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {k: v for k, v in result.items() if k != "workspaces"}
    write_json(out / "crosscheck.json", {"schema": SCHEMA, **doc})
    solvers = result["solvers"]
    fig, ax = plt.subplots(figsize=(6, 6))
    for s, style in zip(solvers, ("-", "--")):
        for lp in result["workspaces"][s].loops:
            xy = lp.xy
            if len(xy):
                xy = np.vstack([xy, xy[:1]]) if lp.closed else xy
                ax.plot(xy[:, 0], xy[:, 1], style, lw=1.0, label=s if lp is result["workspaces"][s].loops[0] else None)
    ax.set_aspect("equal")
    ax.legend()
    ax.set_title(f"{result['model']}: boundaries by {' and '.join(solvers)}", fontsize=9)
    save_figure(fig, out / "crosscheck_boundaries.png", dpi=120)
    plt.close(fig)
    d = np.array([max(r["du_rel"], 1e-18) for r in result["subproblems"]])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if len(d):
        ax.hist(np.log10(d), bins=40)
    ax.axvline(np.log10(AGREE), color="r", lw=1)
    ax.set_xlabel("log10(|du| / diameter)")
    ax.set_ylabel("sub-problems")
    fig.tight_layout()
    save_figure(fig, out / "crosscheck_differences.png", dpi=120)
    plt.close(fig)
    s = result["summary"]
    a, b = solvers
    lines = [f"# Cross-check: {result['model']} ({result['method']} method, trace by {result['trace_solver']})", "",
             f"{s['subproblems']} sub-problems, each solved by {a} and {b} from the same start. "
             f"Agreement: both succeed, the same active set, and |du| <= {AGREE:g} of the workspace "
             f"diameter ({result['diameter']:.6g}).", "",
             "| | " + " | ".join(solvers) + " |", "|---|---|---|",
             f"| failed sub-problems | {s[a]['failed']} | {s[b]['failed']} |",
             f"| median seconds per sub-problem | {s[a]['median_seconds'] * 1e3:.3f} ms | "
             f"{s[b]['median_seconds'] * 1e3:.3f} ms |",
             f"| total seconds | {s[a]['total_seconds']:.3f} | {s[b]['total_seconds']:.3f} |",
             f"| area of its own trace | {s[a]['area']:.8g} | {s[b]['area']:.8g} |",
             f"| trace complete | {s[a]['complete']} | {s[b]['complete']} |", "",
             f"**{s['agree']} of {s['subproblems']} agree**, {s['disagree']} disagree, {s['both_failed']} both "
             f"failed, {s['several_solutions']} with several solutions; largest |du| / diameter "
             f"{s['max_du_rel']:.3g} ({s['max_du_rel_agreeing']:.3g} among those that agree).", "",
             "![boundaries](crosscheck_boundaries.png)", "", "![differences](crosscheck_differences.png)", ""]
    rows = result["subproblems"]
    lines += _listing("Disagreements", [r for r in rows if not (r["agree"] or r["both_failed"] or
                                                                r["several_solutions"])], a, b)
    lines += _listing("Both failed", [r for r in rows if r["both_failed"]], a, b,
                      "Neither solver solved these from the trace's start (a least squares: no zero "
                      f"residual, f > {ZERO:g}): no disagreement between them.")
    lines += _listing("Several solutions", [r for r in rows if r["several_solutions"]], a, b,
                      f"Least squares that both solvers solved (f <= {ZERO:g}) at different points: the "
                      "problem's solution set is not one point.")
    md = out / "crosscheck.md"
    write_text(md, "\n".join(lines) + "\n")
    return md


def _listing(title, rows, a, b, note=None) -> list:
    """The lines of a section of crosscheck.md that lists ``rows`` (none without rows)."""
    if not rows:
        return []
    lines = [f"## {title}", ""] + ([note, ""] if note else [])
    lines += [f"| # | kind | {a} | {b} | du / diameter | active {a} | active {b} |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['index']} | {r['kind']} | {r[a]['status']} | {r[b]['status']} | {r['du_rel']:.3g} | "
                     f"{', '.join(r[a]['active'])} | {', '.join(r[b]['active'])} |")
    return lines + [""]


def main(argv=None) -> int:
    """``python -m casws.crosscheck MODEL.yaml [--method chord|ray] --out DIR``; 0 when no sub-problem
    disagrees (each agrees, or both solvers failed on it), 1 otherwise."""
    with one_line_warnings():
        ap = ArgumentParser(prog="python -m casws.crosscheck",
                            description="Replay every sub-problem of a trace through LFOPC and IPOPT.")
        ap.add_argument("model", help="model YAML file")
        ap.add_argument("--method", choices=("chord", "ray"), default="chord")
        ap.add_argument("--out", required=True, metavar="DIR", help="folder for crosscheck.json and crosscheck.md")
        args = ap.parse_args(argv)
        from .model import load_model, planar
        try:
            model = planar(load_model(args.model))
        except ModelError as exc:
            return cli_error(exc)
        res = crosscheck(model, method=args.method)
        md = write_report(res, args.out)
        s = res["summary"]
        print(f"{res['model']}: {s['agree']} of {s['subproblems']} sub-problems agree, {s['disagree']} disagree, "
              f"{s['both_failed']} both failed, {s['several_solutions']} with several solutions; largest "
              f"|du| / diameter {s['max_du_rel']:.3g}; report {md}")
        return 0 if s["disagree"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
