"""The tracer's own bookkeeping of a traced point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class _Pt:
    """A traced point in the tracer's own bookkeeping."""

    u: np.ndarray
    w: float | None
    active: tuple
    s1: np.ndarray            # outward reference vector at the point
    bif: bool = False
    label: str | None = None
    pi: bool = False
    switched: bool = False    # chord step moved to an earlier feasible point by the arc check
    bnd: bool | None = None   # Tracer.on_boundary(u, s1), when already known
