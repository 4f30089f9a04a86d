"""A small safe parser for the numbers of a model file (never ``eval``).

Grammar (whitespace ignored)::

    value  := expr ["deg"]
    expr   := term (("+" | "-") term)*
    term   := factor (("*" | "/") factor)*
    factor := ("+" | "-") factor | atom
    atom   := NUMBER | "pi" | "sqrt" "(" expr ")" | "(" expr ")" | NAME

A trailing ``deg`` converts degrees to radians.  ``NAME`` (a key such as
``l1.max``, ``base.E.x`` or ``legs[0].max``) is allowed only by
:func:`parse_expression`, which looks the names up and may return a CasADi
expression (the constraints and objectives of :mod:`casws.optimize`).
"""

from __future__ import annotations

import math
import re

__all__ = ["parse_number", "parse_expression", "ExprError"]

_TOKEN = re.compile(r"\s*(?:(\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)|(sqrt|pi|deg)|(.))")
_NAMED = re.compile(r"\s*(?:(\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)"
                    r"|([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*|\[\d+\])*)|(.))")
_WORDS = ("sqrt", "pi", "deg")


class ExprError(ValueError):
    """The text is not a number expression of the allowed form."""


def _tokens(text: str, names=False):
    out = []
    pos = 0
    text = text.strip()
    while pos < len(text):
        m = (_NAMED if names else _TOKEN).match(text, pos)
        if m is None:  # only trailing whitespace left
            break
        num, word, other = m.groups()
        if num is not None:
            out.append(("num", float(num)))
        elif word is not None:
            out.append((word, word) if word in _WORDS else ("name", word))
        elif other is not None:
            if other not in "+-*/()":
                raise ExprError(f"unexpected character {other!r}")
            out.append((other, other))
        pos = m.end()
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float))


class _Parser:
    def __init__(self, tokens, lookup=None):
        self.t = tokens
        self.i = 0
        self.lookup = lookup

    def peek(self):
        return self.t[self.i][0] if self.i < len(self.t) else None

    def take(self, kind=None):
        if self.i >= len(self.t):
            raise ExprError("unexpected end of expression")
        tok = self.t[self.i]
        if kind is not None and tok[0] != kind:
            raise ExprError(f"expected {kind!r}, got {tok[1]!r}")
        self.i += 1
        return tok

    def expr(self):
        val = self.term()
        while self.peek() in ("+", "-"):
            op = self.take()[0]
            rhs = self.term()
            val = val + rhs if op == "+" else val - rhs
        return val

    def term(self):
        val = self.factor()
        while self.peek() in ("*", "/"):
            op = self.take()[0]
            rhs = self.factor()
            if op == "/" and _is_number(rhs) and rhs == 0:
                raise ExprError("division by zero")
            val = val * rhs if op == "*" else val / rhs
        return val

    def factor(self):
        if self.peek() in ("+", "-"):
            op = self.take()[0]
            val = self.factor()
            return val if op == "+" else -val
        return self.atom()

    def atom(self):
        kind = self.peek()
        if kind == "num":
            return self.take()[1]
        if kind == "pi":
            self.take()
            return math.pi
        if kind == "sqrt":
            self.take()
            self.take("(")
            val = self.expr()
            self.take(")")
            if not _is_number(val):
                import casadi
                return casadi.sqrt(val)
            if val < 0:
                raise ExprError("sqrt of a negative number")
            return math.sqrt(val)
        if kind == "(":
            self.take()
            val = self.expr()
            self.take(")")
            return val
        if kind == "name" and self.lookup is not None:
            return self.lookup(self.take()[1])
        if kind is None:
            raise ExprError("unexpected end of expression")
        raise ExprError(f"unexpected {self.t[self.i][1]!r}")


def parse_number(value) -> float:
    """Return the float value of a YAML number or a number expression string.

    >>> parse_number("sqrt(2)")
    1.4142135623730951
    >>> round(parse_number("-90deg"), 12) == round(-math.pi / 2, 12)
    True

    Raises
    ------
    ExprError
        For anything else (booleans, lists, unknown names, bad syntax).
    """
    if isinstance(value, bool):
        raise ExprError(f"expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        try:
            return float(value)
        except OverflowError:  # an integer literal too large for a float
            raise ExprError(f"number too large: {value!r}") from None
    if not isinstance(value, str):
        raise ExprError(f"expected a number, got {type(value).__name__} {value!r}")
    toks = _tokens(value)
    deg = False
    if toks and toks[-1][0] == "deg":
        deg = True
        toks = toks[:-1]
    if any(k == "deg" for k, _ in toks):
        raise ExprError("'deg' may only end the expression")
    if not toks:
        raise ExprError(f"expected a number, got {value!r}")
    p = _Parser(toks)
    try:
        val = p.expr()
    except RecursionError:
        raise ExprError("expression nested too deeply") from None
    if p.i != len(toks):
        raise ExprError(f"unexpected {toks[p.i][1]!r} in {value!r}")
    return math.radians(val) if deg else float(val)


def parse_expression(text: str, lookup):
    """An expression of the model's number syntax with names: ``l1.max - l1.min + 2*sqrt(2)``.

    Parameters
    ----------
    text : str
    lookup : callable
        ``name -> value`` (a float or a CasADi expression); it raises
        :class:`ExprError` (or ``ValueError``) for a name it does not know.

    Returns
    -------
    float or casadi.SX

    Raises
    ------
    ExprError
    """
    if not isinstance(text, str) or not text.strip():
        raise ExprError(f"expected an expression, got {text!r}")
    toks = _tokens(text, names=True)
    if any(k == "deg" for k, _ in toks[:-1]):
        raise ExprError("'deg' may only end the expression")
    deg = bool(toks) and toks[-1][0] == "deg"
    toks = toks[:-1] if deg else toks

    def look(name):
        try:
            return lookup(name)
        except ExprError:
            raise
        except ValueError as exc:
            raise ExprError(f"unknown name {name!r} ({getattr(exc, 'what', exc)})") from None
    p = _Parser(toks, look)
    try:
        val = p.expr()
    except RecursionError:
        raise ExprError("expression nested too deeply") from None
    if p.i != len(toks):
        raise ExprError(f"unexpected {toks[p.i][1]!r} in {text!r}")
    return val * (math.pi / 180.0) if deg else (float(val) if _is_number(val) else val)
