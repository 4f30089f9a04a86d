"""The boundary of a grid's members: marching squares, crossings refined by bisection, loops.

The second half of the discretization method of :mod:`casws.grid`: given the exact
membership at the nodes of a grid, :func:`boundary_loops` extracts the boundary by marching
squares (:func:`_march`, saddles resolved by the membership at the cell centre), refines every
crossing on a grid edge by bisection on the same membership test, and sorts the loops into
components (outer loops, counter-clockwise) and voids (clockwise).  Plain numpy.
"""

from __future__ import annotations

import numpy as np

from .geometry import shoelace, winding

__all__ = ["boundary_loops"]


def boundary_loops(box, xs, ys, inside, member, refine, bisections):
    """The boundary loops and the area of the members ``inside`` of the grid (xs, ys) on ``box``.

    Marching squares (:func:`_march`) on the grid padded with one ring of outside nodes one
    cell beyond the box, every crossing refined by ``bisections`` bisections on ``member``
    within the box when ``refine`` (:func:`_crossings`), the loops sorted into components and
    voids (:func:`_components`).

    Parameters
    ----------
    box : (xmin, xmax, ymin, ymax)
    xs, ys : ndarray
        The grid's nodes per axis, from box's edges.
    inside : ndarray of bool
        Membership at the nodes, (len(ys), len(xs)).
    member : callable
        ``member(X, Y)``: the membership test, vectorized.
    refine : bool
    bisections : int

    Returns
    -------
    loops : list of dict
        The loops of :class:`casws.grid.GridResult`.
    area : float
    """
    xmin, xmax, ymin, ymax = box
    hx, hy = xs[1] - xs[0], ys[1] - ys[0]
    pad = np.zeros((len(ys) + 2, len(xs) + 2), bool)
    pad[1:-1, 1:-1] = inside
    gx = np.concatenate([[xmin - hx], xs, [xmax + hx]])
    gy = np.concatenate([[ymin - hy], ys, [ymax + hy]])

    def member_in_box(px, py):
        inb = (px >= xmin) & (px <= xmax) & (py >= ymin) & (py <= ymax)
        return member(px, py) & inb

    def centre_inside(j, i):
        return bool(member_in_box(np.array([0.5 * (gx[i] + gx[i + 1])]),
                                  np.array([0.5 * (gy[j] + gy[j + 1])]))[0])

    edge_loops = _march(pad, centre_inside)
    if not edge_loops:
        return [], 0.0
    ax, ay, bx, by = _crossings(pad, gx, gy, np.concatenate(edge_loops), member_in_box if refine else None,
                                bisections)
    pts = np.column_stack([0.5 * (ax + bx), 0.5 * (ay + by)])
    splits = np.cumsum([len(lp) for lp in edge_loops])[:-1]
    polys = np.split(pts, splits)
    inner = np.split(np.column_stack([ax, ay]), splits)     # the member end of each bisection
    return _components(polys, inner)


def _crossings(pad, gx, gy, ids, member=None, bisections=30):
    """The ends ``(ax, ay, bx, by)`` of the grid edges ``ids`` (:func:`_march`'s edge ids on the
    padded field ``pad`` with nodes gx, gy): a inside, b outside; with ``member``, each edge
    narrowed by ``bisections`` bisections on it."""
    NY, NX = pad.shape
    vert = ids >= NY * NX
    r = np.where(vert, ids - NY * NX, ids)
    j, i = r // NX, r % NX
    j2, i2 = np.where(vert, j + 1, j), np.where(vert, i, i + 1)
    a_in = pad[j, i]
    ax = np.where(a_in, gx[i], gx[i2])
    ay = np.where(a_in, gy[j], gy[j2])
    bx = np.where(a_in, gx[i2], gx[i])
    by = np.where(a_in, gy[j2], gy[j])
    if member is not None:
        for _ in range(bisections):
            mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
            ins = member(mx, my)
            ax, ay = np.where(ins, mx, ax), np.where(ins, my, ay)
            bx, by = np.where(ins, bx, mx), np.where(ins, by, my)
    return ax, ay, bx, by


def _components(polys, inner):
    """The loops of :class:`casws.grid.GridResult` from the polygons ``polys`` (outer CCW, voids CW) and the
    member ends ``inner`` of their crossings, and their total area.

    Outer loops are components in order of decreasing area; a void belongs to the smallest
    outer loop around it (component -1 without one).  Outer loops come first, then voids.
    """
    areas = [shoelace(p) for p in polys]
    outers = sorted([k for k, a in enumerate(areas) if a > 0], key=lambda k: -areas[k])
    comp = {k: c for c, k in enumerate(outers)}
    for k, a in enumerate(areas):
        if a > 0:
            continue
        # A void belongs to the smallest outer loop around it.
        best = None
        for o in reversed(outers):
            if winding(polys[o], polys[k][0])[0] != 0:     # simple polygons: even-odd
                best = o
                break
        comp[k] = comp.get(best, -1) if best is not None else -1
    order = outers + [k for k in range(len(polys)) if areas[k] <= 0]
    loops = [{"component": int(comp[k]), "kind": "outer" if areas[k] > 0 else "void",
              "closed": True, "points": polys[k], "inner": inner[k]} for k in order]
    return loops, float(sum(areas))


# Cell corners counter-clockwise: 0 = (j, i), 1 = (j, i+1), 2 = (j+1, i+1), 3 = (j+1, i);
# cell edge k joins corner k to corner k+1: 0 bottom, 1 right, 2 top, 3 left.
def _march(inside, centre_inside):
    """Marching squares on a boolean field padded with False.

    Each boundary segment of a cell is oriented with the inside on its left:
    it starts on a cell edge where the counter-clockwise walk round the cell
    goes inside -> outside and ends on one where it goes outside -> inside.
    Saddle cells are resolved by ``centre_inside(j, i)`` (the true membership
    at the cell centre): connected insides pair edge k with k+1, separated
    insides pair k with k-1.

    Returns
    -------
    list of int arrays: each loop as a sequence of edge ids; edge id
    ``j * nx + i`` is the horizontal edge (j, i)-(j, i+1), ``H + j * nx + i``
    the vertical edge (j, i)-(j+1, i), with ``H = ny * nx``.
    """
    ny, nx = inside.shape
    H = ny * nx
    c = [inside[:-1, :-1], inside[:-1, 1:], inside[1:, 1:], inside[1:, :-1]]
    jj, ii = np.mgrid[0:ny - 1, 0:nx - 1]
    # Edge id of each cell edge k.
    eid = [jj * nx + ii, H + jj * nx + ii + 1, (jj + 1) * nx + ii, H + jj * nx + ii]
    starts, ends = [], []
    case = c[0].astype(int) + 2 * c[1] + 4 * c[2] + 8 * c[3]
    saddle = (case == 5) | (case == 10)
    # Outside saddles, a cell has at most one out -> in edge: where its segment ends.
    end_id = np.zeros(case.shape, np.int64)
    for m in range(4):
        end_id = np.where(~c[m] & c[(m + 1) % 4], eid[m], end_id)
    for k in range(4):
        io = c[k] & ~c[(k + 1) % 4]                     # in -> out on edge k: a segment starts
        single = io & ~saddle
        if single.any():
            starts.append(eid[k][single])
            ends.append(end_id[single])
        sad = io & saddle
        if sad.any():
            js, is_ = np.nonzero(sad)
            conn = np.array([centre_inside(j, i) for j, i in zip(js, is_)], bool)
            nxt = np.where(conn, (k + 1) % 4, (k - 1) % 4)
            e_all = np.stack(eid, axis=0)[:, js, is_]
            starts.append(eid[k][js, is_])
            ends.append(e_all[nxt, np.arange(len(js))])
    if not starts:
        return []
    s = np.concatenate(starts)
    e = np.concatenate(ends)
    nxt = dict(zip(s.tolist(), e.tolist()))
    loops = []
    while nxt:
        first, cur = next(iter(nxt.items()))
        seq = [first]
        del nxt[first]
        while cur != first:
            seq.append(cur)
            cur = nxt.pop(cur)
        loops.append(np.array(seq, np.int64))
    return loops
