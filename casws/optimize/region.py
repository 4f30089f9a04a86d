"""Prescribed workspace regions: a disc, a rectangle or a polygon, from a YAML file.

One of::

    disc: {center: [X, Y], radius: R}
    rectangle: {center: [X, Y], size: [W, H]}
    polygon: [[X, Y], [X, Y], [X, Y], ...]

Numbers are in the model's number syntax (``sqrt(2)``, ``2*pi/3``).  A malformed file is one
line, ``casws: error: <file>: <key path>: <what is wrong>``, as for a model.  A polygon must be
simple (no two edges cross) with a non-zero area; it is stored counter-clockwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..geometry import segment_distances, shoelace, winding
from ..modelcheck import number as _num

__all__ = ["Region", "load_region", "region_from_dict", "FORMS"]

FORMS = ("disc", "rectangle", "polygon")


@dataclass(frozen=True)
class Region:
    """A region of the plane.

    Attributes
    ----------
    kind : str
        ``disc``, ``rectangle`` or ``polygon``.
    data : dict
        ``center`` and ``radius`` (disc), ``center`` and ``size`` (rectangle), ``vertices`` (polygon,
        counter-clockwise), floats.
    source : str
    """

    kind: str
    data: dict
    source: str = "<dict>"

    # ------------------------------------------------------------- geometry
    @property
    def vertices(self) -> np.ndarray:
        """The polygon's or rectangle's corners, counter-clockwise (a disc has none)."""
        if self.kind == "polygon":
            return np.array(self.data["vertices"], float)
        if self.kind == "rectangle":
            (cx, cy), (w, h) = self.data["center"], self.data["size"]
            return np.array([[cx - w / 2, cy - h / 2], [cx + w / 2, cy - h / 2], [cx + w / 2, cy + h / 2],
                             [cx - w / 2, cy + h / 2]])
        return np.zeros((0, 2))

    @property
    def area(self) -> float:
        if self.kind == "disc":
            return math.pi * self.data["radius"] ** 2
        return shoelace(self.vertices)

    @property
    def bbox(self) -> tuple:
        """(xmin, xmax, ymin, ymax)."""
        if self.kind == "disc":
            (cx, cy), r = self.data["center"], self.data["radius"]
            return (cx - r, cx + r, cy - r, cy + r)
        v = self.vertices
        return (float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max()))

    def contains(self, pts) -> np.ndarray:
        """True for points inside the region or on its boundary (to 1e-12 of its size)."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        size = max(self.bbox[1] - self.bbox[0], self.bbox[3] - self.bbox[2])
        if self.kind == "disc":
            c, r = np.asarray(self.data["center"], float), self.data["radius"]
            return np.hypot(*(pts - c).T) <= r * (1 + 1e-12)
        v = self.vertices
        near = segment_distances(pts, v, np.roll(v, -1, axis=0)).min(axis=1) <= 1e-12 * size
        return (winding(v, pts) != 0) | near

    def boundary(self, n) -> np.ndarray:
        """``n`` points on the boundary, evenly spaced by arc length, the corners among them first."""
        n = int(n)
        if self.kind == "disc":
            (cx, cy), r = self.data["center"], self.data["radius"]
            t = 2 * math.pi * np.arange(n) / n
            return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])
        v = self.vertices
        w = np.roll(v, -1, axis=0)
        lengths = np.hypot(*(w - v).T)
        per = lengths.sum()
        out = []
        for a, b, ln in zip(v, w, lengths):          # each edge its share of the points, its corner first
            k = max(1, int(round(n * ln / per)))
            t = np.arange(k) / k
            out.append(a + t[:, None] * (b - a))
        return np.vstack(out)

    def interior(self, n) -> np.ndarray:
        """About ``n`` points of a square lattice inside the region (strictly, by a tenth of a spacing)."""
        xmin, xmax, ymin, ymax = self.bbox
        h = math.sqrt(self.area / max(int(n), 1))
        xs = np.arange(xmin + h / 2, xmax, h)
        ys = np.arange(ymin + h / 2, ymax, h)
        X, Y = np.meshgrid(xs, ys)
        pts = np.column_stack([X.ravel(), Y.ravel()])
        keep = self.contains(pts) & (self._boundary_distance(pts) >= 0.1 * h)
        return pts[keep]

    def _boundary_distance(self, pts) -> np.ndarray:
        if self.kind == "disc":
            c, r = np.asarray(self.data["center"], float), self.data["radius"]
            return np.abs(r - np.hypot(*(pts - c).T))
        v = self.vertices
        return segment_distances(pts, v, np.roll(v, -1, axis=0)).min(axis=1)

    def test_points(self, n=10000, seed=0) -> np.ndarray:
        """``n`` test points: a fifth on the boundary (evenly), the rest uniform inside (seeded)."""
        nb = n // 5
        rng = np.random.default_rng(seed)
        xmin, xmax, ymin, ymax = self.bbox
        inside = np.zeros((0, 2))
        while len(inside) < n - nb:
            cand = rng.uniform([xmin, ymin], [xmax, ymax], size=(2 * (n - nb), 2))
            inside = np.vstack([inside, cand[self.contains(cand)]])
        return np.vstack([self.boundary(nb)[:nb], inside[:n - nb]])

    def describe(self) -> str:
        d = self.data
        if self.kind == "disc":
            return f"disc centre ({d['center'][0]:.6g}, {d['center'][1]:.6g}), radius {d['radius']:.6g}"
        if self.kind == "rectangle":
            return (f"rectangle centre ({d['center'][0]:.6g}, {d['center'][1]:.6g}), "
                    f"size {d['size'][0]:.6g} x {d['size'][1]:.6g}")
        return f"polygon of {len(d['vertices'])} vertices"

    def to_dict(self) -> dict:
        return {"kind": self.kind, **{k: (np.asarray(v).tolist() if not isinstance(v, float) else v)
                                      for k, v in self.data.items()}, "source": self.source}


# ---------------------------------------------------------------- loading
def _pair(src, key, value, positive=False):
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ModelError(src, key, f"must be a pair [X, Y] of numbers, got {value!r}")
    return (_num(src, f"{key}[0]", value[0], positive=positive), _num(src, f"{key}[1]", value[1], positive=positive))


def _keys(src, key, value, allowed):
    if not isinstance(value, dict):
        raise ModelError(src, key, f"must be a mapping with {', '.join(allowed)}, got {type(value).__name__}")
    for k in value:
        if k not in allowed:
            raise ModelError(src, f"{key}.{k}", f"unknown key (allowed: {', '.join(allowed)})")
    for k in allowed:
        if k not in value:
            raise ModelError(src, f"{key}.{k}", "missing required key")


def _crossing(v) -> tuple | None:
    """The first pair of non-adjacent edges of the closed polygon v that meet, or None."""
    n = len(v)
    for i in range(n):
        a, b = v[i], v[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i or (j + 1) % n == i or j == (i + 1) % n:
                continue
            c, d = v[j], v[(j + 1) % n]
            if segment_distances(np.array([a, b]), c[None], d[None]).min() == 0 or \
                    segment_distances(np.array([c, d]), a[None], b[None]).min() == 0 or _cross(a, b, c, d):
                return i, j
    return None


def _cross(a, b, c, d) -> bool:
    def side(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    return side(a, b, c) * side(a, b, d) < 0 and side(c, d, a) * side(c, d, b) < 0


def region_from_dict(data, source="<dict>") -> Region:
    """Validate a parsed region mapping (module docstring).

    Raises
    ------
    ModelError
    """
    src = str(source)
    if not isinstance(data, dict) or len(data) != 1 or next(iter(data)) not in FORMS:
        got = list(data) if isinstance(data, dict) else type(data).__name__
        raise ModelError(src, "(top level)", f"must be exactly one of {', '.join(FORMS)}, got {got!r}")
    kind, value = next(iter(data.items()))
    if kind == "disc":
        _keys(src, kind, value, ("center", "radius"))
        return Region(kind, {"center": _pair(src, "disc.center", value["center"]),
                             "radius": _num(src, "disc.radius", value["radius"], positive=True)}, src)
    if kind == "rectangle":
        _keys(src, kind, value, ("center", "size"))
        return Region(kind, {"center": _pair(src, "rectangle.center", value["center"]),
                             "size": _pair(src, "rectangle.size", value["size"], positive=True)}, src)
    if not isinstance(value, list) or len(value) < 3:
        raise ModelError(src, "polygon", f"must be a list of at least 3 vertices [X, Y], got {value!r}")
    v = np.array([_pair(src, f"polygon[{i}]", p) for i, p in enumerate(value)])
    bad = _crossing(v)
    if bad is not None:
        raise ModelError(src, "polygon", f"is not simple: edge {bad[0]} meets edge {bad[1]}")
    a = shoelace(v)
    size = float(np.ptp(v, axis=0).max())
    if not abs(a) > 1e-12 * size * size:
        raise ModelError(src, "polygon", "has no area (its vertices are collinear or repeated)")
    if a < 0:
        v = v[::-1]
    return Region("polygon", {"vertices": [tuple(map(float, p)) for p in v]}, src)


def load_region(path) -> Region:
    """Load and validate a region file (read like a model file: duplicate keys and bad YAML are errors).

    Raises
    ------
    ModelError
    """
    from ..fileio import MODEL_BYTES, load_yaml
    return region_from_dict(load_yaml(path, MODEL_BYTES), source=str(path))
