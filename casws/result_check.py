"""Reading a ``casws.result/1`` document back: its structure checked in linear time, and the
names of its points' coordinates (x, y; roll, pitch for a spatial orientation plane)."""

from __future__ import annotations

import math

from .errors import ModelError

__all__ = ["check_result", "point_coords", "slice_title", "ORIENTATION_COORDS", "SCHEMA"]

SCHEMA = "casws.result/1"


def _need(ok, src, key, what):
    if not ok:
        raise ModelError(src, key, what)


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_point(p, src, key, coords=("x", "y")):
    _need(isinstance(p, dict), src, key, "must be an object (a boundary point)")
    for name in coords:
        _need(_is_num(p.get(name)), src, f"{key}.{name}", f"must be a finite number, got {p.get(name)!r}")
    extra = set(p) - (_POINT_KEYS if coords == ("x", "y") else _ORIENTATION_POINT_KEYS)
    _need(not extra, src, f"{key}.{min(extra) if extra else ''}", "unknown key")
    _need(p.get("phi") is None or _is_num(p["phi"]), src, f"{key}.phi", "must be a finite number or null")
    legs = p.get("legs", [])
    _need(isinstance(legs, list) and all(_is_num(v) for v in legs), src, f"{key}.legs", "must be a list of numbers")
    active = p.get("active", [])
    _need(isinstance(active, list) and all(isinstance(v, str) for v in active), src, f"{key}.active",
          "must be a list of constraint names")
    for flag in ("bifurcation", "pi_point"):
        _need(isinstance(p.get(flag, False), bool), src, f"{key}.{flag}", "must be true or false")
    _need(p.get("label") is None or isinstance(p["label"], str), src, f"{key}.label", "must be text or null")


_POINT_KEYS = {"x", "y", "phi", "legs", "active", "bifurcation", "label", "pi_point"}
#: The coordinates of an orientation plane's points (:mod:`casws.spatial`).
ORIENTATION_COORDS = ("roll", "pitch")
_ORIENTATION_POINT_KEYS = (_POINT_KEYS - {"x", "y", "phi"}) | set(ORIENTATION_COORDS)


def point_coords(d) -> tuple:
    """The names of a document's point coordinates: roll and pitch for an orientation plane's
    (``slice`` with ``position``), else x and y."""
    sl = d.get("slice")
    return ORIENTATION_COORDS if isinstance(sl, dict) and "position" in sl else ("x", "y")


def slice_title(sl) -> str:
    """A spatial plane's fixed coordinates, angles in degrees: ``slice z = 800, orientation (0, 0,
    0) deg`` or ``orientations at (0, 0, 800), yaw = 0 deg``."""
    deg = lambda vs: ", ".join(f"{math.degrees(v):.4g}" for v in vs)          # noqa: E731
    if "position" in sl:
        pos = ", ".join(f"{v:.6g}" for v in sl["position"])
        return f"orientations at ({pos}), yaw = {deg([sl['yaw']])} deg"
    return f"slice z = {sl['z']:.6g}, orientation ({deg(sl['orientation'])}) deg"


def check_result(d, src="<dict>") -> None:
    """Check the structure of a ``casws.result/1`` document (what :meth:`Workspace.from_dict` reads),
    in time linear in its size.

    Raises
    ------
    casws.ModelError
        ``<src>: <key path>: <what is wrong>``.
    """
    _need(isinstance(d, dict), src, "(top level)", f"must be a {SCHEMA} object, got {type(d).__name__}")
    _need(d.get("schema") == SCHEMA, src, "schema", f"not a {SCHEMA} document (schema {d.get('schema')!r})")
    for name in ("model", "method", "solver"):
        _need(isinstance(d.get(name), str), src, name, "must be text")
    _need(isinstance(d.get("workspace", "maximal"), str), src, "workspace", "must be text")
    _need(isinstance(d.get("complete", True), bool), src, "complete", "must be true or false")
    missing = d.get("missing", [])
    _need(isinstance(missing, list) and all(isinstance(m, str) for m in missing), src, "missing",
          "must be a list of text")
    for name in ("stats", "options"):
        _need(isinstance(d.get(name, {}), dict), src, name, "must be an object")
    grad = d.get("gradient")
    _need(grad is None or (isinstance(grad, dict) and all(_is_num(v) for v in grad.values())), src, "gradient",
          "must be an object of numbers (dA/dKEY) or null")
    _need(d.get("orientation") is None or isinstance(d["orientation"], dict), src, "orientation",
          "must be an object or null")
    _check_extras(d, src)
    _check_slice(d, src)
    pairs = [("radiating_points", i, v) for i, v in enumerate(_as_list(d, "radiating_points", src))]
    base = d.get("base", {})
    _need(isinstance(base, dict), src, "base", "must be an object")
    pairs += [("base", k, v) for k, v in base.items()]
    for name, k, v in pairs:
        key = f"{name}[{k}]" if isinstance(k, int) else f"{name}.{k}"
        _need(isinstance(v, list) and len(v) == 2 and all(_is_num(t) for t in v), src, key,
              "must be a point [x, y] of two finite numbers")
    for i, lp in enumerate(_as_list(d, "loops", src, required=True)):
        key = f"loops[{i}]"
        _need(isinstance(lp, dict), src, key, "must be an object (a loop)")
        _need(isinstance(lp.get("component"), int) and not isinstance(lp.get("component"), bool), src,
              f"{key}.component", "must be an integer")
        _need(lp.get("kind") in ("outer", "void"), src, f"{key}.kind", f"must be 'outer' or 'void', got {lp.get('kind')!r}")
        _need(isinstance(lp.get("closed"), bool), src, f"{key}.closed", "must be true or false")
        coords = point_coords(d)
        for j, p in enumerate(_as_list(lp, "points", src, required=True, prefix=f"{key}.")):
            _check_point(p, src, f"{key}.points[{j}]", coords)


def _check_extras(d, src) -> None:
    """``singular_loci`` and ``largest_disc``, when present."""
    for i, curve in enumerate(_as_list(d, "singular_loci", src)):
        key = f"singular_loci[{i}]"
        _need(isinstance(curve, dict) and isinstance(curve.get("closed"), bool), src, key,
              "must be an object with points and closed")
        for j, p in enumerate(_as_list(curve, "points", src, required=True, prefix=f"{key}.")):
            _need(isinstance(p, dict) and _is_num(p.get("x")) and _is_num(p.get("y")), src, f"{key}.points[{j}]",
                  "must be a point {x, y} of two finite numbers")
    disc = d.get("largest_disc")
    if disc is not None:
        _need(isinstance(disc, dict), src, "largest_disc", "must be an object")
        for name in ("center", "point"):
            v = disc.get(name)
            _need(isinstance(v, list) and len(v) == 2 and all(_is_num(t) for t in v), src, f"largest_disc.{name}",
                  "must be a point [x, y] of two finite numbers")
        _need(_is_num(disc.get("radius")) and disc["radius"] >= 0, src, "largest_disc.radius",
              "must be a number >= 0")
        _need(isinstance(disc.get("active"), list) and all(isinstance(n, str) for n in disc["active"]), src,
              "largest_disc.active", "must be a list of constraint names")


def _check_slice(d, src) -> None:
    """``slice``, when present: ``{"z", "orientation": [r, p, y]}`` or ``{"position": [x, y, z],
    "yaw"}``."""
    sl = d.get("slice")
    if sl is None:
        return
    _need(isinstance(sl, dict), src, "slice", "must be an object")
    if "position" in sl:
        _need(isinstance(sl["position"], list) and len(sl["position"]) == 3 and all(map(_is_num, sl["position"])),
              src, "slice.position", "must be [x, y, z], three finite numbers")
        _need(_is_num(sl.get("yaw")), src, "slice.yaw", "must be a finite number")
    else:
        _need(_is_num(sl.get("z")), src, "slice.z", "must be a finite number")
        o = sl.get("orientation")
        _need(isinstance(o, list) and len(o) == 3 and all(map(_is_num, o)), src, "slice.orientation",
              "must be [roll, pitch, yaw], three finite numbers")


def _as_list(d, name, src, required=False, prefix=""):
    if name not in d:
        _need(not required, src, f"{prefix}{name}", "missing required key")
        return []
    _need(isinstance(d[name], list), src, f"{prefix}{name}", "must be a list")
    return d[name]
