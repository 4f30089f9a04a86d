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
import sys
import warnings

from .errors import ArgumentParser, ModelError, cli_error, one_line_warnings, protect_negative_values
from .expr import ExprError, parse_number
from .fileio import MODEL_BYTES, load_yaml
from .manipulator import (Geometry, JointLimit, Leg, Manipulator, Singularity, can_be_singular, triangle_bc,
                          triangle_vertices)
from .modelcheck import (dimension as _dimension, joints as _joints, legs as _legs, mapping as _mapping,
                         name_and_description as _name_and_description, number as _num)

__all__ = ["Leg", "JointLimit", "Geometry", "Manipulator", "load_model", "model_from_dict",
           "planar", "planar_model_files", "triangle_vertices", "triangle_bc", "main"]

TOP_KEYS = {"name", "description", "base", "platform", "triangle", "legs", "joint_limits", "orientation",
            "singularity"}
LIMIT_KEYS = {"leg", "at", "min", "max"}
TRIANGLE_KEYS = {"r1", "r2", "r3", "mu", "working_point"}
TRIANGLE_WP = ("centroid", "A", "B", "C")
SINGULARITY_KEYS = {"min", "sign"}
SINGULARITY_SIGNS = ("positive", "negative")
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
