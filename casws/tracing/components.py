"""Components and voids: which loop belongs to which component, and where components touch."""

from __future__ import annotations

import numpy as np

from ..geometry import dist_to_polyline, inside, perimeter, shoelace
from .options import GUARANTEE_CELLS

__all__ = ["components", "near_contacts", "stray_voids"]


def components(ctx, loops):
    """Component numbers: each outer loop one, voids that of the smallest outer loop around
    them; outer loops that touch (closer than the resolution) are one component, and the
    contact points are returned."""
    outer = [i for i, lp in enumerate(loops) if lp.kind == "outer"]
    parent = {i: i for i in outer}

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    contacts = []
    h = ctx.classification.h
    for a_i, a in enumerate(outer):
        for b in outer[a_i + 1:]:
            xa, xb = loops[a].xy, loops[b].xy
            d = dist_to_polyline(xa, xb, closed=True)
            k = int(np.argmin(d))
            if d[k] <= 2.0 * h:
                parent[find(b)] = find(a)
                contacts.append([float(xa[k][0]), float(xa[k][1])])
    roots = sorted({find(i) for i in outer}, key=lambda r: -abs(shoelace(loops[r].xy)))
    num = {r: c for c, r in enumerate(roots)}
    for i, lp in enumerate(loops):
        if lp.kind == "outer":
            lp.component = num[find(i)]
        else:
            probe = lp.xy[0]
            around = [j for j in outer if inside(loops[j].xy, probe)[0]]
            best = min(around, key=lambda j: abs(shoelace(loops[j].xy)), default=None)
            lp.component = num[find(best)] if best is not None else -1
    return contacts


def stray_voids(h, loops):
    """Void loops that lie in no outer loop (:func:`components` gave them component -1): a void
    must be a hole of a component.  A sliver traced at a tip narrower than the resolution (its
    signed area a rounding error) is one; when its inscribed disc, at most 2 |area| / perimeter
    in radius, is below the guarantee (:data:`.options.GUARANTEE_CELLS` cells across) it is
    dropped and noted, else it is missing.  Returns ``(loops kept, limitations, missing)``."""
    keep, notes, missing = [], [], []
    for lp in loops:
        if lp.kind != "void" or lp.component != -1:
            keep.append(lp)
            continue
        xy = lp.xy
        per = perimeter(xy)
        p = xy[0]
        if 4.0 * abs(shoelace(xy)) / max(per, 1e-300) < GUARANTEE_CELLS * h:
            notes.append(f"a loop of {len(xy)} points outside every outer loop near ({p[0]:.6g}, {p[1]:.6g}), "
                         f"narrower than the resolution, dropped")
        else:
            keep.append(lp)
            missing.append(f"a void loop lies outside every outer loop near ({p[0]:.6g}, {p[1]:.6g})")
    return keep, notes, missing


def near_contacts(cr, loops, cells=3.0):
    """Limitation notes for loops whose boundaries come within ``cells`` classification cells of
    each other: a contact of no width (two cusps tip to tip) and a gap narrower than the
    resolution look alike, so the topology there is the resolution's.  Pairs of components (they
    may touch), a void and the outer boundary of its component (a slit narrower than the
    resolution may join it to the outside: a pocket, not a void), and two voids of one component
    (they may be one).  A loop's boundary is its points and every crossing of the groups of
    crossings it meets (:func:`.seeds.crossing_groups`), where its chords have cut a tip off too."""
    closed = [lp for lp in loops if lp.closed and len(lp.points) >= 3]
    near = [cr.mid[np.isin(cr.groups, np.unique(cr.groups[cr.near(lp.xy, True)]))] for lp in closed]
    notes = []
    for i in range(len(closed)):
        for j in range(i + 1, len(closed)):
            what = _pair(closed[i], closed[j])
            if what is None:
                continue
            at = _closest(closed[i].xy, closed[j].xy, cells * cr.h, True)  # the loops themselves
            if at is None:
                at = _closest(near[i], near[j], cells * cr.h)            # or their crossings
            if at is not None:
                notes.append(what.format(at=f"near ({at[0]:.6g}, {at[1]:.6g})"))
    return notes


def _closest(a, b, within, polyline=False):
    """A point midway between ``a`` and ``b`` (points (n, 2); ``b`` a closed polyline when
    ``polyline``) where they come closest, or None if they are farther apart than ``within``."""
    if len(a) == 0 or len(b) == 0:
        return None
    d = dist_to_polyline(a, b) if polyline else np.array([np.hypot(*(b - q).T).min() for q in a])
    k = int(np.argmin(d))
    if d[k] > within:
        return None
    return 0.5 * (a[k] + b[int(np.argmin(np.hypot(*(b - a[k]).T)))])


def _pair(a, b):
    """The note of :func:`near_contacts` for two loops (``{at}`` to fill), or None for a pair it
    does not concern: two outer loops of one component, or loops of different components that
    are not both outer."""
    if a.kind == b.kind == "outer":
        if a.component == b.component:
            return None
        return (f"components {a.component} and {b.component} come within the resolution of each other {{at}}: "
                f"they may touch there")
    if a.component != b.component:
        return None
    if a.kind == b.kind == "void":
        return (f"two voids of component {a.component} come within the resolution of each other {{at}}: "
                f"they may be one void")
    return (f"a void of component {a.component} comes within the resolution of its outer boundary {{at}}: a slit "
            f"narrower than the resolution may join it to the outside there")
