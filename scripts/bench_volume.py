"""The Nategh-Agheli hexapod's volume above its base (issue 24): ``python -m casws.volume
models/nategh_agheli_hexapod.yaml --z-range 0 1100 --out DIR --export DIR/hexapod.stl`` as a
whole process (wall and CPU time), its volume against the exact reference, and the STL read
back by trimesh (closed, and the volume it encloses).

The reference, 911,465,234 mm^3 (estimated error 4.4e3), is ``python
scripts/spatial_volume_reference.py``: 216 exact slices of the independent scan-line grid of
tests/spatial_reference.py (400 rows of 800 samples), Gauss-Legendre in z (114 s; its scan refined where the midpoint rule errs, 6634a8a: 5.8e-5 below the first value).

    python scripts/bench_volume.py [--out DIR] [--workers N] [--no-export]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = 911465233.91


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="/tmp/casws-bench-volume")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--no-export", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    stl = out / "hexapod.stl"
    cmd = [sys.executable, "-m", "casws.volume", str(ROOT / "models" / "nategh_agheli_hexapod.yaml"), "--z-range",
           "0", "1100", "--out", str(out), "--quiet"] + ([] if args.no_export else ["--export", str(stl)])
    cmd += [] if args.workers is None else ["--workers", str(args.workers)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    status = subprocess.run(cmd).returncode
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    doc = json.loads((out / ("volume.json" if status == 0 else "volume.incomplete.json")).read_text())
    rel = doc["volume"] / REFERENCE - 1
    print(f"exit {status}, {wall:.1f} s wall, {cpu:.1f} s CPU; volume {doc['volume']:.9g} ({rel:+.2e} of the "
          f"reference), estimate {doc['relative_error_estimate']:.2e}, {sum(s['traced'] for s in doc['slices'])} slices")
    ok = status == 0 and abs(rel) <= 0.01 and wall <= 30
    if not args.no_export:
        import trimesh
        mesh = trimesh.load(stl)
        mrel = mesh.volume / REFERENCE - 1
        print(f"STL: watertight {mesh.is_watertight}, winding consistent {mesh.is_winding_consistent}, "
              f"{len(mesh.faces)} faces, volume {mesh.volume:.9g} ({mrel:+.2e} of the reference)")
        ok = ok and mesh.is_watertight and abs(mrel) <= 0.02
    print("ok" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
