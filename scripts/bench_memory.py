"""Peak resident memory of whole runs: a default trace and a prescribed-workspace synthesis.

Each run is a fresh process (``python -m casws.trace``, ``python -m casws.optimize``) whose
process tree (the run, its build process, its plot process and any compiler they start) is
sampled every ``--interval`` seconds from ``/proc``: the peak of the *sum* of the tree's resident
set sizes is printed, with the wall time and the exit status.  A run whose tree passes
``--kill-above`` MB is stopped (its verdict is then "killed"), so that a leak cannot take the
machine down.

The runs of issue 25 (limits 200 MB, 1 GB and 1 GB):

* ``trace``: ``python -m casws.trace`` (haug_standard, chord, LFOPC) with its figure;
* ``contain``: ``python -m casws.optimize models/merlet_M3_centroid.yaml --vary l1.min=-50%:+50%
  ... --vary l3.max=-50%:+50% --contain DISC.yaml --objective stroke``, the disc of centre
  (14.2, -3.2) and radius 5;
* ``volume``: ``python -m casws.volume models/nategh_agheli_hexapod.yaml --z-range 0 1100`` (the
  spatial volume of issue 24, its slices on local worker processes; limit 1 GB).

Usage::

    python scripts/bench_memory.py [--runs trace contain] [--interval 0.05] [--kill-above 4000]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGE = os.sysconf("SC_PAGE_SIZE")
#: The limits of issue 25, MB.
LIMITS = {"trace": 200, "contain": 1000, "volume": 1000}
DISC = {"disc": {"center": [14.2, -3.2], "radius": 5}}


def _children() -> dict:
    """``{ppid: [pid, ...]}`` of every process on the machine (one pass over /proc)."""
    kids: dict = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as fh:
                stat = fh.read()
        except OSError:                     # gone between listdir and open
            continue
        ppid = int(stat[stat.rindex(")") + 2:].split()[1])
        kids.setdefault(ppid, []).append(int(name))
    return kids


def tree_rss(pid: int) -> int:
    """The summed resident set size (bytes) of ``pid`` and all its descendants."""
    kids, total, todo = _children(), 0, [pid]
    while todo:
        p = todo.pop()
        todo.extend(kids.get(p, ()))
        try:
            with open(f"/proc/{p}/statm") as fh:
                total += int(fh.read().split()[1]) * PAGE
        except OSError:
            pass
    return total


def measure(cmd, cwd, interval=0.05, kill_above_mb=4000.0, env=None) -> dict:
    """Run ``cmd`` and sample its process tree's RSS until it exits.

    Returns
    -------
    dict
        ``peak_mb`` (the largest summed RSS seen), ``seconds``, ``returncode``, ``killed``.
    """
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    peak, killed = 0, False
    while proc.poll() is None:
        peak = max(peak, tree_rss(proc.pid))
        if peak > kill_above_mb * 2**20:
            os.killpg(proc.pid, signal.SIGKILL)   # the run's own session: nobody else's process
            killed = True
            break
        time.sleep(interval)
    err = proc.stderr.read().decode(errors="replace")
    proc.wait()
    return {"peak_mb": peak / 2**20, "seconds": time.perf_counter() - t0, "returncode": proc.returncode,
            "killed": killed, "stderr_tail": err.strip().splitlines()[-3:]}


def commands(tmp: Path) -> dict:
    """The command line of each run, writing into ``tmp``."""
    disc = tmp / "disc.yaml"
    disc.write_text(json.dumps(DISC))                 # JSON is YAML
    vary = [a for leg in ("l1", "l2", "l3") for side in ("min", "max") for a in ("--vary", f"{leg}.{side}=-50%:+50%")]
    py = sys.executable
    return {"trace": [py, "-m", "casws.trace", "--quiet", "--out", str(tmp / "ws.json"), "--plot", str(tmp / "ws.png")],
            "contain": [py, "-m", "casws.optimize", str(ROOT / "models" / "merlet_M3_centroid.yaml"), *vary,
                        "--contain", str(disc), "--objective", "stroke", "--out", str(tmp / "contain")],
            "volume": [py, "-m", "casws.volume", str(ROOT / "models" / "nategh_agheli_hexapod.yaml"), "--z-range", "0",
                       "1100", "--quiet", "--out", str(tmp / "volume")]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", default=list(LIMITS), choices=list(LIMITS))
    ap.add_argument("--interval", type=float, default=0.05, help="seconds between samples")
    ap.add_argument("--kill-above", type=float, default=4000.0, help="MB: stop a run whose tree passes this")
    a = ap.parse_args(argv)
    worst = 0
    with tempfile.TemporaryDirectory() as tmp:
        cmds = commands(Path(tmp))
        print(f"{'run':<8} {'peak MB':>8} {'limit':>6} {'seconds':>8} {'exit':>5}  verdict")
        for name in a.runs:
            r = measure(cmds[name], ROOT, a.interval, a.kill_above)
            ok = not r["killed"] and r["peak_mb"] <= LIMITS[name]
            verdict = "killed" if r["killed"] else ("within" if ok else "OVER")
            print(f"{name:<8} {r['peak_mb']:8.1f} {LIMITS[name]:6d} {r['seconds']:8.1f} {r['returncode']:5d}  {verdict}",
                  flush=True)
            if r["returncode"] not in (0,) and not r["killed"]:
                print("   " + "\n   ".join(r["stderr_tail"]))
            worst = max(worst, 0 if ok else 1)
    return worst


if __name__ == "__main__":
    sys.exit(main())
