"""The campaign's comparison of a traced workspace with the exact grid (scripts/campaign.py).

A traced :class:`casws.result.Workspace` is compared with
:func:`casws.grid.grid_workspace` of the same class (tight box, exact membership, crossings refined
by bisection); ``D`` is the diameter of the grid's boundary (the trace's when the grid is empty).
The checks, each with its tolerance:

``area``
    ``|area / grid area - 1| <= 0.5%`` (both empty: passes; one empty: fails).
``points``
    Every traced point lies within ``1e-6 D`` of a member and of a non-member: the exact
    membership (:func:`casws.grid.class_membership`, its slack at most 1e-8 D: :func:`membership_tol`)
    at the point and at 16 offsets of ``1e-6 D`` around it has both.  A point closer than ``0.98e-6 D`` to a smooth boundary always passes.
``hausdorff``
    Both directed Hausdorff distances between the traced boundary (polygons densified to
    ``0.002 D``) and the grid's boundary are at most ``1% D``; from the traced boundary, the
    distance of a point farther than half that from the grid's boundary is its distance to the exact
    boundary (a tip the grid's nodes do not resolve; :func:`check_hausdorff`).
``counts``
    The trace's components and voids equal the grid's, counted as below.
``loops``
    Every loop is closed, and no two segments of the loops cross properly (a traced loop must be a
    simple polygon and loops must not cross one another; touching at a point is allowed).

Counting components and voids of the grid.  The workspace is a closed set, so two parts that touch
at a single point are one component (2.7), and two voids that touch at a point are two.  The grid
sees neither when no node lies on the contact point: CuikSuite's middle component (two lobes
touching at (0, 0)) is one loop of the grid at n = 400 and two at n = 401, whose node row y = 0
runs through the contact.  So wherever two stretches of the grid's boundary come within 3 cells of
each other (different loops, or one loop with itself when the arc between them is longer than 16
cells), the site is decided by zooming (:func:`zoom`): a local grid with 1/8 of the reference's
spacing, reaching 1.5 reference cells round the closest pair, is labelled (4-connected); the two
sides meet in it (a neck, or a contact across which their nodes are 4-adjacent), or their closest
nodes are more than 4 nodes apart (a real gap), or the next grid, 4 times finer, is made round that
closest pair; a gap that falls below ``1e-9 D`` is a contact.  A contact joins members, never
non-members.  Joining two regions of the grid merges them (components, or voids, or a void with
the outside); joining a region to itself splits the opposite kind (a pocket closed off: one void
more; a member strip cut: one component more).  The rule is local: a region cut at one site and
joined at another is counted site by site.

Limits of the reference, reported rather than hidden: a feature that leaves no trace on the grid's
boundary (a slit or gap narrower than a cell between nodes, a component or void smaller than a
cell) is invisible to it; at a site, a gap narrower than the zoom's spacing (1/8 of a cell, about
2e-4 D at n = 400) with member nodes 4-adjacent across it is taken for a contact; two member horns
meeting tip to tip (two_leg_L2's tangent inner circles) leave a gap that closes only like the
square root of the spacing, so they stay two components, the grid's own answer; the sites are
capped at :data:`MAX_SITES` (the record says when the cap was hit, and which sites stayed
undecided).

Functions
---------
reference(model, workspace, phi, phi_range, n)
    The grid of a class on its tight box.
compare(model, ws, grid, workspace, phi, phi_range)
    Every check: the numbers and the list of failed checks.
verdict(status, have_json, complete, failed, limited)
    correct, limited, incomplete, WRONG, timeout or error.
explained(comparison, limitations)
    Whether the result's own limitations account for every failed check.
"""

from __future__ import annotations

import math

import numpy as np

from casws.grid import class_membership, grid_workspace
from casws.membership import TOL, tolerance_scale
from casws.report import _densify, directed_hausdorff
from casws.result import Workspace

AREA_TOL = 0.005
POINT_TOL = 1e-6
HAUSDORFF_TOL = 0.01
#: Offsets around a traced point for the membership check.
POINT_DIRECTIONS = 16
#: Boundary stretches of the grid closer than this many cells are decided by zooming.
SITE_CELLS = 3.0
#: A loop approaching itself is a site only when the arc between is longer than this many cells.
SITE_ARC_CELLS = 16.0
MAX_SITES = 40
#: Zoom: first spacing as a fraction of the reference's cell, most levels, contact below this fraction of D.
ZOOM_SPACING, ZOOM_LEVELS, CONTACT = 1.0 / 8.0, 40, 1e-9
VERDICTS = ("correct", "limited", "incomplete", "WRONG", "timeout", "error")


def reference(model, workspace="maximal", phi=None, phi_range=None, n=400, ws=None):
    """:func:`casws.grid.grid_workspace` of the class on its tight box, refined.  With a traced
    result ``ws`` whose boundary reaches out of that box (a component smaller than the coarse grid
    that chose the box, which it missed), the grid is made again on the box of both, widened by a
    twentieth: the reference then looks wherever the trace says there is boundary."""
    grid = grid_workspace(model, n=n, bbox="tight", workspace=workspace, phi=phi, phi_range=phi_range)
    if ws is None or not ws.loops:
        return grid
    pts = np.vstack([lp.xy for lp in ws.loops])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    b = grid.bbox
    if lo[0] >= b[0] and hi[0] <= b[1] and lo[1] >= b[2] and hi[1] <= b[3]:
        return grid
    box = [min(b[0], lo[0]), max(b[1], hi[0]), min(b[2], lo[1]), max(b[3], hi[1])]
    wx, wy = 0.05 * (box[1] - box[0]), 0.05 * (box[3] - box[2])
    box = (box[0] - wx, box[1] + wx, box[2] - wy, box[3] + wy)
    return grid_workspace(model, n=n, bbox=box, workspace=workspace, phi=phi, phi_range=phi_range)


def member_function(model, workspace="maximal", phi=None, phi_range=None, tol=None):
    """Exact membership ``f(X, Y) -> bool array`` of the class (slack ``tol``, default casws's
    :data:`~casws.membership.TOL`)."""
    tol = TOL if tol is None else tol

    def member(X, Y):
        return class_membership(model, X, Y, workspace, phi, phi_range, tol=tol)
    return member


def membership_tol(model, D) -> float:
    """The slack of the checks' exact membership: casws's TOL (relative to the design's size,
    :func:`casws.membership.tolerance_scale`), or less where that would not be small beside the points' radius ``POINT_TOL * D``:
    at most a hundredth of it.  A workspace far smaller than its design's coordinates (a
    constant class 1e-3 of the length scale across) would otherwise have the membership's own
    widening, not the trace, decide whether a point has a non-member within the radius."""
    return min(TOL, 0.01 * POINT_TOL * D / tolerance_scale(model)) if D > 0 else TOL


def diameter(xy) -> float:
    """Diagonal of the bounding box of the points (n, 2)."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    if len(xy) < 2:
        return 0.0
    return float(math.hypot(*(xy.max(axis=0) - xy.min(axis=0))))


# ------------------------------------------------------------------ the checks
def check_area(area, grid_area):
    """(relative difference, failure or None)."""
    if grid_area == 0:
        return (0.0 if area == 0 else math.inf), (None if area == 0 else f"area {area:.6g} where the grid is empty")
    rel = area / grid_area - 1.0
    return rel, (None if abs(rel) <= AREA_TOL else f"area {rel:+.3%} off the grid's (tolerance {AREA_TOL:.1%})")


def _distance_to_other(member, pt, inside, D):
    """Roughly how far the other kind is from ``pt``: the first of 57 radii from 1e-8 D to 1e-1 D
    (16 directions each) with a point of the other kind; inf beyond."""
    ang = np.linspace(0.0, 2 * math.pi, POINT_DIRECTIONS, endpoint=False)
    for rad in np.logspace(-8, -1, 57) * D:
        m = member(pt[0] + rad * np.cos(ang), pt[1] + rad * np.sin(ang))
        if (not m.all()) if inside else m.any():
            return float(rad)
    return math.inf


def check_points(member, pts, D):
    """Points not within ``POINT_TOL * D`` of both a member and a non-member.

    Returns
    -------
    dict
        ``n``, ``bad`` (count), ``outside`` and ``inside`` (counts of each kind of bad point),
        ``first`` (the first bad point and what is wrong with it), ``worst`` (the largest distance
        / D of a bad point to the other kind, over the first 20), ``failure`` (or None).
    """
    pts = np.asarray(pts, float).reshape(-1, 2)
    out = {"n": len(pts), "bad": 0, "outside": 0, "inside": 0, "first": None, "worst": None, "failure": None}
    if len(pts) == 0:
        return out
    r = POINT_TOL * D
    ang = np.linspace(0.0, 2 * math.pi, POINT_DIRECTIONS, endpoint=False)
    off = np.concatenate([[[0.0, 0.0]], r * np.column_stack([np.cos(ang), np.sin(ang)])])
    X = pts[:, None, 0] + off[None, :, 0]
    Y = pts[:, None, 1] + off[None, :, 1]
    m = member(X, Y)
    outside, inside = ~m.any(axis=1), m.all(axis=1)
    bad = np.nonzero(outside | inside)[0]
    out.update(bad=int(len(bad)), outside=int(outside.sum()), inside=int(inside.sum()), indices=bad[:200].tolist())
    if len(bad):
        k = int(bad[0])
        why = "no member" if outside[k] else "no non-member"
        worst = max(_distance_to_other(member, pts[j], bool(inside[j]), D) for j in bad[:20]) / D
        out["first"] = {"index": k, "x": float(pts[k, 0]), "y": float(pts[k, 1]), "why": why}
        out["worst"] = worst
        out["failure"] = (f"{len(bad)} of {len(pts)} points off the boundary ({int(outside.sum())} outside, "
                          f"{int(inside.sum())} inside, up to {worst:.1e} D; first ({pts[k, 0]:.6g}, {pts[k, 1]:.6g}): "
                          f"{why} within {POINT_TOL:g} D)")
    return out


def check_hausdorff(ws: Workspace, grid, D, member=None):
    """Directed Hausdorff distances / D: traced -> boundary and grid -> traced, and the failure.

    Traced -> boundary is the distance of each point of the traced polygons (densified) to the
    grid's boundary, or, where that exceeds half the tolerance and ``member`` is given, to the exact
    boundary (:func:`_distance_to_other`, the nearer kind of point found round it): a tip or
    wall the trace follows beyond what the grid's nodes resolve is not the trace's error, while
    a segment across a void or beyond the workspace is as far from the exact boundary as from
    the grid's.  Grid -> traced uses the grid's boundary as it is (what the grid sees, the
    trace must have).
    """
    from casws.geometry import dist_to_polyline
    loops = [(lp.xy, lp.closed) for lp in ws.loops if len(lp.points)]
    ref = [(np.asarray(lp["points"]), True) for lp in grid.loops]
    if not loops and not ref:
        return 0.0, 0.0, None
    if not loops or not ref or D == 0:
        return math.inf, math.inf, "one of the trace and the grid is empty"
    step = 0.002 * D
    pts = _densify(loops, step)
    d1 = np.min([dist_to_polyline(pts, xy, closed) for xy, closed in ref if len(xy) >= 2], axis=0)
    if member is not None:
        for k in np.flatnonzero(d1 > 0.5 * HAUSDORFF_TOL * D):
            inside = bool(member(pts[k:k + 1, 0], pts[k:k + 1, 1])[0])
            d1[k] = min(d1[k], _distance_to_other(member, pts[k], inside, D))
    h1 = float(d1.max()) / D
    h2 = directed_hausdorff(_densify(ref, step), loops) / D
    fail = None
    if max(h1, h2) > HAUSDORFF_TOL:
        fail = f"Hausdorff traced->grid {h1:.2%} D, grid->traced {h2:.2%} D (tolerance {HAUSDORFF_TOL:.0%})"
    return h1, h2, fail


def _orient(a, b, c):
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])


def crossings(loops, block=64):
    """Proper crossings between the segments of closed polygons (not at shared end points).

    Parameters
    ----------
    loops : list of (n, 2) arrays, each a closed polygon

    Returns
    -------
    list of (loop i, segment a, loop j, segment b), at most 10.
    """
    segs, owner, index, size = [], [], [], []
    for k, xy in enumerate(loops):
        xy = np.asarray(xy, float).reshape(-1, 2)
        if len(xy) < 2:
            continue
        segs.append(np.stack([xy, np.roll(xy, -1, axis=0)], axis=1))
        owner += [k] * len(xy)
        index += list(range(len(xy)))
        size += [len(xy)] * len(xy)
    if not segs:
        return []
    S = np.concatenate(segs)
    owner, index, size = np.array(owner), np.array(index), np.array(size)
    A, B = S[:, 0], S[:, 1]
    L = np.hypot(*(B - A).T)
    found = []
    for s in range(0, len(S), block):
        a, b = A[s:s + block, None], B[s:s + block, None]
        scale = L[s:s + block, None] * L[None, :] * 1e-9
        o1, o2 = _orient(a, b, A[None]), _orient(a, b, B[None])
        o3, o4 = _orient(A[None], B[None], a), _orient(A[None], B[None], b)
        prop = (o1 * o2 < 0) & (o3 * o4 < 0) & (np.minimum(abs(o1), abs(o2)) > scale) \
            & (np.minimum(abs(o3), abs(o4)) > scale)
        same = owner[s:s + block, None] == owner[None]
        gap = np.abs(index[s:s + block, None] - index[None])
        adjacent = same & ((gap <= 1) | (gap == size[None] - 1))
        prop &= ~adjacent & (np.arange(s, min(s + block, len(S)))[:, None] < np.arange(len(S))[None])
        for i, j in zip(*np.nonzero(prop)):
            found.append((int(owner[s + i]), int(index[s + i]), int(owner[j]), int(index[j])))
            if len(found) >= 10:
                return found
    return found


def check_loops(ws: Workspace):
    """Open loops and crossing segments of a traced workspace: (record, failure or None)."""
    open_ = [k for k, lp in enumerate(ws.loops) if not lp.closed]
    closed = [k for k, lp in enumerate(ws.loops) if lp.closed]
    cross = crossings([ws.loops[k].xy for k in closed])
    fail = []
    if open_:
        fail.append(f"{len(open_)} open loops")
    if cross:
        i, a, j, b = cross[0]
        i, j = closed[i], closed[j]
        p = ws.loops[i].xy[a]
        fail.append(f"{len(cross)}{'+' if len(cross) >= 10 else ''} crossing segments (first: loop {i} "
                    f"segment {a} at ({p[0]:.6g}, {p[1]:.6g}) and loop {j} segment {b})")
    return {"open": len(open_), "crossings": len(cross)}, ("; ".join(fail) or None)


# ------------------------------------------------------------------ the grid's topology
def _label4(T):
    """Labels of the 4-connected True regions of a boolean array (-1 elsewhere)."""
    ny, nx = T.shape
    big = ny * nx
    lab = np.where(T, np.arange(big).reshape(T.shape), big)
    while True:
        new = lab.copy()
        new[1:] = np.minimum(new[1:], lab[:-1])
        new[:-1] = np.minimum(new[:-1], lab[1:])
        new[:, 1:] = np.minimum(new[:, 1:], lab[:, :-1])
        new[:, :-1] = np.minimum(new[:, :-1], lab[:, 1:])
        new = np.where(T, new, big)
        if np.array_equal(new, lab):
            return np.where(T, lab, -1)
        lab = new


def _seed(member, want, X, Y, T, lab, a, h):
    """Label of the nearest True node within 1.5 h of ``a`` that the straight segment from ``a``
    reaches through its own kind (8 exact tests along it), or None."""
    dist = np.where(T, np.hypot(X - a[0], Y - a[1]), np.inf).ravel()
    t = np.linspace(0.0, 1.0, 10)[1:-1, None]
    for k in np.argsort(dist)[:9]:
        if dist[k] > 1.5 * h:
            break
        node = np.array([X.flat[k], Y.flat[k]])
        seg = a[None] + t * (node - a)[None]
        if np.all(member(seg[:, 0], seg[:, 1]) == want):
            return int(lab.flat[k])
    return None


def zoom(member, want, a1, a2, h, floor, reach=0.0):
    """Do the regions of ``a1`` and ``a2`` (exact points with ``member == want``) meet here?

    A grid of spacing ``h`` with a node on ``a1``, reaching ``max(8 h, reach)`` beyond both
    points, is labelled (4-connected); the two points' regions meet (``"connected"``), or their
    closest nodes are more than 4 nodes apart (``"separated"``: a real gap), or the next grid is
    made round that closest pair, 4 times finer.  A gap below ``floor`` is a contact point:
    ``"connected"`` for members (``want`` True), else ``"separated"``.  ``"undecided"`` when a
    point has no node of its kind next to it, or after :data:`ZOOM_LEVELS` levels.

    Returns
    -------
    (str, float, int)
        The outcome, the last gap, the levels used.
    """
    a1, a2 = np.asarray(a1, float), np.asarray(a2, float)
    gap = float(np.hypot(*(a2 - a1)))
    for level in range(ZOOM_LEVELS):
        if gap <= floor:
            return ("connected" if want else "separated"), gap, level
        r = int(math.ceil(max(8.0, reach / h)))
        k2 = np.round((a2 - a1) / h).astype(int)
        ix = np.arange(min(0, k2[0]) - r, max(0, k2[0]) + r + 1)
        iy = np.arange(min(0, k2[1]) - r, max(0, k2[1]) + r + 1)
        X, Y = np.meshgrid(a1[0] + ix * h, a1[1] + iy * h)
        T = member(X, Y) == want
        lab = _label4(T)
        s1 = _seed(member, want, X, Y, T, lab, a1, h)
        s2 = _seed(member, want, X, Y, T, lab, a2, h)
        if s1 is None or s2 is None:
            return "undecided", gap, level
        if s1 == s2:
            return "connected", gap, level
        P1 = np.column_stack([X[lab == s1], Y[lab == s1]])
        P2 = np.column_stack([X[lab == s2], Y[lab == s2]])
        d = np.hypot(P1[:, None, 0] - P2[None, :, 0], P1[:, None, 1] - P2[None, :, 1])
        i, j = np.unravel_index(int(np.argmin(d)), d.shape)
        gap = float(d[i, j])
        if gap > 4.0 * h:
            return "separated", gap, level
        a1, a2, h, reach = P1[i], P2[j], h / 4.0, 0.0
    return "undecided", gap, ZOOM_LEVELS


def _loop_arrays(grid):
    """Points, loop index, point index, arc length and loop length of every grid boundary point."""
    pts, owner, idx, arc, length = [], [], [], [], []
    for k, lp in enumerate(grid.loops):
        p = np.asarray(lp["points"], float)
        seg = np.hypot(*(np.roll(p, -1, axis=0) - p).T)
        s = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
        pts.append(p)
        owner.append(np.full(len(p), k))
        idx.append(np.arange(len(p)))
        arc.append(s)
        length.append(np.full(len(p), seg.sum()))
    return tuple(np.concatenate(v) for v in (pts, owner, idx, arc, length))


def sites(grid, block=512):
    """Where two stretches of the grid's boundary come within :data:`SITE_CELLS` cells.

    Returns
    -------
    list of (loop i, point a, loop j, point b, distance), closest first, at most
    :data:`MAX_SITES` + 1 (one more than the cap says that it was hit).
    """
    if not grid.loops:
        return []
    h = _cell(grid)
    P, owner, idx, arc, length = _loop_arrays(grid)
    cand = []
    for s in range(0, len(P), block):
        d = np.hypot(P[s:s + block, None, 0] - P[None, :, 0], P[s:s + block, None, 1] - P[None, :, 1])
        rows = np.arange(s, min(s + block, len(P)))[:, None]
        ok = (d < SITE_CELLS * h) & (rows < np.arange(len(P))[None])
        same = owner[rows] == owner[None]
        along = np.abs(arc[rows] - arc[None])
        along = np.minimum(along, length[rows] - along)
        ok &= ~same | ((along > SITE_ARC_CELLS * h) & (along > 4 * d))
        for i, j in zip(*np.nonzero(ok)):
            cand.append((float(d[i, j]), s + int(i), int(j)))
    cand.sort()
    chosen = []
    for dist, a, b in cand:
        mid = 0.5 * (P[a] + P[b])
        pair = {int(owner[a]), int(owner[b])}
        if any(pair == {c[0], c[2]} and np.hypot(*(mid - c[5])) < 16 * h for c in chosen):
            continue
        chosen.append((int(owner[a]), int(idx[a]), int(owner[b]), int(idx[b]), dist, mid))
        if len(chosen) > MAX_SITES:
            break
    return [c[:5] for c in chosen]


def _anchor(member, want, base, normal, depth):
    """A point of the side ``want`` up to ``depth`` beyond ``base`` along ``normal`` (``base`` if none)."""
    for f in (1.0, 0.5, 0.25, 0.125):
        c = base + f * depth * normal
        if bool(member(np.array([c[0]]), np.array([c[1]]))[0]) == want:
            return c
    return base


def _outside_region(grid, k):
    """The non-member region around outer loop ``k``: the smallest void that holds it, or the outside."""
    from casws.result import shoelace, winding
    p0 = np.asarray(grid.loops[k]["points"], float)[:1]
    best, area = ("outside",), math.inf
    for v, lp in enumerate(grid.loops):
        if lp["kind"] == "void" and winding(lp["points"], p0)[0] != 0:
            a = abs(shoelace(lp["points"]))
            if a < area:
                best, area = ("void", v), a
    return best


def _grid_inside(grid, pt) -> bool:
    """The grid's own view of a point: inside its polygons (windings of outer loops and voids summed)."""
    from casws.result import winding
    w = sum(int(winding(lp["points"], pt[None])[0]) for lp in grid.loops)
    return w > 0


def _site(member, grid, site, D):
    """Decide one site: (sides are members?, outcome, levels, point).

    The grid's polygons say what lies between the two stretches (at the middle of the closest
    pair); the two sides are of the other kind, and :func:`zoom` decides whether they meet, on a
    first grid 8 times finer than the reference reaching 1.5 of its cells round the pair (the
    closest approach of the true boundary can lie anywhere between the reference's crossings).
    """
    i, a, j, b, dist = site
    p, q = np.asarray(grid.loops[i]["points"], float)[a], np.asarray(grid.loops[j]["points"], float)[b]
    mid = 0.5 * (p + q)
    want = not _grid_inside(grid, mid)            # a gap between the stretches: the sides are members
    inner_p, inner_q = np.asarray(grid.loops[i]["inner"])[a], np.asarray(grid.loops[j]["inner"])[b]
    base_p = inner_p if want else 2 * p - inner_p  # the member or non-member end of the bisection
    base_q = inner_q if want else 2 * q - inner_q
    cell = _cell(grid)
    h = cell * ZOOM_SPACING
    u = (p - q) / dist                             # away from the middle, into each side
    a1 = _anchor(member, want, base_p, u, 2 * h)
    a2 = _anchor(member, want, base_q, -u, 2 * h)
    outcome, _, levels = zoom(member, want, a1, a2, h, CONTACT * D, reach=1.5 * cell)
    return want, outcome, levels, mid


def _cell(grid) -> float:
    """The larger node spacing of the grid."""
    return max(grid.bbox[1] - grid.bbox[0], grid.bbox[3] - grid.bbox[2]) / (grid.n - 1)


def grid_counts(member, grid, D):
    """Components and voids of the grid, with every close approach of its boundary decided by
    :func:`zoom` (module docstring).

    Returns
    -------
    dict
        ``components``, ``voids`` (the counts), ``raw`` (the grid's own counts), ``sites`` (one
        record per site: where, the sides' kind, the outcome, the effect), ``capped`` (more sites
        than :data:`MAX_SITES`).
    """
    parent = {}

    def find(x):
        while parent.setdefault(x, x) != x:
            x = parent[x]
        return x

    region = {}
    for k, lp in enumerate(grid.loops):
        outside = ("void", k) if lp["kind"] == "void" else _outside_region(grid, k)
        region[k] = {True: ("comp", lp["component"]), False: outside}
    extra = {"components": 0, "voids": 0}
    found = sites(grid)
    records = []
    for s in found[:MAX_SITES]:
        want, outcome, levels, mid = _site(member, grid, s, D)
        effect = "none"
        if outcome == "connected":
            r1, r2 = find(region[s[0]][want]), find(region[s[2]][want])
            if r1 == r2:                           # a region joined to itself cuts the other kind in two
                key = "voids" if want else "components"
                extra[key] += 1
                effect = f"one {key[:-1]} more"
            else:
                parent[r1] = r2
                effect = f"merged two {'components' if want else 'non-member regions'}"
        records.append({"x": float(mid[0]), "y": float(mid[1]), "gap": s[4],
                        "sides": "members" if want else "non-members", "outcome": outcome,
                        "levels": levels, "effect": effect})
    comps = {find(("comp", lp["component"])) for lp in grid.loops}
    outside = find(("outside",))
    voids = {find(("void", k)) for k, lp in enumerate(grid.loops) if lp["kind"] == "void"} - {outside}
    return {"components": len(comps) + extra["components"], "voids": len(voids) + extra["voids"],
            "raw": [grid.n_components, grid.n_voids], "sites": records, "capped": len(found) > MAX_SITES}


# ------------------------------------------------------------------ the comparison
def compare(model, ws: Workspace, grid, workspace="maximal", phi=None, phi_range=None) -> dict:
    """Every check of a traced workspace against the grid of the same class.

    Returns
    -------
    dict
        The numbers of each check and ``failed``, the list of failed checks (``"<check>: <what>"``).
    """
    gpts = np.vstack([lp["points"] for lp in grid.loops]) if grid.loops else np.zeros((0, 2))
    tpts = np.vstack([lp.xy for lp in ws.loops]) if ws.loops else np.zeros((0, 2))
    D = diameter(gpts) or diameter(tpts)
    member = member_function(model, workspace, phi, phi_range, membership_tol(model, D))
    rel, f_area = check_area(ws.area, grid.area)
    pts = check_points(member, tpts, D) if D > 0 else check_points(member, np.zeros((0, 2)), 1.0)
    flat = [p for lp in ws.loops for p in lp.points]
    kinds = [("P-I point" if flat[k].pi_point else "bifurcation point" if flat[k].bifurcation else "point")
             for k in pts.get("indices", [])]
    pts["kinds"] = {k: kinds.count(k) for k in sorted(set(kinds))}
    h1, h2, f_haus = check_hausdorff(ws, grid, D, member)
    topo = grid_counts(member, grid, D)
    f_counts = None
    if (ws.n_components, ws.n_voids) != (topo["components"], topo["voids"]):
        f_counts = (f"{ws.n_components} components and {ws.n_voids} voids, the grid "
                    f"{topo['components']} and {topo['voids']}")
    loops, f_loops = check_loops(ws)
    failed = [f"{name}: {f}" for name, f in (("area", f_area), ("points", pts["failure"]),
                                                ("hausdorff", f_haus), ("counts", f_counts), ("loops", f_loops)) if f]
    return {"area": ws.area, "grid_area": grid.area, "area_rel": rel, "diameter": D, "points": pts,
            "hausdorff_traced_to_grid": h1, "hausdorff_grid_to_traced": h2,
            "components": ws.n_components, "voids": ws.n_voids,
            "grid_components": topo["components"], "grid_voids": topo["voids"], "grid_topology": topo,
            "loops": loops, "failed": failed}


def verdict(status, have_json: bool, complete: bool, failed, timed_out: bool = False, limited: bool = False) -> str:
    """The verdict of one run (one of :data:`VERDICTS`).

    ``timeout``: killed after the time limit; ``error``: an exit status other than 0 and 1, no
    JSON, or an exit status that disagrees with the result's ``complete``; ``incomplete``: the
    result says ``complete: false``; ``limited``: it says complete, a check fails and the
    result's limitations account for it (``limited``, :func:`explained`); ``WRONG``: it says
    complete and a check fails otherwise; else ``correct``.
    """
    if timed_out:
        return "timeout"
    if status not in (0, 1) or not have_json or (status == 0) != bool(complete):
        return "error"
    if not complete:
        return "incomplete"
    if not failed:
        return "correct"
    return "limited" if limited else "WRONG"


def explained(cmp, limitations) -> bool:
    """Whether a complete result's limitations account for its failed checks: only the counts
    differ from the grid's, by no more components and voids in all than the result lists places
    where loops "come within the resolution" of each other (two components that may touch, a
    void that a slit may join to the outside, two voids that may be one).  Any other failure, or
    a difference the notes do not cover, is not explained."""
    failed = cmp["failed"]
    if not failed or any(not f.startswith("counts:") for f in failed):
        return False
    notes = sum("within the resolution" in m for m in limitations)
    diff = abs(cmp["components"] - cmp["grid_components"]) + abs(cmp["voids"] - cmp["grid_voids"])
    return diff <= notes


#: The checks whose verdict depends on the grid's resolution (the points check is exact).
GRID_CHECKS = ("area", "hausdorff", "counts")
#: The finest reference grid :func:`judge` goes to.
GRID_N_MAX = 1600


def judge(model, ws: Workspace, workspace="maximal", phi=None, phi_range=None, n=400) -> tuple:
    """:func:`compare` against the grid of ``n`` nodes; where only checks that depend on the
    grid's resolution fail (a sliver or neck the grid does not resolve), again on grids twice
    as fine, up to :data:`GRID_N_MAX` nodes.  Returns (the comparison, the grid's n)."""
    while True:
        grid = reference(model, workspace, phi, phi_range, n=n, ws=ws)
        cmp = compare(model, ws, grid, workspace, phi, phi_range)
        failed = cmp["failed"]
        if not failed or 2 * n > GRID_N_MAX or any(f.split(":")[0] not in GRID_CHECKS for f in failed):
            return cmp, n
        n *= 2
