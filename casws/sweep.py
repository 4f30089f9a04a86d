"""Design sweeps: trace every combination of varied model parameters, in parallel.

``python -m casws.sweep MODEL.yaml --vary l1.max=-25%,0,+25% --vary l2.max=-25%,0,+25%``
traces the Cartesian product of the varied values (here 3 x 3 designs, as in
the thesis's Figures 3-3 to 3-6), on local processes or on a Dask cluster,
and writes ``DIR/sweep.csv``, ``DIR/sweep.json``, one result per design in
``DIR/designs/`` and the figure ``DIR/sweep.png``.

Keys (``KEY`` of ``--vary KEY=VALUES``) name a numeric leaf of the model file:

* ``<leg>.min``, ``<leg>.max``: a leg's length limits (``l1.max``);
* ``xi<k>.min``, ``zeta<k>.max``, ...: a joint limit that the model gives, named
  like its constraint (k is the leg's 1-based position in ``legs``);
* ``phi.min``, ``phi.max``: the orientation limits;
* ``base.<J>.x``, ``platform.<J>.y``, ...: a joint coordinate;
* any numeric leaf by its path in the file: ``triangle.r1``, ``legs[0].max``,
  ``orientation[1]``, ``base.A[0]``.

Values (comma separated): ``-25%`` or ``+10%`` change the nominal value by that
fraction of itself (value = nominal * (1 + p/100)); ``0`` is the nominal value;
``=VALUE`` is an absolute value in the model's own number syntax (``=3.5``,
``=sqrt(2)``, ``=-60deg``).  A bare number other than 0 is refused as
ambiguous.  Each design is the model file's data with the varied leaves
replaced, validated again by :func:`casws.model.model_from_dict`; a design that
the validation rejects, whose trace fails or is incomplete is a row with its
error.
"""

from __future__ import annotations

import copy
import csv
import inspect
import io
import itertools
import math
import os
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

from .design import leaf, parse_value, resolve_key, set_leaf
from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings, protect_negative_values
from .expr import ExprError, parse_number
from .fileio import save_figure, write_json, write_text
from .workspaces import CLASS_OPTIONS, CLASSES, add_class_arguments, check_spec, class_arguments

__all__ = ["Vary", "Sweep", "SweepError", "parse_vary", "run_sweep", "main"]

SCHEMA = "casws.sweep/1"
METHODS = ("chord", "ray")
SOLVERS = ("lfopc", "ipopt")
class SweepError(ValueError):
    """Bad sweep input that is not about the model file (``--workers``, ``--dask``, ``--workspace``)."""


@dataclass(frozen=True)
class Vary:
    """One varied parameter.

    Attributes
    ----------
    key : str
        The key as given (``l1.max``).
    path : tuple
        The leaf's path in the model data (``("legs", 0, "max")``).
    nominal : float
        The model file's value (radians for angles).
    values : tuple of float
        The values of the sweep, in the order given.
    labels : tuple of str
        The value specifications as given (``-25%``, ``0``, ``=3.5``).
    """

    key: str
    path: tuple
    nominal: float
    values: tuple
    labels: tuple


def parse_vary(text, data, source="<dict>") -> Vary:
    """Parse one ``KEY=VALUES`` against the model data.

    Parameters
    ----------
    text : str or (str, sequence)
        ``"l1.max=-25%,0,+25%"``, or a pair ``(key, values)`` whose values are
        specifications (``"-25%"``, ``"0"``, ``"=3.5"``) or numbers (absolute).
    data : dict
        The model file's data (as loaded from YAML).
    source : str
        The model file, for error messages.

    Raises
    ------
    ModelError
        ``<source>: <key>: <what is wrong>``.
    """
    src = str(source)
    if isinstance(text, str):
        key, eq, rest = text.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ModelError(src, text or "--vary", "expected KEY=VALUES, e.g. l1.max=-25%,0,+25%")
        specs = [s.strip() for s in rest.split(",")]
    else:
        key, specs = text
        specs = [s.strip() if isinstance(s, str) else s for s in specs]
    path = resolve_key(data, key, src)
    try:
        nominal = parse_number(leaf(data, path))
    except (ExprError, TypeError) as exc:
        raise ModelError(src, key, f"the model's value is not a number ({exc})") from None
    if not specs or specs == [""]:
        raise ModelError(src, key, "no values given")
    values, labels = [], []
    for spec in specs:
        if spec == "":
            raise ModelError(src, key, "empty value in the list")
        value, label = parse_value(spec, nominal, key, src)
        values.append(value)
        labels.append(label)
    return Vary(key, path, float(nominal), tuple(values), tuple(labels))


# --------------------------------------------------------------- result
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
            title = "\n".join(_describe(v.key, lab, row[v.key], 4) for v, lab in zip(self.varies, row["labels"]))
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


def _describe(key, label, value, digits) -> str:
    """``l1.max = 2.438 (-25%)``; an absolute value without its label."""
    text = f"{key} = {value:.{digits}g}"
    return text if label.startswith("=") else f"{text} ({label})"


def _wrap(text, width):
    import textwrap
    return "\n".join(textwrap.wrap(str(text), width)[:6])


# ---------------------------------------------------------------- designs
def _error_row(index, varies, values, what, seconds=0.0) -> dict:
    row = {"design": index, **{v.key: x for v, x in zip(varies, values)}, "area": None, "components": None,
           "voids": None, "complete": False, "seconds": seconds, "subproblems": None, "failures": None,
           "error": " ".join(str(what).split())}
    return row


def _run_design(spec) -> dict:
    """Trace one design (in a worker process); never raises.

    ``spec``: ``index``, ``data`` (the design's model data), ``source``,
    ``method``, ``solver``, ``trace`` (keyword arguments of trace_workspace).
    Returns ``{"row": {...}, "result": casws.result/1 document or None}``.
    """
    from .model import model_from_dict
    from .tracing import TraceError, trace_workspace
    t0 = time.perf_counter()
    row = {"area": None, "components": None, "voids": None, "complete": False, "subproblems": None,
           "failures": None, "error": ""}
    result = None
    try:
        model = model_from_dict(spec["data"], source=spec["source"])
        ws = trace_workspace(model, method=spec["method"], solver=spec["solver"], **spec["trace"])
        result = ws.to_dict()
        row.update(area=ws.area, components=ws.n_components, voids=ws.n_voids, complete=bool(ws.complete),
                   subproblems=ws.stats.get("subproblems"), failures=ws.stats.get("failed"))
        if not ws.complete:
            row["error"] = "incomplete: " + "; ".join(ws.missing)
    except ModelError as exc:
        row["error"] = f"invalid model: {exc.keypath}: {exc.what}"
    except TraceError as exc:
        row["error"] = f"trace failed: {exc}"
    except Exception as exc:  # a design's failure is its row, never the sweep's
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["error"] = " ".join(row["error"].split())
    row["seconds"] = time.perf_counter() - t0
    return {"row": row, "result": result}


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


_NOT_RUN = {"row": {"error": "not run: interrupted"}, "result": None}


def _map_local(specs, workers, done, cancel=None):
    """Run the specs on ``workers`` local processes (in this process when 1); call ``done(spec, out)``.
    Once ``cancel`` is set, the designs not started are not run (their rows say so)."""
    if workers == 1:
        for spec in specs:
            done(spec, _NOT_RUN if cancel is not None and cancel.is_set() else _run_design(spec))
        return
    import multiprocessing
    from concurrent.futures import CancelledError, FIRST_COMPLETED, ProcessPoolExecutor, wait
    from .interrupt import ignore_interrupts
    # spawn: fresh interpreters, nothing inherited from a caller that may hold threads or compiled state.
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=ignore_interrupts) as pool:
        futures = {pool.submit(_run_design, spec): spec for spec in specs}
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            for fut in finished:
                try:
                    out = fut.result()
                except CancelledError:
                    out = _NOT_RUN
                except Exception as exc:  # the worker process died (BrokenProcessPool) or the result did not pickle
                    out = {"row": {"error": f"worker failed: {type(exc).__name__}: {exc}"}, "result": None}
                done(futures[fut], out)
            if cancel is not None and cancel.is_set():
                for fut in pending:
                    fut.cancel()              # not started yet: never started; running ones stop by the flag


def _map_dask(specs, address, workers, done):
    """Run the specs on a dask.distributed cluster (``"local"``: a LocalCluster of ``workers`` processes)."""
    try:
        import distributed
    except ImportError:
        raise SweepError("--dask: dask.distributed is not installed; pip install 'casws[dask]'") from None
    cluster = None
    try:
        if isinstance(address, distributed.Client):
            client, own = address, False
        else:
            if address == "local":
                cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                   dashboard_address=None)
                address = cluster.scheduler_address
            try:
                client, own = distributed.Client(address, timeout=30), True
            except (OSError, TimeoutError, ValueError) as exc:
                raise SweepError(f"--dask: cannot connect to {address}: {exc}") from None
        try:
            futures = client.map(_run_design, specs, pure=False)
            by_key = {f.key: spec for f, spec in zip(futures, specs)}
            for fut in distributed.as_completed(futures):
                try:
                    out = fut.result()
                except Exception as exc:  # a lost worker or an unpicklable result: that design's row
                    out = {"row": {"error": f"worker failed: {type(exc).__name__}: {exc}"}, "result": None}
                done(by_key[fut.key], out)
        finally:
            if own:
                client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _progress_fn(progress):
    if callable(progress):
        return progress
    if progress:
        return lambda line: print(line, file=sys.stderr, flush=True)
    return lambda line: None


def run_sweep(model, vary, *, method="chord", solver="lfopc", workspace="maximal", phi=None, phi_range=None,
              workers=None, dask=None, out=None, progress=False, cancel=None, **options) -> Sweep:
    """Trace every combination of the varied values.

    Parameters
    ----------
    model : str or path
        The model file.
    vary : sequence
        ``"KEY=VALUES"`` strings or ``(key, values)`` pairs (see the module docstring).
    method : {"chord", "ray"}
    solver : {"lfopc", "ipopt"}
    workspace : {"maximal", "constant", "inclusive", "total", "dextrous"}
        With ``phi`` and ``phi_range`` (radians), forwarded to
        :func:`casws.trace_workspace` (checked by :func:`casws.workspaces.check_spec`).
    workers : int or None
        Local processes (default min(CPUs, designs)); 1 runs in this process.
        With ``dask="local"``, the LocalCluster's worker processes.
    dask : None, str or distributed.Client
        A scheduler address, ``"local"`` (a LocalCluster) or a Client:
        run the designs on that cluster instead of local processes.
    out : str or path, optional
        Write the files of :meth:`Sweep.save` there.
    progress : bool or callable
        One line per finished design (stderr, or to the callable).
    cancel : object with ``is_set()``, optional
        Once set (:class:`casws.interrupt.Interrupt`), the designs being traced stop at their next
        sub-problem with their partial results, and those not started are not run;
        ``Sweep.stopped`` is then ``"interrupted"``.
    **options
        Further keyword arguments of trace_workspace (``chord_length``, ``resolution``,
        ``time_limit`` per design, ...).

    Returns
    -------
    Sweep

    Raises
    ------
    ModelError
        A bad model file, key or value.
    SweepError
        Bad ``workers``, ``dask`` or ``workspace``.
    """
    from .fileio import MODEL_BYTES, load_yaml
    from .model import model_from_dict
    from .tracing import TraceOptions, trace_workspace
    if method not in METHODS:
        raise SweepError(f"--method: must be one of {', '.join(METHODS)}, got {method!r}")
    if workspace not in CLASSES:
        raise SweepError(f"--workspace: must be one of {', '.join(CLASSES)}, got {workspace!r}")
    if solver not in SOLVERS:
        raise SweepError(f"--solver: must be one of {', '.join(SOLVERS)}, got {solver!r}")
    known = ({f.name for f in fields(TraceOptions)} | set(inspect.signature(trace_workspace).parameters)) - {
        "model", "method", "solver", "options", "workspace", "phi", "phi_range"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise SweepError(f"unknown trace option {unknown[0]!r} (known: {', '.join(sorted(known))})")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise SweepError(f"--workers: must be a positive integer, got {workers!r}")
    src = str(model)
    data = load_yaml(src, MODEL_BYTES)                 # read once, under the limits of casws.fileio
    base_model = model_from_dict(copy.deepcopy(data), source=src)     # validates it, with its messages
    if isinstance(vary, str):
        vary = [vary]
    elif isinstance(vary, dict):
        vary = list(vary.items())
    varies = [parse_vary(v, data, src) for v in vary]
    if not varies:
        raise ModelError(src, "--vary", "give at least one KEY=VALUES")
    for a, b in itertools.combinations(varies, 2):
        if a.path == b.path:
            raise ModelError(src, b.key, f"varied twice (also as {a.key})")

    try:
        workspace, phi, phi_range = check_spec(workspace, phi, phi_range)
    except ValueError as exc:
        raise SweepError(str(exc)) from None
    trace = dict(options)
    if workspace != "maximal":
        trace.update(workspace=workspace, phi=phi, phi_range=phi_range)

    sweep = Sweep(model=base_model.name, source=src, method=method, solver=solver, workspace=workspace,
                  varies=varies, options={"phi": phi, "phi_range": None if phi_range is None else list(phi_range),
                                          **options})
    combos = list(itertools.product(*(v.values for v in varies)))
    label_combos = list(itertools.product(*(v.labels for v in varies)))
    sweep.rows = [None] * len(combos)
    sweep.results = [None] * len(combos)
    say = _progress_fn(progress)
    finished = [0]

    def record(index, row, result):
        values = combos[index]
        full = _error_row(index, varies, values, "")
        full.update(row)
        full["labels"] = list(label_combos[index])
        sweep.rows[index], sweep.results[index] = full, result
        finished[0] += 1
        what = ", ".join(_describe(v.key, lab, x, 6) for v, lab, x in zip(varies, label_combos[index], values))
        status = (f"area {full['area']:.6g}, {full['components']} components, {full['voids']} voids"
                  if full["complete"] else ("FAILED: " if result is None else "") + full["error"])
        say(f"[casws sweep {finished[0]}/{len(combos)}] design {index}: {what}: {status} ({full['seconds']:.1f} s)")

    specs = []
    for index, values in enumerate(combos):
        d = copy.deepcopy(data)
        for v, x in zip(varies, values):
            set_leaf(d, v.path, x)
        design_src = f"{src} (design {index})"
        try:
            model_from_dict(d, source=design_src)      # an invalid design is a row at once, never dispatched
        except ModelError as exc:
            record(index, {"error": f"invalid model: {exc.keypath}: {exc.what}"}, None)
            continue
        specs.append({"index": index, "data": d, "source": design_src, "method": method, "solver": solver,
                      "trace": trace})

    n = min(workers or _cpu_count(), max(1, len(specs)))

    def done(spec, res):
        record(spec["index"], res["row"], res["result"])

    if specs:
        from .interrupt import shared_flag
        with shared_flag(cancel if (dask is not None or n > 1) else None) as flag:
            flag = cancel if flag is None else flag
            if flag is not None:
                for spec in specs:
                    spec["trace"] = {**spec["trace"], "cancel": flag}
            if dask is not None:
                _map_dask(specs, dask, n, done)
            else:
                _map_local(specs, n, done, flag)
    if cancel is not None and cancel.is_set():
        sweep.stopped = "interrupted"
    if out is not None:
        sweep.save(out)
    return sweep


# -------------------------------------------------------------------- CLI
def _parser():
    ap = ArgumentParser(prog="python -m casws.sweep",
                        description="Trace every combination of varied model parameters (a design sweep), "
                                    "in parallel.")
    ap.add_argument("model", help="model YAML file")
    ap.add_argument("--vary", action="append", default=[], metavar="KEY=VALUES", required=True,
                    help="a varied parameter and its values, e.g. l1.max=-25%%,0,+25%% (relative), "
                         "base.B.x==3.5,=4 (absolute); repeat for a product of designs")
    add_class_arguments(ap)
    ap.add_argument("--method", choices=METHODS, default="chord", help="tracing method (default chord)")
    ap.add_argument("--solver", choices=SOLVERS, default="lfopc", help="NLP backend (default lfopc)")
    ap.add_argument("--chord-length", type=float, default=None, metavar="L",
                    help="chord length of problem (b) for every design (default: each design's mean actuator "
                         "range / 20)")
    ap.add_argument("--workers", type=int, default=None, metavar="N",
                    help="local worker processes (default min(CPUs, designs)); with --dask local, its workers")
    ap.add_argument("--dask", default=None, metavar="ADDRESS",
                    help="run the designs on a dask.distributed scheduler at ADDRESS (tcp://host:8786), or on a "
                         "LocalCluster started here for 'local'; needs the dask extra")
    ap.add_argument("--out", default="sweep", metavar="DIR", help="output folder (default ./sweep)")
    ap.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                    help="stop each design's trace after SECONDS of wall time (its row and result then say "
                         "what is missing)")
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr and no summary")
    return ap


def main(argv=None) -> int:
    """Command-line entry point; returns the exit status (0 every design complete, 1 not, 2 bad input)."""
    with one_line_warnings():
        return _main(argv)


def _main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = _parser().parse_args(protect_negative_values(argv, CLASS_OPTIONS))
    try:
        workspace, phi, phi_range = class_arguments(args)
    except ValueError as exc:
        return cli_error(exc)
    if args.chord_length is not None and not args.chord_length > 0:
        return cli_error(f"--chord-length: must be a positive number, got {args.chord_length}")
    from .interrupt import Interrupt
    from .trace import check_time_limit
    try:
        check_time_limit(args.time_limit)
    except ValueError as exc:
        return cli_error(exc)
    limits = {} if args.time_limit is None else {"time_limit": args.time_limit}
    with Interrupt(quiet=args.quiet) as stop:
        try:
            sweep = run_sweep(args.model, args.vary, method=args.method, solver=args.solver, workspace=workspace,
                              phi=phi, phi_range=phi_range, workers=args.workers, dask=args.dask, out=args.out,
                              progress=not args.quiet, cancel=stop.flag, chord_length=args.chord_length,
                              **limits)
        except (ModelError, SweepError) as exc:
            return cli_error(exc)
    if stop.status is not None:
        n = len(sweep.rows)
        print(f"casws: interrupted: {n - sweep.n_failed} of {n} designs complete; "
              f"{Path(args.out) / 'sweep.json'} says \"complete\": false", file=sys.stderr)
        return stop.status
    if not args.quiet:
        n = len(sweep.rows)
        print(f"{n} designs: {n - sweep.n_failed} complete, {sweep.n_failed} failed or incomplete")
        files = ["sweep.csv", "sweep.json", "designs/"] + (["sweep.png"] if len(sweep.varies) <= 2 else [])
        print(f"wrote {', '.join(str(Path(args.out) / f) for f in files)}")
        if len(sweep.varies) > 2:
            print(f"no figure: {len(sweep.varies)} varied keys (a figure needs one or two)")
    return 0 if sweep.complete else 1


if __name__ == "__main__":
    sys.exit(main())
