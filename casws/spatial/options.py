"""The command-line options of a spatial plane (``casws.trace``) and of a volume
(``casws.volume``): parsed here into the keywords of :func:`casws.trace_workspace`.

``--z Z [--orientation ROLL PITCH YAW]``: a slice; ``--position X Y Z [--yaw YAW]``: an
orientation workspace.  Numbers in the models' syntax (:func:`casws.expr.parse_number`):
lengths in the model's unit, angles in radians or with a trailing ``deg``.
"""

from __future__ import annotations

import math

__all__ = ["PLANE_OPTIONS", "add_plane_arguments", "plane_arguments", "numbers"]

#: The plane options and how many values each takes (for protect_negative_values).
PLANE_OPTIONS = {"--z": 1, "--orientation": 3, "--position": 3, "--yaw": 1}


def add_plane_arguments(ap) -> None:
    """Add ``--z``, ``--orientation``, ``--position`` and ``--yaw`` to an argument parser."""
    ap.add_argument("--z", metavar="Z", default=None,
                    help="spatial models: trace the slice z = Z of the constant-orientation workspace")
    ap.add_argument("--orientation", nargs=3, metavar=("ROLL", "PITCH", "YAW"), default=None,
                    help="the slice's orientation, R = Rz(yaw) Ry(pitch) Rx(roll) (default 0 0 0; radians or 'deg')")
    ap.add_argument("--position", nargs=3, metavar=("X", "Y", "Z"), default=None,
                    help="spatial models: trace the orientation workspace (roll, pitch) at this position")
    ap.add_argument("--yaw", metavar="YAW", default=None,
                    help="the orientation workspace's yaw (default 0; radians or 'deg')")


def numbers(option, texts, angle=False) -> list:
    """The finite numbers of an option's values (the models' number syntax).

    Raises
    ------
    ValueError
        ``<option>: must be a number, got '<text>' (<why>)``.
    """
    from ..expr import ExprError, parse_number
    out = []
    for text in texts:
        try:
            v = parse_number(text)
        except ExprError as exc:
            what = "an angle (radians, or with a trailing 'deg')" if angle else "a number"
            raise ValueError(f"{option}: must be {what}, got {text.strip()!r} ({exc})") from None
        if not math.isfinite(v):
            raise ValueError(f"{option}: must be a finite number, got {text.strip()!r}")
        out.append(v)
    return out


def plane_arguments(args) -> dict:
    """The plane keywords of :func:`casws.trace_workspace` (``{}`` for none) from parsed
    arguments.

    Raises
    ------
    ValueError
        A value that is not a number, or options that do not go together.
    """
    if args.z is not None and args.position is not None:
        return _fail("--z and --position: a slice (--z, --orientation) or an orientation workspace "
                     "(--position, --yaw), not both")
    if args.orientation is not None and args.z is None:
        return _fail("--orientation: the orientation of a slice: give --z Z too (an orientation workspace takes "
                     "--position and --yaw)")
    if args.yaw is not None and args.position is None:
        return _fail("--yaw: the yaw of an orientation workspace: give --position X Y Z too")
    if args.z is not None:
        out = {"z": numbers("--z", [args.z])[0]}
        if args.orientation is not None:
            out["orientation"] = tuple(numbers("--orientation", args.orientation, angle=True))
        return out
    if args.position is not None:
        out = {"position": tuple(numbers("--position", args.position))}
        if args.yaw is not None:
            out["yaw"] = numbers("--yaw", [args.yaw], angle=True)[0]
        return out
    return {}


def _fail(message):
    raise ValueError(message)
