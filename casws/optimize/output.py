"""The files of an optimization: ``optimize.json`` (``casws.optimize/1``), ``optimized.yaml``, ``optimize.png``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..fileio import save_figure, write_json, write_text

__all__ = ["SCHEMA", "document", "save"]

SCHEMA = "casws.optimize/1"


def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def document(spec, problem, result, evaluations, options) -> dict:
    """The ``casws.optimize/1`` document.

    Parameters
    ----------
    spec : Spec
    problem : str
        ``area`` or ``contain``.
    result : OuterResult or ContainResult
    evaluations : list of Evaluation
        Every workspace evaluation of the run, in order (area maximization).
    options : dict
        The run's settings (workspace class, solvers, method, region, ...).
    """
    keys = spec.keys
    doc = {
        "schema": SCHEMA, "model": spec.design.model.name, "source": spec.design.source, "problem": problem,
        "objective": {"kind": spec.objective.kind, "text": spec.objective.text,
                      "sense": "maximize" if spec.objective.kind == "area" else "minimize"},
        "parameters": [{"key": p.key, "path": list(p.path), "kind": p.kind, "unit": p.unit,
                        "start": float(t), "lo": float(lo), "hi": float(hi), "labels": list(lab)}
                       for p, t, lo, hi, lab in zip(spec.design.params, spec.design.theta, spec.lo, spec.hi,
                                                    spec.labels)],
        "constraints": [{"text": c.name, "lo": _num(c.lo), "hi": _num(c.hi)} for c in spec.constraints],
        "validity": [c.name for c in spec.validity()],
        "options": options,
        "success": bool(result.success), "status": result.status, "message": result.message,
        "optimum": dict(zip(keys, map(float, result.theta))),
    }
    if problem == "area":
        doc.update({"area_start": _num(result.start.area), "area": _num(result.best.area),
                    "gradient": None if result.best.gradient is None else dict(zip(keys, map(float, result.best.gradient))),
                    "kkt": result.kkt, "feasibility": result.feasibility, "solver": result.solver,
                    "evaluations": len(evaluations),
                    "failed_evaluations": sum(1 for e in evaluations if not e.ok),
                    "iterations": [e.record(keys) for e in evaluations]})
    else:
        doc.update({"objective_start": _num(result.objective_start), "objective_value": _num(result.objective),
                    "verification": result.verification, "rounds": result.rounds})
    return doc


def save(out, doc, yaml_text, start_ws, best_ws, history_areas, region=None) -> list:
    """Write ``optimize.json``, ``optimized.yaml`` and ``optimize.png`` into ``out``; return the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "optimize.json", doc)                # atomically (casws.fileio)
    write_text(out / "optimized.yaml", yaml_text)
    figure(out / "optimize.png", doc, start_ws, best_ws, history_areas, region)
    return [out / "optimize.json", out / "optimized.yaml", out / "optimize.png"]


def figure(path, doc, start_ws, best_ws, history, region=None) -> None:
    """The initial and optimized workspaces overlaid; the convergence of the area (or the rounds)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 5))
    for ws, color, label in ((start_ws, "#969696", "start"), (best_ws, "#08519c", "optimized")):
        if ws is None:
            continue
        for k, lp in enumerate(ws.loops):
            xy = lp.xy
            if len(xy):
                xy = np.vstack([xy, xy[:1]]) if lp.closed else xy
                ax.plot(xy[:, 0], xy[:, 1], "-", color=color, lw=1.2 if label == "optimized" else 0.9,
                        label=f"{label} (area {ws.area:.4g})" if k == 0 else None)
    if region is not None:
        b = region.boundary(256)
        b = np.vstack([b, b[:1]])
        ax.fill(b[:, 0], b[:, 1], color="#fdae6b", alpha=0.6, label="region")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    ax.set_title(f"{doc['model']}: {doc['objective']['text']} ({doc['status']})", fontsize=9)
    if history:
        idx, val = zip(*history)
        bx.plot(idx, val, ".-", color="#08519c")
        bx.set_xlabel("workspace evaluation" if doc["problem"] == "area" else "NLP round")
        bx.set_ylabel("area" if doc["problem"] == "area" else doc["objective"]["text"])
    bx.set_title("convergence", fontsize=9)
    fig.tight_layout()
    try:
        save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)

