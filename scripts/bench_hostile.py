"""Wall time of every command line refusing hostile input files (issue 14: one line, exit 2, < 5 s).

Writes the files nobody should write into a scratch folder (5,000 brackets deep, 50 MB of one
character, 1 MB of values, a FIFO, a 50 MB and a 5,000-deep JSON result) and runs each
``casws COMMAND`` on each, in a fresh interpreter as a user would; prints the median and the
largest wall time of ``--repeat`` runs (Python start-up and imports included), and checks
the exit status and the one-line message.

Usage: ``python scripts/bench_hostile.py [--repeat 3] [--out bench_hostile.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

ROOT = Path(__file__).resolve().parent.parent


def files(d: Path) -> dict:
    good = (ROOT / "models" / "two_leg_L3.yaml").read_text()
    texts = {
        "deep-5000.yaml": "name: x\nbase: {A: [0, 0]}\nlegs: " + "[" * 5000 + "]" * 5000 + "\n",
        "one-character-50MB.yaml": "a" * 50_000_000,
        "values-1MB.yaml": good + "description: [" + ", ".join(["0"] * 330_000)[:990_000] + "]\n",
        "deep-5000.json": "[" * 5000 + "]" * 5000,
        "one-character-50MB.json": "a" * 50_000_000,
    }
    out = {}
    for name, text in texts.items():
        (d / name).write_text(text)
        out[name] = d / name
    os.mkfifo(d / "fifo.yaml")
    out["fifo.yaml"] = d / "fifo.yaml"
    return out


def argv(cmd, path, d):
    return {
        "model": [str(path)],
        "trace": [str(path), "--out", str(d / "w.json"), "--plot", str(d / "w.png"), "--quiet"],
        "sweep": [str(path), "--vary", "l1.max=0,+10%", "--out", str(d / "sweep"), "--quiet"],
        "grid": [str(path)],
        "crosscheck": [str(path), "--out", str(d / "cc")],
        "report": ["--models", str(path), "--out", str(d / "report")],
        "export": [str(path), "--to", str(d / "w.geojson")],
    }[cmd]


def main(argv_=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=None, help="write the table as JSON here")
    args = ap.parse_args(argv_)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for name, path in files(d).items():
            cmds = ["export"] if name.endswith(".json") else ["model", "trace", "sweep", "grid", "crosscheck", "report"]
            for cmd in cmds:
                secs, ok = [], True
                for _ in range(args.repeat):
                    t = time.perf_counter()
                    res = subprocess.run([sys.executable, "-m", "casws", cmd] + argv(cmd, path, d), capture_output=True,
                                         text=True, timeout=120, cwd=d)
                    secs.append(time.perf_counter() - t)
                    ok &= (res.returncode == 2 and res.stderr.count("\n") == 1
                           and res.stderr.startswith(f"casws: error: {path}: (file): "))
                rows.append({"file": name, "command": cmd, "median_s": median(secs), "max_s": max(secs), "ok": ok,
                             "message": res.stderr.strip()[len(f"casws: error: {path}: "):][:90]})
                r = rows[-1]
                print(f"{name:24s} casws {cmd:10s} {r['median_s']:5.2f} s (max {r['max_s']:5.2f})  "
                      f"{'ok' if ok else 'FAILED'}  {r['message']}", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")
    worst = max(r["max_s"] for r in rows)
    print(f"{len(rows)} cases, all one line and exit 2: {all(r['ok'] for r in rows)}; slowest {worst:.2f} s")
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
