"""Every model in models/, both methods, both solvers, against the exact grid reference.

The correctness criteria of issue 4, on each (model, method, solver):

* the trace is complete, with the grid's numbers of components and voids;
* the area is within 0.5% of the grid's (n = 300, crossings refined by
  bisection on the exact membership test of casws.grid, which shares no code
  with the optimization path);
* every reported point is feasible: exact membership within 1e-6 of the
  workspace diameter, and the model's own margins at the reported phi at least
  -1e-6 x diameter (lengths) or -1e-6 rad (angles);
* every reported point is on the boundary: some point within 1e-4 of the
  diameter of it is not reachable;
* every point of the reference boundary is within 1% of the diameter of the
  traced polyline.

This is also the per-model check of the grid method against the traced
results asked by issue 5.
"""

from __future__ import annotations

import numpy as np
import pytest

from casws.grid import membership
from casws.model import load_model
from casws.result import dist_to_polyline

from conftest import MODELS

STEMS = sorted(p.stem for p in MODELS.glob("*.yaml"))

#: Where the grid's count of components is not the count of (2.7): the lobes of
#: two_leg_L2 touch at the single point (2, 0), so the set is connected (one
#: component), while the grid, which counts connected cells, sees two (see
#: test_tracing.py::test_two_leg_L2_lobes_touch_at_one_point for the closed form).
COMPONENTS = {"two_leg_L2": 1}


CASES = [(stem, method, solver) for stem in STEMS for method in ("chord", "ray") for solver in ("lfopc", "ipopt")]


@pytest.mark.parametrize("stem, method, solver", CASES)
def test_trace_against_grid_reference(traced, grid_reference, stem, method, solver):
    ws = traced(stem, method=method, solver=solver)
    ref = grid_reference(stem)
    assert ws.complete, ws.missing
    assert (ws.n_components, ws.n_voids) == (COMPONENTS.get(stem, ref.n_components), ref.n_voids)
    assert ws.area == pytest.approx(ref.area, rel=5e-3)

    model = load_model(MODELS / f"{stem}.yaml")
    diam = ws.diameter
    xy = np.vstack([lp.xy for lp in ws.loops])
    inside = membership(model, xy[:, 0], xy[:, 1], tol=1e-6 * diam)
    assert inside.all(), xy[~inside][:5]
    units = dict(zip(model.constraint_names, model.constraint_units))
    for lp in ws.loops:
        for p in lp.points:
            if p.pi_point:
                continue      # an intersection in the x-y plane: its phi is not unique
            for name, margin in model.margins_at(p.x, p.y, p.phi or 0.0).items():
                tol = 1e-6 * diam if units[name] == "length" else 1e-6
                assert margin >= -tol, (p, name, margin)

    eps = 1e-4 * diam
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = xy[:, None, :] + eps * np.stack([np.cos(ang), np.sin(ang)], axis=1)[None]
    reach = membership(model, ring[..., 0].ravel(), ring[..., 1].ravel()).reshape(ring.shape[:2])
    interior = reach.all(axis=1)
    assert not interior.any(), xy[interior][:5]

    ref_xy = np.vstack([np.asarray(lp["points"]) for lp in ref.loops])
    d = np.min([dist_to_polyline(ref_xy, lp.xy, closed=lp.closed) for lp in ws.loops], axis=0)
    assert d.max() <= 1e-2 * diam, ref_xy[np.argmax(d)]
