"""``python -m casws.volume``: the volume of a spatial platform's constant-orientation workspace.

``python -m casws.volume MODEL [--orientation R P Y] [--z-range ZMIN ZMAX] [--tolerance 0.01]
[--workers N | --dask ADDRESS] --out DIR [--export FILE.stl|.ply|.obj]``; in Python
``casws.volume(model, ...)`` (this module is callable: :func:`volume`).

The algorithm
-------------
1. *The heights* (:func:`z_extent`).  The legs' reach bounds z (leg i keeps
   ``|z + (R p_i)_z - b_iz| <= l_max``), clipped to ``--z-range``.  65 levels across that
   range are tested cheaply: a slice is *empty* when its certified box is
   (:meth:`casws.spatial.membership.SliceMembership.default_bbox`), *occupied* when a member
   shows on a 96 x 96 grid over the box.  Every change between neighbouring levels is
   bisected to 1e-7 of the range; the occupied parts are the *intervals*, whose ends are
   either the clip (a traced slice) or where the workspace ends (area 0 there: the slice
   just beyond is certified empty or holds no member of the grid, so what it may hold is
   smaller than a grid cell).
2. *Slices* (:func:`volume`).  Each interval starts with 4 Simpson panels (9 slices); every
   slice is a complete trace (:func:`casws.trace_workspace` with ``z``), spread over local
   processes or a Dask cluster as :mod:`casws.sweep` does (its pool and client).  A panel
   (a, m, b) gives Simpson's S and the trapezoidal T on the same slices; their difference
   ``w (2 A_m - A_a - A_b) / 12`` is the panel's error estimate.  While the sum of the
   estimates exceeds the tolerance times the volume, every panel whose estimate exceeds half
   its share of it (share by width) is split in two (two new slices), and so is every panel
   whose slices differ in their numbers of components or voids (the area changes fast or
   not smoothly there), down to 1/64 of the intervals; so the slices gather where the area
   or the topology changes fast (at z = l_min the legs' inner spheres vanish and A'(z)
   is unbounded).  Work is bounded by ``max_slices``.
3. *The result* (:mod:`casws.volume_result`): the volume is the sum of the panels' S,
   ``volume.json`` lists every slice, ``volume.png`` draws them; ``--export`` writes a
   closed triangle mesh (:mod:`casws.mesh`).

The volume is complete when every slice is, the refinement ran to the tolerance and was
not stopped; the command exits 0 then, 1 when not, 2 for bad input, 130 or 143 when
interrupted.  The slices' own areas are accurate to about 1e-4 (their chords cut the arcs);
that is not in the estimate.
"""

from __future__ import annotations

import json
import math
import sys
import time
import types
from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings, protect_negative_values

__all__ = ["volume", "z_extent", "model_data", "main"]

#: Levels of the first scan of heights, and the grid of its occupied test.
SCAN_LEVELS, SCAN_GRID = 65, 96
#: Simpson panels per interval at the start; most slices of one volume.
FIRST_PANELS, MAX_SLICES = 4, 200


# ----------------------------------------------------------------- the model
def model_data(model) -> dict:
    """The model file's data of a spatial model (what :func:`casws.model.model_from_dict`
    builds it from again): the worker processes rebuild it from this."""
    data = {"name": model.name, "description": model.description,
            "base": {k: list(v) for k, v in model.base.items()},
            "platform": {k: list(v) for k, v in model.platform.items()},
            "legs": [{"name": g.name, "base": g.base, "platform": g.platform, "min": g.min, "max": g.max}
                     for g in model.legs]}
    if model.cones:
        data["joint_limits"] = [{"leg": c.leg, "at": c.at, "axis": list(c.axis), "max": c.max} for c in model.cones]
    if model.leg_diameter:
        data["leg_diameter"] = model.leg_diameter
    if model.orientation:
        data["orientation"] = {a: list(v) for a, v in model.orientation.items()}
    return data


@lru_cache(maxsize=8)
def _load(text, source):
    from .model import model_from_dict
    return model_from_dict(json.loads(text), source=source)


def _run_slice(spec) -> dict:
    """Trace one slice (in a worker process); never raises.  Returns ``{"row", "result"}``."""
    from .tracing import TraceError, trace_workspace
    t0 = time.perf_counter()
    row = {"z": spec["z"], "area": None, "complete": False, "components": None, "voids": None, "traced": True,
           "subproblems": None, "error": ""}
    result = None
    try:
        model = _load(spec["data"], spec["source"])
        ws = trace_workspace(model, method=spec["method"], solver=spec["solver"], z=spec["z"],
                             orientation=tuple(spec["orientation"]), **spec["trace"])
        result = ws.to_dict()
        row.update(area=ws.area, complete=bool(ws.complete), components=ws.n_components, voids=ws.n_voids,
                   subproblems=ws.stats.get("subproblems"))
        if not ws.complete:
            row["error"] = "incomplete: " + "; ".join(ws.missing)
    except TraceError as exc:
        row["error"] = f"trace failed: {exc}"
    except Exception as exc:  # a slice's failure is its row, never the volume's
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["error"] = " ".join(row["error"].split())
    row["seconds"] = time.perf_counter() - t0
    return {"row": row, "result": result}


# --------------------------------------------------------------- the heights
def reach_range(model, orientation) -> tuple:
    """The heights z at which every leg can reach: ``|z + (R p_i)_z - b_iz| <= l_max``."""
    from .spatial import kinematics as K
    R = K.rotation(*orientation, K.NUMPY)
    lo, hi = -math.inf, math.inf
    for leg in model.legs:
        c = leg.base_xyz[2] - K.rotate(R, leg.platform_xyz)[2]
        lo, hi = max(lo, c - leg.max), min(hi, c + leg.max)
    return lo, hi


def _occupied(model, z, orientation):
    """True (a member found), False (certified empty) or None (neither) for the slice z."""
    from .spatial.membership import SliceMembership
    mem = SliceMembership(model, z, orientation)
    try:
        box = mem.default_bbox(0.0)
    except ValueError:
        return False
    n = SCAN_GRID
    X, Y = np.meshgrid(np.linspace(box[0], box[1], n), np.linspace(box[2], box[3], n))
    return True if mem.member(X, Y).any() else None


def z_extent(model, orientation=(0.0, 0.0, 0.0), z_range=None, rounds=None):
    """The heights that hold the workspace (the module docstring, step 1).

    Returns
    -------
    (z_range, intervals)
        ``z_range`` the legs' reach clipped to ``z_range``; ``intervals`` the occupied parts,
        each ``(z0, z1, end0, end1)`` with ``end`` True where the workspace ends (area 0)
        and False at the clip.
    """
    lo, hi = reach_range(model, orientation)
    if z_range is not None:
        lo, hi = max(lo, z_range[0]), min(hi, z_range[1])
    if not lo < hi:
        return (lo, hi), []
    zs = np.linspace(lo, hi, SCAN_LEVELS)
    occ = [_occupied(model, float(z), orientation) is True for z in zs]
    rounds = rounds or int(math.ceil(math.log2(SCAN_LEVELS / 1e-7)))
    edges = []
    for k in range(len(zs) - 1):
        if occ[k] != occ[k + 1]:
            z_in, z_out = (zs[k], zs[k + 1]) if occ[k] else (zs[k + 1], zs[k])
            for _ in range(rounds):
                mid = 0.5 * (z_in + z_out)
                if _occupied(model, float(mid), orientation) is True:
                    z_in = mid
                else:
                    z_out = mid
            edges.append(float(z_in))
    intervals, start = [], (float(lo), False) if occ[0] else None
    for z in edges:
        if start is None:
            start = (z, True)
        else:
            intervals.append((start[0], z, start[1], True))
            start = None
    if start is not None:
        intervals.append((start[0], float(hi), start[1], False))
    return (float(lo), float(hi)), intervals


# ---------------------------------------------------------------- the panels
def _panel_error(rows, panel) -> float:
    a, m, b = (rows[z]["area"] or 0.0 for z in panel)
    return abs((panel[2] - panel[0]) * (2.0 * m - a - b) / 12.0)


def _simpson(rows, panel) -> float:
    a, m, b = (rows[z]["area"] or 0.0 for z in panel)
    return (panel[2] - panel[0]) * (a + 4.0 * m + b) / 6.0


def _topology_changes(rows, panel) -> bool:
    tops = {(rows[z]["components"], rows[z]["voids"]) for z in panel if rows[z]["traced"]}
    return len(tops) > 1


def _to_split(rows, panels, tolerance, min_width) -> list:
    """The panels to split this round (module docstring, step 2): none once the estimate is
    within the tolerance; else those whose estimate exceeds half their share, and those wider
    than ``min_width`` whose slices differ in topology."""
    vol = sum(_simpson(rows, p) for p in panels)
    errs = [_panel_error(rows, p) for p in panels]
    if sum(errs) <= tolerance * abs(vol):
        return []
    share = 0.5 * tolerance * abs(vol) / sum(p[2] - p[0] for p in panels)
    out = [p for p, e in zip(panels, errs)
           if e > share * (p[2] - p[0]) or (p[2] - p[0] > min_width and _topology_changes(rows, p))]
    return out or [panels[int(np.argmax(errs))]]


def _first_panels(intervals) -> list:
    out = []
    for z0, z1, _, _ in intervals:
        nodes = np.linspace(z0, z1, 2 * FIRST_PANELS + 1)
        out += [tuple(float(v) for v in nodes[k:k + 3]) for k in range(0, 2 * FIRST_PANELS, 2)]
    return out


def _end_row(z) -> dict:
    """The row of an interval's end where the workspace ends: area 0, not traced."""
    return {"z": z, "area": 0.0, "complete": True, "components": 0, "voids": 0, "traced": False, "seconds": 0.0,
            "subproblems": 0, "error": ""}


# ------------------------------------------------------------------ the run
def volume(model, orientation=(0.0, 0.0, 0.0), z_range=None, tolerance=0.01, *, method="chord", solver="lfopc",
           workers=None, dask=None, out=None, export=None, progress=False, cancel=None, max_slices=MAX_SLICES,
           **options):
    """The volume of the constant-orientation workspace (module docstring).

    Parameters
    ----------
    model : str, path or SpatialManipulator
    orientation : (roll, pitch, yaw)
        R, radians.
    z_range : (zmin, zmax), optional
        Clip the heights to this range (default: the legs' reach).
    tolerance : float
        The estimated relative error to reach, in (0, 1).
    method, solver : as :func:`casws.trace_workspace`.
    workers, dask :
        As :func:`casws.sweep.run_sweep`: local processes (default min(CPUs, 4)), or a Dask
        scheduler address, ``"local"`` or a Client.
    out : path, optional
        Write ``volume.json``, ``slices/`` and ``volume.png`` there.
    export : path, optional
        Also write a closed triangle mesh (``.stl``, ``.ply``, ``.obj``; :mod:`casws.mesh`).
    progress : bool or callable
        One line per slice (stderr, or to the callable).
    cancel : object with ``is_set()``, optional
        Once set, the slices being traced stop, none is started, and the volume is stopped.
    max_slices : int
        Most slices traced.
    **options
        Trace options of every slice (``resolution``, ``chord_length``, ``time_limit``, ...).

    Returns
    -------
    Volume

    Raises
    ------
    ModelError, ValueError
        A bad model, a planar model, or bad arguments.
    """
    from .model import Manipulator, load_model
    from .volume_result import Volume
    t0 = time.perf_counter()
    model = load_model(model) if isinstance(model, (str, Path)) else model
    if isinstance(model, Manipulator):
        raise ModelError(model.source, "base", "a volume is for spatial models (three coordinates per joint)")
    _check(orientation, z_range, tolerance, workers, max_slices)
    if export is not None:
        from .mesh import check_mesh_path
        export = check_mesh_path(export, out)
    orientation = tuple(float(a) for a in orientation)
    say = _say(progress, t0)
    full, intervals = z_extent(model, orientation, z_range)
    say(f"z range [{full[0]:.6g}, {full[1]:.6g}]: {len(intervals)} occupied interval(s) "
        + ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b, _, _ in intervals))
    vol = Volume(model=model.name, source=str(model.source), method=method, solver=solver, orientation=orientation,
                 z_range=full, requested=None if z_range is None else tuple(map(float, z_range)), tolerance=tolerance,
                 intervals=[(a, b) for a, b, _, _ in intervals], options=dict(options))
    rows = {z: _end_row(z) for a, b, ea, eb in intervals for z, end in ((a, ea), (b, eb)) if end}
    spec = {"data": json.dumps(model_data(model)), "source": str(model.source), "orientation": orientation,
            "method": method, "solver": solver, "trace": dict(options)}
    vol.workers = _refine(vol, rows, _first_panels(intervals), spec, workers, dask, cancel, say, max_slices,
                          min_width=sum(b - a for a, b, _, _ in intervals) / 64.0)
    vol.slices = [rows[z] for z in sorted(rows)]
    vol.seconds = time.perf_counter() - t0
    if out is not None:
        vol.save(out)
    if export is not None:
        from .mesh import export_mesh
        export_mesh(vol, export)
    return vol


def _refine(vol, rows, panels, spec, workers, dask, cancel, say, max_slices, min_width) -> int:
    """Trace the panels' slices round by round and split panels until the tolerance (step 2);
    sets ``vol.volume``, ``vol.error``, ``vol.stopped``; returns the number of workers."""
    from .interrupt import shared_flag
    from .sweep import _cpu_count, _map_dask, _map_local, dask_client, local_pool
    n = max(1, min(workers or _cpu_count(), 4))
    with shared_flag(cancel if (dask is not None or n > 1) else None) as flag:
        flag = cancel if flag is None else flag
        trace = {**spec["trace"], **({} if flag is None else {"cancel": flag})}
        with _runner(n, dask, dask_client, local_pool) as run:
            while True:
                todo = sorted({z for p in panels for z in p if z not in rows})
                if len(rows) + len(todo) > max_slices + sum(1 for r in rows.values() if not r["traced"]):
                    vol.stopped = f"the slice budget ({max_slices}) ran out before the tolerance was met"
                    break
                specs = [{**spec, "z": z, "trace": trace} for z in todo]

                def done(sp, res, total=len(todo)):
                    rows[sp["z"]] = {"z": sp["z"], "traced": True, **res["row"]}
                    r = rows[sp["z"]]
                    say(f"slice z = {sp['z']:.6g}: area {r['area'] if r['area'] is not None else float('nan'):.6g}, "
                        f"{r['components']} components, {r['voids']} voids"
                        + ("" if r["complete"] else f", INCOMPLETE ({r['error']})"))
                    if res.get("result") is not None:
                        vol.results[sp["z"]] = res["result"]
                if dask is not None:
                    _map_dask(specs, run, n, done, fn=_run_slice)
                else:
                    _map_local(specs, n, done, flag, fn=_run_slice, pool=run)
                if flag is not None and flag.is_set():
                    vol.stopped = "interrupted"
                    break
                split = _to_split(rows, panels, vol.tolerance, min_width)
                vol.volume = float(sum(_simpson(rows, p) for p in panels))
                vol.error = float(sum(_panel_error(rows, p) for p in panels))
                say(f"{len(panels)} panels: volume {vol.volume:.8g}, estimated error {vol.error:.3g}")
                if not split:
                    break
                panels = _split(panels, split)
    return n


def _split(panels, split) -> list:
    keep = set(split)
    out = []
    for a, m, b in panels:
        if (a, m, b) in keep:
            out += [(a, 0.5 * (a + m), m), (m, 0.5 * (m + b), b)]
        else:
            out.append((a, m, b))
    return out


class _runner:
    """The pool (local processes; None in this process) or the Dask client of all rounds."""

    def __init__(self, n, dask, dask_client, local_pool):
        self.n, self.dask, self.client, self.pool = n, dask, dask_client, local_pool
        self.ctx = None

    def __enter__(self):
        if self.dask is not None:
            self.ctx = self.client(self.dask, self.n)
        elif self.n > 1:
            self.ctx = self.pool(self.n)
        return None if self.ctx is None else self.ctx.__enter__()

    def __exit__(self, *exc):
        return None if self.ctx is None else self.ctx.__exit__(*exc)


def _check(orientation, z_range, tolerance, workers, max_slices) -> None:
    if len(tuple(orientation)) != 3 or not all(math.isfinite(float(a)) for a in orientation):
        raise ValueError(f"--orientation: must be three finite angles (roll, pitch, yaw), got {orientation!r}")
    if z_range is not None and not (len(z_range) == 2 and float(z_range[0]) < float(z_range[1])):
        raise ValueError(f"--z-range: must be ZMIN ZMAX with ZMIN < ZMAX, got {z_range!r}")
    if not 0 < float(tolerance) < 1:
        raise ValueError(f"--tolerance: must be a relative error in (0, 1), got {tolerance!r}")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"--workers: must be a positive integer, got {workers!r}")
    if not (isinstance(max_slices, int) and max_slices >= 2 * FIRST_PANELS + 1):
        raise ValueError(f"max_slices: must be an integer of at least {2 * FIRST_PANELS + 1}, got {max_slices!r}")


def _say(progress, t0):
    if callable(progress):
        return progress
    if progress:
        return lambda line: print(f"[casws volume {time.perf_counter() - t0:6.2f}s] {line}", file=sys.stderr,
                                  flush=True)
    return lambda line: None


# -------------------------------------------------------------------- CLI
def _parser():
    ap = ArgumentParser(prog="python -m casws.volume",
                        description="The volume of a spatial platform's constant-orientation workspace, from "
                                    "adaptive slices each traced completely.")
    ap.add_argument("model", help="spatial model YAML file")
    ap.add_argument("--orientation", nargs=3, metavar=("ROLL", "PITCH", "YAW"), default=["0", "0", "0"],
                    help="R = Rz(yaw) Ry(pitch) Rx(roll) (default 0 0 0; radians or with a trailing 'deg')")
    ap.add_argument("--z-range", nargs=2, metavar=("ZMIN", "ZMAX"), default=None,
                    help="clip the heights to [ZMIN, ZMAX] (default: where the legs reach)")
    ap.add_argument("--tolerance", type=float, default=0.01,
                    help="the estimated relative error to reach (default 0.01)")
    ap.add_argument("--workers", type=int, default=None, metavar="N",
                    help="local worker processes (default min(CPUs, 4)); with --dask local, its workers")
    ap.add_argument("--dask", default=None, metavar="ADDRESS",
                    help="trace the slices on a dask.distributed scheduler at ADDRESS, or on a LocalCluster for "
                         "'local'; needs the dask extra")
    ap.add_argument("--method", choices=("chord", "ray"), default="chord", help="tracing method (default chord)")
    ap.add_argument("--solver", choices=("lfopc", "ipopt"), default="lfopc", help="NLP backend (default lfopc)")
    ap.add_argument("--resolution", type=float, default=None, metavar="R",
                    help="each slice's classification resolution (casws.trace --resolution)")
    ap.add_argument("--out", required=True, metavar="DIR", help="write volume.json, slices/ and volume.png here")
    ap.add_argument("--export", default=None, metavar="FILE",
                    help="also write a closed triangle mesh of the volume: .stl, .ply or .obj (needs the mesh "
                         "extra: pip install 'casws[mesh]')")
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr and no summary")
    return ap


def main(argv=None) -> int:
    """Command-line entry point; the exit status (0 complete, 1 not, 2 bad input)."""
    with one_line_warnings():
        return _main(argv)


def _main(argv) -> int:
    from .interrupt import Interrupt
    from .spatial.options import numbers
    argv = sys.argv[1:] if argv is None else argv
    args = _parser().parse_args(protect_negative_values(argv, {"--orientation": 3, "--z-range": 2}))
    try:
        orientation = numbers("--orientation", args.orientation, angle=True)
        z_range = None if args.z_range is None else numbers("--z-range", args.z_range)
        options = {} if args.resolution is None else {"resolution": args.resolution}
        if args.resolution is not None and not 1e-5 <= args.resolution <= 0.1:
            raise ValueError(f"--resolution: must be in [1e-5, 0.1], got {args.resolution}")
        if Path(args.out).exists() and not Path(args.out).is_dir():
            raise ValueError(f"--out: {args.out} is not a folder")
        with Interrupt(quiet=args.quiet) as stop:
            vol = volume(args.model, orientation, z_range, args.tolerance, method=args.method, solver=args.solver,
                         workers=args.workers, dask=args.dask, out=args.out, export=args.export,
                         progress=not args.quiet, cancel=stop.flag, **options)
    except (ModelError, ValueError) as exc:
        return cli_error(exc)
    if not args.quiet:
        print(vol.summary())
        print(f"wrote {args.out}" + (f", {args.export}" if args.export else ""))
    if stop.status is not None:
        return stop.status
    return 0 if vol.complete else 1


class _CallableModule(types.ModuleType):
    """``casws.volume(model, ...)`` works whether ``casws.volume`` is this module or :func:`volume`."""

    def __call__(self, *args, **kwargs):
        return volume(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule


if __name__ == "__main__":
    from .cli import exit_now, run
    exit_now(run(main))
