"""Manipulator models: the YAML format, its loader and its validation.

A model file describes a planar parallel manipulator (README, "Model
format").  :func:`load_model` validates it and returns an immutable
:class:`Manipulator` that holds the symbolic kinematics and every constraint
family as CasADi SX graphs, with stable constraint names used everywhere
later (:mod:`casws.manipulator` lists them; its names are imported from here
too).

Run ``python -m casws.model MODEL.yaml [--pose X Y PHI]`` for a summary or
the legs, margins, feasibility and det A at one pose; a spatial model (three coordinates
per joint, :mod:`casws.spatial`) takes ``--pose X Y Z ROLL PITCH YAW``.
"""

from __future__ import annotations

import json
import math
import re
import sys
import warnings

from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings, protect_negative_values
from .expr import ExprError, parse_number
from .fileio import MODEL_BYTES, load_yaml
from .manipulator import (Geometry, JointLimit, Leg, Manipulator, Singularity, can_be_singular, triangle_bc,
                          triangle_vertices)

__all__ = ["Leg", "JointLimit", "Geometry", "Manipulator", "load_model", "model_from_dict",
           "planar", "planar_model_files", "triangle_vertices", "triangle_bc", "main"]

TOP_KEYS = {"name", "description", "base", "platform", "triangle", "legs", "joint_limits", "orientation",
            "singularity"}
LEG_KEYS = {"name", "base", "platform", "min", "max"}
LIMIT_KEYS = {"leg", "at", "min", "max"}
TRIANGLE_KEYS = {"r1", "r2", "r3", "mu", "working_point"}
TRIANGLE_WP = ("centroid", "A", "B", "C")
SINGULARITY_KEYS = {"min", "sign"}
SINGULARITY_SIGNS = ("positive", "negative")
NAME_RE = re.compile(r"^[A-Za-z0-9-]+$")
JOINT_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# Leg names prefix the constraint names "<leg>.min"/"<leg>.max"; these would collide with
# the joint angle constraints xi<i>.*, zeta<i>.*, the orientation limits phi.*, the singularity
# constraint kappa.min and the NLP rows ray.*, chord.*.
RESERVED_LEG_RE = re.compile(r"^(?:(?:xi|zeta)[0-9]+|phi|kappa|ray|chord)$")
# r2 of a triangle is only a check of the vertices built from r1, r3, mu.
TRIANGLE_WARN, TRIANGLE_REJECT = 1e-3, 1e-2


# --------------------------------------------------------------------- loading
def load_model(path) -> "Manipulator":
    """Load and validate a model file (read under the limits of :func:`casws.fileio.load_yaml`).

    Raises
    ------
    ModelError
        Naming the file and the key path of the first problem found.
    """
    return model_from_dict(load_yaml(path, MODEL_BYTES), source=str(path))


def planar(model):
    """``model``, for the commands that take planar models; a spatial model (:mod:`casws.spatial`)
    raises ModelError, which they report in one line."""
    if isinstance(model, Manipulator):
        return model
    raise ModelError(model.source, "base", "three coordinates per joint make a spatial model, which this command "
                                           "does not take (casws.spatial has its planes)")


def planar_model_files(folder) -> list:
    """The model files ``*.yaml`` of ``folder``, sorted, without the spatial ones (three
    coordinates per joint, :mod:`casws.spatial`), which the planar commands do not take; a file
    that does not read stays, for its loader to report."""
    from pathlib import Path
    out = []
    for path in sorted(Path(folder).glob("*.yaml")):
        try:
            spatial = _dimension(str(path), load_yaml(path, MODEL_BYTES)) == 3
        except ModelError:
            spatial = False
        if not spatial:
            out.append(path)
    return out


def _num(src, key, value, *, positive=False):
    try:
        x = parse_number(value)
    except ExprError as exc:
        raise ModelError(src, key, f"must be a number, got {value!r} ({exc})") from None
    if not math.isfinite(x):
        raise ModelError(src, key, f"must be a finite number, got {value!r}")
    if positive and x <= 0:
        raise ModelError(src, key, f"must be a positive number, got {value!r}")
    return x


_POINT_FORM = {2: "[x, y] of two", 3: "[x, y, z] of three"}


def _point(src, key, value, dim=2):
    if not isinstance(value, (list, tuple)) or len(value) != dim:
        raise ModelError(src, key, f"must be a point {_POINT_FORM[dim]} finite numbers, got {value!r}")
    return tuple(_num(src, f"{key}[{k}]", value[k]) for k in range(dim))


def _mapping(src, key, value, allowed=None, required=()):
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


def _joints(src, key, value, dim=2):
    _mapping(src, key, value)
    if not value:
        raise ModelError(src, key, "must name at least one joint")
    out = {}
    for name, pt in value.items():
        if not isinstance(name, str) or not JOINT_RE.match(name):
            raise ModelError(src, f"{key}.{name}", "joint names must be identifiers (letters, digits, '_')")
        out[name] = _point(src, f"{key}.{name}", pt, dim)
    return out


def _triangle(src, value):
    key = "triangle"
    _mapping(src, key, value, TRIANGLE_KEYS, required=("r1", "r3", "mu"))
    r1 = _num(src, f"{key}.r1", value["r1"], positive=True)
    r3 = _num(src, f"{key}.r3", value["r3"], positive=True)
    mu = _num(src, f"{key}.mu", value["mu"])
    if not 0 < mu < math.pi:
        raise ModelError(src, f"{key}.mu", f"must be an angle in (0, 180deg), got {value['mu']!r}")
    wp = value.get("working_point", "centroid")
    if wp not in TRIANGLE_WP:
        raise ModelError(src, f"{key}.working_point", f"must be one of {', '.join(TRIANGLE_WP)}, got {wp!r}")
    verts = triangle_vertices(r1, r3, mu, wp)
    bc = float(triangle_bc(r1, r3, mu))
    if "r2" in value:
        r2 = _num(src, f"{key}.r2", value["r2"], positive=True)
        rel = abs(bc - r2) / r2
        if rel > TRIANGLE_REJECT:
            raise ModelError(src, f"{key}.r2", f"inconsistent triangle: r1, r3 and mu give |BC| = {bc:.6g}, "
                                               f"not {r2:.6g} (relative mismatch {rel:.2g} > {TRIANGLE_REJECT:g})")
        if rel > TRIANGLE_WARN:
            warnings.warn(f"{src}: {key}.r2: r1, r3 and mu give |BC| = {bc:.6g}, not {r2:.6g} "
                          f"(relative mismatch {rel:.2g})", stacklevel=3)
    return {n: tuple(float(t) for t in pt) for n, pt in verts.items()}


def model_from_dict(data, source="<dict>") -> "Manipulator":
    """Validate a parsed model mapping and build the :class:`Manipulator`."""
    src = str(source)
    if data is None:
        raise ModelError(src, "(file)", "is empty")
    if _dimension(src, data) == 3:
        from .spatial.model import spatial_model_from_dict       # not at import: it imports this module
        return spatial_model_from_dict(data, src)
    _mapping(src, "(top level)", data, TOP_KEYS, required=("name", "base", "legs"))
    name, desc = _name_and_description(src, data)
    base = _joints(src, "base", data["base"])
    if ("platform" in data) == ("triangle" in data):
        raise ModelError(src, "platform", "give exactly one of 'platform' and 'triangle'")
    platform = _joints(src, "platform", data["platform"]) if "platform" in data else _triangle(src, data["triangle"])
    legs = _legs(src, data["legs"], base, platform)
    scale_len = max(1.0, max(abs(c) for pt in list(base.values()) + list(platform.values()) for c in pt))
    has_w = any(math.hypot(*platform[leg.platform]) > 1e-12 * scale_len for leg in legs)
    limits = _joint_limits(src, data.get("joint_limits", []), legs, has_w)
    orientation = _orientation(src, data.get("orientation"), has_w)
    singularity = _singularity(src, data.get("singularity"), len(legs), has_w)
    return Manipulator(name=name, description=desc, source=src, base=base, platform=platform,
                       legs=tuple(legs), joint_limits=tuple(limits), orientation=orientation, has_w=has_w,
                       singularity=singularity)


def _dimension(src, data) -> int:
    """3 when every joint of ``base`` and ``platform`` has three coordinates (a spatial model,
    :mod:`casws.spatial`), else 2; joints of both kinds raise, at the first one that differs from
    most of them (malformed joints are left to the validation that follows)."""
    if not isinstance(data, dict):
        return 2
    joints = [(f"{side}.{n}", pt) for side in ("base", "platform") if isinstance(data.get(side), dict)
              for n, pt in data[side].items() if isinstance(pt, (list, tuple)) and len(pt) in (2, 3)]
    dims = [len(pt) for _, pt in joints]
    if 3 not in dims or 2 not in dims:
        return 3 if dims and 2 not in dims else 2
    major = 3 if dims.count(3) > dims.count(2) else 2 if dims.count(2) > dims.count(3) else dims[0]
    key, pt = next((k, p) for k, p in joints if len(p) != major)
    raise ModelError(src, key, f"must be a point {_POINT_FORM[major]} finite numbers, as the model's other "
                               f"joints (2 and 3 coordinates do not mix), got {pt!r}")


def _name_and_description(src, data):
    """The model's ``name`` (letters, digits and '-') and ``description`` (text, default "")."""
    name = data["name"]
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise ModelError(src, "name", f"must be letters, digits and '-', got {name!r}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise ModelError(src, "description", "must be text")
    return name, desc


def _legs(src, legs_raw, base, platform) -> list:
    """The :class:`Leg` list of ``legs``: a non-empty list of legs with distinct names."""
    if not isinstance(legs_raw, list) or not legs_raw:
        raise ModelError(src, "legs", "must be a non-empty list of legs")
    legs, seen = [], set()
    for i, leg in enumerate(legs_raw):
        legs.append(_leg(src, f"legs[{i}]", leg, base, platform, seen))
    return legs


def _leg(src, key, leg, base, platform, seen) -> Leg:
    """One entry ``key`` of ``legs``: its name (an identifier, not reserved, not in ``seen``, then
    added to it), joints defined in ``base`` and ``platform``, and 0 < min < max."""
    _mapping(src, key, leg, LEG_KEYS, required=("name", "base", "platform", "min", "max"))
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
    lo = _num(src, f"{key}.min", leg["min"], positive=True)
    hi = _num(src, f"{key}.max", leg["max"], positive=True)
    if lo >= hi:
        raise ModelError(src, f"{key}", f"min must be less than max, got min {lo:g} >= max {hi:g}")
    return Leg(lname, leg["base"], leg["platform"], lo, hi, base[leg["base"]], platform[leg["platform"]])


def _joint_limits(src, limits_raw, legs, has_w) -> list:
    """The :class:`JointLimit` list of ``joint_limits`` (a list, or None for none): at most one
    limit per leg and joint."""
    if limits_raw is None:
        limits_raw = []
    if not isinstance(limits_raw, list):
        raise ModelError(src, "joint_limits", "must be a list")
    leg_index = {leg.name: i for i, leg in enumerate(legs)}
    limits, seen = [], set()
    for i, jl in enumerate(limits_raw):
        limits.append(_joint_limit(src, f"joint_limits[{i}]", jl, leg_index, has_w, seen))
    return limits


def _joint_limit(src, key, jl, leg_index, has_w, seen) -> JointLimit:
    """One entry ``key`` of ``joint_limits``: a defined leg, ``at`` the platform (only with an
    orientation coordinate) or the base, not in ``seen`` (then added to it), and min, max or both
    in [-pi, pi] with min < max."""
    _mapping(src, key, jl, LIMIT_KEYS, required=("leg", "at"))
    if not isinstance(jl["leg"], str) or jl["leg"] not in leg_index:
        raise ModelError(src, f"{key}.leg", f"undefined leg {jl['leg']!r} (defined: {', '.join(leg_index)})")
    if jl["at"] not in ("platform", "base"):
        raise ModelError(src, f"{key}.at", f"must be 'platform' or 'base', got {jl['at']!r}")
    if jl["at"] == "platform" and not has_w:
        raise ModelError(src, f"{key}.at", "a platform joint angle needs a platform orientation, "
                                           "but every platform joint sits at the working point")
    if (jl["leg"], jl["at"]) in seen:
        raise ModelError(src, key, f"duplicate limit for leg {jl['leg']!r} at {jl['at']}")
    seen.add((jl["leg"], jl["at"]))
    if "min" not in jl and "max" not in jl:
        raise ModelError(src, key, "give min, max or both")
    lo = _num(src, f"{key}.min", jl["min"]) if "min" in jl else None
    hi = _num(src, f"{key}.max", jl["max"]) if "max" in jl else None
    for side, val in (("min", lo), ("max", hi)):
        if val is not None and not -math.pi <= val <= math.pi:
            raise ModelError(src, f"{key}.{side}", f"must lie in [-180deg, 180deg], got {jl[side]!r}")
    if lo is not None and hi is not None and lo >= hi:
        raise ModelError(src, key, f"min must be less than max, got {lo:g} >= {hi:g}")
    return JointLimit(jl["leg"], leg_index[jl["leg"]], jl["at"], lo, hi)


def _orientation(src, o, has_w):
    """The orientation limits ``(min, max)`` of ``orientation`` (None: none), which only a model
    with an orientation coordinate has."""
    if o is None:
        return None
    if not has_w:
        raise ModelError(src, "orientation", "this model has no orientation coordinate "
                                             "(every platform joint sits at the working point)")
    if not isinstance(o, (list, tuple)) or len(o) != 2:
        raise ModelError(src, "orientation", f"must be [min, max], got {o!r}")
    lo, hi = _num(src, "orientation[0]", o[0]), _num(src, "orientation[1]", o[1])
    if lo >= hi:
        raise ModelError(src, "orientation", f"min must be less than max, got {lo:g} >= {hi:g}")
    return (lo, hi)


def _singularity(src, value, n_legs, has_w):
    """The :class:`Singularity` of ``singularity: {min: EPS[, sign: positive|negative]}`` (None:
    none), which only a model whose kappa is a square determinant has."""
    if value is None:
        return None
    key = "singularity"
    _mapping(src, key, value, SINGULARITY_KEYS, required=("min",))
    if not can_be_singular(n_legs, has_w):
        what = "an orientation coordinate" if has_w else "no orientation coordinate"
        need = "three legs" if has_w else "two legs"
        raise ModelError(src, key, f"kappa is a square determinant only with {need} on a model with {what}; "
                                   f"this one has {n_legs} legs")
    eps = _num(src, f"{key}.min", value["min"])
    if eps < 0:
        raise ModelError(src, f"{key}.min", f"must be a number >= 0, got {value['min']!r}")
    sign = value.get("sign")
    if sign is not None and sign not in SINGULARITY_SIGNS:
        raise ModelError(src, f"{key}.sign", f"must be one of {', '.join(SINGULARITY_SIGNS)}, got {sign!r}")
    return Singularity(min=eps, sign=sign)


# ------------------------------------------------------------------ command line
def main(argv=None) -> int:
    with one_line_warnings():
        return _main(argv)


def _main(argv=None) -> int:
    """``python -m casws.model MODEL.yaml [--pose X Y PHI | --pose X Y Z ROLL PITCH YAW]``."""
    ap = ArgumentParser(prog="python -m casws.model", description="Inspect a casws manipulator model.")
    ap.add_argument("model", help="model YAML file")
    ap.add_argument("--pose", nargs="+", metavar="VALUE",
                    help="print legs, margins, feasibility (det A and kappa for a planar model) at this pose "
                         "as JSON: X Y PHI (PHI ignored without orientation), or X Y Z ROLL PITCH YAW for a "
                         "spatial model (angles in radians, or with a trailing 'deg')")
    args = ap.parse_args(protect_negative_values(sys.argv[1:] if argv is None else argv, {"--pose": 6}))
    try:
        model = load_model(args.model)
        if args.pose is None:
            print(model.summary())
            return 0
        names = getattr(model, "pose_names", ("X", "Y", "PHI"))
        if len(args.pose) != len(names):
            raise ModelError("--pose", " ".join(names), f"takes {len(names)} values for this model, "
                                                        f"got {len(args.pose)}")
        vals = []
        for name, text in zip(names, args.pose):
            try:
                val = parse_number(text)
            except ExprError as exc:
                raise ModelError("--pose", name, f"must be a number, got {text!r} ({exc})") from None
            if not math.isfinite(val):
                raise ModelError("--pose", name, f"must be a finite number, got {text!r}")
            vals.append(val)
        print(json.dumps(model.pose(*vals), indent=2))
        return 0
    except ModelError as exc:
        return cli_error(exc)


if __name__ == "__main__":
    sys.exit(main())
