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

import contextlib
import copy
import inspect
import itertools
import os
import sys
import time
from dataclasses import dataclass, fields
from pathlib import Path

from .design import leaf, parse_value, resolve_key, set_leaf
from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings, protect_negative_values
from .expr import ExprError, parse_number
from .sweep_result import SCHEMA, Sweep, describe
from .workspaces import CLASS_OPTIONS, CLASSES, add_class_arguments, check_spec, class_arguments

__all__ = ["Vary", "Sweep", "SweepError", "parse_vary", "run_sweep", "main", "SCHEMA"]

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


def local_pool(workers):
    """The process pool of :func:`_map_local` (``with local_pool(n) as pool``), to keep across
    several calls (casws.volume's rounds of slices)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from .interrupt import ignore_interrupts
    # spawn: fresh interpreters, nothing inherited from a caller that may hold threads or compiled state.
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=ignore_interrupts)


def _map_local(specs, workers, done, cancel=None, fn=_run_design, pool=None):
    """Run ``fn`` on the specs on ``workers`` local processes (in this process when 1 and no
    ``pool`` is given; else on ``pool``, :func:`local_pool`, kept open); call ``done(spec, out)``.
    Once ``cancel`` is set, the specs not started are not run (their rows say so)."""
    if workers == 1 and pool is None:
        for spec in specs:
            done(spec, _NOT_RUN if cancel is not None and cancel.is_set() else fn(spec))
        return
    from concurrent.futures import CancelledError, FIRST_COMPLETED, wait
    with contextlib.nullcontext(pool) if pool is not None else local_pool(workers) as run:
        futures = {run.submit(fn, spec): spec for spec in specs}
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


@contextlib.contextmanager
def dask_client(address, workers):
    """A dask.distributed Client for ``address`` (a scheduler address, ``"local"``: a LocalCluster
    of ``workers`` processes, or a Client, kept open), closed (with its cluster) at the end."""
    try:
        import distributed
    except ImportError:
        raise SweepError("--dask: dask.distributed is not installed; pip install 'casws[dask]'") from None
    if isinstance(address, distributed.Client):
        yield address
        return
    cluster = None
    try:
        if address == "local":
            cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               dashboard_address=None)
            address = cluster.scheduler_address
        try:
            client = distributed.Client(address, timeout=30)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"--dask: cannot connect to {address}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _map_dask(specs, address, workers, done, fn=_run_design):
    """Run ``fn`` on the specs on a dask.distributed cluster (:func:`dask_client`)."""
    with dask_client(address, workers) as client:
        import distributed
        futures = client.map(fn, specs, pure=False)
        by_key = {f.key: spec for f, spec in zip(futures, specs)}
        for fut in distributed.as_completed(futures):
            try:
                out = fut.result()
            except Exception as exc:  # a lost worker or an unpicklable result: that spec's row
                out = {"row": {"error": f"worker failed: {type(exc).__name__}: {exc}"}, "result": None}
            done(by_key[fut.key], out)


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
    from .model import model_from_dict, planar
    _check_arguments(method, workspace, solver, workers, options)
    src = str(model)
    data = load_yaml(src, MODEL_BYTES)                 # read once, under the limits of casws.fileio
    base_model = planar(model_from_dict(copy.deepcopy(data), source=src))     # validates it, with its messages
    varies = _varies(vary, data, src)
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
    record = _Recorder(sweep, combos, _progress_fn(progress))
    specs = []
    for index, values in enumerate(combos):
        spec = _design_spec(data, src, index, varies, values, record)
        if spec is not None:
            specs.append({**spec, "method": method, "solver": solver, "trace": trace})
    if specs:
        _run_specs(specs, min(workers or _cpu_count(), max(1, len(specs))), dask, cancel, record)
    if cancel is not None and cancel.is_set():
        sweep.stopped = "interrupted"
    if out is not None:
        sweep.save(out)
    return sweep


def _check_arguments(method, workspace, solver, workers, options) -> None:
    """Raise :class:`SweepError` for a bad method, workspace class, solver, trace option or
    ``workers`` of :func:`run_sweep`, in that order."""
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


def _varies(vary, data, src) -> list:
    """The :class:`Vary` of each ``KEY=VALUES`` of ``vary`` (a string, a sequence or a mapping of
    key to values): at least one, each leaf varied once."""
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
    return varies


class _Recorder:
    """Puts each finished design's row and result into the sweep and says one line about it.

    Parameters
    ----------
    sweep : Sweep
        Its ``varies`` are the sweep's; its ``rows`` and ``results`` are set to one None per
        design here.
    combos : list of tuple
        The varied values of every design, in product order.
    say : callable
        Takes the progress line.
    """

    def __init__(self, sweep, combos, say):
        self.sweep, self.combos, self.say, self.finished = sweep, combos, say, 0
        self.labels = list(itertools.product(*(v.labels for v in sweep.varies)))
        sweep.rows = [None] * len(combos)
        sweep.results = [None] * len(combos)

    def __call__(self, index, row, result):
        """Record design ``index``: its ``row`` (on top of an error row of its values) and its
        ``result`` (a ``casws.result/1`` document or None)."""
        varies, values, labels = self.sweep.varies, self.combos[index], self.labels[index]
        full = _error_row(index, varies, values, "")
        full.update(row)
        full["labels"] = list(labels)
        self.sweep.rows[index], self.sweep.results[index] = full, result
        self.finished += 1
        what = ", ".join(describe(v.key, lab, x, 6) for v, lab, x in zip(varies, labels, values))
        status = (f"area {full['area']:.6g}, {full['components']} components, {full['voids']} voids"
                  if full["complete"] else ("FAILED: " if result is None else "") + full["error"])
        self.say(f"[casws sweep {self.finished}/{len(self.combos)}] design {index}: {what}: {status} "
                 f"({full['seconds']:.1f} s)")


def _design_spec(data, src, index, varies, values, record):
    """The model data of design ``index`` (``data`` with the varied leaves set to ``values``) as
    ``{"index", "data", "source"}``; None for an invalid design, recorded at once as a row."""
    from .model import model_from_dict
    d = copy.deepcopy(data)
    for v, x in zip(varies, values):
        set_leaf(d, v.path, x)
    design_src = f"{src} (design {index})"
    try:
        model_from_dict(d, source=design_src)      # an invalid design is a row at once, never dispatched
    except ModelError as exc:
        record(index, {"error": f"invalid model: {exc.keypath}: {exc.what}"}, None)
        return None
    return {"index": index, "data": d, "source": design_src}


def _run_specs(specs, n, dask, cancel, record) -> None:
    """Trace the designs ``specs`` on ``n`` local processes or on the Dask cluster ``dask``,
    recording each; with ``cancel`` (shared with the workers), stopped once it is set."""
    from .interrupt import shared_flag

    def done(spec, res):
        record(spec["index"], res["row"], res["result"])

    with shared_flag(cancel if (dask is not None or n > 1) else None) as flag:
        flag = cancel if flag is None else flag
        if flag is not None:
            for spec in specs:
                spec["trace"] = {**spec["trace"], "cancel": flag}
        if dask is not None:
            _map_dask(specs, dask, n, done)
        else:
            _map_local(specs, n, done, flag)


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
