"""The designs of a design sweep and their results (:func:`casws.sweep.run_sweep`).

:class:`Sweep` holds one row and one ``casws.result/1`` document per design and writes
``sweep.csv``, the ``casws.sweep/1`` document ``sweep.json``, the designs' files and the figure
``sweep.png`` (Figures 3-3 to 3-6).  Its names are imported from :mod:`casws.sweep` too.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

from .fileio import save_figure, write_json, write_text

__all__ = ["SCHEMA", "Sweep"]

SCHEMA = "casws.sweep/1"


@dataclass
class Sweep:
    """The designs of a sweep and their results.

    Attributes
    ----------
    model, source, method, solver, workspace : str
    varies : list of Vary
    rows : list of dict
        One per design, in product order (the first key varies slowest):
        ``design``, the varied values by key, ``area``, ``components``,
        ``voids``, ``complete``, ``seconds``, ``subproblems``, ``failures``,
        ``error`` (empty when the design completed).
    results : list of dict or None
        The ``casws.result/1`` document of each design (None when it failed
        before a result existed).
    stopped : str or None
        ``"interrupted"`` when the sweep was stopped (``run_sweep(cancel=...)``).
    options : dict
        ``phi``, ``phi_range`` and the trace options forwarded.
    """

    model: str
    source: str
    method: str
    solver: str
    workspace: str
    varies: list
    rows: list = field(default_factory=list)
    results: list = field(default_factory=list)
    options: dict = field(default_factory=dict)
    stopped: str | None = None

    @property
    def complete(self) -> bool:
        """True when every design completed."""
        return all(r["complete"] for r in self.rows)

    @property
    def n_failed(self) -> int:
        return sum(1 for r in self.rows if not r["complete"])

    @property
    def columns(self) -> list:
        return ["design"] + [v.key for v in self.varies] + ["area", "components", "voids", "complete", "seconds",
                                                             "subproblems", "failures", "error"]

    def csv_text(self) -> str:
        """The ``sweep.csv`` table (numbers with 10 significant digits; empty cells where a design failed)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for r in self.rows:
            cells = []
            for c in self.columns:
                v = r[c]
                cells.append("" if v is None else str(v).lower() if isinstance(v, bool)
                             else f"{v:.10g}" if isinstance(v, float) else v)
            w.writerow(cells)
        return buf.getvalue()

    def to_dict(self) -> dict:
        """The ``casws.sweep/1`` document (the designs' results are in their own files)."""
        return {"schema": SCHEMA, "model": self.model, "source": self.source, "method": self.method,
                "solver": self.solver, "workspace": self.workspace, "complete": self.complete,
                **({} if self.stopped is None else {"stopped": self.stopped}),
                "options": self.options,
                "vary": [{"key": v.key, "path": list(v.path), "nominal": v.nominal, "values": list(v.values),
                          "labels": list(v.labels)} for v in self.varies],
                "designs": self.rows}

    def save(self, out) -> list:
        """Write ``sweep.csv``, ``sweep.json``, ``designs/design_NNN[.incomplete].json`` and
        (for one or two varied keys) ``sweep.png`` into ``out``; return the paths written."""
        out = Path(out)
        (out / "designs").mkdir(parents=True, exist_ok=True)
        written = []
        for row, res in zip(self.rows, self.results):
            row["result"] = None
            if res is not None:
                # A result that is not complete must never look complete.
                name = f"design_{row['design']:03d}" + ("" if row["complete"] else ".incomplete") + ".json"
                write_json(out / "designs" / name, res)
                row["result"] = f"designs/{name}"
        write_text(out / "sweep.csv", self.csv_text())
        written.append(out / "sweep.csv")
        doc = self.to_dict()
        doc["figure"] = "sweep.png" if len(self.varies) <= 2 else None
        write_json(out / "sweep.json", doc)
        written.append(out / "sweep.json")
        if len(self.varies) <= 2:
            self.save_figure(out / "sweep.png")
            written.append(out / "sweep.png")
        return written

    def save_figure(self, path) -> None:
        """The figure of Figures 3-3 to 3-6: one varied key a row of panels; two a grid whose columns are
        the first key's values left to right and whose rows the second key's, the first value at the bottom.
        Each panel is the design's workspace (radiating point +) titled with its varied values."""
        if not 1 <= len(self.varies) <= 2:
            raise ValueError(f"a sweep figure needs one or two varied keys, not {len(self.varies)}")
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from .result import Workspace
        nc = len(self.varies[0].values)
        nr = len(self.varies[1].values) if len(self.varies) == 2 else 1
        fig, axes = plt.subplots(nr, nc, figsize=_panel_size(self.results, nc, nr), squeeze=False,
                                 sharex=True, sharey=True)
        for row, res in zip(self.rows, self.results):
            i, j = divmod(row["design"], nr)       # product order: the first key varies slowest
            ax = axes[nr - 1 - j][i]
            title = "\n".join(describe(v.key, lab, row[v.key], 4) for v, lab in zip(self.varies, row["labels"]))
            if res is not None:
                Workspace.from_dict(res).plot(ax, labels=False)
                title += f"\narea {row['area']:.4g}" + ("" if row["complete"] else " INCOMPLETE")
            else:
                ax.text(0.5, 0.5, "FAILED\n" + _wrap(row["error"], 30), transform=ax.transAxes,
                        ha="center", va="center", fontsize=7, color="#a50f15")
            ax.set_title(title, fontsize=8)
            ax.tick_params(labelsize=6)
        axes_text = f"{self.varies[0].key} left to right"
        if nr > 1:
            axes_text += f", {self.varies[1].key} bottom to top"
        fig.suptitle(f"{self.model} ({self.workspace}, {self.method}/{self.solver})\n{axes_text}; "
                     "+ radiating point", fontsize=9)
        fig.tight_layout()
        try:
            save_figure(fig, path, dpi=110)
        finally:
            plt.close(fig)


def _panel_size(results, nc, nr, height=3.0):
    """Figure size whose panels have about the aspect ratio of the designs' common extent (equal axes)."""
    import numpy as np
    pts = [(p["x"], p["y"]) for res in results if res for lp in res["loops"] for p in lp["points"]]
    pts += [tuple(b) for res in results if res for b in res.get("base", {}).values()]
    ratio = 1.0
    if len(pts) >= 2:
        span = np.ptp(np.asarray(pts, float), axis=0)
        if span[1] > 0:
            ratio = float(np.clip(span[0] / span[1], 0.5, 2.5))
    return (height * ratio * nc + 0.3, height * nr + 0.8)


def describe(key, label, value, digits) -> str:
    """``l1.max = 2.438 (-25%)``; an absolute value without its label."""
    text = f"{key} = {value:.{digits}g}"
    return text if label.startswith("=") else f"{text} ({label})"


def _wrap(text, width):
    import textwrap
    return "\n".join(textwrap.wrap(str(text), width)[:6])
