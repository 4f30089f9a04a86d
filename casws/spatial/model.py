"""The spatial model format, its validation and loader.

A model whose joints have three coordinates is spatial (:func:`casws.model.model_from_dict`
hands it over here)::

    name: nategh-agheli-hexapod
    description: free text
    base:     {B1: [305.4001, 111.1565, 0], ...}       # global frame, z up
    platform: {P1: [92.1597, 84.4488, 0], ...}         # platform frame, origin the working point
    legs:                                              # at least 3; keys as in planar models
      - {name: l1, base: B1, platform: P1, min: 604.8652, max: 1100}
    joint_limits:                                      # optional: cones
      - {leg: l1, at: base, axis: [0, 0, 1], max: 40deg}      # angle(leg, axis) <= max
    leg_diameter: 50                                   # optional: legs keep 50 apart
    orientation: {roll: [-30deg, 30deg], pitch: [..], yaw: [..]}   # optional, any of them

R = Rz(yaw) Ry(pitch) Rx(roll).  Numbers are those of :func:`casws.expr.parse_number`.
Malformed input raises :class:`casws.errors.ModelError` naming the file and the key path,
with the checks of :mod:`casws.modelcheck` that planar models use too.
"""

from __future__ import annotations

import math
import re

from ..errors import ModelError
from .. import modelcheck as mc
from .manipulator import ANGLES, ConeLimit, SpatialLeg, SpatialManipulator

__all__ = ["spatial_model_from_dict", "SPATIAL_KEYS"]

SPATIAL_KEYS = {"name", "description", "base", "platform", "legs", "joint_limits", "leg_diameter", "orientation"}
CONE_KEYS = {"leg", "at", "axis", "max"}
#: Leg names that would collide with the spatial constraint names (cone<k>.*, clear<i>_<j>,
#: roll.*, pitch.*, yaw.*); the planar reserved names are refused by casws.model's _legs.
RESERVED_SPATIAL_RE = re.compile(r"^(?:cone[0-9]+|clear[0-9]+_[0-9]+|roll|pitch|yaw)$")
MIN_LEGS = 3


def spatial_model_from_dict(data, source="<dict>") -> SpatialManipulator:
    """Validate a parsed spatial model mapping and build the :class:`SpatialManipulator`."""
    src = str(source)
    mc.mapping(src, "(top level)", data, SPATIAL_KEYS, required=("name", "base", "platform", "legs"))
    name, desc = mc.name_and_description(src, data)
    base = mc.joints(src, "base", data["base"], dim=3)
    platform = mc.joints(src, "platform", data["platform"], dim=3)
    planar_legs = mc.legs(src, data["legs"], base, platform)
    if len(planar_legs) < MIN_LEGS:
        raise ModelError(src, "legs", f"a spatial platform needs at least {MIN_LEGS} legs, got {len(planar_legs)}")
    for i, leg in enumerate(planar_legs):
        if RESERVED_SPATIAL_RE.match(leg.name):
            raise ModelError(src, f"legs[{i}].name", f"leg name {leg.name!r} is reserved (it would clash with "
                                                     "the constraint names cone<k>, clear<i>_<j>, roll, pitch, yaw)")
    legs = tuple(SpatialLeg(leg.name, leg.base, leg.platform, leg.min, leg.max, leg.base_xy, leg.platform_xy)
                 for leg in planar_legs)
    cones = _cones(src, data.get("joint_limits"), legs)
    diameter = None
    if data.get("leg_diameter") is not None:
        diameter = mc.number(src, "leg_diameter", data["leg_diameter"], positive=True)
    return SpatialManipulator(name=name, description=desc, source=src, base=base, platform=platform, legs=legs,
                              cones=cones, leg_diameter=diameter, orientation=_orientation(src, data.get("orientation")))


def _cones(src, raw, legs) -> tuple:
    """The :class:`ConeLimit` tuple of ``joint_limits`` (a list, or None for none): at most one
    cone per leg and joint, a nonzero axis of three numbers, 0 < max < 180deg."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ModelError(src, "joint_limits", "must be a list")
    index = {leg.name: i for i, leg in enumerate(legs)}
    out, seen = [], set()
    for i, jl in enumerate(raw):
        key = f"joint_limits[{i}]"
        mc.mapping(src, key, jl, CONE_KEYS, required=("leg", "at", "axis", "max"))
        if not isinstance(jl["leg"], str) or jl["leg"] not in index:
            raise ModelError(src, f"{key}.leg", f"undefined leg {jl['leg']!r} (defined: {', '.join(index)})")
        if jl["at"] not in ("base", "platform"):
            raise ModelError(src, f"{key}.at", f"must be 'base' or 'platform', got {jl['at']!r}")
        if (jl["leg"], jl["at"]) in seen:
            raise ModelError(src, key, f"duplicate limit for leg {jl['leg']!r} at {jl['at']}")
        seen.add((jl["leg"], jl["at"]))
        axis = mc.point(src, f"{key}.axis", jl["axis"], 3)
        size = math.sqrt(sum(c * c for c in axis))
        if not size > 0:
            raise ModelError(src, f"{key}.axis", f"must be a nonzero vector, got {jl['axis']!r}")
        top = mc.number(src, f"{key}.max", jl["max"])
        if not 0 < top < math.pi:
            raise ModelError(src, f"{key}.max", f"must be an angle in (0, 180deg), got {jl['max']!r}")
        out.append(ConeLimit(jl["leg"], index[jl["leg"]], jl["at"], tuple(c / size for c in axis), top))
    return tuple(out)


def _orientation(src, raw) -> dict:
    """The limits ``{angle: (min, max)}`` of ``orientation`` in the order roll, pitch, yaw (None:
    none), each [min, max] in [-180deg, 180deg] with min < max."""
    if raw is None:
        return {}
    mc.mapping(src, "orientation", raw, set(ANGLES))
    out = {}
    for name in ANGLES:
        if name not in raw:
            continue
        key, o = f"orientation.{name}", raw[name]
        if not isinstance(o, (list, tuple)) or len(o) != 2:
            raise ModelError(src, key, f"must be [min, max], got {o!r}")
        lo, hi = mc.number(src, f"{key}[0]", o[0]), mc.number(src, f"{key}[1]", o[1])
        for k, val in enumerate((lo, hi)):
            if not -math.pi <= val <= math.pi:
                raise ModelError(src, f"{key}[{k}]", f"must lie in [-180deg, 180deg], got {o[k]!r}")
        if lo >= hi:
            raise ModelError(src, key, f"min must be less than max, got {lo:g} >= {hi:g}")
        out[name] = (lo, hi)
    return out
