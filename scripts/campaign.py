"""The random-design campaign of issue 12: every design traced as a whole process, checked against the grid.

For every design of a manifest written by ``scripts/random_designs.py`` (``DIR/designs.json``) this
runs the whole process

    python -m casws.trace DESIGN.yaml --method M --solver S --out X.json --plot X.png --quiet

as a subprocess in its own process group, so that the wall time includes Python's start-up and the
plot, and a hang is bounded: after ``--timeout`` seconds the group is killed.  Then, in the same
worker, the result is compared with the exact grid of the same class (``scripts/campaign_check.py``:
area, every traced point's membership, Hausdorff distances both ways, component and void counts,
simple non-crossing loops).  A run's verdict is ``correct`` (complete and every check passes),
``limited`` (complete, and the only failed check is a count of components or voids that the
result's own limitations account for: loops that come within the resolution of each other),
``incomplete`` (the result says ``complete: false``), ``WRONG`` (it says complete and a check
fails otherwise), ``timeout`` or ``error`` (an exit status other than 0 and 1, no JSON, or an
exit status that disagrees with the result).

Designs of the spatial families (issue 24, scripts/spatial_designs.py) are traced in their two
planes instead, the slice (``--z Z --orientation R P Y``) and the orientation workspace
(``--position X Y Z --yaw YAW``) through the nominal pose, and judged by the independent
reference of tests/spatial_reference.py (:func:`spatial_designs.judge_plane`: area, every point
on the boundary, the grid's boundary covered, component and void counts).

With ``--classes`` the constant, inclusive and total classes of each design are traced too, with
the manifest's PHI and ranges (radians on the command line), against the grid of the same class;
``--no-maximal`` leaves the maximal workspace out.  Designs of the ``singularity`` family (issue 23)
are traced in their constant and total classes always, and never in the maximal one.

Results: ``DIR2/campaign.md`` (the summary lines, a table per run, and the details of every run
that is not correct), ``DIR2/campaign.json`` (schema ``casws.campaign/1``), and the traces'
JSON and PNG files in ``DIR2/runs/``.  The summary lines are printed as well, e.g.

    chord/lfopc maximal: 97 of 100 correct, 0 limited, 3 incomplete, 0 WRONG, 0 timeout, 0 error; whole-process median 1.4 s, max 9.8 s

Usage: ``python scripts/campaign.py DIR [--method chord|ray] [--solver lfopc|ipopt] [--workers N]
[--timeout S] [--classes] [--no-maximal] [--grid N] [--limit K] [--only NAME ...] [--out DIR2]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shlex
import signal
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import campaign_check as cc  # noqa: E402

SCHEMA = "casws.campaign/1"
CLASSES = ("constant", "inclusive", "total")
PLANES = ("slice", "orientation")


# ------------------------------------------------------------------ the runs
def jobs(manifest: dict, root: Path, maximal=True, classes=False, limit=None, only=None) -> list:
    """One job per design and class: ``{design, family, file, workspace, phi, phi_range}``."""
    out = []
    designs = manifest["designs"]
    if only:
        designs = [e for e in designs if e["name"] in set(only)]
    if limit is not None:
        designs = designs[:limit]
    for e in designs:
        base = {"design": e["name"], "family": e["family"], "file": str(root / e["file"])}
        if e["family"].startswith("spatial"):         # issue 24: its two planes
            for plane in e["planes"]:
                kind = "slice" if "z" in plane else "orientation"
                out.append({**base, "workspace": kind, "phi": None, "phi_range": None,
                            "plane": {k: v for k, v in plane.items() if k != "area_fraction"}})
            continue
        singular = e["family"] == "singularity"      # issue 23: the constant and total classes
        if maximal and not singular:
            out.append({**base, "workspace": "maximal", "phi": None, "phi_range": None})
        if classes or singular:
            spec = e["classes"]
            out.append({**base, "workspace": "constant", "phi": spec["phi"], "phi_range": None})
            for w in ("total",) if singular else ("inclusive", "total"):
                out.append({**base, "workspace": w, "phi": None, "phi_range": list(spec[w])})
    return out


def job_name(job) -> str:
    return job["design"] if job["workspace"] == "maximal" else f"{job['design']}.{job['workspace']}"


def class_label(job) -> str:
    """``maximal``, ``constant 12.3 deg``, ``inclusive [-10, 20.5] deg``, a plane's title."""
    if job.get("plane"):
        from casws.result_check import slice_title
        return slice_title(job["plane"])
    if job["phi"] is not None:
        return f"{job['workspace']} {math.degrees(job['phi']):.4g} deg"
    if job["phi_range"] is not None:
        lo, hi = (math.degrees(t) for t in job["phi_range"])
        return f"{job['workspace']} [{lo:.4g}, {hi:.4g}] deg"
    return job["workspace"]


def trace_command(job, method, solver, out_json, out_png) -> list:
    """The ``python -m casws.trace`` command line of a job (angles in radians, exact repr)."""
    cmd = [sys.executable, "-m", "casws.trace", job["file"], "--method", method, "--solver", solver,
           "--out", str(out_json), "--plot", str(out_png), "--quiet"]
    if job["workspace"] not in ("maximal",) + PLANES:
        cmd += ["--workspace", job["workspace"]]
    if job["phi"] is not None:
        cmd += [f"--phi={job['phi']!r}"]
    if job["phi_range"] is not None:
        cmd += ["--phi-range", repr(job["phi_range"][0]), repr(job["phi_range"][1])]
    plane = job.get("plane") or {}
    if "z" in plane:
        cmd += [f"--z={plane['z']!r}", "--orientation", *(repr(a) for a in plane["orientation"])]
    elif "position" in plane:
        cmd += ["--position", *(repr(c) for c in plane["position"]), f"--yaw={plane['yaw']!r}"]
    return cmd


def _tagged(tag) -> list:
    """Ids of the processes whose environment carries ``CASWS_CAMPAIGN_RUN=<tag>``."""
    marker = f"CASWS_CAMPAIGN_RUN={tag}".encode()
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                if marker in (d / "environ").read_bytes().split(b"\0"):
                    found.append(int(d.name))
            except OSError:
                continue
    return found


#: Longest wait (seconds) for a run's background builds with ``builds="wait"``.
BUILD_WAIT = 300.0


def run_process(cmd, timeout, cpu_limit=None, builds="wait") -> dict:
    """Run a command in its own process group; kill the group after ``timeout`` seconds.

    ``cpu_limit`` (seconds, optional) also bounds the process's CPU time (RLIMIT_CPU): on a loaded
    machine the wall time measures the load, the CPU time the work.

    The trace leaves a background build process (casws.compiled, its own session) compiling the
    design's kernels for a next run (found by a tag in its environment).  ``builds="wait"``: it
    is let finish before the next run starts (at most :data:`BUILD_WAIT` s, not counted in the
    run's time), as for a user who traces one design after another: a kernel structure is then
    compiled for every run after its first.  ``"kill"``: it is ended at once, so that only the
    builds that land within a run are there for the next ones (most runs of a structure then
    run its kernels in CasADi's VM).  Either way it never loads the machine under the next run.
    ``cpu`` is the CPU time of the process (and of the children it waited for); ``build_wait``
    the seconds waited for the builds.
    """
    tag = f"{os.getpid()}-{time.monotonic_ns()}"
    env = {**os.environ, "CASWS_CAMPAIGN_RUN": tag}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    def limit():
        if cpu_limit:
            resource.setrlimit(resource.RLIMIT_CPU, (int(math.ceil(cpu_limit)), int(math.ceil(cpu_limit)) + 5))

    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env=env, preexec_fn=limit)
    timed_out = False
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        timed_out = True
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        out, err = proc.communicate()
    seconds = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if cpu_limit and (proc.returncode == -signal.SIGXCPU
                      or (proc.returncode == -signal.SIGKILL and cpu >= 0.9 * cpu_limit)):
        timed_out = True                     # RLIMIT_CPU: SIGXCPU at the soft limit, SIGKILL at the hard one
    left = _tagged(tag)
    t1 = time.perf_counter()
    while builds == "wait" and left and time.perf_counter() - t1 < BUILD_WAIT:
        time.sleep(0.2)
        left = _tagged(tag)
    build_wait = time.perf_counter() - t1
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return {"status": proc.returncode, "timed_out": timed_out, "seconds": seconds, "cpu": cpu,
            "left": len(left), "build_wait": build_wait, "stdout": out[-2000:], "stderr": err[-2000:]}


def run_job(job, method, solver, timeout, grid_n, runs_dir, cpu_limit=None, reuse=None, builds="wait") -> dict:
    """Trace one job as a whole process, compare with the grid, and return its row.

    ``reuse``: the job's row of an earlier campaign whose result is still in ``runs_dir``: the
    trace is not run again, only judged again (``--recheck``).  ``builds``: see :func:`run_process`.
    """
    from casws.model import load_model
    from casws.result import Workspace
    runs_dir = Path(runs_dir)
    out_json, out_png = runs_dir / f"{job_name(job)}.json", runs_dir / f"{job_name(job)}.png"
    partial = out_json.with_suffix(".incomplete.json")
    cmd = trace_command(job, method, solver, out_json, out_png)
    if reuse is not None:
        proc = {"status": reuse["status"], "timed_out": reuse["verdict"] == "timeout", "seconds": reuse["seconds"],
                "cpu": reuse.get("cpu", math.nan), "stderr": reuse.get("stderr", ""), "left": 0}
        if reuse["status"] == -signal.SIGXCPU or (reuse.get("note") or "").startswith("killed"):
            proc["timed_out"] = True
    else:
        for f in (out_json, out_png, partial):
            f.unlink(missing_ok=True)
        proc = run_process(cmd, timeout, cpu_limit, builds)
    row = {**job, "class": class_label(job), "command": shlex.join(cmd), "status": proc["status"],
           "seconds": proc["seconds"], "cpu": proc["cpu"], "build_wait": proc.get("build_wait"), "subproblems": None, "complete": None, "missing": [], "failed": [],
           "note": None}
    path = out_json if out_json.exists() else (partial if partial.exists() else None)
    row["result"] = None if path is None else str(path)
    ws = None
    if path is not None:
        try:
            ws = Workspace.from_json(path)
        except (ValueError, KeyError, TypeError, json.JSONDecodeError) as exc:
            row["note"] = f"unreadable result: {exc}"
    if ws is not None:
        row.update(complete=ws.complete, missing=list(ws.missing), subproblems=ws.stats.get("subproblems"))
        t0 = time.perf_counter()
        try:
            model = load_model(job["file"])
            if job.get("plane"):
                import spatial_designs
                n = min(grid_n, 200)
                cmp = spatial_designs.judge_plane(model, ws, job["plane"], n=n)
            else:
                cmp, n = cc.judge(model, ws, job["workspace"], job["phi"], job["phi_range"], n=grid_n)
            row["check"] = {k: v for k, v in cmp.items() if k != "failed"}
            row["check"]["grid_n"] = n
            row["failed"] = cmp["failed"]
        except Exception as exc:                # the checker's own failure: reported, never hidden
            row["note"] = f"checker failed: {type(exc).__name__}: {exc}"
            ws = None
        row["check_seconds"] = time.perf_counter() - t0
    if proc["timed_out"]:
        by_cpu = proc["status"] in (-signal.SIGXCPU, -signal.SIGKILL) and proc["seconds"] < timeout
        row["note"] = f"killed after {cpu_limit:g} s of CPU time" if by_cpu else f"killed after {timeout:g} s"
    elif ws is None and row["note"] is None:
        tail = (proc["stderr"].strip().splitlines() or ["(no output)"])[-1]
        row["note"] = f"exit status {proc['status']}, no result: {tail}"
    elif ws is not None and (proc["status"] == 0) != ws.complete:
        row["note"] = f"exit status {proc['status']} but complete: {str(ws.complete).lower()}"
    limited = ws is not None and "check" in row and cc.explained({**row["check"], "failed": row["failed"]},
                                                                  ws.limitations)
    row["limitations"] = list(ws.limitations) if ws is not None else []
    row["verdict"] = cc.verdict(proc["status"], ws is not None, bool(ws and ws.complete), row["failed"],
                                proc["timed_out"], limited)
    if row["verdict"] == "error":
        row["stderr"] = proc["stderr"]
    return row


# ------------------------------------------------------------------ the report
def summary_line(rows, label) -> str:
    """``chord/lfopc maximal: 97 of 100 correct, 3 incomplete, ...; whole-process median 1.4 s, max 9.8 s``."""
    counts = {v: sum(r["verdict"] == v for r in rows) for v in cc.VERDICTS}
    secs, cpu = [r["seconds"] for r in rows], [r["cpu"] for r in rows if not math.isnan(r["cpu"])] or [math.nan]
    timing = (f"whole-process median {statistics.median(secs):.1f} s, max {max(secs):.1f} s"
              f"{' (timeouts at their limit)' if counts['timeout'] else ''} "
              f"(CPU median {statistics.median(cpu):.1f} s, max {max(cpu):.1f} s)") if secs else "no runs"
    return (f"{label}: {counts['correct']} of {len(rows)} correct, {counts['limited']} limited, "
            f"{counts['incomplete']} incomplete, "
            f"{counts['WRONG']} WRONG, {counts['timeout']} timeout, {counts['error']} error; {timing}")


def summary_lines(rows, method, solver) -> list:
    """One line per workspace class present, and one for the classes together."""
    lines = []
    kinds = [w for w in ("maximal",) + CLASSES + PLANES if any(r["workspace"] == w for r in rows)]
    for w in kinds:
        lines.append(summary_line([r for r in rows if r["workspace"] == w], f"{method}/{solver} {w}"))
    cls = [r for r in rows if r["workspace"] in CLASSES]
    if len(kinds) > 1 and cls:
        lines.append(summary_line(cls, f"{method}/{solver} constant+inclusive+total"))
    return lines


def _f(v, fmt):
    return "" if v is None else format(v, fmt)


def table_row(r) -> str:
    """One markdown row of the campaign table."""
    c = r.get("check") or {}
    counts = ""
    if c:
        counts = f"{c['components']}c {c['voids']}v / {c['grid_components']}c {c['grid_voids']}v"
    what = ""
    if r["verdict"] == "incomplete":
        what = (r["missing"] or ["(nothing named)"])[0]
    elif r["verdict"] in ("WRONG", "limited"):
        what = r["failed"][0]
    elif r["verdict"] in ("timeout", "error"):
        what = r["note"] or ""
    cells = [r["design"], r["family"], r["class"], r["verdict"], f"{r['seconds']:.1f}", f"{r['cpu']:.1f}",
             _f(r["subproblems"], "d"),
             _f(c.get("area"), ".6g"), _f(c.get("grid_area"), ".6g"), _f(c.get("area_rel"), "+.2e"),
             _f(c.get("hausdorff_traced_to_grid"), ".1e"), _f(c.get("hausdorff_grid_to_traced"), ".1e"), counts,
             what.replace("|", "/")[:160]]
    return "| " + " | ".join(cells) + " |"


HEADER = ("| design | family | class | verdict | seconds | CPU s | sub-problems | area | grid area | rel. diff | "
          "H traced->grid / D | H grid->traced / D | counts (trace / grid) | first missing item or failed check |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def markdown(doc) -> str:
    """``campaign.md``: command, summary lines, the table, and the details of every run not correct."""
    lines = [f"# Campaign: {doc['method']}/{doc['solver']} on {doc['designs']}", "",
             f"Command: `{doc['command']}`  ",
             *([f"Traced by: `{doc['traced_by']}` (judged again by the command above)  "] if doc.get("traced_by") else []), f"Grid: n = {doc['grid']} (tight box), timeout {doc['timeout']:g} s"
             f"{'' if not doc.get('cpu_limit') else ' (CPU limit %g s)' % doc['cpu_limit']}, "
             f"{len(doc['rows'])} of {doc.get('runs', len(doc['rows']))} runs{' so far' if doc.get('partial') else ''}, "
             f"{doc['workers']} worker(s), {doc['seconds']:.0f} s in all, commit {doc['commit']}; load average "
             f"{doc['load']['start'][1]:.1f} at the start, {doc['load']['end'][1]:.1f} at the end "
             f"({doc['load']['cpus']} CPUs).", ""]
    lines += [f"    {s}" for s in doc["summary"]] + ["", HEADER] + [table_row(r) for r in doc["rows"]]
    bad = [r for r in doc["rows"] if r["verdict"] != "correct"]
    if bad:
        lines += ["", "## Runs that are not correct", ""]
    for r in bad:
        lines.append(f"* **{job_name(r)}** ({r['class']}): {r['verdict']}, {r['seconds']:.1f} s. ")
        for m in r["missing"]:
            lines.append(f"  missing: {m}  ")
        for f in r["failed"]:
            lines.append(f"  failed: {f}  ")
        if r["verdict"] == "limited":
            for m in r.get("limitations", []):
                lines.append(f"  limitation: {m}  ")
        if r["note"]:
            lines.append(f"  note: {r['note']}  ")
        topo = (r.get("check") or {}).get("grid_topology") or {}
        for s in topo.get("sites", []):
            if s["effect"] != "none" or s["outcome"] == "undecided":
                lines.append(f"  grid site ({s['x']:.6g}, {s['y']:.6g}): {s['sides']} {s['outcome']}, {s['effect']}  ")
    return "\n".join(lines) + "\n"


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(Path(__file__).resolve().parent), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


# ------------------------------------------------------------------ the campaign
def run_campaign(jobs_, method, solver, timeout, grid_n, out, workers=1, progress=None, cpu_limit=None,
                 previous=None, checkpoint=None, builds="wait") -> list:
    """Run every job (on ``workers`` processes), rows in the order of the jobs.

    ``builds``: what happens to each run's background builds (:func:`run_process`).

    ``previous``: rows of an earlier campaign by job name, judged again instead of traced again.
    ``checkpoint(rows)`` is called after every finished job with the rows done so far.
    """
    runs = Path(out) / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    rows = [None] * len(jobs_)
    previous = previous or {}

    def done(k, row):
        rows[k] = row
        if progress:
            n = sum(r is not None for r in rows)
            what = row["missing"] if row["verdict"] == "incomplete" else row["failed"]
            progress(f"[{n}/{len(jobs_)}] {job_name(row)}: {row['verdict']}, {row['seconds']:.1f} s"
                     + (f" ({(what or [row['note'] or ''])[0][:100]})" if row["verdict"] != "correct" else ""))
        if checkpoint:
            checkpoint([r for r in rows if r is not None])

    if workers <= 1:
        for k, job in enumerate(jobs_):
            done(k, run_job(job, method, solver, timeout, grid_n, runs, cpu_limit, previous.get(job_name(job)), builds))
        return rows
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futs = {pool.submit(run_job, job, method, solver, timeout, grid_n, runs, cpu_limit,
                            previous.get(job_name(job)), builds): k for k, job in enumerate(jobs_)}
        for fut in as_completed(futs):
            done(futs[fut], fut.result())
    return rows


def _parser():
    ap = argparse.ArgumentParser(prog="scripts/campaign.py", description=__doc__.splitlines()[0])
    ap.add_argument("designs", help="directory with designs.json (scripts/random_designs.py)")
    ap.add_argument("--method", choices=("chord", "ray"), default="chord")
    ap.add_argument("--solver", choices=("lfopc", "ipopt"), default="lfopc")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per trace process (default 60)")
    ap.add_argument("--cpu-limit", type=float, metavar="S",
                    help="also kill a trace after S seconds of CPU time (for a loaded machine, with a larger --timeout)")
    ap.add_argument("--builds", choices=("wait", "kill"), default="wait",
                    help="each run's background kernel builds: let finish before the next run, untimed (default; "
                         "as for a user tracing one design after another), or kill at once (only builds that land "
                         "within a run help the next ones)")
    ap.add_argument("--classes", action="store_true", help="trace the constant, inclusive and total classes too")
    ap.add_argument("--no-maximal", action="store_true", help="leave the maximal workspace out")
    ap.add_argument("--grid", type=int, default=400, help="grid nodes per axis of the reference (default 400)")
    ap.add_argument("--limit", type=int, help="only the first K designs of the manifest")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="only these designs")
    ap.add_argument("--out", default="campaign", help="output directory (default ./campaign)")
    ap.add_argument("--recheck", action="store_true",
                    help="judge the results of an earlier campaign in --out again, without tracing (after a "
                         "change of the checks); its times are kept")
    return ap


def _previous(args, out):
    """The earlier campaign's document for ``--recheck`` (or None); raises ValueError."""
    if not args.recheck:
        return None
    try:
        old = json.loads((out / "campaign.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"--recheck: {out / 'campaign.json'}: {exc}") from None
    if (old["method"], old["solver"]) != (args.method, args.solver):
        raise ValueError(f"--recheck: {out} holds {old['method']}/{old['solver']} results")
    return old


def write_results(out, doc) -> None:
    """``campaign.json``, ``campaign.md`` and ``summary.txt`` of a (possibly partial) campaign."""
    (out / "campaign.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    (out / "campaign.md").write_text(markdown(doc))
    (out / "summary.txt").write_text("\n".join(doc["summary"]) + "\n")


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    root, out = Path(args.designs), Path(args.out)
    try:
        manifest = json.loads((root / "designs.json").read_text())
        old = _previous(args, out)
    except (OSError, json.JSONDecodeError, ValueError) as exc:
        print(f"campaign: error: {exc}", file=sys.stderr)
        return 2
    if args.workers < 1 or args.timeout <= 0 or args.grid < 10:
        print("campaign: error: --workers >= 1, --timeout > 0 and --grid >= 10 are required", file=sys.stderr)
        return 2
    todo = jobs(manifest, root, not args.no_maximal, args.classes, args.limit, args.only)
    previous = None
    if old is not None:
        previous = {job_name(r): r for r in old["rows"]}
        todo = [j for j in todo if job_name(j) in previous]
        args.timeout, args.cpu_limit = old["timeout"], old.get("cpu_limit")
    if not todo:
        print("campaign: error: no runs selected", file=sys.stderr)
        return 2
    t0, load0 = time.perf_counter(), os.getloadavg()
    doc = {"schema": SCHEMA, "designs": str(root), "seed": manifest.get("seed"), "method": args.method,
           "solver": args.solver, "timeout": args.timeout, "cpu_limit": args.cpu_limit, "grid": args.grid,
           "workers": args.workers, "builds": args.builds,
           "command": shlex.join(["python", "scripts/campaign.py"] + (sys.argv[1:] if argv is None else list(argv))),
           "traced_by": None if old is None else (old.get("traced_by") or old["command"]), "commit": _commit(), "runs": len(todo)}

    def checkpoint(rows, final=False):
        doc.update(seconds=time.perf_counter() - t0, partial=not final,
                   load={"start": list(load0), "end": list(os.getloadavg()), "cpus": os.cpu_count()},
                   summary=summary_lines(rows, args.method, args.solver), rows=rows)
        write_results(out, doc)

    out.mkdir(parents=True, exist_ok=True)
    rows = run_campaign(todo, args.method, args.solver, args.timeout, args.grid, out, args.workers,
                        progress=lambda m: print(m, file=sys.stderr, flush=True), cpu_limit=args.cpu_limit,
                        previous=previous, checkpoint=checkpoint, builds=args.builds)
    checkpoint(rows, final=True)
    print("\n".join(doc["summary"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
