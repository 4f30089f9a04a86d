"""Seeded random 6-6 Gough-Stewart platforms for the spatial campaign of issue 24
(``scripts/random_designs.py --families spatial spatial-cones spatial-interference``), and their
judgement by the independent reference of tests/spatial_reference.py (``scripts/campaign.py``).

A design: six base joints at z = 0 in three pairs about directions 120 degrees apart (each
direction moved by up to 10 degrees, each pair's half-separation 6-28 degrees, each joint's
radius R_b (1 +- 0.08), R_b from 50 to 2000); six platform joints likewise about directions
60 degrees off the base's, on a radius R_p = (0.2 .. 0.8) R_b, their heights within +-0.05 R_p;
leg i from base joint i to platform joint i, paired as in the Nategh-Agheli hexapod (each base
pair's joints go to two neighbouring platform pairs).  The nominal pose: height (0.8 .. 2.5) R_b,
x and y within 0.15 R_b, roll, pitch and yaw within 8 degrees.  Leg ranges about the nominal
lengths l: min = (0.55 .. 0.92) l, max = (1.1 .. 1.7) l, one ratio for all legs or one per
leg.  ``spatial-cones``: a cone on every base joint about the leg's nominal direction (rounded
to 4 digits), 18-45 degrees, and on every platform joint about the platform's normal, the nominal
angle plus 8-35 degrees.  ``spatial-interference``: a leg diameter of 0.3-0.85 of the legs'
least distance at the nominal pose.

Each design's planes: the slice through the nominal pose at its orientation, and the
orientation workspace at its position and yaw.  A draw is kept when both planes hold members
(on a 64 x 64 grid of the plane's certified box, with the exact reference), the slice's cover at
least 2% of its box, and the orientation set does not wrap round the torus; else it is drawn
again.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "tests") not in sys.path:
    sys.path.insert(0, str(ROOT / "tests"))

import spatial_reference as ref  # noqa: E402

SPATIAL_FAMILIES = ("spatial", "spatial-cones", "spatial-interference")


def _ring(rng, radius, centres, half, zjit):
    """Six joints: pairs about ``centres`` (degrees) at +-``half``, radius jittered by 8%."""
    out = []
    for c in centres:
        for s in (-1.0, 1.0):
            a = math.radians(c + s * half)
            r = radius * (1.0 + rng.uniform(-0.08, 0.08))
            out.append([r * math.cos(a), r * math.sin(a), zjit * rng.uniform(-1.0, 1.0)])
    return out


def _rot(roll, pitch, yaw):
    return ref.rotations(roll, pitch, yaw)[0]


def draw(seed: int, index: int, family: str, attempt: int = 0):
    """One candidate spatial design: ``(data, info)`` (module docstring)."""
    rng = np.random.default_rng([seed, index, attempt, 24])
    rb = float(10 ** rng.uniform(math.log10(50), math.log10(2000)))
    rp = rb * rng.uniform(0.2, 0.8)
    bc = [120.0 * k + rng.uniform(-10, 10) for k in range(3)]
    pc = [60.0 + 120.0 * k + rng.uniform(-10, 10) for k in range(3)]
    base = _ring(rng, rb, bc, rng.uniform(6, 28), 0.0)
    base = base[1:] + base[:1]                       # B1 = the first pair's second joint, as the hexapod
    plat = _ring(rng, rp, pc, rng.uniform(6, 28), 0.05 * rp)
    pose = [rb * rng.uniform(-0.15, 0.15), rb * rng.uniform(-0.15, 0.15), rb * rng.uniform(0.8, 2.5),
            *(math.radians(rng.uniform(-8, 8)) for _ in range(3))]
    R = _rot(*pose[3:])
    J = [np.array(pose[:3]) + R @ np.array(p) for p in plat]
    d = [j - np.array(b) for j, b in zip(J, base)]
    lengths = [float(np.linalg.norm(v)) for v in d]
    same = rng.uniform() < 0.5
    lo_r, hi_r = rng.uniform(0.55, 0.92, 6), rng.uniform(1.1, 1.7, 6)
    if same:
        lo_r[:], hi_r[:] = lo_r[0], hi_r[0]
    num = lambda v: float(f"{v:.6g}")                # noqa: E731
    data = {"name": f"rd{seed}-{index:03d}-{family}", "description": "",
            "base": {f"B{k + 1}": [num(c) for c in b] for k, b in enumerate(base)},
            "platform": {f"P{k + 1}": [num(c) for c in p] for k, p in enumerate(plat)},
            "legs": [{"name": f"l{k + 1}", "base": f"B{k + 1}", "platform": f"P{k + 1}",
                      "min": num(lengths[k] * lo_r[k]), "max": num(lengths[k] * hi_r[k])} for k in range(6)]}
    extra = ""
    if family == "spatial-cones":
        data["joint_limits"] = _cones(rng, d, R, num)
        extra = "; cones on every joint"
    elif family == "spatial-interference":
        least = min(float(ref.segment_distance(np.array([base[i]]), np.array([J[i]]), np.array([base[j]]),
                                               np.array([J[j]]))[0]) for i in range(6) for j in range(i + 1, 6))
        data["leg_diameter"] = num(least * rng.uniform(0.3, 0.85))
        extra = f"; leg diameter {data['leg_diameter']:.4g} (least distance {least:.4g} at the nominal pose)"
    data["description"] = (f"family {family}: random 6-6 platform {index} of scripts/random_designs.py --seed {seed} "
                           f"(attempt {attempt}); base radius {rb:.4g}, platform {rp:.4g}; leg ranges "
                           f"{'one ratio' if same else 'per leg'}{extra}.")
    info = {"family": family, "scale": rb, "base_shape": "6-6", "leg_style": "same" if same else "per leg",
            "nominal_pose": [float(t) for t in pose], "attempt": attempt,
            "planes": [{"z": float(pose[2]), "orientation": [float(t) for t in pose[3:]]},
                       {"position": [float(t) for t in pose[:3]], "yaw": float(pose[5])}]}
    return data, info


def _cones(rng, d, R, num):
    out = []
    for k, v in enumerate(d):
        u = v / np.linalg.norm(v)
        out.append({"leg": f"l{k + 1}", "at": "base", "axis": [round(float(c), 4) for c in u],
                    "max": f"{num(rng.uniform(18, 45))}deg"})
    for k, v in enumerate(d):
        u = v / np.linalg.norm(v)
        angle = math.degrees(math.acos(float(np.clip(u @ R[:, 2], -1, 1))))
        out.append({"leg": f"l{k + 1}", "at": "platform", "axis": [0, 0, 1],
                    "max": f"{num(min(170.0, angle + rng.uniform(8, 35)))}deg"})
    return out


def plane_of(model, plane):
    """The :class:`casws.spatial.Plane` of a manifest's plane entry."""
    from casws.tracing import spatial_plane
    return spatial_plane(model, **{k: (tuple(v) if isinstance(v, list) else v) for k, v in plane.items()
                                   if k != "area_fraction"})


def screen(model, info):
    """Why a draw is rejected (module docstring), or None; sets each plane's ``area_fraction``."""
    for plane in info["planes"]:
        p = plane_of(model, plane)
        if p.empty_proof() is not None:
            return f"{p.kind}: {p.empty_proof()}"
        if p.wraps:
            return "the orientation set wraps round the torus"
        box = p.bbox(0.0)
        n = 64
        U, V = np.meshgrid(np.linspace(box[0], box[1], n), np.linspace(box[2], box[3], n))
        frac = float(ref.members(model, p.kind, p.fixed_values, U, V).mean())
        if frac == 0 or (p.kind == "slice" and frac < 0.02):
            return f"{p.kind}: members on {frac:.3g} of the box"
        plane["area_fraction"] = frac
    return None


def judge_plane(model, ws, plane, n=200) -> dict:
    """A traced plane against the reference: the campaign's comparison (keys of
    ``campaign_check.compare`` that campaign.md shows) and ``failed`` (the checks that fail).

    The checks: complete; the area within 0.5% of the scan-line grid's (``n`` rows of ``2 n``
    samples, crossings bisected); every traced point within 1e-6 D of the boundary; every grid
    boundary point within 1% D of the traced loops; the numbers of components and voids those of
    marching squares on the reference membership (``n`` x ``n`` nodes, crossings bisected), less
    the loops that a finer grid joins (:func:`_joined_counts`), plus the pieces it finds about
    traced loops the coarse grid missed (:func:`_zoomed`).
    """
    from casws.marching import boundary_loops
    p = plane_of(model, plane)
    box = p.bbox(0.05)
    rows = n if not model.pairs else max(100, n // 2)
    j = ref.judge(ws, model, p.kind, p.fixed_values, box, rows=rows, samples=2 * rows)
    m = min(rows, 150)
    xs, ys = np.linspace(box[0], box[1], m), np.linspace(box[2], box[3], m)
    X, Y = np.meshgrid(xs, ys)

    def member(A, B):
        return ref.members(model, p.kind, p.fixed_values, np.ravel(A), np.ravel(B)).reshape(np.shape(A))
    loops, _ = boundary_loops(box, xs, ys, member(X, Y), member, True, 30)
    gc, gv = _joined_counts(loops, member, (xs[1] - xs[0], ys[1] - ys[0]))
    found = _zoomed(ws, loops, member, (xs[1] - xs[0], ys[1] - ys[0]))
    gc, gv = gc + found["outer"], gv + found["void"]
    failed = []
    if j["area_error"] > 5e-3:
        failed.append(f"area: {ws.area:.6g} against the grid's {j['area']:.6g} ({j['area_error']:.2e})")
    if j["off"]:
        failed.append(f"points: {j['off']} of {j['points']} traced points farther than 1e-6 D from the boundary")
    if j["coverage"] > 1e-2:
        failed.append(f"coverage: a grid boundary point {j['coverage']:.2e} D from the traced loops")
    if (ws.n_components, ws.n_voids) != (gc, gv):
        failed.append(f"counts: {ws.n_components} components, {ws.n_voids} voids; the grid {gc}, {gv}")
    cmp = {"area": ws.area, "grid_area": j["area"], "area_rel": (ws.area - j["area"]) / j["area"] if j["area"] else 0.0,
           "hausdorff_traced_to_grid": None, "hausdorff_grid_to_traced": j["coverage"], "points_off": j["off"],
           "components": ws.n_components, "voids": ws.n_voids, "grid_components": gc, "grid_voids": gv,
           "diameter": j["diameter"], "failed": failed}
    return cmp


def _joined_counts(loops, member, cell, reach=10, fine=16, most=200) -> tuple:
    """(components, voids) of the coarse grid's loops, counting as one the loops that a
    finer grid joins.

    Marching squares cuts a horn or a corner narrower than a cell into pieces: runs of nodes
    whose cells no boundary passes between.  For every two regions of a kind whose loops
    come within ``reach`` cells of each other (components: the members inside an outer loop;
    voids: the non-members inside a void loop, and the non-members outside every outer
    loop), a grid of the exact membership with ``fine`` nodes a cell (at most ``most`` a
    side) on the box about their two nearest boundary points, grown by two cells, is
    searched (4-neighbour flood fill of the members, or the non-members) for one connected
    set that holds a node of each region: then they are one component (one void; a void
    joined to the outside is no void).  So pieces joined by a neck wider than about a
    ``fine``-th of a cell count as one.
    """
    from matplotlib.path import Path as _Path
    outer = [np.asarray(g["points"], float).reshape(-1, 2) for g in loops if g["kind"] == "outer"]
    voids = [np.asarray(g["points"], float).reshape(-1, 2) for g in loops if g["kind"] == "void"]
    po, pv = [_Path(p) for p in outer], [_Path(p) for p in voids]
    reach = reach * math.hypot(*cell)

    def inside(paths, pts):
        return np.array([p.contains_points(pts) for p in paths]).reshape(len(paths), len(pts))

    def regions(kind, pts):
        """Per region of the kind, its nodes among pts (rows: regions)."""
        if kind == "outer":
            return inside(po, pts) & ~inside(pv, pts).any(axis=0)[None, :] if po else np.zeros((0, len(pts)), bool)
        ext = ~inside(po, pts).any(axis=0) if po else np.ones(len(pts), bool)
        return np.vstack([inside(pv, pts), ext[None, :]]) if pv else ext[None, :]

    counts = []
    for kind, polys in (("outer", outer), ("void", voids)):
        n = len(polys) + (1 if kind == "void" else 0)          # the voids' last region: the outside
        bounds = polys + ([np.concatenate(outer)] if kind == "void" and outer else [])
        parent = list(range(n))

        def find(a):
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a
        for a in range(len(bounds)):
            for b in range(a + 1, len(bounds)):
                d = np.linalg.norm(bounds[a][:, None, :] - bounds[b][None, :, :], axis=2)
                if d.min() > reach or find(a) == find(b):
                    continue
                i, j = np.unravel_index(np.argmin(d), d.shape)
                lo = np.minimum(bounds[a][i], bounds[b][j]) - 2 * np.asarray(cell)
                hi = np.maximum(bounds[a][i], bounds[b][j]) + 2 * np.asarray(cell)
                nx, ny = (min(most, int(math.ceil(fine * (h - l) / c)) + 1) for h, l, c in zip(hi, lo, cell))
                xs, ys = np.linspace(lo[0], hi[0], nx), np.linspace(lo[1], hi[1], ny)
                X, Y = np.meshgrid(xs, ys)
                want = member(X, Y) if kind == "outer" else ~member(X, Y)
                reg = regions(kind, np.column_stack([X.ravel(), Y.ravel()]))
                lab = _flood(want)
                ka, kb = set(lab.ravel()[reg[a] & want.ravel()]), set(lab.ravel()[reg[b] & want.ravel()])
                if ka & kb:
                    parent[find(a)] = find(b)
        roots = {find(a) for a in range(len(polys))}
        if kind == "void" and outer:
            roots.discard(find(n - 1))
        counts.append(len(roots))
    return tuple(counts)


def _flood(mask) -> np.ndarray:
    """Labels (from 1; 0 outside ``mask``) of the 4-connected sets of True nodes."""
    lab = np.zeros(mask.shape, int)
    k = 0
    for start in zip(*np.nonzero(mask)):
        if lab[start]:
            continue
        k += 1
        lab[start] = k
        stack = [start]
        while stack:
            r, c = stack.pop()
            for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= rr < mask.shape[0] and 0 <= cc < mask.shape[1] and mask[rr, cc] and not lab[rr, cc]:
                    lab[rr, cc] = k
                    stack.append((rr, cc))
    return lab


def _zoomed(ws, loops, member, cell) -> dict:
    """Per kind, the loops of the reference that a fine grid finds about traced loops of that
    kind whose box (grown by a cell) holds no point of a coarse grid loop of the kind."""
    from casws.marching import boundary_loops
    out = {"outer": 0, "void": 0}
    for lp in ws.loops:
        xy = lp.xy
        lo, hi = xy.min(axis=0) - cell, xy.max(axis=0) + cell
        near = [g for g in loops if g["kind"] == lp.kind and _within(g["points"], lo, hi).any()]
        if near:
            continue
        pad = 0.5 * (hi - lo)
        box = (lo[0] - pad[0], hi[0] + pad[0], lo[1] - pad[1], hi[1] + pad[1])
        xs, ys = np.linspace(box[0], box[1], 48), np.linspace(box[2], box[3], 48)
        X, Y = np.meshgrid(xs, ys)
        fine, _ = boundary_loops(box, xs, ys, member(X, Y), member, True, 30)
        out[lp.kind] += sum(1 for g in fine if g["kind"] == lp.kind and _within(g["points"], lo, hi).all())
    return out


def _within(pts, lo, hi):
    pts = np.asarray(pts, float).reshape(-1, 2)
    return (pts[:, 0] >= lo[0]) & (pts[:, 0] <= hi[0]) & (pts[:, 1] >= lo[1]) & (pts[:, 1] <= hi[1])
