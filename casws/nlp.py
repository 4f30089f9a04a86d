"""The neutral NLP object that every solver backend consumes.

A :class:`Problem` is a plain symbolic NLP in CasADi SX,

    minimize_x  f(x, p)   subject to   lbg <= g(x, p) <= ubg,   lbx <= x <= ubx,

plus the names of the rows of g and index maps that say which slice of x and
of p is which quantity.  It knows nothing about solvers; solvers know nothing
about manipulators (the acados / CasADi ``{"x", "p", "f", "g"}`` pattern).
Rows with ``lbg == ubg`` are equality constraints.

One built problem serves a whole trace: everything that changes from one
sub-problem to the next (radiating point, direction, previous boundary point,
chord length, ...) lives in the parameter vector p.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from .fastcall import FastCall

__all__ = ["Problem"]


@dataclass(frozen=True, eq=False)
class Problem:
    """One parameterised NLP, built once and solved many times.

    Parameters
    ----------
    kind : str
        What the problem is, e.g. ``"ray"``, ``"chord"``, ``"radiating"``,
        ``"bifurcation"`` or a test name.
    nlp : dict
        ``{"x": SX, "p": SX, "f": SX, "g": SX}`` exactly as ``casadi.nlpsol``
        takes it.  ``g`` may be empty (``SX(0, 1)``).
    lbg, ubg : numpy.ndarray
        Bounds on g; ``lbg[i] == ubg[i]`` marks an equality.
    names : tuple of str
        One name per row of g (``"l1.max"``, ``"xi1.min"``, ``"ray.line"``...).
    index : dict
        Slices of x, e.g. ``{"u": slice(0, 2), "w": slice(2, 3)}``.
    pindex : dict
        Slices of p, e.g. ``{"u0": slice(0, 2), "s": slice(2, 4)}``.
    lbx, ubx : numpy.ndarray or None
        Simple bounds on x (default: unbounded).
    scale : float
        Length scale L of section 4.2.8: lengths in x and g are divided by L
        so that they are of the order of radians.  ``u = L * x[index["u"]]``.
    wscale : float
        The unit W of the orientation coordinates in x: ``w = W * x[index["w"]]``.
    gscale : numpy.ndarray or None
        Per row of g, the factor that turns a margin of the NLP back into the
        constraint's own unit (L for lengths, 1 for angles).
    pdefault : dict
        Default values for :meth:`pack`.
    meta : dict
        Anything else a tracer wants to remember (model name, options).
    """

    kind: str
    nlp: dict
    lbg: np.ndarray
    ubg: np.ndarray
    names: tuple
    index: dict = field(default_factory=dict)
    pindex: dict = field(default_factory=dict)
    lbx: np.ndarray | None = None
    ubx: np.ndarray | None = None
    scale: float = 1.0
    wscale: float = 1.0
    gscale: np.ndarray | None = None
    pdefault: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        x, p, f, g = (self.nlp[k] for k in ("x", "p", "f", "g"))
        for key, val in (("lbg", self.lbg), ("ubg", self.ubg)):
            object.__setattr__(self, key, np.asarray(val, dtype=float).reshape(-1))
        if g.numel() != self.lbg.size or g.numel() != self.ubg.size:
            raise ValueError(f"{self.kind}: g has {g.numel()} rows but bounds have {self.lbg.size}/{self.ubg.size}")
        if len(self.names) != g.numel():
            raise ValueError(f"{self.kind}: {len(self.names)} names for {g.numel()} constraints")
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"{self.kind}: duplicate constraint names {self.names}")
        if f.numel() != 1:
            raise ValueError(f"{self.kind}: f must be scalar")
        n = x.numel()
        lbx = np.full(n, -np.inf) if self.lbx is None else np.asarray(self.lbx, float).reshape(-1)
        ubx = np.full(n, np.inf) if self.ubx is None else np.asarray(self.ubx, float).reshape(-1)
        object.__setattr__(self, "lbx", lbx)
        object.__setattr__(self, "ubx", ubx)
        gs = np.ones(g.numel()) if self.gscale is None else np.asarray(self.gscale, float).reshape(-1)
        object.__setattr__(self, "gscale", gs)
        object.__setattr__(self, "names", tuple(self.names))

    # ------------------------------------------------------------------ sizes
    @property
    def nx(self) -> int:
        """Number of decision variables."""
        return int(self.nlp["x"].numel())

    @property
    def npar(self) -> int:
        """Number of parameters."""
        return int(self.nlp["p"].numel())

    @property
    def ng(self) -> int:
        """Number of constraint rows."""
        return int(self.nlp["g"].numel())

    @cached_property
    def is_equality(self) -> np.ndarray:
        """Boolean mask of the equality rows of g."""
        return self.lbg == self.ubg

    # -------------------------------------------------------------- functions
    @cached_property
    def fg(self) -> ca.Function:
        """``fg(x, p) -> (f, g)``, the NLP functions."""
        n = self.nlp
        return ca.Function(f"{self.kind}_fg", [n["x"], n["p"]], [n["f"], n["g"]],
                           ["x", "p"], ["f", "g"])

    @cached_property
    def fg_grad(self) -> ca.Function:
        """``fg_grad(x, p) -> (f, grad_f, g, jac_g)`` by CasADi AD."""
        n = self.nlp
        grad = ca.gradient(n["f"], n["x"])
        jac = ca.jacobian(n["g"], n["x"])
        return ca.Function(f"{self.kind}_fg_grad", [n["x"], n["p"]],
                           [n["f"], grad, n["g"], jac],
                           ["x", "p"], ["f", "grad_f", "g", "jac_g"])

    # -------------------------------------------------------------- numerics
    def pack(self, **values) -> np.ndarray:
        """Build the parameter vector p from named pieces.

        Pieces not given take :attr:`pdefault`; an unknown or missing name
        raises ``KeyError`` naming the known ones.
        """
        p = np.zeros(self.npar)
        unknown = set(values) - set(self.pindex)
        if unknown:
            raise KeyError(f"{self.kind}: unknown parameter(s) {sorted(unknown)}; known: {sorted(self.pindex)}")
        for name, sl in self.pindex.items():
            if name in values:
                val = values[name]
            elif name in self.pdefault:
                val = self.pdefault[name]
            else:
                raise KeyError(f"{self.kind}: parameter {name!r} has no value and no default")
            p[sl] = np.asarray(val, dtype=float).reshape(-1)
        return p

    def default_p(self) -> np.ndarray:
        """The parameter vector of :attr:`pdefault`, zero where a piece has no default."""
        return self.pack(**{k: np.zeros(sl.stop - sl.start) for k, sl in self.pindex.items()
                            if k not in self.pdefault})

    @cached_property
    def _fg_fast(self) -> FastCall:
        return FastCall(self.fg)

    def evaluate(self, x, p) -> tuple[float, np.ndarray]:
        """Return ``(f, g)`` at x for parameters p as floats / numpy."""
        f, g = self._fg_fast(np.asarray(x, float).reshape(-1), np.asarray(p, float).reshape(-1))
        return float(f[0]), g

    def margins_of(self, g) -> np.ndarray:
        """Signed margins of constraint values g, >= 0 when satisfied.

        Inequalities: distance to the nearer bound (negative when violated);
        equalities: ``-|g - lbg|``.  In the NLP's (scaled) units.
        """
        g = np.asarray(g, float).reshape(-1)
        with np.errstate(invalid="ignore"):
            m = np.minimum(g - self.lbg, self.ubg - g)
        eq = self.is_equality
        m[eq] = -np.abs(g[eq] - self.lbg[eq])
        return m

    def margins(self, x, p) -> dict:
        """Named signed margins at x (NLP units, see :meth:`margins_of`)."""
        _, g = self.evaluate(x, p)
        return dict(zip(self.names, self.margins_of(g)))

    def max_violation(self, x, p) -> float:
        """Largest constraint violation at x (0 when feasible), NLP units."""
        _, g = self.evaluate(x, p)
        m = self.margins_of(g)
        xv = np.concatenate([self.lbx - np.asarray(x, float), np.asarray(x, float) - self.ubx])
        return float(max(0.0, -m.min(initial=np.inf), xv.max(initial=-np.inf)))

    # ---------------------------------------------------------------- coding
    def part(self, x, name: str) -> np.ndarray:
        """The slice ``index[name]`` of a decision vector x."""
        return np.asarray(x, float).reshape(-1)[self.index[name]]

    def encode(self, u, w=None) -> np.ndarray:
        """Physical output u (and intermediate w) -> decision vector, using
        ``index``, ``scale`` and ``wscale`` (u is divided by L, w by W)."""
        x = np.zeros(self.nx)
        x[self.index["u"]] = np.asarray(u, float).reshape(-1) / self.scale
        if "w" in self.index and w is not None:
            x[self.index["w"]] = np.asarray(w, float).reshape(-1) / self.wscale
        return x

    def decode_u(self, x) -> np.ndarray:
        """Decision vector -> physical output u."""
        return self.part(x, "u") * self.scale

    def decode_w(self, x):
        """Decision vector -> intermediate coordinates w (None if the problem has none)."""
        return self.part(x, "w") * self.wscale if "w" in self.index else None

    @staticmethod
    def from_expressions(kind, x, f, g=None, lbg=None, ubg=None, names=None, p=None, **kw) -> "Problem":
        """Convenience constructor from SX expressions (used by tests and builders).

        ``g`` defaults to none, ``lbg`` to 0, ``ubg`` to +inf (so ``g >= 0``),
        names to ``g0, g1, ...`` and ``p`` to an empty parameter vector.
        """
        g = ca.SX(0, 1) if g is None else ca.vertcat(*g) if isinstance(g, (list, tuple)) else g
        ng = g.numel()
        lbg = np.zeros(ng) if lbg is None else lbg
        ubg = np.full(ng, np.inf) if ubg is None else ubg
        names = tuple(f"g{i}" for i in range(ng)) if names is None else names
        p = ca.SX(0, 1) if p is None else p
        return Problem(kind=kind, nlp={"x": x, "p": p, "f": f, "g": g}, lbg=lbg, ubg=ubg,
                       names=names, **kw)
