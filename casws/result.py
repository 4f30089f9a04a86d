"""The traced workspace: loops of boundary points, the ``casws.result/1`` JSON, and the plot.

Outer loops run counter-clockwise and voids clockwise, so the area is the
sum of the signed shoelace areas of the loops.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import asdict, dataclass, field

import numpy as np

from .fileio import load_json, save_figure, write_json
from .geometry import dist_to_polyline, segment_distances, shoelace, winding
from .result_check import ORIENTATION_COORDS, SCHEMA, check_result, point_coords, slice_title

__all__ = ["BoundaryPoint", "Loop", "Workspace", "SCHEMA", "plot_figure", "shoelace", "winding", "dist_to_polyline",
           "segment_distances", "check_result"]

_XY = namedtuple("_XY", "x y")       # a marker's place in Workspace.plot


@dataclass
class BoundaryPoint:
    """One point of a traced boundary."""

    x: float
    y: float
    phi: float | None
    legs: list
    active: list
    bifurcation: bool = False
    label: str | None = None
    pi_point: bool = False

    @property
    def u(self) -> np.ndarray:
        return np.array([self.x, self.y])


@dataclass
class Loop:
    """A boundary loop: points in boundary order, outer (ccw) or void (cw)."""

    component: int
    kind: str
    closed: bool
    points: list = field(default_factory=list)

    @property
    def xy(self) -> np.ndarray:
        """The points as an (n, 2) array."""
        return np.array([[p.x, p.y] for p in self.points]).reshape(-1, 2)

    @property
    def signed_area(self) -> float:
        """Shoelace area, positive for a counter-clockwise loop."""
        return shoelace(self.xy)


@dataclass
class Workspace:
    """A traced workspace, as returned by :func:`casws.trace_workspace`.

    Attributes
    ----------
    model, workspace, method, solver : str
    loops : list of Loop
    complete : bool
        False when something could not be traced; ``missing`` says what.
    missing : list of str
    limitations : list of str
        What the result does not resolve although it is complete: features
        narrower than the resolution (``stats["resolution"]``) that the traced
        boundary simplifies.
    radiating_points : list of (x, y)
    stats : dict
        ``subproblems``, ``failed``, ``seconds`` and more.
    base : dict
        Base joints of the model (for the plot).
    orientation : dict or None
        The orientation data of the class (:mod:`casws.workspaces`):
        ``{"phi": PHI}`` (constant), ``{"phi_range": [MIN, MAX]}`` (inclusive,
        total; dextrous: the whole circle), None (maximal); radians.
    gradient : dict or None
        ``{key: dA/dkey}`` when it was computed and stored (``python -m casws.trace
        --gradient``, :meth:`area_gradient`); written to the JSON only when set.
    singular_loci : list or None
        The curves kappa = 0 in the workspace (``--singular-loci``, :mod:`casws.loci`):
        ``{"points": [{"x", "y"}], "closed": bool}``; written as ``singular_loci`` when set.
    disc : dict or None
        The largest disc about a centre (``--largest-disc``, :meth:`largest_disc`); written as
        ``largest_disc`` when set.
    slice : dict or None
        A spatial plane's fixed coordinates (:mod:`casws.spatial`): ``{"z", "orientation"}`` (a
        slice, points x, y) or ``{"position", "yaw"}`` (an orientation workspace, points roll,
        pitch in radians, area in rad^2); None for a planar result.
    coords, units : (str, str)
        The names and units (``"length"``, ``"angle"``) of the traced coordinates, which a point
        stores as ``x`` and ``y``: ``("x", "y")``, or ``("roll", "pitch")`` (written by name).
    manipulator : Manipulator or None
        The model the trace was made from (not written; :meth:`largest_disc` needs it).
    """

    model: str
    method: str
    solver: str
    loops: list = field(default_factory=list)
    workspace: str = "maximal"
    complete: bool = True
    missing: list = field(default_factory=list)
    limitations: list = field(default_factory=list)
    radiating_points: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    base: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    orientation: dict | None = None
    gradient: dict | None = None
    singular_loci: list | None = None
    disc: dict | None = None
    slice: dict | None = None
    coords: tuple = ("x", "y")
    units: tuple = ("length", "length")
    manipulator: object = field(default=None, repr=False, compare=False)

    def __getstate__(self):
        # the model's CasADi graphs stay in this process (the figure's process needs none)
        return {**self.__dict__, "manipulator": None}

    # -------------------------------------------------------------- summary
    @property
    def area(self) -> float:
        """Sum of the signed shoelace areas of the closed loops."""
        return float(sum(lp.signed_area for lp in self.loops if lp.closed))

    @property
    def components(self) -> list:
        """Component indices present."""
        return sorted({lp.component for lp in self.loops})

    @property
    def n_components(self) -> int:
        return len(self.components)

    @property
    def n_voids(self) -> int:
        return sum(1 for lp in self.loops if lp.kind == "void")

    @property
    def bifurcation_points(self) -> list:
        return [p for lp in self.loops for p in lp.points if p.bifurcation]

    @property
    def pi_points(self) -> list:
        return [p for lp in self.loops for p in lp.points if p.pi_point]

    @property
    def diameter(self) -> float:
        """Largest extent of the traced boundary (for relative tolerances)."""
        pts = np.vstack([lp.xy for lp in self.loops]) if self.loops else np.zeros((0, 2))
        if len(pts) < 2:
            return 0.0
        span = pts.max(axis=0) - pts.min(axis=0)
        return float(math.hypot(*span))

    def contains(self, pts) -> np.ndarray:
        """True for points inside the workspace (winding over all closed loops is 1)."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        w = np.zeros(len(pts), dtype=int)
        for lp in self.loops:
            if lp.closed:
                w += winding(lp.xy, pts)
        return w > 0

    def area_gradient(self, params, details=False, allow_incomplete=False):
        """dA/dtheta of this traced workspace with respect to design parameters.

        Parameters
        ----------
        params : casws.design.Design
            The design parameters of this result's model (or a model that declares them).
        details : bool
            Return the :class:`casws.gradient.AreaGradient` (with statistics) instead of the dict.
        allow_incomplete : bool
            See :func:`casws.gradient.area_gradient`.

        Returns
        -------
        dict
            ``{key: dA/dkey}``, in the model's units (radians for angles).

        Raises
        ------
        casws.gradient.GradientError
            An unsupported class or an incomplete result (see :mod:`casws.gradient`).
        """
        from .gradient import area_gradient
        g = area_gradient(self, params, allow_incomplete=allow_incomplete)
        return g if details else dict(g.gradient)

    def largest_disc(self, center, model=None, solver=None) -> dict:
        """The largest disc centred at ``center`` inside this workspace, every constraint included
        (:func:`casws.disc.largest_disc`), kept as :attr:`disc` (written as ``largest_disc``).

        Raises
        ------
        casws.disc.DiscError
            A centre outside the workspace, or an incomplete result.
        """
        from .disc import largest_disc
        self.disc = largest_disc(self, center, model=model, solver=solver)
        return self.disc

    @property
    def workspace_title(self) -> str:
        """The class with its orientation data in degrees, e.g. ``total, phi in [-15, 15] deg``."""
        if self.slice is not None:
            return slice_title(self.slice)
        o = self.orientation or {}
        if "phi" in o:
            return f"{self.workspace}, phi = {math.degrees(o['phi']):.4g} deg"
        if "phi_range" in o and self.workspace != "dextrous":
            lo, hi = (math.degrees(t) for t in o["phi_range"])
            return f"{self.workspace}, phi in [{lo:.4g}, {hi:.4g}] deg"
        return self.workspace

    def summary(self) -> str:
        """The short summary that ``python -m casws.trace`` prints."""
        s = self.stats
        lines = [
            f"model: {self.model}   method: {self.method}   solver: {self.solver}   workspace: {self.workspace_title}",
            f"components: {self.n_components}   voids: {self.n_voids}   area: {self.area:.6g}"
            + (" rad^2" if self.units[0] == "angle" else ""),
            f"bifurcation points: {len(self.bifurcation_points)}   P-I points: {len(self.pi_points)}",
            f"sub-problems: {s.get('subproblems', 0)} solved, {s.get('failed', 0)} failed   "
            f"seconds: {s.get('seconds', 0.0):.3f}",
        ]
        if not self.loops and self.stats.get("empty"):
            lines.append(f"empty: {self.stats['empty']}")
        if self.gradient:
            lines.append("area gradient: " + ", ".join(f"dA/d{k} = {v:.6g}" for k, v in self.gradient.items()))
        if self.singular_loci is not None:
            lines.append(f"singular loci (kappa = 0): {len(self.singular_loci)} curves, "
                         f"{sum(len(c['points']) for c in self.singular_loci)} points")
        if self.disc:
            d = self.disc
            lines.append(f"largest disc about ({d['center'][0]:.6g}, {d['center'][1]:.6g}): radius {d['radius']:.10g}, "
                         f"nearest point ({d['point'][0]:.6g}, {d['point'][1]:.6g}), active {', '.join(d['active'])}"
                         + ("" if d.get("refined", True) else " (not refined: " + d.get("message", "") + ")"))
        if not self.complete:
            lines.append("INCOMPLETE: " + "; ".join(self.missing))
        for note in self.limitations:
            lines.append(f"limitation: {note}")
        return "\n".join(lines)

    # ----------------------------------------------------------------- JSON
    def to_dict(self) -> dict:
        """The ``casws.result/1`` document."""
        return {
            "schema": SCHEMA,
            "model": self.model,
            "workspace": self.workspace,
            "orientation": None if self.orientation is None else dict(self.orientation),
            "method": self.method,
            "solver": self.solver,
            "area": self.area,
            "complete": self.complete,
            "missing": list(self.missing),
            "limitations": list(self.limitations),
            "components": self.n_components,
            "voids": self.n_voids,
            "bifurcation_points": len(self.bifurcation_points),
            "pi_points": len(self.pi_points),
            "radiating_points": [list(map(float, p)) for p in self.radiating_points],
            "loops": [{"component": lp.component, "kind": lp.kind, "closed": lp.closed,
                       "points": [self._point_dict(p) for p in lp.points]} for lp in self.loops],
            "stats": dict(self.stats),
            "base": {k: list(v) for k, v in self.base.items()},
            "options": dict(self.options),
            **({} if self.gradient is None else {"gradient": dict(self.gradient)}),
            **({} if self.singular_loci is None else {"singular_loci": list(self.singular_loci)}),
            **({} if self.disc is None else {"largest_disc": dict(self.disc)}),
            **({} if self.slice is None else {"slice": dict(self.slice)}),
        }

    def _point_dict(self, p) -> dict:
        """A point of the document: its coordinates by name (an orientation plane's: roll and
        pitch, without phi)."""
        d = asdict(p)
        if self.coords != ("x", "y"):
            d = {self.coords[0]: d.pop("x"), self.coords[1]: d.pop("y"), **d}
            d.pop("phi")
        return d

    def to_json(self, path) -> None:
        """Write the ``casws.result/1`` JSON to ``path`` (atomically, :func:`casws.fileio.write_json`)."""
        write_json(path, self.to_dict())

    @classmethod
    def from_dict(cls, d: dict, source="<dict>") -> "Workspace":
        """The workspace of a ``casws.result/1`` document.

        Raises
        ------
        casws.ModelError
            ``<source>: <key path>: <what is wrong>`` (a ValueError) for a document that does not
            follow the schema's structure (casws/schemas/result-1.json).
        """
        check_result(d, str(source))
        coords = point_coords(d)
        loops = [Loop(component=lp["component"], kind=lp["kind"], closed=lp["closed"],
                      points=[_read_point(p, coords) for p in lp["points"]]) for lp in d["loops"]]
        return cls(model=d["model"], method=d["method"], solver=d["solver"], loops=loops,
                   workspace=d.get("workspace", "maximal"), complete=d.get("complete", True),
                   missing=list(d.get("missing", [])), limitations=list(d.get("limitations", [])),
                   radiating_points=[tuple(p) for p in d.get("radiating_points", [])],
                   stats=dict(d.get("stats", {})), base={k: tuple(v) for k, v in d.get("base", {}).items()},
                   options=dict(d.get("options", {})), orientation=d.get("orientation"),
                   gradient=None if d.get("gradient") is None else dict(d["gradient"]),
                   singular_loci=d.get("singular_loci"), disc=d.get("largest_disc"), slice=d.get("slice"),
                   coords=coords, units=("angle",) * 2 if coords == ORIENTATION_COORDS else ("length",) * 2)

    @classmethod
    def from_json(cls, path) -> "Workspace":
        """Read a ``casws.result/1`` JSON file (under the limits of :func:`casws.fileio.load_json`).

        Raises
        ------
        casws.ModelError
            Naming the file and the key path of the first problem found.
        """
        return cls.from_dict(load_json(path), source=str(path))

    # ----------------------------------------------------------------- plot
    def plot(self, ax=None, *, fill=True, labels=True):
        """Draw the workspace with matplotlib and return the axes.

        The filled workspace, boundary points as dots, bifurcation points
        labelled, P-I points marked ``i``, radiating points ``+``, the base
        joints, the model name and area in the title, equal axes.
        """
        import matplotlib
        if ax is None:
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
            _, ax = plt.subplots(figsize=(6, 6))
        from matplotlib.path import Path as MPath
        from matplotlib.patches import PathPatch
        closed = [lp for lp in self.loops if lp.closed and len(lp.points) >= 3]
        if fill and closed:
            verts, codes = [], []
            for lp in closed:
                xy = lp.xy
                verts += list(xy) + [xy[0]]
                codes += [MPath.MOVETO] + [MPath.LINETO] * (len(xy) - 1) + [MPath.CLOSEPOLY]
            ax.add_patch(PathPatch(MPath(np.array(verts), codes), facecolor="#9ecae1", edgecolor="none", alpha=0.8))
        for i, lp in enumerate(self.loops):
            xy = lp.xy
            if len(xy) == 0:
                continue
            line = np.vstack([xy, xy[:1]]) if lp.closed else xy
            # gid: the loop's element in an SVG export (casws.export)
            ax.plot(line[:, 0], line[:, 1], "-", color="#08519c" if lp.kind == "outer" else "#a50f15", lw=0.8,
                    gid=f"loop-{i}-{lp.kind}")
            ax.plot(xy[:, 0], xy[:, 1], ".", color="k", ms=2)
        self._plot_singularity(ax)
        # one artist per kind of marker (an artist per point costs more to draw than its pixels)
        markers = ((self.bifurcation_points, "o", "#d62728", 4), (self.pi_points, "s", "#2ca02c", 4),
                   ([_XY(*rp[:2]) for rp in self.radiating_points], "+", "k", 9),
                   ([_XY(bx, by) for bx, by in self.base.values()], "^", "#444444", 6))
        for pts, marker, color, ms in markers:
            if pts:
                ax.plot([p.x for p in pts], [p.y for p in pts], marker, color=color, ms=ms, ls="none")
        for p in self.bifurcation_points:
            if labels and p.label:
                ax.annotate(p.label, (p.x, p.y), textcoords="offset points", xytext=(3, 3), fontsize=7)
        for p in self.pi_points:
            ax.annotate("i", (p.x, p.y), textcoords="offset points", xytext=(3, -9), fontsize=9, color="#2ca02c")
        for name, (bx, by) in self.base.items():
            ax.annotate(name, (bx, by), textcoords="offset points", xytext=(4, -10), fontsize=7)
        title = f"{self.model} ({self.workspace_title}, {self.method}/{self.solver}): area {self.area:.4g}"
        if self.slice is not None:            # two lines: a plane's title is long
            title = (f"{self.model} ({self.method}/{self.solver}): area {self.area:.4g}"
                     + (" rad^2" if self.units[0] == "angle" else "") + f"\n{self.workspace_title}")
        if not self.complete:
            title += " INCOMPLETE"
        ax.set_title(title, fontsize=9)
        if self.slice is not None:
            ax.figure.subplots_adjust(top=min(ax.figure.subplotpars.top, 0.92))     # room for two lines
            unit = " (rad)" if self.units[0] == "angle" else ""
            ax.set_xlabel(self.coords[0] + unit, fontsize=8)
            ax.set_ylabel(self.coords[1] + unit, fontsize=8)
        ax.set_aspect("equal")
        ax.autoscale_view()
        return ax

    def _plot_singularity(self, ax) -> None:
        """The arcs of the boundary where kappa.min is active, the singular loci and the largest disc,
        each in its own colour with a legend entry."""
        handles = []
        kappa = []
        for lp in self.loops:
            n = len(lp.points)
            for k in range(n if lp.closed else n - 1):
                a, b = lp.points[k], lp.points[(k + 1) % n]
                if "kappa.min" in a.active and "kappa.min" in b.active:
                    kappa += [[a.x, b.x, np.nan], [a.y, b.y, np.nan]]
        if kappa:
            xs, ys = np.concatenate(kappa[0::2]), np.concatenate(kappa[1::2])
            handles += ax.plot(xs, ys, "-", color="#ff7f00", lw=2.0, label="kappa.min active", gid="kappa-arcs")
        if self.singular_loci:
            xs, ys = [], []
            for curve in self.singular_loci:
                pts = curve["points"] + (curve["points"][:1] if curve["closed"] else [])
                xs += [p["x"] for p in pts] + [np.nan]
                ys += [p["y"] for p in pts] + [np.nan]
            handles += ax.plot(xs, ys, "--", color="#e7298a", lw=1.2, label="singular loci (kappa = 0)",
                               gid="singular-loci")
        if self.disc:
            t = np.linspace(0.0, 2.0 * np.pi, 361)
            (cx, cy), r = self.disc["center"], self.disc["radius"]
            handles += ax.plot(cx + r * np.cos(t), cy + r * np.sin(t), "-", color="#1b9e77", lw=1.2,
                               label=f"largest disc, r = {r:.6g}", gid="largest-disc")
            ax.plot([cx], [cy], "x", color="#1b9e77", ms=6)
        if handles:
            ax.legend(handles=handles, loc="best", fontsize=7, framealpha=0.8)

    def save_plot(self, path, figure=None) -> None:
        """Plot to an image file, atomically: PNG, or SVG and PDF as vector graphics (the format
        by the extension).  The file's metadata title gives the area in full precision.
        ``figure``: an empty ``(Figure, Axes)`` of :func:`plot_figure` to draw in (default: a new one)."""
        import matplotlib
        with matplotlib.rc_context(_PLOT_RC):
            fig, ax = figure or plot_figure()
            self.plot(ax)
            title = f"{self.model} ({self.workspace_title}, {self.method}/{self.solver}): area " \
                    f"{self.area!r}" + ("" if self.complete else " INCOMPLETE")
            # PNG at zlib level 1: a fifth larger, and a fifth of the time to save the figure less
            png = {"pil_kwargs": {"compress_level": 1}} if str(path).lower().endswith(".png") else {}
            save_figure(fig, path, dpi=130, metadata={"Title": title}, **png)


# no path simplification: a vector export keeps every boundary point (matplotlib would merge
# nearly collinear ones, and repeat a loop's last vertex); axes.titley fixed: the title is not
# moved above top tick labels (there are none), which would measure the x axis's extent once more
_PLOT_RC = {"path.simplify": False, "axes.titley": 1.0}


def plot_figure(ticks=0):
    """An empty figure for :meth:`Workspace.save_plot`: ``(Figure, Axes)``, with ``ticks``
    tick objects made on each axis ahead of drawing (as the plotting process does while the
    run traces: a tenth of the time to draw a figure)."""
    import matplotlib
    from matplotlib.figure import Figure        # not pyplot: no GUI backend, half the import time
    with matplotlib.rc_context(_PLOT_RC):
        fig = Figure(figsize=(6, 6))
        # fixed margins for the title and tick labels: tight_layout would lay the text out once
        # more, a third of the time to draw the figure
        fig.subplots_adjust(left=0.12, right=0.97, bottom=0.07, top=0.95)
        ax = fig.subplots()
        for axis in (ax.xaxis, ax.yaxis):
            axis.get_major_ticks(ticks)
    return fig, ax


def _read_point(p, coords) -> BoundaryPoint:
    if coords == ("x", "y"):
        return BoundaryPoint(**p)
    q = dict(p)
    return BoundaryPoint(x=q.pop(coords[0]), y=q.pop(coords[1]), phi=None, **q)
