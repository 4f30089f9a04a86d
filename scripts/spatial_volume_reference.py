"""The exact reference volume of the Nategh-Agheli hexapod's constant-orientation workspace above
its base (R = I, 0 <= z <= top), by many exact slices of the independent scan-line grid of
tests/spatial_reference.py and Gauss-Legendre quadrature in z.

The slice area A(z) is smooth but at a few heights, where the pieces meet: below z = l_min the
legs' inner spheres cut voids (A' is unbounded as z -> l_min, where they vanish: the piece
[540, l_min] is integrated in s = sqrt(l_min - z), smooth in s); between 560 and 605 the voids
and components change.  Each piece has its own composite rule; the same with half the panels
gives the error estimate.

    python scripts/spatial_volume_reference.py [--rows 400] [--samples 800] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from spatial_reference import scan_plane  # noqa: E402


def area(model, z, rows, samples):
    """The reference area of the slice z (R = I) over a box the legs' reach bounds."""
    R = 1150.0
    return scan_plane(model, "slice", (z, 0.0, 0.0, 0.0), (-R, R, -R, R), rows, samples)[0]


def gauss(f, a, b, panels, order):
    t, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(a, b, panels + 1)
    return sum(0.5 * (e1 - e0) * sum(wk * f(0.5 * (e0 + e1) + 0.5 * (e1 - e0) * tk) for tk, wk in zip(t, w))
               for e0, e1 in zip(edges[:-1], edges[1:]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", type=int, default=400)
    ap.add_argument("--samples", type=int, default=800)
    ap.add_argument("--top", type=float, default=None, help="the top of the workspace (default: casws.volume's)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    from casws.model import load_model
    from casws.volume import z_extent
    model = load_model(ROOT / "models" / "nategh_agheli_hexapod.yaml")
    top = args.top or z_extent(model, (0, 0, 0), (0, 1100))[1][0][1]
    lmin = model.legs[0].min
    t0 = time.perf_counter()
    cache = {}

    def A(z):
        z = float(z)
        if z not in cache:
            cache[z] = area(model, z, args.rows, args.samples)
        return cache[z]

    def pieces(scale):
        p1 = gauss(A, 0.0, 540.0, 2 * scale, 6)
        s_max = np.sqrt(lmin - 540.0)             # z = lmin - s^2, dz = 2 s ds
        p2 = gauss(lambda s: A(lmin - s * s) * 2 * s, 0.0, s_max, 6 * scale, 6)
        p3 = gauss(A, lmin, top, 4 * scale, 6)
        return p1 + p2 + p3
    fine, coarse = pieces(2), pieces(1)
    doc = {"model": model.name, "z_range": [0.0, top], "volume": fine, "coarse": coarse,
           "error_estimate": abs(fine - coarse), "slices": len(cache), "rows": args.rows, "samples": args.samples,
           "seconds": time.perf_counter() - t0}
    print(json.dumps(doc, indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
