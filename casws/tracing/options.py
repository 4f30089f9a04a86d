"""Options of a trace, and the exceptions a trace raises."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["TraceOptions", "TraceError", "StopTrace", "METHODS", "GUARANTEE_CELLS"]

METHODS = ("chord", "ray")

#: A component or void that contains a disc of this many classification cells across is traced.
GUARANTEE_CELLS = 6


class TraceError(RuntimeError):
    """A trace could not start (for example: bad options)."""


class StopTrace(Exception):
    """Raised inside a trace when its time limit passes or it is cancelled; the driver
    catches it and returns the partial result."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason          # "time_limit" or "interrupted"


@dataclass
class TraceOptions:
    """Options of a trace (lengths in the model's units).

    Attributes
    ----------
    chord_length : float or None
        Chord l of problem (b), and the length of the modified ray method's
        sections; default one twentieth of the mean actuator range (4.2.4), or
        longer where the boundary would need more than 400 chords
        (:func:`.tracer.default_chord`).
    resolution : float
        The classification's finest cell as a fraction of the diameter of the
        box it finds the workspace in (:mod:`.classify`).  Every component and
        void that contains a disc of 6 cells (:data:`GUARANTEE_CELLS`) is traced.
    k_max : int
        Most steps per loop (K_max of 4.2.9).
    refine_halvings : int
        Most halvings of the chord in a local re-trace.
    max_loops : int
        Most loops traced (components and voids together).
    budget : int
        Most membership evaluations of the classification.
    time_limit : float or None
        Seconds of wall time; past it the trace stops and returns what it has.
    cancel : object or None
        Anything with ``is_set()``; once set, the trace stops likewise.
    progress : bool
        Progress on stderr.
    solver_options : dict
        Keyword arguments of the solver backend.
    record : list or None
        If a list, every sub-problem is appended to it as
        ``(kind, problem, x0, p, SolveResult)`` (for cross-checking).
    """

    chord_length: float | None = None
    resolution: float = 1.5e-3
    k_max: int = 4000
    refine_halvings: int = 5
    max_loops: int = 40
    budget: int = 400_000
    time_limit: float | None = None
    cancel: object | None = None
    progress: bool = False
    solver_options: dict = field(default_factory=dict)
    record: list | None = None
