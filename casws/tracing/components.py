"""Components and voids: which loop belongs to which component, and where components touch."""

from __future__ import annotations

import numpy as np

from ..geometry import dist_to_polyline, inside, shoelace

__all__ = ["components", "near_contacts"]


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


def near_contacts(cr, loops, cells=3.0):
    """Limitation notes for components whose boundaries come within ``cells`` classification
    cells of each other: a contact of no width (two cusps tip to tip) and a gap narrower than
    the resolution look alike, so the count of components there is the resolution's.  A loop's
    boundary is every crossing of the groups of crossings it meets (:func:`.seeds.crossing_groups`),
    where its chords have cut a tip off too."""
    outer = [lp for lp in loops if lp.kind == "outer" and lp.closed]
    near = [cr.mid[np.isin(cr.groups, np.unique(cr.groups[cr.near(lp.xy, True)]))] for lp in outer]
    notes = []
    for i in range(len(outer)):
        for j in range(i + 1, len(outer)):
            a, b = near[i], near[j]
            if outer[i].component == outer[j].component or not len(a) or not len(b):
                continue
            d = np.array([np.hypot(*(b - q).T).min() for q in a])      # point to point: the crossings
            k = int(np.argmin(d))
            if d[k] <= cells * cr.h:
                p = 0.5 * (a[k] + b[int(np.argmin(np.hypot(*(b - a[k]).T)))])
                notes.append(f"components {outer[i].component} and {outer[j].component} come within the resolution "
                             f"of each other near ({p[0]:.6g}, {p[1]:.6g}): they may touch there")
    return notes
