"""Design parameters: numeric leaves of a model file as CasADi symbols theta.

A key names a numeric leaf of the model file (the keys of ``casws.sweep``):

* ``<leg>.min``, ``<leg>.max``: a leg's length limits (``l1.max``);
* ``xi<k>.min``, ``zeta<k>.max``, ...: a joint limit that the model gives, named
  like its constraint (k is the leg's 1-based position in ``legs``);
* ``phi.min``, ``phi.max``: the orientation limits;
* ``kappa.min``: EPS of the singularity constraint;
* ``base.<J>.x``, ``platform.<J>.y``, ...: a joint coordinate;
* any numeric leaf by its path in the file: ``triangle.r1``, ``legs[0].max``,
  ``orientation[1]``, ``base.A[0]``.

A value is written ``-25%`` / ``+10%`` (relative to the nominal value), ``0``
(the nominal value) or ``=VALUE`` (absolute, in the model's number syntax).

:class:`Design` declares some keys as design parameters theta.  Its model is
the file's :class:`~casws.model.Manipulator` whose graphs also take theta:
``margin_expr(u, w, theta)`` is g(x, y, phi; theta), differentiable in theta,
and ``functions["margin_derivatives"]`` gives g and its derivatives in u, w
and theta.  The traced graphs (``margin_expr(u, w)``) are those of the numbers,
exactly as without parameters.  :meth:`Design.at` is the design at other
values of theta, validated like a model file; :meth:`Design.validity` the
conditions of a valid model (min < max, a consistent triangle, ...) as
smooth inequalities in theta, for optimizers.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass

import numpy as np

from .errors import ModelError
from .expr import ExprError, parse_number

__all__ = ["KEY_HINT", "Parameter", "Design", "resolve_key", "parse_value", "leaf", "set_leaf"]

_SIDE = ("min", "max")
_RAW_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")
KEY_HINT = ("a leg limit (l1.max), a joint limit (xi1.min, zeta2.max), phi.min/phi.max, kappa.min, a joint "
            "coordinate (base.A.x) or a numeric leaf by its path (triangle.r1, legs[0].max)")


# ----------------------------------------------------------------- keys
def _numeric(value) -> bool:
    """A YAML number or a number expression of the model syntax (``sqrt(2)``, ``-90deg``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        return False
    try:
        parse_number(value)
    except ExprError:
        return False
    return True


def _raw_path(data, key):
    """The path of ``key`` read as a path in the file (``legs[0].max``), or None."""
    parts, pos = [], 0
    while pos < len(key):
        m = _RAW_PART.match(key, pos)
        if m is None:
            return None
        parts.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
        if pos < len(key) and key[pos] == ".":
            pos += 1
            if pos == len(key):
                return None
    node = data
    for part in parts:
        if isinstance(part, int) and isinstance(node, list) and part < len(node):
            node = node[part]
        elif isinstance(part, str) and isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return None
    return tuple(parts) if parts and _numeric(node) else None


def _alias_path(data, key, src):
    """The path of a short key (``l1.max``, ``xi1.min``, ``phi.max``, ``base.A.x``), or None."""
    legs = data.get("legs") if isinstance(data.get("legs"), list) else []
    names = [leg.get("name") if isinstance(leg, dict) else None for leg in legs]
    head, _, side = key.rpartition(".")
    if side in _SIDE and head in names:
        return ("legs", names.index(head), side)
    m = re.fullmatch(r"(xi|zeta)(\d+)", head)
    if side in _SIDE and m:
        k = int(m.group(2))
        if not 1 <= k <= len(names):
            raise ModelError(src, key, f"no leg {k} (the model has {len(names)} legs)")
        at = "platform" if m.group(1) == "xi" else "base"
        for j, jl in enumerate(data.get("joint_limits") or []):
            if isinstance(jl, dict) and jl.get("leg") == names[k - 1] and jl.get("at") == at:
                if side not in jl:
                    raise ModelError(src, key, f"the model gives no {side} for this joint limit (nothing to vary)")
                return ("joint_limits", j, side)
        raise ModelError(src, key, f"the model has no joint limit on leg {names[k - 1]!r} at the {at}")
    if key == "kappa.min":
        if not isinstance(data.get("singularity"), dict) or "min" not in data["singularity"]:
            raise ModelError(src, key, "the model gives no singularity constraint (nothing to vary)")
        return ("singularity", "min")
    if head == "phi" and side in _SIDE:
        if not isinstance(data.get("orientation"), list):
            raise ModelError(src, key, "the model gives no orientation limits (nothing to vary)")
        return ("orientation", _SIDE.index(side))
    parts = key.split(".")
    if len(parts) == 3 and parts[0] in ("base", "platform") and parts[2] in ("x", "y"):
        joints = data.get(parts[0])
        if isinstance(joints, dict) and parts[1] in joints:
            return (parts[0], parts[1], "xy".index(parts[2]))
    return None


def resolve_key(data, key, source="<dict>") -> tuple:
    """The path of a key in the model data (``l1.max`` -> ``("legs", 0, "max")``).

    Raises
    ------
    ModelError
        ``<source>: <key>: <what is wrong>`` for a key that names no numeric leaf.
    """
    path = _alias_path(data, key, str(source)) or _raw_path(data, key)
    if path is None:
        raise ModelError(str(source), key, f"not a numeric parameter of the model; vary {KEY_HINT}")
    return path


def leaf(data, path):
    """The value at ``path`` in the model data."""
    node = data
    for part in path:
        node = node[part]
    return node


def set_leaf(data, path, value) -> None:
    """Set the value at ``path`` in the model data (in place)."""
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value


def parse_value(spec, nominal: float, key: str, source="<dict>") -> tuple:
    """One value specification of a key: ``(value, label)``.

    ``-25%`` / ``+10%``: nominal x (1 + p/100); ``0``: the nominal value;
    ``=VALUE``: absolute, in the model's number syntax; a number (from Python):
    absolute.  A bare number other than 0 is refused as ambiguous.

    Raises
    ------
    ModelError
    """
    src = str(source)
    if isinstance(spec, str):
        spec = spec.strip()
    if spec == "":
        raise ModelError(src, key, "empty value")
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        value, spec = float(spec), f"={spec}"
    elif not isinstance(spec, str):
        raise ModelError(src, key, f"bad value {spec!r}")
    elif spec == "0":
        value = nominal
    elif spec.endswith("%"):
        try:
            pct = float(spec[:-1])
        except ValueError:
            raise ModelError(src, key, f"bad relative value {spec!r} (write e.g. -25% or +10%)") from None
        if pct != 0 and nominal == 0:
            raise ModelError(src, key, f"a relative change {spec} of the nominal value 0 changes nothing; "
                                       "give absolute values (=VALUE)")
        value = nominal * (1 + pct / 100)
    elif spec.startswith("="):
        try:
            value = parse_number(spec[1:])
        except ExprError as exc:
            raise ModelError(src, key, f"bad absolute value {spec!r} ({exc})") from None
    else:
        raise ModelError(src, key, f"ambiguous value {spec!r}: write a relative change with % (+10%), "
                                   "an absolute value with = (=2.5), or 0 for the nominal value")
    if not math.isfinite(value):
        raise ModelError(src, key, f"value {spec!r} is not finite")
    return float(value), spec


# ------------------------------------------------------------ parameters
@dataclass(frozen=True)
class Parameter:
    """One design parameter.

    Attributes
    ----------
    key : str
        The key as given (``l1.max``).
    path : tuple
        Its leaf in the model data (``("legs", 0, "max")``).
    kind : str
        ``leg``, ``joint_limit``, ``orientation``, ``singularity``, ``base``, ``platform`` or
        ``triangle``.
    unit : str
        ``length``, ``angle`` (radians) or ``index`` (dimensionless: ``kappa.min``).
    """

    key: str
    path: tuple
    kind: str
    unit: str


def _kind(path, src, key):
    head = path[0]
    if head == "legs" and len(path) == 3 and path[2] in _SIDE:
        return "leg", "length"
    if head == "joint_limits" and len(path) == 3 and path[2] in _SIDE:
        return "joint_limit", "angle"
    if head == "orientation" and len(path) == 2:
        return "orientation", "angle"
    if head == "singularity" and path == ("singularity", "min"):
        return "singularity", "index"
    if head in ("base", "platform") and len(path) == 3:
        return head, "length"
    if head == "triangle" and len(path) == 2 and path[1] in ("r1", "r2", "r3", "mu"):
        return "triangle", "angle" if path[1] == "mu" else "length"
    raise ModelError(src, key, "is not a design quantity (a leg or joint limit, an orientation limit, the "
                               "singularity threshold kappa.min, a joint coordinate or a triangle side or angle)")


class Design:
    """A model file's data with declared design parameters theta.

    Parameters
    ----------
    data : dict
        The model file's data, as loaded from YAML (not changed).
    keys : sequence of str
        The parameters, in the order of theta (see the module docstring).
    source : str
        The model file, for messages.

    Attributes
    ----------
    params : tuple of Parameter
    theta : numpy.ndarray
        The design's values (radians for angles).
    model : Manipulator
        The validated model, whose graphs take theta (``model.parameters`` is this design).

    Raises
    ------
    ModelError
        An invalid model, an unknown or repeated key, or a key that is no design quantity.
    """

    def __init__(self, data, keys, source="<dict>", _params=None):
        from .model import model_from_dict, planar
        self.source = str(source)
        self.data = data
        if _params is None:
            keys = list(keys)
            if not keys:
                raise ModelError(self.source, "--vary", "declare at least one design parameter")
            planar(model_from_dict(data, source=self.source))      # the file's own errors first
            params, seen = [], {}
            for key in keys:
                if not isinstance(key, str) or not key.strip():
                    raise ModelError(self.source, "(parameter keys)", f"a parameter key must be a non-empty string, got {key!r}")
                key = key.strip()
                path = resolve_key(data, key, self.source)
                if path in seen:
                    raise ModelError(self.source, key, f"declared twice (also as {seen[path]})")
                seen[path] = key
                params.append(Parameter(key, path, *_kind(path, self.source, key)))
            _params = tuple(params)
        self.params = tuple(_params)
        self.theta = np.array([parse_number(leaf(data, p.path)) for p in self.params], float)
        self.model = model_from_dict(data, source=self.source).with_parameters(self)

    @classmethod
    def from_file(cls, path, keys) -> "Design":
        """The design of a model file (read once under the limits of :func:`casws.fileio.load_yaml`,
        and validated as a model first)."""
        import copy
        from .fileio import MODEL_BYTES, load_yaml
        from .model import model_from_dict, planar
        data = load_yaml(path, MODEL_BYTES)
        planar(model_from_dict(copy.deepcopy(data), source=str(path)))
        return cls(data, keys, source=str(path))

    # ---------------------------------------------------------------- sizes
    @property
    def n(self) -> int:
        """Number of parameters."""
        return len(self.params)

    @property
    def keys(self) -> tuple:
        return tuple(p.key for p in self.params)

    def __repr__(self):
        return f"Design({self.model.name!r}, {dict(zip(self.keys, self.theta.round(6)))})"

    # ------------------------------------------------------------- designs
    def data_at(self, theta) -> dict:
        """A copy of the model data with the parameters set to ``theta``."""
        theta = self._check(theta)
        d = copy.deepcopy(self.data)
        for p, t in zip(self.params, theta):
            set_leaf(d, p.path, float(t))
        return d

    def at(self, theta, source=None) -> "Design":
        """The design at ``theta`` (same keys), validated like a model file.

        Raises
        ------
        ModelError
            When that design's model is invalid (min >= max, an inconsistent triangle, ...).
        """
        return Design(self.data_at(theta), None, source=source or self.source, _params=self.params)

    def _check(self, theta) -> np.ndarray:
        theta = np.asarray(theta, float).reshape(-1)
        if theta.size != self.n:
            raise ValueError(f"theta has {theta.size} entries; the design has {self.n} parameters {self.keys}")
        return theta

    def yaml_text(self, theta=None, name_suffix="", header="") -> str:
        """The model file of the design at ``theta`` (default: this design), angles in degrees."""
        import yaml
        theta = self.theta if theta is None else self._check(theta)
        d = self.data_at(theta)
        for p, t in zip(self.params, theta):
            if p.unit == "angle":
                set_leaf(d, p.path, f"{math.degrees(float(t))!r}deg")
        if name_suffix:
            d["name"] = f"{d['name']}{name_suffix}"
        text = yaml.safe_dump(d, sort_keys=False, default_flow_style=None, width=110)
        lines = "".join(f"# {t}\n" for t in header.splitlines()) if header else ""
        return lines + text

    # ------------------------------------------------------------ symbolic
    def value(self, key, theta=None):
        """The value of any key of the model: ``theta[k]`` for a parameter (an SX entry when
        ``theta`` is symbolic; default this design's values), else the file's number.

        Raises
        ------
        ModelError
            A key that names no numeric leaf.
        """
        path = resolve_key(self.data, key, self.source)
        th = self.theta if theta is None else theta
        for k, p in enumerate(self.params):
            if p.path == path:
                return th[k]
        return parse_number(leaf(self.data, path))

    def geometry(self, model, theta):
        """The numbers of ``model``'s graphs with the parameters as the entries of ``theta``
        (SX, n): the hook of :meth:`casws.model.Manipulator.geometry`."""
        from .model import Geometry, triangle_vertices
        g = model.geometry()
        platform = {n: list(v) for n, v in g.platform.items()}
        base = [list(b) for b in g.leg_base]
        lo, hi = list(g.leg_min), list(g.leg_max)
        limits = [list(t) for t in g.limits]
        orient = None if g.orientation is None else list(g.orientation)
        kappa = g.singularity
        tri = {}
        for k, p in enumerate(self.params):
            t, path = theta[k], p.path
            if p.kind == "leg":
                (lo if path[2] == "min" else hi)[path[1]] = t
            elif p.kind == "joint_limit":
                limits[path[1]][_SIDE.index(path[2])] = t
            elif p.kind == "orientation":
                orient[path[1]] = t
            elif p.kind == "singularity":
                kappa = t
            elif p.kind == "base":
                for i, leg in enumerate(model.legs):
                    if leg.base == path[1]:
                        base[i][_coord(path[2])] = t
            elif p.kind == "platform":
                platform[path[1]][_coord(path[2])] = t
            else:
                tri[path[1]] = t                # r2 only checks the triangle: no effect on the graphs
        if {"r1", "r3", "mu"} & set(tri):
            t = self.data["triangle"]
            r1, r3, mu = (tri[n] if n in tri else parse_number(t[n]) for n in ("r1", "r3", "mu"))
            platform = {n: list(v) for n, v in
                        triangle_vertices(r1, r3, mu, t.get("working_point", "centroid")).items()}
        return Geometry(platform={n: tuple(v) for n, v in platform.items()}, leg_base=tuple(map(tuple, base)),
                        leg_min=tuple(lo), leg_max=tuple(hi), limits=tuple(map(tuple, limits)),
                        orientation=None if orient is None else tuple(orient), singularity=kappa)

    def validity(self, theta) -> list:
        """The conditions of a valid model that the parameters can break, as ``(name, expr)``
        with ``expr >= 0`` valid (``theta``: SX or numbers).

        A leg's 0 < min < max, a joint limit's -pi <= min < max <= pi, the orientation
        limits' min < max, a triangle's positive sides, 0 < mu < pi and the consistency
        of r2 (relative mismatch at most the loader's rejection threshold).  Strict
        inequalities keep a relative clearance of 1e-6.
        """
        from .model import TRIANGLE_REJECT, triangle_bc
        out, eps = [], 1e-6
        val = {p.path: theta[k] for k, p in enumerate(self.params)}

        def num(path):
            return val[path] if path in val else parse_number(leaf(self.data, path))
        varied = {p.path[:2] if p.kind in ("leg", "joint_limit") else p.path[:1] for p in self.params}
        for head in sorted(varied, key=str):
            if head[0] == "legs":
                i = head[1]
                lo, hi = num(("legs", i, "min")), num(("legs", i, "max"))
                scale = max(abs(parse_number(self.data["legs"][i]["max"])), 1e-300)
                out += [(f"legs[{i}]: min > 0", lo - eps * scale), (f"legs[{i}]: min < max", hi - lo - eps * scale)]
            elif head[0] == "joint_limits":
                j = head[1]
                jl = self.data["joint_limits"][j]
                sides = [s for s in _SIDE if s in jl]
                for s in sides:
                    t = num(("joint_limits", j, s))
                    out += [(f"joint_limits[{j}].{s} >= -180deg", t + math.pi),
                            (f"joint_limits[{j}].{s} <= 180deg", math.pi - t)]
                if len(sides) == 2:
                    out.append((f"joint_limits[{j}]: min < max",
                                num(("joint_limits", j, "max")) - num(("joint_limits", j, "min")) - eps))
            elif head[0] == "orientation":
                out.append(("orientation: min < max", num(("orientation", 1)) - num(("orientation", 0)) - eps))
            elif head[0] == "singularity":
                out.append(("singularity.min >= 0", num(("singularity", "min"))))
            elif head[0] == "triangle":
                r1, r3, mu = (num(("triangle", n)) for n in ("r1", "r3", "mu"))
                scale = parse_number(self.data["triangle"]["r1"])
                out += [("triangle.r1 > 0", r1 - eps * scale), ("triangle.r3 > 0", r3 - eps * scale),
                        ("triangle.mu > 0", mu - eps), ("triangle.mu < 180deg", math.pi - mu - eps)]
                if "r2" in self.data["triangle"]:
                    r2 = num(("triangle", "r2"))
                    bc = triangle_bc(r1, r3, mu)
                    lim = TRIANGLE_REJECT * (1 - 1e-3)
                    out += [("triangle: r2 consistent (|BC| <= r2 (1 + 1e-2))", lim * r2 - (bc - r2)),
                            ("triangle: r2 consistent (|BC| >= r2 (1 - 1e-2))", lim * r2 + (bc - r2))]
        return out


def _coord(c) -> int:
    """A joint coordinate's index: 0/1 from ``base.A[0]``, or ``x``/``y``."""
    return c if isinstance(c, int) else "xy".index(c)
