"""Wall time of whole ``python -m casws.trace`` runs, LFOPC against IPOPT, warm and cold caches.

Rounds of: both solvers with everything cached; LFOPC with its kernels
removed from the cache (the cost of a structure LFOPC meets for the first time);
both with an empty cache (``$CASWS_CACHE`` pointed at a scratch folder: the
first run on a machine).  In each case the two solvers run back to back, in
alternating order from round to round, and the paired differences LFOPC -
IPOPT are reported with the medians: on a shared machine the noise between
runs is larger than the difference.  Background builds (started when a run
ends) are waited for between runs.  Prints and writes JSON.

Usage: ``python scripts/bench_cli.py [--repeat 15] [--model models/haug_standard.yaml] [--out bench_cli.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median


def run(solver, model, env, tmp):
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "casws.trace", model, "--solver", solver, "--quiet",
                    "--out", str(tmp / "w.json"), "--plot", str(tmp / "w.png")], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def _build_processes():
    """PIDs of running casws build processes (``python -m casws.compiled --serve``)."""
    pids = []
    for d in Path("/proc").glob("[0-9]*"):
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"casws.compiled" in cmd and b"--serve" in cmd:
            pids.append(int(d.name))
    return pids


def wait_builds(cache):
    """Until the build processes a run left behind are done (their libraries are in the cache)."""
    t0 = time.time()
    while time.time() - t0 < 600:
        if not list(cache.glob("build-*")) and not list(cache.glob("job-*")) and not _build_processes():
            break
        time.sleep(0.5)
    time.sleep(1.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--model", default=str(Path(__file__).resolve().parent.parent / "models" / "haug_standard.yaml"))
    ap.add_argument("--out", default="bench_cli.json")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="casws-bench-"))
    cache = tmp / "cache"
    env = dict(os.environ, CASWS_CACHE=str(cache))
    times = {}                                   # case -> solver -> seconds, one per round

    def rec(case, solver):
        times.setdefault(case, {}).setdefault(solver, []).append(run(solver, args.model, env, tmp))

    def refill():
        for solver in ("ipopt", "lfopc"):
            run(solver, args.model, env, tmp)
            wait_builds(cache)

    refill()
    refill()                                     # a structure first compiled in the first run is there now
    for i in range(args.repeat):
        # The two solvers back to back in each case, in alternating order (ABBA), so that the
        # machine's drift falls on both; the paired differences are what is compared.
        order = ("ipopt", "lfopc") if i % 2 == 0 else ("lfopc", "ipopt")
        for solver in order:
            rec("everything cached", solver)
        for f in cache.glob("lfopc_*"):
            f.unlink()
        rec("LFOPC kernels not cached", "lfopc")
        wait_builds(cache)
        for solver in order:
            shutil.rmtree(cache, ignore_errors=True)
            rec("empty cache", solver)
            wait_builds(cache)
        refill()
    out = {"repeat": args.repeat, "model": args.model, "cases": {}, "paired": {}}
    for case, by in times.items():
        for solver, ts in by.items():
            st = sorted(ts)
            out["cases"][f"{case}, {solver}"] = {"median": median(ts), "min": st[0], "max": st[-1], "all": ts}
            print(f"{case + ', ' + solver:34s} median {median(ts):.2f} s  range {st[0]:.2f}-{st[-1]:.2f} s")
    pairs = {"everything cached": ("everything cached", "everything cached"),
             "empty cache": ("empty cache", "empty cache"),
             "LFOPC kernels not cached vs IPOPT cached": ("LFOPC kernels not cached", "everything cached")}
    for name, (cl, ci) in pairs.items():
        d = [a - b for a, b in zip(times[cl]["lfopc"], times[ci]["ipopt"])]
        faster = sum(x < 0 for x in d)
        out["paired"][name] = {"median_lfopc_minus_ipopt": median(d), "lfopc_faster": faster, "rounds": len(d),
                               "all": d}
        print(f"paired, {name}: LFOPC - IPOPT median {median(d):+.3f} s, LFOPC faster in {faster}/{len(d)} rounds")
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
