"""The singular loci: the curves kappa = 0 (Type II singularities, (A.6)-(A.8)) inside a workspace.

At a constant orientation D(x, y) = det [e_i^T, (R p_i) x e_i] = -det A is a polynomial of
degree 2 in (x, y), a conic (Sefrioui and Gosselin 1995), and kappa = D / (rho prod |e_i|)
has its zero set; for the two-leg manipulator kappa = e_1 x e_2 / (|e_1| |e_2|) vanishes on
the line through the base joints.  :func:`singular_loci` samples the sign of D on a grid over
the workspace, follows its zero contour by marching squares (:mod:`casws.marching`, saddles
resolved by D at the cell centre), bisects every crossing of a grid edge on the sign of D (so
that |kappa| at the point is at the level of rounding; a point with |kappa| above
:data:`ON_CURVE` is dropped), and keeps the stretches inside the workspace.  A stretch ends
where the curve leaves the workspace: its last point there is placed by bisection along the
curve (the midpoint of two neighbours moved onto D = 0 by Newton steps along grad D) on the
exact membership.

The workspace is the class's without the singularity constraint itself: with ``kappa.min`` the
curves lie in the band it removes (both aspects) or on the far side of the aspect kept, so the
loci show where the singularities run through the workspace the other constraints leave.
"""

from __future__ import annotations

import math

import numpy as np

from .marching import _crossings, _march

__all__ = ["ON_CURVE", "singular_loci", "loci_model"]

#: Largest |kappa| of a point of a locus.
ON_CURVE = 1e-9
#: Grid nodes per axis of the contour.
GRID = 400


def loci_model(model):
    """The model whose workspace holds the loci: the same without its singularity constraint."""
    return model if model.singularity is None else model.replace(singularity=None)


def singular_loci(model, workspace="constant", phi=None, phi_range=None, n=GRID, bbox=None):
    """The curves kappa = 0 inside a workspace class of a model at one orientation.

    Parameters
    ----------
    model : Manipulator
        A model whose kappa is defined (:func:`casws.manipulator.can_be_singular`).
    workspace : str
        ``"constant"`` (or any class of a model without an orientation coordinate, where every
        class is the maximal workspace).
    phi : float
        PHI of the constant class (radians).
    n : int
        Grid nodes per axis.
    bbox : (xmin, xmax, ymin, ymax), optional
        Where to look; default the extent of the class's members (:func:`casws.grid.grid_workspace`'s
        tight box).

    Returns
    -------
    list of dict
        ``{"points": [{"x", "y"}], "closed": bool}``: a closed curve inside the workspace, or a
        stretch between two points where the curve leaves it.

    Raises
    ------
    ValueError
        kappa undefined for the model, or a class with more than one orientation.
    """
    from .grid import _fit_grid, _start_bbox
    from .manipulator import can_be_singular
    from .membership import Membership
    if not can_be_singular(len(model.legs), model.has_w):
        raise ValueError(f"{model.name}: kappa is not defined (it needs three legs and an orientation coordinate, "
                         "or two legs without)")
    if model.has_w and workspace != "constant":
        raise ValueError("the singular loci are curves of one orientation: give the constant class "
                         "(--workspace constant --phi PHI)")
    free = loci_model(model)
    mem = Membership(free, workspace if model.has_w else "maximal", phi, phi_range)
    phi0 = float(phi) if model.has_w else 0.0
    if bbox is None:
        start, safe = _start_bbox(free, n, "tight", mem.member)
        bbox = _fit_grid(max(60, n // 4), start, safe, mem.member)[0]
    curve = _Curve(model, phi0)
    return [piece for loop in curve.contours(bbox, n) for piece in curve.clip(loop, mem)]


class _Curve:
    """D(x, y) at one orientation, its gradient, and the pieces of its zero set."""

    def __init__(self, model, phi):
        from .singularity import KappaFamily
        self.fam = KappaFamily.of(model.replace(singularity=_unit_threshold(model)))
        self.c, self.s = math.cos(phi), math.sin(phi)

    def parts(self, x, y):
        """(D, rho^2 prod |e_i|^2) at the points."""
        f = self.fam
        x, y = np.asarray(x, float), np.asarray(y, float)
        px, py = f.pxy[:, 0], f.pxy[:, 1]
        dx = x[..., None] - f.bxy[:, 0] + self.c * px - self.s * py
        dy = y[..., None] - f.bxy[:, 1] + self.s * px + self.c * py
        return f.parts(dx, dy, self.c, self.s)

    def kappa(self, x, y):
        D, P = self.parts(x, y)
        return D / np.sqrt(P)

    def onto(self, p, steps=6):
        """Points (m, 2) moved onto D = 0 by Newton steps along grad D (central differences of the
        quadratic D are exact up to rounding)."""
        p = np.array(p, float)
        h = 1e-6 * max(1.0, float(np.abs(p).max()))
        for _ in range(steps):
            d = self.parts(p[:, 0], p[:, 1])[0]
            gx = (self.parts(p[:, 0] + h, p[:, 1])[0] - self.parts(p[:, 0] - h, p[:, 1])[0]) / (2 * h)
            gy = (self.parts(p[:, 0], p[:, 1] + h)[0] - self.parts(p[:, 0], p[:, 1] - h)[0]) / (2 * h)
            g2 = gx * gx + gy * gy
            ok = g2 > 0
            p[ok] -= (d[ok] / g2[ok])[:, None] * np.column_stack([gx[ok], gy[ok]])
        return p

    def contours(self, bbox, n):
        """The zero contours of D on an n x n grid of bbox, each crossing bisected on D's sign:
        lists of points (m, 2), closed loops (the grid is padded with D <= 0, so a curve leaving
        the box returns along the box's edge, whose points are not on the curve)."""
        xmin, xmax, ymin, ymax = bbox
        xs, ys = np.linspace(xmin, xmax, n), np.linspace(ymin, ymax, n)
        hx, hy = xs[1] - xs[0], ys[1] - ys[0]
        gx = np.concatenate([[xmin - hx], xs, [xmax + hx]])
        gy = np.concatenate([[ymin - hy], ys, [ymax + hy]])
        pos = np.zeros((n + 2, n + 2), bool)
        X, Y = np.meshgrid(xs, ys)
        pos[1:-1, 1:-1] = self.parts(X, Y)[0] > 0

        def centre(j, i):
            return bool(self.parts(0.5 * (gx[i] + gx[i + 1]), 0.5 * (gy[j] + gy[j + 1]))[0] > 0)

        def sign(px, py):
            inb = (px >= xmin) & (px <= xmax) & (py >= ymin) & (py <= ymax)
            return (self.parts(px, py)[0] > 0) & inb

        loops = _march(pos, centre)
        if not loops:
            return []
        ax, ay, bx, by = _crossings(pos, gx, gy, np.concatenate(loops), sign, 60)
        pts = np.column_stack([0.5 * (ax + bx), 0.5 * (ay + by)])
        return np.split(pts, np.cumsum([len(lp) for lp in loops])[:-1])

    def clip(self, loop, mem):
        """The pieces of one contour loop that lie on the curve and inside the workspace ``mem``."""
        keep = (np.abs(self.kappa(loop[:, 0], loop[:, 1])) <= ON_CURVE) & mem.member(loop[:, 0], loop[:, 1])
        if keep.all():
            return [_piece(loop, True)]
        if not keep.any():
            return []
        start = int(np.flatnonzero(~keep)[0])          # rotate so that the loop starts outside a piece
        loop, keep = np.roll(loop, -start, axis=0), np.roll(keep, -start)
        out = []
        # keep[a] False, keep[a + 1 .. b] True, keep[b + 1] False (b + 1 = len: the loop's start)
        edges = np.flatnonzero(np.diff(np.append(keep, False).astype(int)))
        for a, b in zip(edges[::2], edges[1::2]):
            seg = loop[a + 1:b + 1]
            ends = [self._end(seg[0], loop[a], mem), self._end(seg[-1], loop[(b + 1) % len(loop)], mem)]
            seg = np.vstack([p for p in (ends[0],) if p is not None] + [seg] + [p for p in (ends[1],) if p is not None])
            out.append(_piece(seg, False))
        return out

    def _end(self, inner, outer, mem, rounds=50):
        """The point where the curve leaves the workspace between a kept point and its neighbour:
        bisection on the membership along the curve; None when the neighbour is not on the curve
        (a loop's return along the grid's edge)."""
        if abs(float(self.kappa(*outer))) > ON_CURVE:
            return None
        a, b = np.array(inner, float), np.array(outer, float)
        for _ in range(rounds):
            m = self.onto(0.5 * (a + b)[None])[0]
            if abs(float(self.kappa(*m))) > ON_CURVE:
                break
            if mem.member(m[0:1], m[1:2])[0]:
                a = m
            else:
                b = m
        return a if np.hypot(*(a - inner)) > 0 else None


def _unit_threshold(model):
    """A singularity entry for models without one (the loci need only kappa's numbers)."""
    from .manipulator import Singularity
    return model.singularity or Singularity(min=0.0)


def _piece(pts, closed):
    return {"points": [{"x": float(x), "y": float(y)} for x, y in pts], "closed": bool(closed)}
