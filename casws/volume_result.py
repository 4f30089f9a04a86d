"""The volume of a spatial platform's constant-orientation workspace and its slices
(:func:`casws.volume.volume`): the ``casws.volume/1`` document and the figure ``volume.png``.

:class:`Volume` holds one row per slice (its z, area, completeness, components and voids)
and, for the traced ones, their ``casws.result/1`` documents; it writes ``volume.json``, the
slices' results in ``slices/`` and the figure: the stacked slices in 3-D beside the area
against z.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .fileio import save_figure, write_json

__all__ = ["SCHEMA", "Volume"]

SCHEMA = "casws.volume/1"


@dataclass
class Volume:
    """The volume of the constant-orientation workspace between two heights.

    Attributes
    ----------
    model, source, method, solver : str
    orientation : (roll, pitch, yaw)
        R of the constant-orientation workspace, radians.
    z_range : (zmin, zmax)
        The heights that hold the workspace, clipped to ``requested``.
    requested : (zmin, zmax) or None
        ``--z-range`` (None: the legs' reach).
    intervals : list of (z0, z1)
        The parts of ``z_range`` where the slices have members (between them none).
    volume, error : float
        Simpson's rule over the slices, and the estimated error: the sum over the panels of
        the difference between Simpson's and the trapezoidal rule on the same slices.
    tolerance : float
        The relative error asked for.
    slices : list of dict
        Per slice in z order: ``z``, ``area``, ``complete``, ``components``, ``voids``,
        ``traced`` (False at an end of an interval where the workspace ends: area 0 there,
        the slice beyond certified empty), ``seconds``, ``subproblems``, ``error`` ("" when
        complete), ``result`` (its file, once saved).
    results : dict
        z -> the ``casws.result/1`` document of each traced slice.
    stopped : str or None
        ``"interrupted"``, or why the refinement stopped before the tolerance was met.
    """

    model: str
    source: str
    method: str
    solver: str
    orientation: tuple
    z_range: tuple
    requested: tuple | None
    tolerance: float
    intervals: list = field(default_factory=list)
    volume: float = 0.0
    error: float = 0.0
    slices: list = field(default_factory=list)
    results: dict = field(default_factory=dict)
    seconds: float = 0.0
    workers: int = 1
    stopped: str | None = None
    options: dict = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """Every slice complete, the refinement not stopped, and the estimated error within the
        tolerance."""
        return (self.stopped is None and all(s["complete"] for s in self.slices)
                and self.error <= self.tolerance * abs(self.volume) + 1e-300)

    @property
    def missing(self) -> list:
        """Why the volume is not complete (empty when it is)."""
        out = [f"slice z = {s['z']:.6g}: {s['error'] or 'incomplete'}" for s in self.slices if not s["complete"]]
        if self.stopped:
            out.append(f"stopped: {self.stopped}")
        if self.error > self.tolerance * abs(self.volume):
            out.append(f"estimated relative error {self.error / max(abs(self.volume), 1e-300):.3g} above the "
                       f"tolerance {self.tolerance:g}")
        return out

    def summary(self) -> str:
        rel = self.error / self.volume if self.volume else 0.0
        n = sum(1 for s in self.slices if s["traced"])
        lines = [f"model: {self.model}   method: {self.method}   solver: {self.solver}   orientation: "
                 f"({', '.join(f'{np.degrees(a):.4g}' for a in self.orientation)}) deg",
                 f"z range: [{self.z_range[0]:.6g}, {self.z_range[1]:.6g}]   slices: {n} traced   "
                 f"seconds: {self.seconds:.2f}",
                 f"volume: {self.volume:.8g}   estimated error: {self.error:.3g} ({rel:.2e} relative, tolerance "
                 f"{self.tolerance:g})"]
        if not self.complete:
            lines.append("INCOMPLETE: " + "; ".join(self.missing))
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The ``casws.volume/1`` document."""
        return {"schema": SCHEMA, "model": self.model, "source": self.source, "method": self.method,
                "solver": self.solver, "orientation": list(self.orientation), "z_range": list(self.z_range),
                "requested_range": None if self.requested is None else list(self.requested),
                "intervals": [list(iv) for iv in self.intervals], "volume": self.volume, "error_estimate": self.error,
                "relative_error_estimate": self.error / self.volume if self.volume else 0.0,
                "tolerance": self.tolerance, "complete": self.complete, "missing": self.missing,
                "seconds": self.seconds, "workers": self.workers, "stopped": self.stopped,
                "options": dict(self.options), "slices": [dict(s) for s in self.slices]}

    def save(self, out, figure=True) -> list:
        """Write ``volume.json`` (``volume.incomplete.json`` when not complete), the traced slices'
        results in ``slices/`` and ``volume.png``; return the paths written."""
        out = Path(out)
        (out / "slices").mkdir(parents=True, exist_ok=True)
        for s in self.slices:
            res = self.results.get(s["z"])
            s["result"] = None
            if res is not None:
                name = f"z_{s['z']:.6f}".replace("-", "m") + ("" if s["complete"] else ".incomplete") + ".json"
                write_json(out / "slices" / name, res)
                s["result"] = f"slices/{name}"
        path = out / ("volume.json" if self.complete else "volume.incomplete.json")
        write_json(path, self.to_dict())
        written = [path]
        if figure:
            self.save_figure(out / "volume.png")
            written.append(out / "volume.png")
        return written

    def loops(self, z) -> list:
        """The closed loops ``(kind, xy)`` of the traced slice at z (none for an end)."""
        res = self.results.get(z)
        if res is None:
            return []
        return [(lp["kind"], np.array([[p["x"], p["y"]] for p in lp["points"]]).reshape(-1, 2))
                for lp in res["loops"] if lp["closed"] and len(lp["points"]) >= 3]

    def save_figure(self, path) -> None:
        """The stacked slices in 3-D (outer loops blue, voids red) beside the area against z."""
        import matplotlib
        from matplotlib.figure import Figure
        with matplotlib.rc_context({"path.simplify": False}):
            fig = Figure(figsize=(11, 5))
            ax3 = fig.add_subplot(1, 2, 1, projection="3d")
            for s in self.slices:
                for kind, xy in self.loops(s["z"]):
                    ring = np.vstack([xy, xy[:1]])
                    ax3.plot(ring[:, 0], ring[:, 1], np.full(len(ring), s["z"]), lw=0.7,
                             color="#08519c" if kind == "outer" else "#a50f15")
            ax3.set_xlabel("x")
            ax3.set_ylabel("y")
            ax3.set_zlabel("z")
            ax3.set_title(f"{self.model}: {sum(1 for s in self.slices if s['traced'])} slices", fontsize=9)
            ax = fig.add_subplot(1, 2, 2)
            zs = [s["z"] for s in self.slices]
            ax.plot(zs, [s["area"] for s in self.slices], "-", color="#08519c", lw=1)
            bad = [s for s in self.slices if not s["complete"]]
            ax.plot(zs, [s["area"] for s in self.slices], ".", color="k", ms=4)
            if bad:
                ax.plot([s["z"] for s in bad], [s["area"] for s in bad], "x", color="#d62728", ms=7,
                        label="incomplete")
                ax.legend(fontsize=7)
            ax.set_xlabel("z")
            ax.set_ylabel("slice area")
            title = f"volume {self.volume:.6g} (estimated error {self.error:.2g})"
            ax.set_title(title + ("" if self.complete else " INCOMPLETE"), fontsize=9)
            fig.subplots_adjust(left=0.02, right=0.97, bottom=0.1, top=0.92, wspace=0.25)
            save_figure(fig, path, dpi=110, metadata={"Title": f"{self.model}: volume {self.volume!r}"})
