"""``python -m casws.trace``: trace a workspace, write the JSON result and the plot.

A thin layer over :func:`casws.tracing.trace_workspace` (and, for
``--method grid``, :func:`casws.grid.grid_workspace`).  ``--workspace``
chooses the class (:mod:`casws.workspaces`); ``--phi`` and ``--phi-range``
take radians, or degrees with a trailing ``deg``, as the model files.  A spatial
model is traced one plane at a time: ``--z Z [--orientation R P Y]`` (a slice) or
``--position X Y Z [--yaw YAW]`` (an orientation workspace), :mod:`casws.spatial.options`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings, protect_negative_values
from .interrupt import Interrupt

DEFAULT_MODEL = Path(__file__).resolve().parent.parent / "models" / "haug_standard.yaml"


def _parser():
    from .workspaces import add_class_arguments
    from .spatial.options import add_plane_arguments
    ap = ArgumentParser(prog="python -m casws.trace",
                                 description="Trace the complete workspace (maximal, constant, inclusive, total or "
                                             "dextrous) of a planar parallel manipulator, or a slice or an "
                                             "orientation workspace of a spatial one.")
    ap.add_argument("model", nargs="?", default=None,
                    help="model YAML file (default: models/haug_standard.yaml)")
    ap.add_argument("--method", choices=("chord", "ray", "grid"), default="chord",
                    help="tracing method (default chord); grid: the discretization method (1.3.1) with exact "
                         "membership, the independent reference")
    ap.add_argument("--grid", type=int, default=300, metavar="N",
                    help="grid nodes per axis for --method grid (default 300)")
    ap.add_argument("--solver", choices=("lfopc", "ipopt"), default="lfopc", help="NLP backend (default lfopc)")
    ap.add_argument("--chord-length", type=float, default=None, metavar="L",
                    help="chord length of problem (b) (default: mean actuator range / 20)")
    ap.add_argument("--resolution", type=float, default=None, metavar="R",
                    help="the classification's finest cell as a fraction of the workspace's box diagonal "
                         "(default 1.5e-3): every component and void wider than 6 cells is traced")
    ap.add_argument("--out", default="workspace.json", metavar="result.json", help="JSON result (default workspace.json)")
    ap.add_argument("--plot", default="workspace.png", metavar="figure.png", help="figure (default workspace.png)")
    ap.add_argument("--export", action="append", default=[], metavar="FILE",
                    help="also export the result to FILE, by its extension: .csv (one row per boundary point), "
                         ".geojson (a Polygon per component, voids as holes), .svg or .pdf (the figure), .dxf "
                         "(polylines on layers outer and void; needs ezdxf); repeatable")
    add_class_arguments(ap)
    add_plane_arguments(ap)
    ap.add_argument("--gradient", metavar="KEY[,KEY...]", default=None,
                    help="also compute the exact area gradient dA/dKEY for these design parameters (keys of "
                         "casws.sweep: l1.max, xi1.min, phi.max, base.E.x, triangle.r1, ...), written to the JSON "
                         "as \"gradient\"; chord and ray methods")
    ap.add_argument("--singular-loci", action="store_true",
                    help="also compute the curves kappa = 0 (Type II singularities) inside the constant-orientation "
                         "workspace of the constraints other than kappa.min, written as \"singular_loci\" and "
                         "drawn in the figure (the constant class; any class without an orientation coordinate)")
    ap.add_argument("--largest-disc", nargs=2, metavar=("X", "Y"), default=None,
                    help="also compute the largest disc centred at (X, Y) inside the workspace, every constraint "
                         "included, written as \"largest_disc\" and drawn; chord and ray methods")
    ap.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                    help="stop the trace after SECONDS of wall time and write what was traced to "
                         "<out>.incomplete.json (exit status 1); chord and ray methods")
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr and no summary")
    return ap


def check_time_limit(seconds) -> None:
    """Raise ValueError unless ``seconds`` (``--time-limit``) is None or a positive finite number."""
    if seconds is not None and not 0 < seconds < float("inf"):
        raise ValueError(f"--time-limit: must be a positive number of seconds, got {seconds}")


def main(argv=None) -> int:
    """Command-line entry point; returns the exit status (0 complete, 1 incomplete, 2 bad input)."""
    from .plot_process import PlotProcess
    # the plotting process first, before numpy and the tracer are imported here: it loads
    # matplotlib meanwhile (a run with bad options ends it at once)
    with one_line_warnings(), PlotProcess() as plotter:
        return _main(argv, plotter)


def _main(argv, plotter) -> int:
    from .spatial.options import PLANE_OPTIONS
    from .workspaces import CLASS_OPTIONS
    argv = sys.argv[1:] if argv is None else argv
    args = _parser().parse_args(protect_negative_values(argv, {**CLASS_OPTIONS, **PLANE_OPTIONS, "--largest-disc": 2}))
    error = _argument_error(args)
    if error:
        return cli_error(error)
    return _run(args, plotter)


def _argument_error(args) -> str:
    """What is wrong with the options that need no model (a message), or ``""``."""
    from .spatial.options import plane_arguments
    from .workspaces import class_arguments
    if args.chord_length is not None and not args.chord_length > 0:
        return f"--chord-length: must be a positive number, got {args.chord_length}"
    if args.resolution is not None and not 1e-5 <= args.resolution <= 0.1:
        return f"--resolution: must be in [1e-5, 0.1], got {args.resolution}"
    try:
        class_arguments(args)
        check_time_limit(args.time_limit)
        args.plane = plane_arguments(args)
    except ValueError as exc:
        return str(exc)
    if args.time_limit is not None and args.method == "grid":
        return "--time-limit: for the chord and ray methods (the grid is not stopped part way)"
    if args.gradient is not None and args.method == "grid":
        return ("--gradient: needs a traced result (--method chord or ray); the grid's boundary points have no "
                "exact active constraints")
    if args.largest_disc is not None:
        if args.method == "grid":
            return "--largest-disc: needs a traced result (--method chord or ray), whose boundary starts its NLP"
        try:
            args.largest_disc = disc_centre(args.largest_disc)
        except ValueError as exc:
            return str(exc)
    return ""


def disc_centre(texts) -> tuple:
    """The centre (X, Y) of ``--largest-disc``: two finite numbers in the model's number syntax."""
    import math
    from .expr import ExprError, parse_number
    out = []
    for name, text in zip("XY", texts):
        try:
            v = parse_number(text)
        except ExprError as exc:
            raise ValueError(f"--largest-disc: {name} must be a number, got {text!r} ({exc})") from None
        if not math.isfinite(v):
            raise ValueError(f"--largest-disc: {name} must be a finite number, got {text!r}")
        out.append(v)
    return tuple(out)


def _extras_error(args, model, workspace, phi, phi_range) -> str:
    """What is wrong with --singular-loci and --largest-disc for this model and class, or ``""``: kappa
    undefined, a class with more than one orientation, or a centre outside the workspace."""
    if args.singular_loci:
        from .manipulator import can_be_singular
        if not can_be_singular(len(model.legs), model.has_w):
            return (f"--singular-loci: {model.name}: kappa is not defined (three legs and an orientation "
                    f"coordinate, or two legs without); this model has {len(model.legs)} legs")
        if model.has_w and workspace != "constant":
            return "--singular-loci: the loci are curves of one orientation: use --workspace constant --phi PHI"
    if args.largest_disc is not None:
        from .membership import Membership
        from .workspaces import inclusive_model
        x, y = args.largest_disc
        m = inclusive_model(model, phi_range) if workspace == "inclusive" else None
        mem = Membership(m, "maximal") if m is not None else Membership(model, workspace, phi, phi_range)
        if not mem.member([x], [y])[0]:
            return f"--largest-disc: the centre ({x:.6g}, {y:.6g}) is outside the {workspace} workspace"
    return ""


def _plane_error(args, model) -> str:
    """What is wrong with the plane options for this model (a message), or ``""``: plane options
    for a planar model; for a spatial one none, or options of planar models."""
    from .model import Manipulator
    if isinstance(model, Manipulator):
        if args.plane:
            return (f"{'--z' if 'z' in args.plane else '--position'}: slices and orientation workspaces are for "
                    f"spatial models (three coordinates per joint); {model.name} is planar")
        return ""
    if not args.plane:
        return (f"{model.name} is a spatial model, traced one plane at a time: give --z Z [--orientation R P Y] (a "
                "slice) or --position X Y Z [--yaw YAW] (an orientation workspace)")
    planar_only = [name for name, given in (("--workspace", args.workspace != "maximal"), ("--phi", args.phi),
                                            ("--phi-range", args.phi_range), ("--gradient", args.gradient),
                                            ("--singular-loci", args.singular_loci),
                                            ("--largest-disc", args.largest_disc),
                                            ("--method grid", args.method == "grid")) if given]
    if planar_only:
        return f"{planar_only[0]}: for planar models; {model.name} is spatial"
    return ""


def _run(args, plotter) -> int:
    """Load the model, trace, write; the exit status."""
    from .model import load_model
    from .workspaces import class_arguments
    from .tracing import TraceError, trace_workspace
    model_path = args.model or str(DEFAULT_MODEL)
    workspace, phi, phi_range = class_arguments(args)
    design = None
    try:
        exports = []
        if args.export:
            from .export import check_export_path
            exports = [check_export_path(p) for p in args.export]
        model = load_model(model_path)
        error = _plane_error(args, model)
        if error:
            return cli_error(f"{model_path}: {error}")
        if args.gradient is not None:
            from .design import Design
            design = Design.from_file(model_path, [k for k in args.gradient.split(",")])
            model = design.model
    except (ModelError, ValueError) as exc:
        return cli_error(exc)
    if args.method == "grid" and args.grid < 3:
        return cli_error(f"--grid: must be at least 3, got {args.grid}")
    error = _extras_error(args, model, workspace, phi, phi_range)
    if error:
        return cli_error(f"{model_path}: {error}")
    with Interrupt(quiet=args.quiet) as stop:
        try:
            if args.method == "grid":
                from .grid import grid_workspace
                ws = grid_workspace(model, n=args.grid, bbox="tight", workspace=workspace, phi=phi,
                                    phi_range=phi_range).to_workspace(model)
            else:
                extra = {} if args.time_limit is None else {"time_limit": args.time_limit}
                if args.resolution is not None:
                    extra["resolution"] = args.resolution
                extra.update(args.plane)
                ws = trace_workspace(model, method=args.method, solver=args.solver, workspace=workspace, phi=phi,
                                     phi_range=phi_range, chord_length=args.chord_length,
                                     progress=not args.quiet, cancel=stop.flag, **extra)
        except TraceError as exc:
            print(f"casws: trace failed: {exc}", file=sys.stderr)
            return stop.status or 1
        error = _extras(args, ws, model, workspace, phi, phi_range)
        if error:
            return cli_error(f"{model_path}: {error}")
        status = _write(args, ws, design, exports, plotter)
    return status if stop.status is None else stop.status      # 130 (SIGINT), 143 (SIGTERM)


def _extras(args, ws, model, workspace, phi, phi_range) -> str:
    """The singular loci and the largest disc of ``--singular-loci`` and ``--largest-disc`` added to the
    result; an error message, or ``""``.  The disc needs a complete trace (an incomplete one is
    written without it, and says so)."""
    if args.singular_loci:
        from .loci import singular_loci
        ws.singular_loci = singular_loci(model, workspace if model.has_w else "maximal", phi, phi_range)
    if args.largest_disc is not None:
        if not ws.complete:
            print("casws: no largest disc: the trace is incomplete", file=sys.stderr)
            return ""
        from .disc import DiscError
        try:
            d = ws.largest_disc(args.largest_disc, model=model)
        except DiscError as exc:
            return f"--largest-disc: {exc}"
        if not d["refined"]:
            print(f"casws: largest disc not refined: {d['message']}", file=sys.stderr)
    return ""


def _write(args, ws, design, exports, plotter=None) -> int:
    """Write the result (complete: --out, --plot, the exports; else the partial result), then say
    so; the status.  ``plotter``: a :class:`~casws.plot_process.PlotProcess` that draws the figure
    (else, or when it fails, it is drawn here).  The files come first: a reader of stdout that
    goes away (``| head``) stops the run at its next print."""
    if exports:
        from .export import export
    if design is not None and ws.complete:
        from .gradient import GradientError
        try:
            ws.gradient = ws.area_gradient(design)
        except GradientError as exc:
            return cli_error(f"--gradient: {exc}")
    if not ws.complete:
        # Never write a result that looks complete when it is not.
        partial = incomplete_name(args.out)
        ws.to_json(partial)
        written = [export(ws, incomplete_name(path)) for path in exports]
        if not args.quiet:
            print(ws.summary())
        if design is not None:
            print("casws: no area gradient: the trace is incomplete", file=sys.stderr)
        print("casws: incomplete trace, missing: " + "; ".join(ws.missing), file=sys.stderr)
        print(f"casws: partial result written to {partial} (complete: false)", file=sys.stderr)
        for path in written:
            print(f"casws: partial export written to {path}", file=sys.stderr)
        return 1
    drawing = plotter is not None and plotter.request(ws, args.plot)       # drawn while the JSON is written
    ws.to_json(args.out)
    if not (drawing and plotter.wait()):
        ws.save_plot(args.plot)
    for path in exports:
        export(ws, path)
    if not args.quiet:
        print(ws.summary())
        print(f"wrote {', '.join(map(str, [args.out, args.plot, *exports]))}")
    return 0


def incomplete_name(path) -> Path:
    """``dir/name.incomplete.ext`` for ``dir/name.ext``: where a file of an incomplete result goes."""
    path = Path(path)
    return path.with_name(f"{path.stem}.incomplete{path.suffix}")


if __name__ == "__main__":
    from .cli import exit_now, run
    exit_now(run(main))
