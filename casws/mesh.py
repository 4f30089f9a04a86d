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
workspace ends a negative constant; between slices it is interpolated linearly in z onto a
uniform grid, and cut by the clip planes (``min(field, z - z0, z1 - z)`` where an interval
ends at a clip, so that the cap lies exactly in that plane).  The grid is padded with
outside nodes, so the surface is closed (watertight).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

__all__ = ["MESH_FORMATS", "check_mesh_path", "volume_field", "volume_mesh", "export_mesh"]

MESH_FORMATS = (".stl", ".ply", ".obj")


def check_mesh_path(path) -> Path:
    """``path`` as a Path when a mesh can be written there.

    Raises
    ------
    ValueError
        An unknown extension, a missing folder or a missing extra.
    """
    path = Path(path)
    if path.suffix.lower() not in MESH_FORMATS:
        raise ValueError(f"--export {path}: unknown mesh format {path.suffix or '(no extension)'!r} "
                         f"(known: {', '.join(MESH_FORMATS)})")
    if not path.parent.is_dir():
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
        f = _slice_field(loops[s["z"]], X, Y, tuple(h)) if loops[s["z"]] else None
        zs.append(s["z"])
        fields.append(np.full(X.shape, far) if f is None else f)
    zs, fields = np.array(zs), np.stack(fields)
    z0, z1 = zs.min(), zs.max()
    dz = (z1 - z0) / nz
    levels = z0 - 1.5 * dz + dz * np.arange(nz + 4)            # no node on the clip planes
    k = np.clip(np.searchsorted(zs, levels) - 1, 0, len(zs) - 2)
    t = np.clip((levels - zs[k]) / (zs[k + 1] - zs[k]), 0.0, 1.0)[:, None, None]
    field = (1 - t) * fields[k] + t * fields[k + 1]
    for a, b in vol.intervals:
        for end, sign in ((a, 1.0), (b, -1.0)):
            if any(s["z"] == end and s["traced"] for s in vol.slices):           # a clip: a flat cap
                field = np.minimum(field, (sign * (levels - end))[:, None, None])
    field[levels < z0 - 1e-9 * dz] = np.minimum(field[levels < z0 - 1e-9 * dz], far)
    field[levels > z1 + 1e-9 * dz] = np.minimum(field[levels > z1 + 1e-9 * dz], far)
    field[:, [0, -1], :] = far
    field[:, :, [0, -1]] = far
    return np.transpose(field, (1, 2, 0)), np.array([lo[0], lo[1], levels[0]]), np.array([h[0], h[1], dz])


def volume_mesh(vol, n=128, nz=160):
    """The closed mesh (a :class:`trimesh.Trimesh`) of the volume's slices."""
    import trimesh
    from skimage.measure import marching_cubes
    field, origin, spacing = volume_field(vol, n, nz)
    # no node exactly on the level: marching cubes would put several vertices of a cell at one
    # place, and faces of no area there, which trimesh's processing would drop (a hole)
    field[field == 0.0] = -1e-9 * float(np.min(spacing))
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
