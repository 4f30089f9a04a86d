"""The data that moves between the steps of a trace: points, loops and the log of what is missing."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["TracePoint", "TraceLoop", "TraceLog"]


@dataclass(frozen=True, eq=False)
class TracePoint:
    """A boundary point as the tracer keeps it.

    Attributes
    ----------
    u : ndarray (2,)
        The working point.
    w : float or None
        Its orientation phi (None without an orientation coordinate).
    active : tuple of str
        The model's constraints active there.
    s1 : ndarray (2,)
        The outward reference vector (4.10)/(4.13).
    kind : str
        How it was found: ``"seed"``, ``"chord"``, ``"ray"``, ``"bifurcation"``,
        ``"pi"`` (a P-I point, 4.2.6), ``"exact"`` (placed by exact bisection
        after the sub-problem failed) or ``"fine"`` (by a fine walk of :mod:`.thin`).
    label : str or None
        The (X1X2X3) label of a bifurcation point (4.2.5).
    """

    u: np.ndarray
    w: float | None
    active: tuple
    s1: np.ndarray
    kind: str = "chord"
    label: str | None = None

    @property
    def bif(self) -> bool:
        return self.kind == "bifurcation"

    @property
    def pi(self) -> bool:
        return self.kind == "pi"


@dataclass
class TraceLoop:
    """One traced loop, in boundary order with the workspace on its left.

    ``kind`` is ``"outer"`` (counter-clockwise) or ``"void"`` (clockwise),
    ``chord`` the chord length it was traced with, ``shortest`` the shortest
    chord of its local re-traces, ``origin`` the radiating point of its seed's
    problem (i).
    """

    points: list
    closed: bool
    chord: float
    kind: str = "outer"
    component: int = -1
    origin: np.ndarray | None = None
    shortest: float = float("inf")

    def __post_init__(self):
        self.shortest = min(self.shortest, self.chord)

    @property
    def xy(self) -> np.ndarray:
        return np.array([p.u for p in self.points], float).reshape(-1, 2)


@dataclass
class TraceLog:
    """What is missing from a trace, with checkpoints: an attempt that is rolled back
    (a local re-trace that is not kept) takes its entries with it."""

    items: list = field(default_factory=list)

    def add(self, msg: str) -> None:
        self.items.append(msg)

    def checkpoint(self) -> int:
        return len(self.items)

    def rollback(self, mark: int) -> None:
        del self.items[mark:]

    def unique(self) -> list:
        return list(dict.fromkeys(self.items))
