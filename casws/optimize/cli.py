"""``python -m casws.optimize``: design optimization on exact workspace-area gradients.

Area maximization::

    python -m casws.optimize MODEL.yaml --vary KEY=LO:HI [--vary ...] --objective area
        [--constraint "EXPR <= VALUE" ...] [--workspace CLASS --phi PHI --phi-range MIN MAX]
        [--solver lfopc|ipopt] --out DIR

The geometry for a prescribed workspace::

    python -m casws.optimize MODEL.yaml --vary KEY=LO:HI ... --contain REGION.yaml
        [--objective stroke|EXPR] [--constraint ...] [--workspace ...] [--solver ...] --out DIR

A thin layer over :func:`casws.optimize.run`.
"""

from __future__ import annotations

import sys

from ..errors import ArgumentParser, ModelError, cli_error, one_line_warnings, protect_negative_values
from ..workspaces import CLASS_OPTIONS, add_class_arguments, class_arguments

__all__ = ["main"]


def _parser():
    ap = ArgumentParser(prog="python -m casws.optimize",
                        description="Optimize a manipulator's design on exact workspace-area gradients: maximize the "
                                    "workspace area, or find the design of least stroke whose workspace contains a "
                                    "prescribed region.")
    ap.add_argument("model", help="model YAML file (the starting design)")
    ap.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI", required=True,
                    help="a design parameter and its bounds, in the value syntax of casws.sweep: l1.max=-25%%:+25%%, "
                         "base.E.x==1.5:=2.5; repeat for more")
    ap.add_argument("--objective", default=None, metavar="area|stroke|EXPR",
                    help="area (maximized; the default), stroke (sum of max - min over the legs, minimized) or an "
                         "expression over the parameters (minimized); with --contain the default is stroke")
    ap.add_argument("--constraint", action="append", default=[], metavar="\"EXPR <= VALUE\"",
                    help="an inequality over the parameters (EXPR <= VALUE or EXPR >= VALUE); repeat for more")
    ap.add_argument("--contain", default=None, metavar="REGION.yaml",
                    help="a region (disc, rectangle or polygon) the workspace class must contain")
    add_class_arguments(ap)
    ap.add_argument("--solver", choices=("lfopc", "ipopt"), default="lfopc",
                    help="the optimizer of the design problem (default lfopc; ipopt to cross-check)")
    ap.add_argument("--method", choices=("chord", "ray"), default="chord", help="tracing method (default chord)")
    ap.add_argument("--trace-solver", choices=("lfopc", "ipopt"), default="lfopc",
                    help="NLP backend of the traces (default lfopc)")
    ap.add_argument("--max-evaluations", type=int, default=150, metavar="N",
                    help="workspace evaluations (traces) at most, for area maximization (default 150)")
    ap.add_argument("--out", default="optimize", metavar="DIR", help="output folder (default ./optimize)")
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr and no summary")
    return ap


def main(argv=None) -> int:
    """Command-line entry point; 0 converged (and verified), 1 not, 2 bad input."""
    with one_line_warnings():
        return _main(argv)


def _main(argv=None) -> int:
    from . import OptimizeError, run
    argv = sys.argv[1:] if argv is None else argv
    args = _parser().parse_args(protect_negative_values(argv, CLASS_OPTIONS))
    try:
        workspace, phi, phi_range = class_arguments(args)
    except ValueError as exc:
        return cli_error(exc)
    if args.max_evaluations < 2:
        return cli_error(f"--max-evaluations: must be at least 2, got {args.max_evaluations}")
    try:
        out = run(args.model, args.vary, objective=args.objective, constraints=args.constraint,
                  contain=args.contain, workspace=workspace, phi=phi, phi_range=phi_range, solver=args.solver,
                  method=args.method, trace_solver=args.trace_solver, max_evaluations=args.max_evaluations,
                  out=args.out, progress=not args.quiet)
    except (ModelError, OptimizeError) as exc:
        return cli_error(exc)
    if not args.quiet:
        print(out.summary())
    return 0 if out.success else 1
