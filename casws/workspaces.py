"""The workspace classes of Merlet's classification (thesis 1.3): their specification.

Five classes, for a working point P (phi is the platform orientation, in
radians, as everywhere in casws):

* ``maximal``: reachable with at least one phi (2.7);
* ``constant``: reachable with phi = PHI;
* ``inclusive``: reachable with at least one phi in [MIN, MAX];
* ``total``: reachable with every phi in [MIN, MAX];
* ``dextrous``: reachable with every phi.

This module checks a class and its orientation data (:func:`check_spec`, and
the command-line options of every program that takes a class).  Tracing a class
needs nothing else: its exact membership (:class:`casws.membership.Membership`:
at PHI, or some or every candidate orientation of the window) drives the
tracer's classification and scans, and its sub-problems are the model's own,
solved for phi (maximal; inclusive, on :func:`inclusive_model`), at PHI
(constant) or at the worst orientation of the range at each point (total,
dextrous): see :mod:`casws.tracing`.  A class whose orientations lie outside
the orientation limits (2.3) is empty, and so is one whose exact classification
certifies every cell outside: both are proven.

A model without an orientation coordinate (every platform joint at P) has
one configuration per working point whatever phi is: every class is its
maximal workspace.
"""

from __future__ import annotations

import math

from .model import Manipulator

__all__ = ["CLASSES", "SPACING", "DEXTROUS_SAMPLES", "check_spec", "add_class_arguments", "class_arguments",
           "orientation_record", "inclusive_model", "dextrous_empty", "CLASS_OPTIONS"]

CLASSES = ("maximal", "constant", "inclusive", "total", "dextrous")
#: Largest spacing of sampled orientations of a range (radians), for formulations that sample
#: the total and dextrous classes (the prescribed-workspace NLP of :mod:`casws.optimize`).
SPACING = math.radians(5.0)
#: Sampled orientations of the dextrous class over the circle, likewise.
DEXTROUS_SAMPLES = 72
_PI = math.pi


# ----------------------------------------------------------------- the specification
def check_spec(workspace, phi=None, phi_range=None, names=None):
    """Validate a workspace class and its orientation data.

    Parameters
    ----------
    workspace : str
        One of :data:`CLASSES`.
    phi : float, optional
        PHI of the constant class, radians in [-pi, pi].
    phi_range : (float, float), optional
        [MIN, MAX] of the inclusive and total classes, radians in [-pi, pi], MIN < MAX.
    names : dict, optional
        How to name ``workspace``, ``phi`` and ``phi_range`` in messages
        (the command line passes its option names).

    Returns
    -------
    (workspace, phi, phi_range)
        phi a float or None, phi_range a tuple of two floats or None.

    Raises
    ------
    ValueError
        ``"<name>: <what is wrong>"``.
    """
    nm = {"workspace": "workspace", "phi": "phi", "phi_range": "phi_range", **(names or {})}
    if workspace not in CLASSES:
        raise ValueError(f"{nm['workspace']}: must be one of {', '.join(CLASSES)}, got {workspace!r}")
    if phi is not None:
        phi = float(phi)
        if not math.isfinite(phi) or not -_PI <= phi <= _PI:
            raise ValueError(f"{nm['phi']}: must be an angle in [-180deg, 180deg], got {phi!r}")
    if phi_range is not None:
        try:
            lo, hi = (float(t) for t in phi_range)
        except (TypeError, ValueError):
            raise ValueError(f"{nm['phi_range']}: must be two angles MIN MAX, got {phi_range!r}") from None
        for t in (lo, hi):
            if not math.isfinite(t) or not -_PI <= t <= _PI:
                raise ValueError(f"{nm['phi_range']}: angles must lie in [-180deg, 180deg], got {t!r}")
        if not lo < hi:
            raise ValueError(f"{nm['phi_range']}: MIN must be less than MAX, got {lo!r} >= {hi!r}")
        phi_range = (lo, hi)
    need_phi = workspace == "constant"
    need_range = workspace in ("inclusive", "total")
    if need_phi and phi is None:
        raise ValueError(f"{nm['phi']}: is required for the constant workspace")
    if not need_phi and phi is not None:
        raise ValueError(f"{nm['phi']}: only the constant workspace takes a fixed orientation, "
                         f"not the {workspace} one")
    if need_range and phi_range is None:
        raise ValueError(f"{nm['phi_range']}: is required for the {workspace} workspace")
    if not need_range and phi_range is not None:
        raise ValueError(f"{nm['phi_range']}: only the inclusive and total workspaces take an orientation range, "
                         f"not the {workspace} one")
    return workspace, phi, phi_range


#: The class options of the command lines and how many values each takes.
CLASS_OPTIONS = {"--phi": 1, "--phi-range": 2}


def add_class_arguments(ap):
    """Add ``--workspace``, ``--phi`` and ``--phi-range`` to an argument parser."""
    ap.add_argument("--workspace", default="maximal", choices=CLASSES,
                    help="workspace class (default maximal): constant (phi = PHI), inclusive (some phi in "
                         "[MIN, MAX]), total (every phi in [MIN, MAX]), dextrous (every phi)")
    ap.add_argument("--phi", metavar="PHI", help="orientation of the constant workspace, radians or with a "
                                                "trailing 'deg', in [-180deg, 180deg]")
    ap.add_argument("--phi-range", nargs=2, metavar=("MIN", "MAX"),
                    help="orientation range of the inclusive and total workspaces, radians or with a trailing "
                         "'deg', in [-180deg, 180deg]")


def class_arguments(args):
    """(workspace, phi, phi_range) from parsed arguments, angles in radians.

    Raises
    ------
    ValueError
        Naming the option, as :func:`check_spec`.
    """
    from .expr import ExprError, parse_number

    def num(opt, text):
        try:
            return parse_number(text)
        except ExprError as exc:
            raise ValueError(f"{opt}: must be an angle (radians, or with a trailing 'deg'), got {text!r} "
                             f"({exc})") from None
    phi = None if args.phi is None else num("--phi", args.phi)
    rng = None if args.phi_range is None else tuple(num("--phi-range", t) for t in args.phi_range)
    return check_spec(args.workspace, phi, rng,
                      names={"workspace": "--workspace", "phi": "--phi", "phi_range": "--phi-range"})


def orientation_record(workspace, phi=None, phi_range=None):
    """The ``orientation`` entry of a result: ``{"phi": PHI}``, ``{"phi_range": [MIN, MAX]}`` or None."""
    if workspace == "constant":
        return {"phi": float(phi)}
    if workspace in ("inclusive", "total"):
        return {"phi_range": [float(phi_range[0]), float(phi_range[1])]}
    if workspace == "dextrous":
        return {"phi_range": [-_PI, _PI]}
    return None


# ------------------------------------------------------------------- derived models
def inclusive_model(model: Manipulator, phi_range):
    """The model with its orientation limits (2.3) intersected with ``phi_range``; None if empty."""
    lo, hi = phi_range
    if model.orientation is not None:
        lo, hi = max(lo, model.orientation[0]), min(hi, model.orientation[1])
    if not lo < hi:
        return None
    return model.replace(orientation=(lo, hi))


def dextrous_empty(model):
    """A closed-form proof that no point is reachable at every orientation, or None.

    Over a full turn the length of leg i, |q + R(phi) p| with q = P - b_i
    (4.15), sweeps [||q| - |p||, |q| + |p|].  It stays in [l_min, l_max]
    (3.5) for some |q| >= |p| only if l_min + 2|p| <= l_max, and for some
    |q| < |p| only if l_min <= |p| <= l_max (then |q| = 0 works best).
    """
    if model.orientation is not None and model.orientation[1] - model.orientation[0] < 2 * _PI:
        return "the orientation limits (2.3) leave out part of the circle"
    for leg in model.legs:
        p = math.hypot(*leg.platform_xy)
        if leg.min + 2 * p > leg.max and not leg.min <= p <= leg.max:
            return (f"leg {leg.name} cannot keep its length in [{leg.min:.6g}, {leg.max:.6g}] over a full turn "
                    f"of the platform (its joint is {p:.6g} from the working point)")
    return None
