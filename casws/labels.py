"""The (X1X2X3) label of a bifurcation point (4.2.5), for planar and spatial planes alike."""

from __future__ import annotations

__all__ = ["bifurcation_label"]


def bifurcation_label(legs, active) -> str:
    """``(X1X2...)``: per leg (``legs``: objects with a ``name``), 0 at its minimum length, 1 at its
    maximum, - otherwise; the other active constraints follow by name (``(1-0)+kappa.min``,
    ``(1-0---)+cone1.base``)."""
    names = {f"{leg.name}.{side}" for leg in legs for side in ("min", "max")}
    code = "(" + "".join("1" if f"{leg.name}.max" in active else "0" if f"{leg.name}.min" in active else "-"
                         for leg in legs) + ")"
    return code + "".join(f"+{n}" for n in sorted(active) if n not in names)
