"""The design problem as given on the command line: parameters with bounds, constraints, objective.

``--vary KEY=LO:HI`` declares a design parameter with its bounds, LO and HI in the value syntax
of ``casws.sweep`` (``-25%:+25%``, ``=1.5:=2.5``); ``--constraint "EXPR <= VALUE"`` (or ``>=``) an
inequality over the parameters, EXPR in the model's number syntax with keys as names (a key that
is not a parameter stands for the model file's number), VALUE a number; ``--objective`` is
``area`` (maximized), ``stroke`` (the sum over legs of max - min, minimized) or an expression
over the parameters (minimized).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..design import Design, leaf, parse_value, resolve_key
from ..errors import ModelError
from ..expr import ExprError, parse_expression, parse_number

__all__ = ["Constraint", "Objective", "Spec", "parse_bounds", "build_spec"]


@dataclass(frozen=True)
class Constraint:
    """``lo <= expr(theta) <= hi``, from the text ``EXPR <= VALUE`` (or a validity condition)."""

    name: str
    expr: object          # SX of the spec's theta
    lo: float
    hi: float


@dataclass(frozen=True)
class Objective:
    """``area`` (maximized), or ``stroke`` / an expression (``expr``, minimized)."""

    kind: str             # "area", "stroke" or "expression"
    text: str
    expr: object = None   # SX of theta for stroke and expressions


@dataclass
class Spec:
    """A design problem: the design, the bounds of theta, the constraints and the objective."""

    design: Design
    lo: np.ndarray
    hi: np.ndarray
    labels: list
    constraints: list
    objective: Objective
    theta: object = field(repr=False)         # the SX symbol the expressions are written in

    @property
    def keys(self) -> tuple:
        return self.design.keys

    def validity(self) -> list:
        """The conditions of a valid model as constraints ``expr >= 0`` (:meth:`Design.validity`)."""
        return [Constraint(name, ex, 0.0, np.inf) for name, ex in self.design.validity(self.theta)]

    def function(self, expr, name):
        """``theta -> value`` of an SX expression of theta."""
        return ca.Function(name, [self.theta], [expr], ["theta"], [name])


def parse_bounds(text, data, source):
    """``KEY=LO:HI`` -> ``(key, lo, hi, (LO, HI))`` against the model data.

    Raises
    ------
    ModelError
    """
    key, eq, rest = str(text).partition("=")
    key = key.strip()
    if not eq or not key or rest.count(":") != 1:
        raise ModelError("--vary", text or "(empty)", "expected KEY=LO:HI, e.g. l1.max=-25%:+25% or base.E.x==1.5:=2.5")
    path = resolve_key(data, key, source)
    nominal = parse_number(leaf(data, path))
    lo_s, hi_s = (s.strip() for s in rest.split(":"))
    lo, _ = parse_value(lo_s, nominal, key, source)
    hi, _ = parse_value(hi_s, nominal, key, source)
    if not lo < hi:
        raise ModelError(source, key, f"LO must be less than HI, got {lo_s} = {lo:.6g} >= {hi_s} = {hi:.6g}")
    if not lo <= nominal <= hi:
        raise ModelError(source, key, f"the model's value {nominal:.6g} (the starting design) lies outside "
                                      f"[{lo:.6g}, {hi:.6g}]")
    return key, lo, hi, (lo_s, hi_s)


def _lookup(design, theta):
    def look(name):
        try:
            return design.value(name, theta)
        except ModelError as exc:
            raise ExprError(f"{name!r} is {exc.what}") from None
    return look


def _depends(expr, theta) -> bool:
    return isinstance(expr, ca.SX) and ca.depends_on(expr, theta)


def parse_constraint(text, design, theta) -> Constraint:
    """``"EXPR <= VALUE"`` or ``"EXPR >= VALUE"`` -> :class:`Constraint`.

    Raises
    ------
    ModelError
        ``--constraint: <text>: <what is wrong>``.
    """
    t = str(text)
    ops = [op for op in ("<=", ">=") if op in t]
    if len(ops) != 1 or t.count(ops[0]) != 1:
        raise ModelError("--constraint", t, "expected EXPR <= VALUE or EXPR >= VALUE, e.g. "
                                            "\"l1.max - l1.min + l2.max - l2.min <= 2\"")
    lhs, rhs = t.split(ops[0])
    try:
        expr = parse_expression(lhs, _lookup(design, theta))
        value = parse_number(rhs.strip())
    except ExprError as exc:
        raise ModelError("--constraint", t, str(exc)) from None
    if not _depends(expr, theta):
        raise ModelError("--constraint", t, f"does not depend on the design parameters ({', '.join(design.keys)})")
    lo, hi = (-np.inf, value) if ops[0] == "<=" else (value, np.inf)
    return Constraint(" ".join(t.split()), expr, lo, hi)


def stroke(design, theta):
    """The total stroke, the sum over legs of max - min (parameters as symbols, others as numbers)."""
    total = 0.0
    for leg in design.model.legs:
        total = total + design.value(f"{leg.name}.max", theta) - design.value(f"{leg.name}.min", theta)
    return total


def parse_objective(text, design, theta) -> Objective:
    """``area``, ``stroke`` or an expression over the parameters -> :class:`Objective`.

    Raises
    ------
    ModelError
    """
    t = " ".join(str(text).split())
    if t == "area":
        return Objective("area", t)
    if t == "stroke":
        expr = stroke(design, theta)
        if not _depends(expr, theta):
            raise ModelError("--objective", t, "no leg limit is a design parameter: the stroke is constant")
        return Objective("stroke", t, expr)
    try:
        expr = parse_expression(t, _lookup(design, theta))
    except ExprError as exc:
        raise ModelError("--objective", t, f"not area, stroke or an expression over the parameters ({exc})") from None
    if not _depends(expr, theta):
        raise ModelError("--objective", t, f"does not depend on the design parameters ({', '.join(design.keys)})")
    return Objective("expression", t, expr)


def build_spec(model, vary, objective="area", constraints=()) -> Spec:
    """The design problem of a model file.

    Parameters
    ----------
    model : str or path
    vary : sequence of str
        ``KEY=LO:HI`` (at least one).
    objective : str
    constraints : sequence of str

    Raises
    ------
    ModelError
        A bad model file, key, bound, constraint or objective (one line each).
    """
    import copy
    from ..fileio import MODEL_BYTES, load_yaml
    from ..model import model_from_dict, planar
    src = str(model)
    data = load_yaml(src, MODEL_BYTES)
    planar(model_from_dict(copy.deepcopy(data), source=src))  # the file's own errors first
    if not vary:
        raise ModelError("--vary", "(none)", "give at least one KEY=LO:HI")
    parsed = [parse_bounds(v, data, src) for v in vary]
    design = Design(data, [p[0] for p in parsed], source=src)
    theta = ca.SX.sym("theta", design.n)
    spec = Spec(design=design, lo=np.array([p[1] for p in parsed]), hi=np.array([p[2] for p in parsed]),
                labels=[p[3] for p in parsed], constraints=[], objective=parse_objective(objective, design, theta),
                theta=theta)
    spec.constraints = [parse_constraint(c, design, theta) for c in constraints]
    return spec
