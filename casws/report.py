"""``python -m casws.report [--out DIR] [--models STEM ...]``: every model, every method and solver, against the grid.

For each model in models/ (or those named): the chord and the modified ray
method with LFOPC and IPOPT, and the grid reference (discretization method
with exact membership).  ``DIR/report.md`` has one section per model: the
figure of the traced workspace, and a table of area, components, voids,
bifurcation and P-I points, sub-problems, failures and seconds per method and
solver, with the area difference and the Hausdorff distance (both
directions) of each traced boundary to the grid's.  ``DIR/report.json`` holds
the same numbers.

For a model with an orientation coordinate the section also has the other
workspace classes (:mod:`casws.workspaces`), traced by the chord method with
LFOPC against the grid of the same class: constant orientation at PHI*, the
orientation whose constant-orientation workspace is largest (the grid's
area at 5 degree steps within the orientation limits, 60 x 60), and the
inclusive and total workspaces of PHI* +- 10 degrees (clipped to the
limits), and the dextrous workspace (the class grids at half the nodes per
axis of the maximal one, :func:`class_grid_n`).  An empty class is listed as empty,
with the reason when its emptiness is proven.

Models are independent and run in parallel on ``--workers`` local processes
(default: the number of CPUs); the sections keep the order of the models.
"""

from __future__ import annotations

import os
import math
import sys
import time
from pathlib import Path

import numpy as np

from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings
from .fileio import load_json, write_json, write_text
from .geometry import dist_to_polyline

__all__ = ["directed_hausdorff", "model_rows", "class_choice", "class_grid_n", "class_rows", "main"]

ROOT = Path(__file__).resolve().parent.parent
RUNS = (("chord", "lfopc"), ("chord", "ipopt"), ("ray", "lfopc"), ("ray", "ipopt"))
#: Half width of the orientation range of the inclusive and total classes in the report.
HALF_RANGE = math.radians(10.0)


def directed_hausdorff(pts, loops) -> float:
    """Largest distance from the points to the polylines ``loops`` [(xy, closed), ...]."""
    pts = np.asarray(pts, float).reshape(-1, 2)
    loops = [(xy, closed) for xy, closed in loops if len(xy) >= 2]
    if len(pts) == 0:
        return 0.0
    if not loops:
        return float("inf")
    return float(np.min([dist_to_polyline(pts, xy, closed) for xy, closed in loops], axis=0).max())


def _densify(loops, step):
    """Points along the polylines at most ``step`` apart (the boundary, not only its vertices)."""
    out = []
    for xy, closed in loops:
        if len(xy) < 2:
            out.append(xy)
            continue
        b = np.roll(xy, -1, axis=0) if closed else xy[1:]
        a = xy if closed else xy[:-1]
        for p, q in zip(a, b):
            n = max(1, int(np.ceil(np.hypot(*(q - p)) / step)))
            out.append(p + (q - p) * (np.arange(n)[:, None] / n))
    return np.vstack(out) if out else np.zeros((0, 2))


def _compare(model, ws, ref, sec) -> dict:
    """One report row: a traced workspace against the grid result ``ref`` of the same class."""
    ref_loops = [(np.asarray(lp["points"]), lp["closed"]) for lp in ref.loops]
    loops = [(lp.xy, lp.closed) for lp in ws.loops]
    # the larger of the two extents: a stopped trace may have only a few points close together
    ref_pts = np.vstack([xy for xy, _ in ref_loops]) if ref_loops else np.zeros((0, 2))
    ref_diam = float(np.hypot(*np.ptp(ref_pts, axis=0))) if len(ref_pts) >= 2 else 0.0
    step = 0.002 * max(ws.diameter, ref_diam, 1e-12)
    h_tr = directed_hausdorff(_densify(loops, step), ref_loops) if loops else float("inf")
    h_ref = directed_hausdorff(_densify(ref_loops, step), loops) if loops else float("inf")
    if not loops and not ref_loops:
        h_tr = h_ref = 0.0                        # both empty
    return {"model": model.name, "workspace": ws.workspace, "orientation": ws.orientation,
            "method": ws.method, "solver": ws.solver, "area": ws.area,
            "area_diff_rel": ws.area / ref.area - 1.0 if ref.area else (0.0 if ws.area == 0 else float("nan")),
            "components": ws.n_components, "voids": ws.n_voids,
            "bifurcation_points": len(ws.bifurcation_points), "pi_points": len(ws.pi_points),
            "subproblems": ws.stats.get("subproblems", 0), "failed": ws.stats.get("failed", 0),
            "seconds": sec, "complete": ws.complete, "missing": ws.missing,
            "hausdorff_traced_to_grid": h_tr, "hausdorff_grid_to_traced": h_ref,
            "diameter": ws.diameter, "empty": ws.stats.get("empty"),
            "grid_area": ref.area, "grid_components": ref.n_components, "grid_voids": ref.n_voids,
            **({"stopped": ws.stats["stopped"]} if ws.stats.get("stopped") else {})}


def class_choice(model):
    """(PHI*, [MIN, MAX]) of the report's classes: the orientation with the largest
    constant-orientation workspace (grid areas at 5 degree steps, 60 x 60) and PHI* +- 10 degrees,
    within the orientation limits (2.3) and [-180deg, 180deg]."""
    from .grid import grid_workspace
    lo, hi = model.orientation or (-math.pi, math.pi)
    lo, hi = max(lo, -math.pi), min(hi, math.pi)
    phis = [p for p in np.radians(np.arange(-180, 181, 5)) if lo <= p <= hi] or [0.5 * (lo + hi)]
    areas = [grid_workspace(model, n=60, workspace="constant", phi=float(p)).area for p in phis]
    best = float(phis[int(np.argmax(areas))])
    return best, (max(lo, best - HALF_RANGE), min(hi, best + HALF_RANGE))


#: Bisections per boundary crossing of the class grids: 2**-20 of a cell, far below the area tolerance.
CLASS_BISECTIONS = 20


def class_grid_n(grid_n: int) -> int:
    """Nodes per axis of the class grids: half the maximal workspace's, at least 100.

    Their membership tests are the costly ones (every root of every constraint over the range),
    and with refined crossings n = 150 is within 6e-5 of n = 600 in area on haug_standard's
    inclusive class, at a quarter of the time of n = 300 (scripts/bench_classes.py).
    """
    return max(100, int(grid_n) // 2)


def class_rows(path, grid_n: int = 300, fig_dir=None, trace_options=None):
    """The constant, inclusive, total and dextrous classes of one model, traced by the chord method
    with LFOPC against the grid of each class (:func:`class_grid_n` nodes per axis); [] for a model
    without orientation (every class is its maximal workspace).  ``trace_options``: further
    keyword arguments of every trace (``time_limit``, ``cancel``)."""
    from .grid import grid_workspace
    from .model import load_model
    from .tracing import trace_workspace
    model = load_model(path)
    if not model.has_w:
        return []
    phi, rng = class_choice(model)
    rows = []
    for kind, kw in (("constant", {"phi": phi}), ("inclusive", {"phi_range": rng}), ("total", {"phi_range": rng}),
                     ("dextrous", {})):
        ref = grid_workspace(model, n=class_grid_n(grid_n), bbox="tight", bisections=CLASS_BISECTIONS,
                             workspace=kind, **kw)
        t = time.perf_counter()
        ws = trace_workspace(model, method="chord", solver="lfopc", workspace=kind, **kw, **(trace_options or {}))
        row = _compare(model, ws, ref, time.perf_counter() - t)
        row["title"] = ws.workspace_title
        rows.append(row)
        if fig_dir is not None and ws.loops:
            row["figure"] = f"{Path(path).stem}_{kind}.png"
            ws.save_plot(Path(fig_dir) / row["figure"])
    return rows


def model_rows(path, grid_n: int = 300, runs=RUNS, fig_dir=None, trace_options=None):
    """Trace one model every way and compare with the grid; returns (rows, grid summary).
    ``trace_options``: further keyword arguments of every trace (``time_limit``, ``cancel``)."""
    from .grid import grid_workspace
    from .model import load_model
    from .tracing import trace_workspace
    model = load_model(path)
    t = time.perf_counter()
    ref = grid_workspace(model, n=grid_n, bbox="tight")
    ref_sec = time.perf_counter() - t
    rows = []
    for method, solver in runs:
        t = time.perf_counter()
        ws = trace_workspace(model, method=method, solver=solver, **(trace_options or {}))
        rows.append(_compare(model, ws, ref, time.perf_counter() - t))
        if fig_dir is not None and method == "chord" and solver == "lfopc":
            ws.save_plot(Path(fig_dir) / f"{Path(path).stem}.png")
    grid = {"area": ref.area, "components": ref.n_components, "voids": ref.n_voids, "n": grid_n,
            "seconds": ref_sec}
    return rows, grid


def _model_entry(path, grid_n, classes, fig_dir, trace_options=None):
    """Everything the report says of one model (run in a worker process)."""
    rows, grid = model_rows(path, grid_n, fig_dir=fig_dir, trace_options=trace_options)
    return rows, grid, (class_rows(path, grid_n, fig_dir=fig_dir, trace_options=trace_options) if classes else [])


def previous_seconds(out) -> dict:
    """Model -> seconds of the previous report in ``out`` (``report.json``; {} when there is none),
    read under the limits of :func:`casws.fileio.load_json`.

    Raises
    ------
    ModelError
        ``<out>/report.json: <key path>: <what is wrong>`` for a file that is not a report.
    """
    path = Path(out) / "report.json"
    if not path.exists():
        return {}
    doc = load_json(path)
    src = str(path)
    if not isinstance(doc, list):
        raise ModelError(src, "(top level)", "must be a list of models (a casws report)")
    prev = {}
    for i, m in enumerate(doc):
        try:
            prev[m["model"]] = float(m["grid"]["seconds"] + sum(r["seconds"] for r in m["runs"])
                                     + sum(r["seconds"] for r in m.get("classes", [])))
        except (KeyError, TypeError, ValueError, AttributeError):
            raise ModelError(src, f"[{i}]", "not a model of a casws report (model, grid.seconds, runs[].seconds)"
                             ) from None
    return prev


def _cost_order(paths, prev):
    """Indices of ``paths``, the costliest models first, so that no worker is left with a long
    model at the end while the others are idle: by the seconds ``prev`` of the previous report
    where it has the model, else models with a leg at the working point (redundancy,
    chapter 5: the longest traces) first."""
    from .model import load_model

    def cost(k):
        stem = Path(paths[k]).stem
        if stem in prev:
            return (0, -prev[stem])
        m = load_model(paths[k])
        return (1, 0.0 if m.has_w and any(math.hypot(*leg.platform_xy) <= 1e-12 for leg in m.legs) else 1.0)
    return sorted(range(len(paths)), key=cost)


def _entries(paths, grid_n, classes, fig_dir, workers, prev, trace_options=None, cancel=None):
    """Yield ``(index, (rows, grid, classes))`` per model as they finish, on ``workers``
    local processes (1: in this process).  Models are independent, so they run in parallel.
    Once ``cancel`` is set, the models not started are left out."""
    if workers <= 1 or len(paths) <= 1:
        for k, path in enumerate(paths):
            if cancel is not None and cancel.is_set():
                return
            yield k, _model_entry(path, grid_n, classes, fig_dir, trace_options)
        return
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from .interrupt import ignore_interrupts
    order = _cost_order(paths, prev)
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=ignore_interrupts) as pool:
        futs = {pool.submit(_model_entry, paths[k], grid_n, classes, fig_dir, trace_options): k for k in order}
        pending = set(futs)
        while pending:
            finished, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            for fut in finished:
                if not fut.cancelled():
                    yield futs[fut], fut.result()
            if cancel is not None and cancel.is_set():
                for fut in pending:
                    fut.cancel()              # not started: left out; running traces stop by the flag


def _parser():
    ap = ArgumentParser(prog="python -m casws.report", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="report", metavar="DIR", help="output folder (default ./report)")
    ap.add_argument("--models", nargs="*", metavar="STEM", help="model file stems (default: all in models/)")
    ap.add_argument("--grid", type=int, default=300, metavar="N", help="grid nodes per axis of the reference")
    ap.add_argument("--no-classes", action="store_true",
                    help="leave out the constant, inclusive, total and dextrous workspaces")
    ap.add_argument("--workers", type=int, default=None, metavar="N",
                    help="models traced in parallel on N local processes (default: the number of CPUs)")
    ap.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                    help="stop each trace after SECONDS of wall time (its row then says it is incomplete)")
    return ap


def main(argv=None) -> int:
    """Command-line entry point; 0 when written, 2 on bad input, 130 / 143 when interrupted
    (``report.incomplete.md`` and ``.json`` then hold the models finished)."""
    with one_line_warnings():
        args = _parser().parse_args(argv)
        if args.workers is not None and args.workers < 1:
            return cli_error(f"--workers: must be a positive integer, got {args.workers}")
        from .interrupt import Interrupt, shared_flag
        from .model import load_model, planar, planar_model_files
        from .trace import check_time_limit
        stems = args.models or [p.stem for p in planar_model_files(ROOT / "models")]
        out = Path(args.out)
        paths = [ROOT / "models" / f"{stem}.yaml" if not stem.endswith(".yaml") else Path(stem) for stem in stems]
        try:                     # bad input before any work, one line
            check_time_limit(args.time_limit)
            for path in paths:
                planar(load_model(path))
            prev = previous_seconds(out)
        except (ModelError, ValueError) as exc:
            return cli_error(exc)
        out.mkdir(parents=True, exist_ok=True)
        workers = args.workers or min(os.cpu_count() or 1, len(paths))
        t0 = time.perf_counter()
        done = {}
        with Interrupt() as stop, shared_flag(stop.flag if workers > 1 else None) as flag:
            opts = {"cancel": flag or stop.flag, **({} if args.time_limit is None else {"time_limit": args.time_limit})}
            for k, entry in _entries(paths, args.grid, not args.no_classes, out, workers, prev, opts, flag or stop.flag):
                done[k] = entry
                print(f"[{len(done)}/{len(stems)}] {stems[k]} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr,
                      flush=True)
        md = _write_report(out, stems, paths, done, args.grid, stopped=stop.status is not None)
        print(f"wrote {md} ({len(done)} of {len(stems)} models, {time.perf_counter() - t0:.0f} s)")
        return 0 if stop.status is None else stop.status


def _write_report(out, stems, paths, done, grid_n, stopped=False) -> Path:
    """report.md and report.json of the models in ``done``; ``report.incomplete.*`` when ``stopped``
    (interrupted: some models missing, some traces stopped).  Returns the .md path."""
    lines = ["# casws report" + (" (INCOMPLETE: interrupted)" if stopped else ""), "",
             f"Every model traced by the chord and the modified ray method with LFOPC and IPOPT, against "
             f"the grid reference ({grid_n} x {grid_n}, exact membership). Area difference relative "
             "to the grid's; Hausdorff distances traced->grid and grid->traced relative to the diameter.", ""]
    if stopped:
        missing = [stem for k, stem in enumerate(stems) if k not in done]
        lines += [f"Interrupted: {len(done)} of {len(stems)} models; not run: {', '.join(missing) or 'none'}.", ""]
    doc = []
    for k, (stem, path) in enumerate(zip(stems, paths)):
        if k not in done:
            continue
        rows, grid, classes = done[k]
        doc.append({"model": stem, "grid": grid, "runs": rows, "classes": classes})
        lines += [f"## {stem}", "", f"![{stem}]({Path(path).stem}.png)", "",
                  f"Grid: area {grid['area']:.6g}, {grid['components']} components, {grid['voids']} voids "
                  f"({grid['seconds']:.2f} s).", "",
                  "| method | solver | area | diff | comp. | voids | bif. | P-I | sub-problems | failed "
                  "| seconds | H tr->grid | H grid->tr | complete |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            d = max(r["diameter"], 1e-300)
            lines.append(f"| {r['method']} | {r['solver']} | {r['area']:.6g} | {r['area_diff_rel']:+.2e} | "
                         f"{r['components']} | {r['voids']} | {r['bifurcation_points']} | {r['pi_points']} | "
                         f"{r['subproblems']} | {r['failed']} | {r['seconds']:.2f} | "
                         f"{r['hausdorff_traced_to_grid'] / d:.2e} | {r['hausdorff_grid_to_traced'] / d:.2e} | "
                         f"{'yes' if r['complete'] else 'NO: ' + '; '.join(r['missing'])[:120]} |")
        lines.append("")
        lines += _class_lines(classes)
    name = "report.incomplete" if stopped else "report"
    write_text(out / f"{name}.md", "\n".join(lines) + "\n")
    write_json(out / f"{name}.json", doc)
    return out / f"{name}.md"


def _class_lines(classes) -> list:
    """The report.md lines of the workspace classes of one model."""
    if not classes:
        return []
    out = ["Workspace classes (chord method, LFOPC; grid of the same class as the reference):", "",
           "| class | area | grid area | diff | comp. | voids | sub-problems | seconds | H tr->grid "
           "| H grid->tr | complete |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in classes:
        if r["area"] == 0 and r["grid_area"] == 0:
            why = f"empty: {r['empty']}" if r["empty"] else "empty (grid and trace)"
            out.append(f"| {r['title']} | 0 | 0 | | 0 | 0 | 0 | {r['seconds']:.2f} | | | "
                       f"{'yes' if r['complete'] else 'NO'}, {why} |")
            continue
        d = max(r["diameter"], 1e-300)
        out.append(f"| {r['title']} | {r['area']:.6g} | {r['grid_area']:.6g} | {r['area_diff_rel']:+.2e} | "
                   f"{r['components']} | {r['voids']} | {r['subproblems']} | {r['seconds']:.2f} | "
                   f"{r['hausdorff_traced_to_grid'] / d:.2e} | {r['hausdorff_grid_to_traced'] / d:.2e} | "
                   f"{'yes' if r['complete'] else 'NO: ' + '; '.join(r['missing'])[:120]} |")
    out.append("")
    out += [f"![{r['title']}]({r['figure']})" for r in classes if r.get("figure")]
    return out + [""]


if __name__ == "__main__":
    sys.exit(main())
