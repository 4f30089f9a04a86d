"""The checks of a model file's values that the planar (:mod:`casws.model`) and the spatial
(:mod:`casws.spatial.model`) formats share: numbers, points, mappings, joints, the name, the
legs, and the joints' coordinate count that tells the two formats apart.

Each raises :class:`casws.errors.ModelError` naming the file and the key path.
"""

from __future__ import annotations

import math
import re

from .errors import ModelError
from .expr import ExprError, parse_number
from .manipulator import Leg

__all__ = ["NAME_RE", "JOINT_RE", "RESERVED_LEG_RE", "LEG_KEYS", "POINT_FORM", "number", "point", "mapping",
           "joints", "dimension", "name_and_description", "legs", "one_leg"]

LEG_KEYS = {"name", "base", "platform", "min", "max"}
NAME_RE = re.compile(r"^[A-Za-z0-9-]+$")
JOINT_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# Leg names prefix the constraint names "<leg>.min"/"<leg>.max"; these would collide with
# the joint angle constraints xi<i>.*, zeta<i>.*, the orientation limits phi.*, the singularity
# constraint kappa.min and the NLP rows ray.*, chord.*.
RESERVED_LEG_RE = re.compile(r"^(?:(?:xi|zeta)[0-9]+|phi|kappa|ray|chord)$")


def number(src, key, value, *, positive=False):
    """The float of ``value`` in the number syntax of :func:`casws.expr.parse_number`, finite (and
    positive)."""
    try:
        x = parse_number(value)
    except ExprError as exc:
        raise ModelError(src, key, f"must be a number, got {value!r} ({exc})") from None
    if not math.isfinite(x):
        raise ModelError(src, key, f"must be a finite number, got {value!r}")
    if positive and x <= 0:
        raise ModelError(src, key, f"must be a positive number, got {value!r}")
    return x


POINT_FORM = {2: "[x, y] of two", 3: "[x, y, z] of three"}


def point(src, key, value, dim=2):
    """A point of ``dim`` (2 or 3) finite numbers, as a tuple of floats."""
    if not isinstance(value, (list, tuple)) or len(value) != dim:
        raise ModelError(src, key, f"must be a point {POINT_FORM[dim]} finite numbers, got {value!r}")
    return tuple(number(src, f"{key}[{k}]", value[k]) for k in range(dim))


def mapping(src, key, value, allowed=None, required=()):
    """``value``, which must be a mapping with keys in ``allowed`` (None: any) and every key of
    ``required``."""
    if not isinstance(value, dict):
        raise ModelError(src, key, f"must be a mapping, got {type(value).__name__}")
    if allowed is not None:
        for k in value:
            if k not in allowed:
                hint = ", ".join(sorted(allowed))
                raise ModelError(src, f"{key}.{k}" if key != "(top level)" else str(k),
                                 f"unknown key (allowed: {hint})")
    for k in required:
        if k not in value:
            raise ModelError(src, f"{key}.{k}" if key != "(top level)" else k, "missing required key")
    return value


def joints(src, key, value, dim=2):
    """A non-empty mapping of joint names (identifiers) to points of ``dim`` numbers."""
    mapping(src, key, value)
    if not value:
        raise ModelError(src, key, "must name at least one joint")
    out = {}
    for name, pt in value.items():
        if not isinstance(name, str) or not JOINT_RE.match(name):
            raise ModelError(src, f"{key}.{name}", "joint names must be identifiers (letters, digits, '_')")
        out[name] = point(src, f"{key}.{name}", pt, dim)
    return out


def dimension(src, data) -> int:
    """3 when every joint of ``base`` and ``platform`` has three coordinates (a spatial model,
    :mod:`casws.spatial`), else 2; joints of both kinds raise, at the first one that differs from
    most of them (malformed joints are left to the validation that follows)."""
    if not isinstance(data, dict):
        return 2
    found = [(f"{side}.{n}", pt) for side in ("base", "platform") if isinstance(data.get(side), dict)
             for n, pt in data[side].items() if isinstance(pt, (list, tuple)) and len(pt) in (2, 3)]
    dims = [len(pt) for _, pt in found]
    if 3 not in dims or 2 not in dims:
        return 3 if dims and 2 not in dims else 2
    major = 3 if dims.count(3) > dims.count(2) else 2 if dims.count(2) > dims.count(3) else dims[0]
    key, pt = next((k, p) for k, p in found if len(p) != major)
    raise ModelError(src, key, f"must be a point {POINT_FORM[major]} finite numbers, as the model's other "
                               f"joints (2 and 3 coordinates do not mix), got {pt!r}")


def name_and_description(src, data):
    """The model's ``name`` (letters, digits and '-') and ``description`` (text, default "")."""
    name = data["name"]
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise ModelError(src, "name", f"must be letters, digits and '-', got {name!r}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise ModelError(src, "description", "must be text")
    return name, desc


def legs(src, legs_raw, base, platform) -> list:
    """The :class:`Leg` list of ``legs``: a non-empty list of legs with distinct names."""
    if not isinstance(legs_raw, list) or not legs_raw:
        raise ModelError(src, "legs", "must be a non-empty list of legs")
    out, seen = [], set()
    for i, raw in enumerate(legs_raw):
        out.append(one_leg(src, f"legs[{i}]", raw, base, platform, seen))
    return out


def one_leg(src, key, leg, base, platform, seen) -> Leg:
    """One entry ``key`` of ``legs``: its name (an identifier, not reserved, not in ``seen``, then
    added to it), joints defined in ``base`` and ``platform``, and 0 < min < max."""
    mapping(src, key, leg, LEG_KEYS, required=("name", "base", "platform", "min", "max"))
    lname = leg["name"]
    if not isinstance(lname, str) or not JOINT_RE.match(lname):
        raise ModelError(src, f"{key}.name", f"must be an identifier, got {lname!r}")
    if RESERVED_LEG_RE.match(lname):
        raise ModelError(src, f"{key}.name", f"leg name {lname!r} is reserved (it would clash with the "
                                             "constraint names xi<i>, zeta<i>, phi, ray, chord)")
    if lname in seen:
        raise ModelError(src, f"{key}.name", f"duplicate leg name {lname!r}")
    seen.add(lname)
    for side in ("base", "platform"):
        if not isinstance(leg[side], str):
            raise ModelError(src, f"{key}.{side}", f"must be the name of a {side} joint, got {leg[side]!r}")
    if leg["base"] not in base:
        raise ModelError(src, f"{key}.base", f"undefined base joint {leg['base']!r} (defined: {', '.join(base)})")
    if leg["platform"] not in platform:
        raise ModelError(src, f"{key}.platform",
                         f"undefined platform joint {leg['platform']!r} (defined: {', '.join(platform)})")
    lo = number(src, f"{key}.min", leg["min"], positive=True)
    hi = number(src, f"{key}.max", leg["max"], positive=True)
    if lo >= hi:
        raise ModelError(src, f"{key}", f"min must be less than max, got min {lo:g} >= max {hi:g}")
    return Leg(lname, leg["base"], leg["platform"], lo, hi, base[leg["base"]], platform[leg["platform"]])
