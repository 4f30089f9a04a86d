"""A closed triangle mesh of a volume's slices (``casws.volume --export FILE``): STL, PLY or OBJ.

The mesh is the zero level set of a field over a 3-D grid, by marching cubes
(:func:`skimage.measure.marching_cubes`), written by trimesh.  Both are the optional extra
``mesh`` (``pip install 'casws[mesh]'``), imported only here: a maintained marching cubes
gives a closed, consistently oriented surface of any topology at once, where lofting the
slices' loops into one another would have to match components, voids and their births and
deaths between slices by hand.

The field: on each traced slice, the signed distance to its traced boundary (positive
inside): the sign by the exact containment of the grid's nodes in the slice's loops, the
distance exact (to the loops' segments) within three cells of the boundary and by
:func:`scipy.ndimage.distance_transform_edt` (half a cell corrected) beyond; on a slice where the
workspace ends none; between slices it is interpolated in z onto a uniform grid (linearly, and
towards an end so that the region shrinks to a point with an area linear in z,
:func:`_between`), and cut by the clip planes (``min(field, z - z0, z1 - z)`` where an interval
ends at a clip, so that the cap lies exactly in that plane).  The grid is padded with
outside nodes, so the surface is closed (watertight).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

__all__ = ["MESH_FORMATS", "check_mesh_path", "volume_field", "volume_mesh", "export_mesh"]

MESH_FORMATS = (".stl", ".ply", ".obj")


def check_mesh_path(path, out=None) -> Path:
    """``path`` as a Path when a mesh can be written there: its folder exists, or is ``out``
    (the volume's output folder, made before the mesh is written).

    Raises
    ------
    ValueError
        An unknown extension, a missing folder or a missing extra.
    """
    path = Path(path)
    if path.suffix.lower() not in MESH_FORMATS:
        raise ValueError(f"--export {path}: unknown mesh format {path.suffix or '(no extension)'!r} "
                         f"(known: {', '.join(MESH_FORMATS)})")
    if not path.parent.is_dir() and (out is None or path.parent.resolve() != Path(out).resolve()):
        raise ValueError(f"--export {path}: no folder {path.parent}")
    missing = [m for m in ("skimage", "trimesh", "scipy") if importlib.util.find_spec(m) is None]
    if missing:
        raise ValueError(f"--export {path}: a mesh needs {', '.join(missing)}: pip install 'casws[mesh]'")
    return path


def _slice_field(loops, X, Y, h):
    """The signed distance (positive inside) of the grid's nodes to a slice's loops."""
    from matplotlib.path import Path as MPath
    from scipy.ndimage import distance_transform_edt
    pts = np.column_stack([X.ravel(), Y.ravel()])
    wind = np.zeros(len(pts), int)
    for kind, xy in loops:
        inside = MPath(xy).contains_points(pts)
        wind += np.where(inside, 1 if kind == "outer" else -1, 0)
    m = (wind > 0).reshape(X.shape)
    if not m.any():
        return None
    d_in = distance_transform_edt(m, sampling=h)
    d_out = distance_transform_edt(~m, sampling=h)
    half = 0.5 * min(h)
    field = np.where(m, d_in - half, -(d_out - half))
    near = np.abs(field) <= 3.0 * max(h)
    field[near] = np.where(m[near], 1.0, -1.0) * _distance(np.column_stack([X[near], Y[near]]),
                                                           [xy for _, xy in loops])
    return field


def _distance(pts, loops, chunk=2048):
    """The distance of each point to the nearest segment of the closed polylines ``loops``."""
    a = np.vstack([xy for xy in loops])
    b = np.vstack([np.roll(xy, -1, axis=0) for xy in loops])
    ab = b - a
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    out = np.empty(len(pts))
    for k in range(0, len(pts), chunk):
        p = pts[k:k + chunk, None, :]
        t = np.clip(np.einsum("pij,ij->pi", p - a, ab) / den, 0.0, 1.0)
        out[k:k + chunk] = np.sqrt(np.min(np.sum((a + t[..., None] * ab - p) ** 2, axis=2), axis=1))
    return out


def volume_field(vol, n=128, nz=160):
    """``(field, origin, spacing)``: the field of the module docstring on an (n + 4) x (n + 4) x
    nz' grid (nodes ``origin + index * spacing``)."""
    loops = {s["z"]: vol.loops(s["z"]) for s in vol.slices}
    pts = np.vstack([xy for ls in loops.values() for _, xy in ls])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    h = (hi - lo) / n
    lo = lo - 2 * h
    hi = lo + (n + 3) * h                     # the nodes lo + k h, k = 0 .. n + 3
    X, Y = np.meshgrid(lo[0] + h[0] * np.arange(n + 4), lo[1] + h[1] * np.arange(n + 4), indexing="ij")
    far = -float(np.hypot(*(hi - lo)))
    zs, fields = [], []
    for s in vol.slices:
        zs.append(s["z"])
        fields.append(_slice_field(loops[s["z"]], X, Y, tuple(h)) if loops[s["z"]] else None)
    zs = np.array(zs)
    z0, z1 = zs.min(), zs.max()
    dz = (z1 - z0) / nz
    levels = z0 - 1.5 * dz + dz * np.arange(nz + 4)            # no node on the clip planes
    field = np.stack([_between(fields, zs, z, far) for z in levels])
    for a, b in vol.intervals:
        for end, sign in ((a, 1.0), (b, -1.0)):
            if any(s["z"] == end and s["traced"] for s in vol.slices):           # a clip: a flat cap
                field = np.minimum(field, (sign * (levels - end))[:, None, None])
    field[:, [0, -1], :] = far
    field[:, :, [0, -1]] = far
    return np.transpose(field, (1, 2, 0)), np.array([lo[0], lo[1], levels[0]]), np.array([h[0], h[1], dz])


def _between(fields, zs, z, far):
    """The field at height z from the slices' fields (None where the workspace ends): linear
    between two traced slices; towards an end, the traced slice's field F lowered by
    ``max(F) (1 - sqrt(1 - s))`` (s the fraction of the way to the end), so that a region that
    shrinks to a point has an area linear in z (a disc's radius ~ sqrt(1 - s)), as the slices'
    areas do where a smooth workspace ends; outside the slices, and between two ends, ``far``."""
    if z < zs[0] or z > zs[-1]:
        return np.full(next(f for f in fields if f is not None).shape, far)
    k = int(np.clip(np.searchsorted(zs, z) - 1, 0, len(zs) - 2))
    t = float(np.clip((z - zs[k]) / (zs[k + 1] - zs[k]), 0.0, 1.0))
    a, b = fields[k], fields[k + 1]
    if a is not None and b is not None:
        return (1.0 - t) * a + t * b
    if a is None and b is None:
        return np.full(next(f for f in fields if f is not None).shape, far)
    F, s = (a, t) if b is None else (b, 1.0 - t)
    return F - max(float(F.max()), 0.0) * (1.0 - np.sqrt(max(1.0 - s, 0.0)))


def volume_mesh(vol, n=128, nz=160):
    """The closed mesh (a :class:`trimesh.Trimesh`) of the volume's slices."""
    import trimesh
    from skimage.measure import marching_cubes
    field, origin, spacing = volume_field(vol, n, nz)
    # no node on or very near the level: marching cubes would put the vertices of its edges at
    # (nearly) one place, which a reader that merges close vertices (trimesh's, on loading an
    # STL) joins into faces of no area, and drops: holes.  Nodes within 1e-4 of a cell move
    # off the level by that much (the surface by at most that much).
    eps = 1e-4 * float(np.min(spacing))
    close = np.abs(field) < eps
    field[close] = np.where(field[close] > 0.0, eps, -eps)
    verts, faces, _, _ = marching_cubes(field, level=0.0, spacing=tuple(spacing))
    # process=False: marching cubes shares each vertex between the cells of its edge already, and
    # trimesh's merging by distance could join two of them (a hole, or a pinch)
    mesh = trimesh.Trimesh(vertices=verts + origin, faces=faces, process=False)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def export_mesh(vol, path) -> Path:
    """Write the volume's mesh to ``path`` (.stl, .ply, .obj), atomically; the path."""
    from .fileio import atomic_path
    path = check_mesh_path(path)
    mesh = volume_mesh(vol)
    with atomic_path(path) as tmp:
        mesh.export(str(tmp), file_type=path.suffix.lower().lstrip("."))
    return path
