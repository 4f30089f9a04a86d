"""The independent check of the area gradient: central differences of exact-grid areas.

:func:`grid_gradient` steps each design parameter and differences the areas of
:func:`casws.grid.grid_workspace` on one shared box.  It lives apart from
:mod:`casws.gradient` (the exact gradient), which :mod:`casws.result` imports: the check
imports the grid, the grid imports the result, so keeping the check there would close a cycle.
"""

from __future__ import annotations

from .grid import grid_workspace

__all__ = ["grid_gradient"]


def grid_gradient(design, n=400, rel_step=1e-2, keys=None, workspace="maximal", phi=None, phi_range=None,
                  bbox=None) -> dict:
    """Central differences of exact-grid areas (:func:`casws.grid.grid_workspace`): the independent check.

    Each parameter is stepped by ``rel_step`` times max(|value|, L) for lengths (L the model's
    length scale) or max(|value|, 1 rad) for angles, and the two designs' grids share one box
    (the nominal design's tight box widened by 5%), so that their areas differ only by the
    moved boundary.

    Returns
    -------
    dict
        key -> ``{"fd": (A+ - A-) / 2h, "h": h, "area_plus": A+, "area_minus": A-}``.
    """
    keys = design.keys if keys is None else tuple(keys)
    cls = dict(workspace=workspace, phi=phi, phi_range=phi_range)
    if bbox is None:
        b = grid_workspace(design.model, n=max(60, n // 4), bbox="tight", **cls).bbox
        wx, wy = 0.05 * (b[1] - b[0]), 0.05 * (b[3] - b[2])
        bbox = (b[0] - wx, b[1] + wx, b[2] - wy, b[3] + wy)
    out = {}
    for key in keys:
        k = design.keys.index(key)
        unit = design.model.length_scale if design.params[k].unit == "length" else 1.0
        h = rel_step * max(abs(design.theta[k]), unit)
        area = []
        for sign in (1.0, -1.0):
            th = design.theta.copy()
            th[k] += sign * h
            area.append(grid_workspace(design.at(th).model, n=n, bbox=bbox, **cls).area)
        out[key] = {"fd": (area[0] - area[1]) / (2 * h), "h": h, "area_plus": area[0], "area_minus": area[1]}
    return out
