"""The discretization method (thesis section 1.3.1) with exact membership.

An independent reference for every workspace class of every model: a grid over
the output plane, the exact membership test at every node, the boundary
extracted by marching squares and every crossing refined by bisection on the
same membership test.

The grid shares no code with the optimization path beyond the model loader and
the exact membership test of :mod:`casws.membership` (plain numpy on the
model's geometry: for a fixed working point every constraint changes sign in
phi only at the roots of a cos(phi) + b sin(phi) + c = 0, so a phi between
every two consecutive roots decides).  The traced boundary's points come from
the NLPs; the grid's from bisections of this test (:mod:`casws.marching`: the
marching squares, the bisections and the loops).

Functions
---------
membership(model, X, Y)
    Vectorized exact membership of working points.
class_membership(model, X, Y, workspace, phi, phi_range)
    The same for the constant, inclusive, total and dextrous classes.
phi_intervals(model, x, y)
    The feasible phi intervals at one working point.
grid_workspace(model, n=200, bbox=None, refine=True)
    Grid, boundary loops (outer CCW, voids CW), area, components, voids.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .membership import TOL as _TOL
from .membership import Membership, default_bbox, length_scale
from .geometry import shoelace
from .marching import boundary_loops

__all__ = ["TOL", "GridResult", "membership", "class_membership", "phi_intervals", "feasible_at", "feasible_phi", "margins",
           "default_bbox", "grid_workspace", "shoelace", "lens_area", "annuli_area"]

#: Tolerance on the margins at candidate phi (:data:`casws.membership.TOL`).
TOL = _TOL

_TWO_PI = 2.0 * math.pi


def _exact(model, window=None, every=False, tol=TOL) -> Membership:
    """The exact membership of :mod:`casws.membership` for some (or ``every``) phi of ``window``
    (default: the orientation limits (2.3), the maximal workspace)."""
    if window is None:
        return Membership(model, tol=tol)
    return Membership(model, "total" if every else "inclusive", phi_range=tuple(window), tol=tol)


def margins(model, X, Y, PHI):
    """Signed margins of every constraint, in the order of ``model.constraint_names``.

    Plain numpy, >= 0 when satisfied, each in its own unit (length or radian):
    :meth:`casws.membership.Membership.margins`.

    Parameters
    ----------
    model : Manipulator
    X, Y, PHI : array_like, broadcast together (PHI ignored without orientation).

    Returns
    -------
    list of ndarray, one per constraint name.
    """
    return Membership(model).margins(X, Y, PHI)


def feasible_at(model, X, Y, PHI, tol=TOL):
    """Full constraint evaluation: is the pose (X, Y, PHI) feasible?

    Parameters
    ----------
    model : Manipulator
    X, Y : arrays broadcastable to PHI's shape (working point).
    PHI : array of orientations (ignored when ``model.has_w`` is False).
    tol : float
        Slack on every margin (lengths relative to the model scale, angles in rad).

    Returns
    -------
    ndarray of bool, the broadcast shape.
    """
    mem = Membership(model, tol=tol)
    X, Y, PHI = np.broadcast_arrays(np.asarray(X, float), np.asarray(Y, float), np.asarray(PHI, float))
    ok = mem.feasible(X, Y, PHI if model.has_w else np.zeros_like(X), mem.limits(0.0))
    if model.orientation is not None and model.has_w:      # (2.3)
        ok = ok & (PHI >= model.orientation[0] - tol) & (PHI <= model.orientation[1] + tol)
    return ok


def feasible_phi(model, X, Y, tol=TOL, window=None, worst=False):
    """One feasible phi per working point, NaN where there is none.

    The feasible candidate (a midpoint between roots, see :mod:`casws.membership`) with the
    largest smallest margin; with ``worst``, the candidate with the smallest one (the
    limiting orientation of the total and dextrous classes), NaN where some candidate is
    infeasible.  0.0 for every member when the model has no orientation coordinate.

    Parameters
    ----------
    model : Manipulator
    X, Y : (N,) array_like
    window : (lo, hi), optional
        The phi window; default the orientation limits.
    worst : bool

    Returns
    -------
    (N,) ndarray
    """
    return _exact(model, window, worst, tol).best_phi(X, Y)


def membership(model, X, Y, tol=TOL, window=None, every=False):
    """Exact membership in the maximal workspace (2.7).

    Is there a phi (within the orientation range) with every constraint
    satisfied at the working point (X, Y)?  Decided by testing a phi between every
    two consecutive roots of the constraint equations in phi (:mod:`casws.membership`).

    Parameters
    ----------
    model : Manipulator
    X, Y : array_like of the same shape
    tol : float
        Slack on the margins, see :data:`TOL`.
    window : (lo, hi), optional
        Test the phi in this window (within the orientation limits (2.3)).
    every : bool
        Ask whether *every* phi of the window is feasible instead of some.

    Returns
    -------
    ndarray of bool with the shape of X.
    """
    return _exact(model, window, every, tol).member(X, Y)


def class_membership(model, X, Y, workspace="maximal", phi=None, phi_range=None, tol=TOL):
    """Exact membership in a workspace class (module docstring).

    Parameters
    ----------
    model : Manipulator
    X, Y : array_like of the same shape
    workspace : {"maximal", "constant", "inclusive", "total", "dextrous"}
    phi : float, optional
        PHI of the constant class (radians).
    phi_range : (float, float), optional
        [MIN, MAX] of the inclusive and total classes (radians).
    tol : float

    Returns
    -------
    ndarray of bool with the shape of X.
    """
    return Membership(model, workspace, phi, phi_range, tol=tol).member(X, Y)


def phi_intervals(model, x, y, tol=TOL):
    """The feasible phi intervals at one working point.

    Parameters
    ----------
    model : Manipulator
    x, y : float
    tol : float

    Returns
    -------
    list of (lo, hi)
        Disjoint closed intervals, sorted, within the orientation range, or
        within [-pi, pi] when phi is unlimited; an interval that wraps around
        +-pi is returned with ``hi > pi`` (e.g. (3.0, 3.5)).  A single
        feasible phi is a degenerate interval (lo == hi, up to the tolerance).
        ``[(0.0, 0.0)]`` or ``[]`` when the model has no orientation coordinate.
    """
    return Membership(model, tol=tol).intervals(x, y)


# ----------------------------------------------------------------- the grid
@dataclass
class GridResult:
    """The workspace by the discretization method.

    Attributes
    ----------
    loops : list of dict
        ``{"component": int, "kind": "outer" | "void", "closed": True,
        "points": (N, 2) ndarray, "inner": (N, 2) ndarray}``; outer loops
        counter-clockwise, voids clockwise, first point not repeated.
        ``points`` are the midpoints of the last bisection bracket,
        ``inner`` its member ends (members for certain).  Components are numbered by
        decreasing area; a void carries the component it lies in.
    area : float
        Sum of the signed shoelace areas of all loops.
    n_components, n_voids : int
        The outer and void loops of the grid's cells.  Parts of the workspace
        that touch at a single point count apart (no node lies on the contact
        point), though by (2.7) they are one connected set: two_leg_L2's lobes,
        whose inner leg circles are tangent at (2, 0), give 2 here and 1 in the
        tracer.
    seconds : float
        Wall time of :func:`grid_workspace`.
    n : int
        Grid nodes per axis.
    bbox : (xmin, xmax, ymin, ymax)
    xs, ys : ndarray
        Grid node coordinates.
    inside : ndarray of bool, shape (len(ys), len(xs))
        Membership at the nodes (row j is ``ys[j]``).
    refined : bool
    workspace : str
        The class (:func:`class_membership`).
    phi, phi_range
        Its orientation data (radians), or None.
    """

    loops: list
    area: float
    n_components: int
    n_voids: int
    seconds: float
    n: int
    bbox: tuple
    xs: np.ndarray = field(repr=False)
    ys: np.ndarray = field(repr=False)
    inside: np.ndarray = field(repr=False)
    refined: bool = True
    workspace: str = "maximal"
    phi: float | None = None
    phi_range: tuple | None = None

    def to_dict(self) -> dict:
        """JSON-ready summary (points as lists)."""
        return {"method": "grid", "workspace": self.workspace, "phi": self.phi,
                "phi_range": None if self.phi_range is None else list(self.phi_range), "n": self.n, "bbox": list(self.bbox), "refined": self.refined,
                "area": self.area, "n_components": self.n_components, "n_voids": self.n_voids,
                "seconds": self.seconds,
                "loops": [{"component": lp["component"], "kind": lp["kind"], "closed": lp["closed"],
                           "area": float(shoelace(lp["points"])), "points": lp["points"].tolist()}
                          for lp in self.loops]}

    def to_workspace(self, model, active_tol=1e-5):
        """The result as a :class:`casws.result.Workspace` (``casws.result/1``).

        Every boundary point gets a feasible phi (:func:`feasible_phi` at the
        inside end of its bisection, within ``h / 2**bisections`` of the
        boundary; PHI for the constant class, the limiting (worst) phi of the
        range for the total and dextrous ones), the leg lengths there and the
        constraints whose margin is
        below ``active_tol`` (times the model's length scale for lengths):
        approximate active sets, for information.

        Parameters
        ----------
        model : Manipulator
            The model this result was computed for.
        active_tol : float

        Returns
        -------
        casws.result.Workspace
        """
        from .result import BoundaryPoint, Loop, Workspace
        names = model.constraint_names
        units = model.constraint_units
        scale = length_scale(model)
        loops = []
        exact = Membership(model, self.workspace, self.phi, self.phi_range)
        for lp in self.loops:
            p = lp["points"]
            phi = exact.best_phi(p[:, 0], p[:, 1])
            # Boundary points are within tol of the boundary; where the exact test says
            # "just outside", take phi at the inside end (the last bisection point).
            inner = lp.get("inner", p)
            miss = np.isnan(phi)
            if miss.any():
                phi[miss] = exact.best_phi(inner[miss, 0], inner[miss, 1])
            ph = np.where(np.isnan(phi), 0.0, phi)
            marg = np.stack(margins(model, p[:, 0], p[:, 1], ph))
            thr = np.array([active_tol * (scale if u == "length" else 1.0) for u in units])[:, None]
            act = np.abs(marg) <= thr
            legs = np.stack([np.hypot(*(_joint(leg, p[:, 0], p[:, 1], ph))) for leg in model.legs])
            pts = [BoundaryPoint(x=float(p[k, 0]), y=float(p[k, 1]),
                                 phi=(None if not model.has_w or np.isnan(phi[k]) else float(phi[k])),
                                 legs=[float(v) for v in legs[:, k]],
                                 active=[names[i] for i in np.nonzero(act[:, k])[0]])
                   for k in range(len(p))]
            loops.append(Loop(component=lp["component"], kind=lp["kind"], closed=lp["closed"], points=pts))
        from .workspaces import orientation_record
        return Workspace(model=model.name, method="grid", solver="none", loops=loops, workspace=self.workspace,
                         orientation=orientation_record(self.workspace, self.phi, self.phi_range),
                         stats={"subproblems": 0, "failed": 0, "seconds": self.seconds,
                                "grid": self.n, "bbox": list(self.bbox), "refined": self.refined},
                         base=dict(model.base),
                         options={"grid": self.n, "refine": self.refined})


def _joint(leg, X, Y, PHI):
    """Leg vector d(phi) = P + R(phi) p - b (4.15), as (dx, dy)."""
    c, s = np.cos(PHI), np.sin(PHI)
    px, py = leg.platform_xy
    bx, by = leg.base_xy
    return X + c * px - s * py - bx, Y + s * px + c * py - by


def grid_workspace(model, n=200, bbox=None, refine=True, bisections=30, tol=TOL, workspace="maximal", phi=None,
                   phi_range=None):
    """A workspace (the maximal one by default) by the discretization method (1.3.1), refined.

    Parameters
    ----------
    model : Manipulator
    n : int
        Grid nodes per axis (n x n).
    bbox : (xmin, xmax, ymin, ymax) or "tight", optional
        Default :func:`default_bbox` (the legs' reach, safe).  ``"tight"``
        first finds the members on a coarse grid (n // 4 nodes per axis, at
        least 60) of the default box and puts the n x n grid on their extent
        widened by two coarse cells, and then by a quarter on each side where
        members lie on the box's edge (a wedge thinner than a coarse cell
        reaching past it), or shrunk to the members' extent widened by two
        cells where they fill less than half of the box either way: finer for
        the same n, but a component thinner than a coarse cell could be
        missed.  The result is the
        workspace within bbox.
    refine : bool
        Refine every boundary crossing on a grid edge by bisection on
        :func:`membership`; otherwise crossings sit at edge midpoints.
    bisections : int
    tol : float
    workspace, phi, phi_range
        The class and its orientation data (radians), see :func:`class_membership`.

    Returns
    -------
    GridResult
    """
    from .workspaces import check_spec        # argument checks only; nothing of the optimization path
    workspace, phi, phi_range = check_spec(workspace, phi, phi_range)
    t0 = time.perf_counter()

    def member(px, py):
        return class_membership(model, px, py, workspace, phi, phi_range, tol)

    if int(n) != n or n < 3:
        raise ValueError(f"n: must be an integer of at least 3, got {n!r}")
    n = int(n)
    bbox, safe = _start_bbox(model, n, bbox, member)
    box, xs, ys, inside = _fit_grid(n, bbox, safe, member)
    loops, area = boundary_loops(box, xs, ys, inside, member, refine, bisections)
    n_comp = sum(1 for lp in loops if lp["kind"] == "outer")
    n_void = sum(1 for lp in loops if lp["kind"] == "void")
    return GridResult(loops=loops, area=area, n_components=n_comp, n_voids=n_void,
                      seconds=time.perf_counter() - t0, n=n, bbox=box,
                      xs=xs, ys=ys, inside=inside, refined=bool(refine), workspace=workspace, phi=phi,
                      phi_range=phi_range)


def _start_bbox(model, n, bbox, member):
    """The first box of :func:`grid_workspace` and the safe box it may grow to.

    Returns
    -------
    bbox : tuple
        ``bbox`` itself, :func:`default_bbox` for None, or :func:`_tight_bbox` on a coarse grid
        (n // 4 nodes per axis, at least 60) for ``"tight"``.
    safe : tuple or None
        :func:`default_bbox` for ``"tight"`` (the box is then fitted, :func:`_fit_grid`), else None.
    """
    if bbox is None:
        return default_bbox(model), None
    if isinstance(bbox, str):
        if bbox != "tight":
            raise ValueError(f"bbox: must be (xmin, xmax, ymin, ymax) or 'tight', got {bbox!r}")
        return _tight_bbox(model, max(60, n // 4), member), default_bbox(model)
    return bbox, None


def _fit_grid(n, bbox, safe, member):
    """The n x n grid on ``bbox``, fitted to its members when ``safe`` is given (a tight box).

    A tight box is grown by a quarter on each side where members lie on its edge (up to the
    ``safe`` box) and shrunk to the members' extent widened by two cells where they fill less
    than half of it either way; at most 8 grids.

    Returns
    -------
    box : (xmin, xmax, ymin, ymax)
        The box of the last grid.
    xs, ys : ndarray
        Its nodes per axis.
    inside : ndarray of bool
        Membership at the nodes, (len(ys), len(xs)).
    """
    for _ in range(8):
        box = tuple(map(float, bbox))
        xs = np.linspace(box[0], box[1], n)
        ys = np.linspace(box[2], box[3], n)
        X, Y = np.meshgrid(xs, ys)
        inside = member(X, Y)
        if safe is None:
            break
        bbox = _refit(box, xs, ys, inside, safe)
        if bbox is None:
            break
    return box, xs, ys, inside


def _refit(box, xs, ys, inside, safe):
    """The next box of a tight grid (:func:`_fit_grid`), or None when this one fits its members."""
    xmin, xmax, ymin, ymax = box
    hx, hy = xs[1] - xs[0], ys[1] - ys[0]
    # A wedge thinner than a coarse cell can reach past the tight box: members on an edge
    # of the box that is not the safe box's widen that side by a quarter of the box.
    grow = [inside[:, 0].any() and xmin > safe[0], inside[:, -1].any() and xmax < safe[1],
            inside[0].any() and ymin > safe[2], inside[-1].any() and ymax < safe[3]]
    if not any(grow):
        if not inside.any():
            return None
        # Members in less than half the box either way (the coarse grid of the tight box
        # found none or few, as for a thin sliver): the grid again on their extent, widened
        # by two cells, as _tight_bbox does from the coarse grid.
        jj, ii = np.nonzero(inside)
        fit = (max(xmin, xs[ii.min()] - 2 * hx), min(xmax, xs[ii.max()] + 2 * hx),
               max(ymin, ys[jj.min()] - 2 * hy), min(ymax, ys[jj.max()] + 2 * hy))
        if fit[1] - fit[0] >= 0.5 * (xmax - xmin) and fit[3] - fit[2] >= 0.5 * (ymax - ymin):
            return None
        return fit
    wx, wy = 0.25 * (xmax - xmin), 0.25 * (ymax - ymin)
    return (max(safe[0], xmin - wx) if grow[0] else xmin, min(safe[1], xmax + wx) if grow[1] else xmax,
            max(safe[2], ymin - wy) if grow[2] else ymin, min(safe[3], ymax + wy) if grow[3] else ymax)


def _tight_bbox(model, m, member):
    b = default_bbox(model)
    xs, ys = np.linspace(b[0], b[1], m), np.linspace(b[2], b[3], m)
    X, Y = np.meshgrid(xs, ys)
    inside = member(X, Y)
    if not inside.any():
        return b
    hx, hy = 2 * (xs[1] - xs[0]), 2 * (ys[1] - ys[0])
    jj, ii = np.nonzero(inside)
    return (max(b[0], xs[ii.min()] - hx), min(b[1], xs[ii.max()] + hx),
            max(b[2], ys[jj.min()] - hy), min(b[3], ys[jj.max()] + hy))


# ------------------------------------------------------------ closed forms
def lens_area(a, b, d):
    """Area of the intersection of two discs of radii a, b with centre distance d."""
    if d >= a + b:
        return 0.0
    if d <= abs(a - b):
        return math.pi * min(a, b) ** 2
    ca = (d * d + a * a - b * b) / (2 * d * a)
    cb = (d * d + b * b - a * a) / (2 * d * b)
    tri = 0.5 * math.sqrt((-d + a + b) * (d + a - b) * (d - a + b) * (d + a + b))
    return a * a * math.acos(ca) + b * b * math.acos(cb) - tri


def annuli_area(r1, R1, r2, R2, d):
    """Area of the intersection of annuli r1 <= |P| <= R1 and r2 <= |P - c| <= R2, |c| = d."""
    return (lens_area(R1, R2, d) - lens_area(R1, r2, d)
            - lens_area(r1, R2, d) + lens_area(r1, r2, d))


# ------------------------------------------------------------ command line
def main(argv=None) -> int:
    from .errors import one_line_warnings
    with one_line_warnings():
        return _main(argv)


def _main(argv=None) -> int:
    """``python -m casws.grid MODEL.yaml [--grid N] [--no-refine] [--workspace CLASS [--phi PHI]
    [--phi-range MIN MAX]] [--out JSON] [--plot PNG]``."""
    import sys
    from .errors import ArgumentParser, ModelError, cli_error
    from .errors import protect_negative_values
    from .model import load_model, planar
    from .workspaces import CLASS_OPTIONS, add_class_arguments, class_arguments

    ap = ArgumentParser(prog="python -m casws.grid",
                        description="A workspace (maximal by default) by the discretization method (1.3.1), "
                                    "exact membership, boundary refined by bisection.")
    ap.add_argument("model", help="model YAML file")
    ap.add_argument("--grid", type=int, default=200, metavar="N", help="grid nodes per axis (default 200)")
    ap.add_argument("--no-refine", action="store_true", help="crossings at edge midpoints, no bisection")
    ap.add_argument("--bbox", type=float, nargs=4, metavar=("XMIN", "XMAX", "YMIN", "YMAX"),
                    help="grid box (default: the legs' reach)")
    ap.add_argument("--tight", action="store_true", help="grid on the members' extent found by a coarse pass")
    ap.add_argument("--out", help="write the casws.result/1 JSON here")
    ap.add_argument("--plot", help="write a PNG of the workspace here")
    add_class_arguments(ap)
    argv = sys.argv[1:] if argv is None else argv
    args = ap.parse_args(protect_negative_values(argv, CLASS_OPTIONS))
    if args.grid < 3:
        return cli_error("--grid: must be at least 3")
    try:
        workspace, phi, phi_range = class_arguments(args)
    except ValueError as exc:
        return cli_error(exc)
    try:
        model = planar(load_model(args.model))
    except ModelError as exc:
        return cli_error(exc)
    try:
        res = grid_workspace(model, n=args.grid, bbox="tight" if args.tight else args.bbox,
                             refine=not args.no_refine, workspace=workspace, phi=phi, phi_range=phi_range)
    except ValueError as exc:
        return cli_error(exc)
    print(f"model: {model.name}   method: grid {res.n} x {res.n}{'' if res.refined else ' (unrefined)'}   "
          f"workspace: {res.workspace}")
    print(f"components: {res.n_components}   voids: {res.n_voids}   area: {res.area:.6g}   "
          f"seconds: {res.seconds:.3f}")
    for lp in res.loops:
        print(f"  {lp['kind']:5s} component {lp['component']}: {len(lp['points'])} points, "
              f"area {shoelace(lp['points']):+.6g}")
    if args.out or args.plot:
        ws = res.to_workspace(model)
        if args.out:
            ws.to_json(args.out)
        if args.plot:
            ws.save_plot(args.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
