"""Design optimization on exact workspace-area gradients (thesis chapter 6).

The two problems chapter 6 names: the maximization of the workspace, and the geometry of a
manipulator for a prescribed workspace.  ``python -m casws.optimize`` (:mod:`.cli`) or
:func:`run`.

Modules, one role each:

==============  ==============================================================
``spec``        the parameters with bounds, the constraints and the objective
``region``      prescribed regions (disc, rectangle, polygon) from YAML files
``evaluate``    one workspace evaluation: trace, area, exact gradient, record
``outer``       area maximization: LFOPC (or IPOPT) on the traced areas
``contain``     the prescribed-workspace NLP over theta and the orientations
``output``      ``optimize.json`` (casws.optimize/1), ``optimized.yaml``, ``optimize.png``
``cli``         the command line
==============  ==============================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..workspaces import check_spec

__all__ = ["OptimizeError", "Optimization", "run"]


class OptimizeError(ValueError):
    """Bad input that is not about the model file, or a start that cannot be evaluated."""


@dataclass
class Optimization:
    """The outcome of :func:`run`: the document written, the result, the files."""

    document: dict
    result: object
    files: list = field(default_factory=list)

    @property
    def success(self) -> bool:
        return bool(self.document["success"])

    def summary(self) -> str:
        d = self.document
        lines = [f"model: {d['model']}   problem: {d['problem']}   objective: {d['objective']['text']}   "
                 f"status: {d['status']}", d["message"]]
        if d["problem"] == "area":
            lines.append(f"area: {d['area_start']:.6g} -> {d['area']:.6g} "
                         f"({100 * (d['area'] / d['area_start'] - 1):+.2f}%), {d['evaluations']} workspace "
                         f"evaluations ({d['failed_evaluations']} failed)")
        else:
            v = d["verification"]
            lines.append(f"objective: {d['objective_start']:.6g} -> {d['objective_value']:.6g}; "
                         f"{v.get('inside', 0)} of {v.get('test_points', 0)} test points inside, smallest margin "
                         f"{v.get('smallest_margin', float('nan')):.3g} ({v.get('smallest_margin_constraint')})")
        lines.append("optimum: " + ", ".join(f"{k} = {t:.6g}" for k, t in d["optimum"].items()))
        if self.files:
            lines.append("wrote " + ", ".join(str(f) for f in self.files))
        return "\n".join(lines)


def run(model, vary, objective=None, constraints=(), contain=None, workspace="maximal", phi=None, phi_range=None,
        solver="lfopc", method="chord", trace_solver="lfopc", max_evaluations=150, out=None,
        progress=False) -> Optimization:
    """Run a design optimization and write its files.

    Parameters
    ----------
    model : str or path
    vary : sequence of str
        ``KEY=LO:HI``.
    objective : str, optional
        ``area`` (default without ``contain``), ``stroke`` (default with it) or an expression.
    constraints : sequence of str
        ``EXPR <= VALUE`` / ``EXPR >= VALUE``.
    contain : str or path, optional
        A region file: the prescribed-workspace problem.
    workspace, phi, phi_range
        The workspace class (radians).
    solver : {"lfopc", "ipopt"}
        The optimizer of the design problem.
    method, trace_solver
        Of the traces.
    max_evaluations : int
        Area maximization: workspace evaluations at most.
    out : str or path, optional
        Write ``optimize.json``, ``optimized.yaml`` and ``optimize.png`` there.
    progress : bool or callable

    Raises
    ------
    ModelError
        Bad model, key, bound, constraint, objective or region.
    OptimizeError
        Other bad input, or a starting design that cannot be evaluated.
    """
    from .evaluate import Evaluator
    from .spec import build_spec
    workspace, phi, phi_range, objective = _check(workspace, phi, phi_range, solver, objective, contain)
    region = None
    if contain:
        from .region import load_region
        region = load_region(contain)
    spec = build_spec(model, vary, objective, constraints)
    say = _say(progress)
    cls = {"workspace": workspace, "phi": phi, "phi_range": None if phi_range is None else list(phi_range)}
    options = {**cls, "solver": solver, "method": method, "trace_solver": trace_solver}
    evaluator = Evaluator(spec, method, trace_solver, workspace, phi, phi_range, progress=say)
    if region is None:
        doc, result, plots = _maximize(spec, evaluator, solver, max_evaluations, options)
    else:
        doc, result, plots = _contain(spec, evaluator, region, (workspace, phi, phi_range), solver, method,
                                      trace_solver, say, options)
    opt = Optimization(doc, result)
    if out is not None:
        opt.files = _write(Path(out), spec, doc, result, plots, region)
    return opt


def _check(workspace, phi, phi_range, solver, objective, contain):
    """The checked workspace class and the objective of :func:`run`.

    Returns
    -------
    workspace, phi, phi_range, objective
        The class (:func:`casws.workspaces.check_spec`) and the objective (``stroke`` with
        ``contain``, ``area`` without, when not given).

    Raises
    ------
    OptimizeError
        A bad class, solver, or objective for the problem.
    """
    try:
        workspace, phi, phi_range = check_spec(workspace, phi, phi_range)
    except ValueError as exc:
        raise OptimizeError(str(exc)) from None
    if solver not in ("lfopc", "ipopt"):
        raise OptimizeError(f"--solver: must be lfopc or ipopt, got {solver!r}")
    objective = objective or ("stroke" if contain else "area")
    if contain and objective == "area":
        raise OptimizeError("--objective area with --contain: give stroke or an expression to minimize")
    if not contain and objective != "area":
        raise OptimizeError(f"--objective {objective}: without --contain only area is supported")
    return workspace, phi, phi_range, objective


def _say(progress):
    """The progress callback of :func:`run`: ``progress`` itself, lines to stderr, or nothing."""
    import sys
    if callable(progress):
        return progress
    return (lambda line: print(line, file=sys.stderr, flush=True)) if progress else (lambda line: None)


def _maximize(spec, evaluator, solver, max_evaluations, options):
    """Area maximization (:func:`.outer.maximize_area`).

    Returns
    -------
    doc : dict
        The ``optimize.json`` document.
    result : casws.optimize.outer.OuterResult
    plots : tuple
        ``(start workspace, best workspace, [(evaluation, area), ...])`` for ``optimize.png``.
    """
    from . import output
    from .outer import maximize_area
    options["max_evaluations"] = max_evaluations
    try:
        result = maximize_area(spec, evaluator, solver=solver, max_evaluations=max_evaluations)
    except RuntimeError as exc:
        raise OptimizeError(str(exc)) from None
    doc = output.document(spec, "area", result, evaluator.history, options)
    history = [(e.index, e.area) for e in evaluator.history if e.ok]
    return doc, result, (result.start.workspace, result.best.workspace, history)


def _contain(spec, evaluator, region, cls, solver, method, trace_solver, say, options):
    """The prescribed-workspace problem (:func:`.contain.contain`) for the class ``cls``
    ``(workspace, phi, phi_range)``; returns ``(doc, result, plots)`` as :func:`_maximize`, with a
    :class:`.contain.ContainResult` and the history ``[(round, objective), ...]``."""
    from . import output
    from .contain import contain as solve_contain
    options["region"] = region.to_dict()
    result = solve_contain(spec, region, *cls, solver=solver, progress=say,
                           trace_method=method, trace_solver=trace_solver)
    doc = output.document(spec, "contain", result, [], options)
    start_ws = evaluator(spec.design.theta).workspace
    best_ws = evaluator(result.theta).workspace
    history = [(r["round"], r["objective"]) for r in result.rounds]
    return doc, result, (start_ws, best_ws, history)


def _write(out: Path, spec, doc, result, plots, region) -> list:
    """Write ``optimize.json``, ``optimized.yaml`` and ``optimize.png`` into ``out``; the files."""
    from . import output
    header = (f"optimized by python -m casws.optimize from {spec.design.source}: {doc['status']}\n"
              f"objective {doc['objective']['text']}; parameters {', '.join(spec.keys)}")
    yaml_text = spec.design.yaml_text(result.theta, name_suffix="-optimized", header=header)
    return output.save(out, doc, yaml_text, *plots, region)
