"""The options of a trace and the error raised when a trace cannot start."""

from __future__ import annotations

from dataclasses import dataclass, field


class TraceError(RuntimeError):
    """A trace could not start (for example: no feasible configuration at all)."""


@dataclass
class TraceOptions:
    """Options of a trace (all lengths in the model's units).

    Attributes
    ----------
    chord_length : float or None
        Chord l of problem (b); default one twentieth of the mean actuator
        range (4.2.4).
    ray_step : float
        Ray increment delta in degrees (2.2.8), default 5.
    k_max : int
        Most chord steps per loop (K_max of 4.2.9).
    samples : int
        Grid points per axis of the feasible-sample search.
    phi_samples : int
        Orientations tried per sample point.
    radiating_point : (float, float) or None
        Start from this radiating point instead of (2.12).
    check_eps : float
        Outward offset of the boundary check, as a fraction of l.
    redundancy : bool
        Detect redundancy and trace with both phi modifications.
    record : list or None
        If a list, every sub-problem is appended to it as
        ``(kind, problem, x0, p, SolveResult)`` (for cross-checking).
    """

    chord_length: float | None = None
    ray_step: float = 5.0
    k_max: int = 4000
    samples: int = 48
    phi_samples: int = 120
    radiating_point: tuple | None = None
    check_eps: float = 0.1
    redundancy: bool = True
    max_components: int = 12
    max_voids: int = 12
    progress: bool = False
    solver_options: dict = field(default_factory=dict)
    record: list | None = None
