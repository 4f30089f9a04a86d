"""Seeded random planar 3-RPR designs for the campaign of issue 12 (scripts/campaign.py).

Each design is a valid model file (README, "Model format"; accepted by ``python -m casws.model``)
of one of four families, named in its ``description`` and in the manifest:

* ``legs``: leg limits only (Merlet-like): a random base triangle, a random platform triangle
  (``triangle:`` with a random working point, or ``platform:`` centred on the working point) and
  random leg ranges;
* ``joints``: the same with passive-joint limits (3.15)-(3.16) on 1 to 4 random joints (platform
  and/or base), asymmetric (min != -max), some one-sided;
* ``orientation``: the same with orientation limits (2.3), some narrow (2-20 degrees);
* ``points``: explicit platform points whose centre is offset from the working point, two or three
  platform joints (two legs share one when there are two), leg limits only;
* ``spatial``, ``spatial-cones``, ``spatial-interference`` (issue 24, with ``--families``): random
  6-6 Gough-Stewart platforms, with joint cones or leg interference (scripts/spatial_designs.py),
  each with a slice and an orientation plane through its nominal pose (``planes`` in the
  manifest), which the campaign traces and judges by the reference of tests/spatial_reference.py;
* ``wide-platform`` (issue 25, with ``--families``): a ``legs`` design whose platform is large
  beside the legs' strokes, the orientation scale W = L / max |p_i| (casws.problems) drawn in
  [0.1, 0.9]: the platform 0.6 to 2.5 times the base, the strokes scaled about the nominal pose;
* ``singularity`` (issue 23, with ``--families``): a design of the ``legs``, ``joints`` or
  ``points`` family (in turn) with the singularity constraint ``kappa.min``: both aspects
  (|kappa| >= EPS) or one, the aspect of the nominal pose, EPS a random fraction of |kappa| there
  (0 for a quarter of the one-aspect designs), so that the nominal pose keeps its margin.  The
  campaign traces these in the constant and total classes.

Scale (the base size is 1e-2 .. 1e2), shape (generic, thin, obtuse, near-collinear and collinear
base triangles; platforms from 1/20 to twice the base) and leg ranges (max/min from 1.05 to 10,
narrow, wide or mixed per design) vary widely.  Every design is drawn around a nominal pose that
satisfies all its limits (so the workspace is not empty) and is kept only when the exact grid of
casws.grid on the legs' reach box (100 x 100, refined) finds an area of at least 1e-4 of that box;
otherwise it is drawn again (at most ``MAX_ATTEMPTS`` times per design, then a clear error).

Design ``i`` is drawn from ``numpy.random.default_rng([seed, i, attempt])``, so the first N designs
of a seed do not depend on how many are asked for.  With ``--with-cuik`` (the default) the
CuikSuite PlanarParallel example is added as ``cuik-planar-parallel`` (family ``cuik``).

The manifest ``DIR/designs.json`` (schema ``casws.designs/1``) lists every design with its file,
family, scale, nominal pose, the grid's area, components and voids at n = 200 (tight box), and a
random class specification for the class campaign: a constant orientation ``phi``, an inclusive
range and a total range (radians), each centred near an orientation whose constant-orientation
workspace is not empty on a coarse grid, the widths 5-60 degrees.

Usage: ``python scripts/random_designs.py --seed S --n N --out DIR [--families F ...] [--no-cuik] [--pick I ...]
[--quiet]`` (``--families``: the families taken in turn, default the first four: design i is of family
i mod their number).
(``--pick``: only the designs of these indices, e.g. the test set tests/designs/).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from casws.errors import ModelError
from casws.grid import class_membership, default_bbox, grid_workspace
from casws.model import model_from_dict

FAMILIES = ("legs", "joints", "orientation", "points")
#: Families a campaign can ask for besides the default ones (``--families``).
EXTRA_FAMILIES = ("wide-platform", "singularity", "spatial", "spatial-cones", "spatial-interference")
#: The families a singularity design is drawn from, in turn.
SINGULAR_BASES = ("legs", "joints", "points")
SCHEMA = "casws.designs/1"
#: Re-draws per design before the generator gives up.
MAX_ATTEMPTS = 200
#: Smallest kept area, as a fraction of the legs' reach box (default_bbox).
MIN_AREA_FRACTION = 1e-4
#: Nodes per axis of the screening grid (reach box) and of the summary grid (tight box).
SCREEN_N, SUMMARY_N = 100, 200
#: Nodes per axis of the coarse grids that choose the class specification.
CLASS_N = 50
CUIK_TEXT = """\
name: cuik-planar-parallel
description: >-
  family cuik: the PlanarParallel example of CuikSuite (Haug's base and platform, l1, l2 in
  [sqrt(2), 2], l3 in [1, 3], no joint limits; exact area 4.1611, three components, the middle
  one two lobes touching at (0, 0) with tangent boundaries).
base: {C: [-1, 0], D: [1, 0], E: [2, 0]}
platform: {A: [-1, 0], B: [1, 0]}
legs:
  - {name: l1, base: C, platform: A, min: sqrt(2), max: 2}
  - {name: l2, base: D, platform: A, min: sqrt(2), max: 2}
  - {name: l3, base: E, platform: B, min: 1, max: 3}
"""


class GenerationError(RuntimeError):
    """No acceptable design within the allowed attempts."""


# ------------------------------------------------------------------ geometry
def _rot(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def _base_triangle(rng, size):
    """Three base joints: a triangle of the drawn shape, turned and shifted at random."""
    shape = rng.choice(["generic", "thin", "obtuse", "near-collinear", "collinear"], p=[.35, .2, .2, .15, .1])
    if shape == "generic":
        t, h = rng.uniform(0.2, 0.8), rng.uniform(0.4, 1.2)
    elif shape == "thin":
        t, h = rng.uniform(0.3, 0.7), rng.uniform(0.05, 0.2)
    elif shape == "obtuse":
        t, h = rng.uniform(-0.8, -0.1), rng.uniform(0.1, 0.6)      # the angle at the first joint > 90 deg
    elif shape == "near-collinear":
        t, h = rng.uniform(-0.5, 1.5), rng.uniform(0.002, 0.03)
    else:
        t, h = rng.uniform(1.1, 1.8), 0.0                            # Haug's layout: three joints on a line
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [t, h]]) * size
    pts = pts - pts.mean(axis=0)
    off = rng.uniform(-0.3, 0.3, 2) * size
    return str(shape), pts @ _rot(rng.uniform(-math.pi, math.pi)).T + off


def _platform_triangle(rng, size):
    """(r1, r3, mu) of a random platform triangle: generic, thin or obtuse."""
    shape = rng.choice(["generic", "thin", "obtuse"], p=[.5, .25, .25])
    r1 = size
    if shape == "generic":
        r3, mu = size * rng.uniform(0.5, 1.5), rng.uniform(40, 100)
    elif shape == "thin":
        r3, mu = size * rng.uniform(0.3, 1.5), rng.uniform(3, 15)
    else:
        r3, mu = size * rng.uniform(0.2, 1.0), rng.uniform(110, 165)
    return str(shape), r1, r3, math.radians(mu)


def _triangle_vertices(r1, r3, mu):
    """Vertices A, B, C as casws.model builds them from r1 = |AB|, r3 = |CA| and mu at A."""
    return np.array([[0.0, 0.0], [r1, 0.0], [r3 * math.cos(mu), r3 * math.sin(mu)]])


def _leg_ranges(rng, lengths):
    """(min, max) per leg around the nominal lengths; max/min in [1.05, 10]."""
    style = rng.choice(["narrow", "medium", "wide", "mixed"])
    bounds = {"narrow": (1.05, 1.3), "medium": (1.3, 2.5), "wide": (2.5, 10.0), "mixed": (1.05, 10.0)}[style]
    out = []
    for length in lengths:
        ratio = math.exp(rng.uniform(math.log(bounds[0]), math.log(bounds[1])))
        f = rng.uniform(0.1, 0.9)          # where the nominal length lies in the range (log scale)
        out.append((length / ratio ** f, length * ratio ** (1.0 - f)))
    return str(style), out


def _leg_vectors(base, plat, legs, pose):
    """Leg vectors d_i = P + R(phi) p_i - b_i (3.8)/(4.15) at the pose (x, y, phi)."""
    x, y, phi = pose
    R = _rot(phi)
    return [np.array([x, y]) + R @ plat[p] - base[b] for b, p in legs]


def _signed_angle(a, b):
    """Signed angle from a to b in (-pi, pi] (3.11)-(3.14)."""
    return math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])


# ------------------------------------------------------------------ families
def _geometry(rng, family):
    """Base joints, platform joints (the platform frame), legs and the YAML of the platform."""
    size = 10.0 ** rng.uniform(-2.0, 2.0)
    base_shape, bxy = _base_triangle(rng, size)
    base = {f"B{k + 1}": bxy[k] for k in range(3)}
    psize = size * (rng.uniform(0.6, 2.5) if family == "wide-platform" else 10.0 ** rng.uniform(-1.3, 0.3))
    if family == "points":
        return size, base, base_shape, *_offset_platform(rng, psize)
    pshape, r1, r3, mu = _platform_triangle(rng, psize)
    verts = _triangle_vertices(r1, r3, mu)
    if rng.uniform() < 0.5:
        wp = str(rng.choice(["centroid", "A", "B", "C"]))
        origin = verts.mean(axis=0) if wp == "centroid" else verts["ABC".index(wp)]
        r2 = float(np.hypot(*(verts[2] - verts[1])))
        yaml_platform = {"triangle": {"r1": _num(r1), "r2": _num(r2), "r3": _num(r3), "mu": _deg(mu),
                                      "working_point": wp}}
        desc = f"platform triangle ({pshape}, working point {wp})"
    else:
        origin = verts.mean(axis=0)
        yaml_platform = None
        desc = f"platform triangle ({pshape}, centred on the working point)"
    plat = {n: verts[k] - origin for k, n in enumerate("ABC")}
    if yaml_platform is None:
        yaml_platform = {"platform": {n: [_num(v[0]), _num(v[1])] for n, v in plat.items()}}
    order = rng.permutation(3)
    legs = [(f"B{k + 1}", "ABC"[order[k]]) for k in range(3)]
    return size, base, base_shape, plat, legs, yaml_platform, desc


def _offset_platform(rng, psize):
    """Explicit platform points whose centre is offset from the working point (family ``points``)."""
    shared = rng.uniform() < 0.5
    if shared:                     # two joints, two legs on the first (Haug-like)
        a = rng.uniform(-math.pi, math.pi)
        pts = np.array([[-0.5, 0.0], [0.5, 0.0]]) * psize @ _rot(a).T
        names = ["A", "B"]
        joints = ["A", "A", "B"] if rng.uniform() < 0.5 else ["A", "B", "B"]
    else:
        pshape, r1, r3, mu = _platform_triangle(rng, psize)
        pts = _triangle_vertices(r1, r3, mu)
        pts = pts - pts.mean(axis=0)
        names = ["A", "B", "C"]
        joints = [names[k] for k in rng.permutation(3)]
    off = rng.uniform(0.3, 2.0) * psize * np.array([math.cos(t := rng.uniform(-math.pi, math.pi)), math.sin(t)])
    plat = {n: pts[k] + off for k, n in enumerate(names)}
    legs = [(f"B{k + 1}", joints[k]) for k in range(3)]
    desc = (f"{len(names)} explicit platform points{' (two legs share A or B)' if shared else ''}, "
            f"their centre {np.hypot(*off) / psize:.2g} platform sizes from the working point")
    return plat, legs, {"platform": {n: [_num(v[0]), _num(v[1])] for n, v in plat.items()}}, desc


def _joint_limits(rng, base, plat, legs, pose):
    """1-4 random passive-joint limits around the angles at the nominal pose: asymmetric, some one-sided."""
    d = _leg_vectors(base, plat, legs, pose)
    normal = _rot(pose[2]) @ np.array([0.0, 1.0])          # N_U (3.9)
    pairs = [(i, at) for i in range(3) for at in ("platform", "base")]
    out = []
    for k in rng.choice(len(pairs), size=int(rng.integers(1, 5)), replace=False):
        i, at = pairs[k]
        ang = _signed_angle(normal if at == "platform" else np.array([0.0, 1.0]), d[i])
        lo, hi = ang - rng.uniform(0.05, 1.6), ang + rng.uniform(0.05, 1.6)
        side = rng.choice(["both", "min", "max"], p=[0.7, 0.15, 0.15])
        lim = {"leg": f"l{i + 1}", "at": at}
        if side != "max" and lo > -math.pi:
            lim["min"] = _deg(lo)
        if side != "min" and hi < math.pi:
            lim["max"] = _deg(hi)
        if "min" in lim and "max" in lim and abs(lo + hi) < 1e-3:
            lim["max"] = _deg(hi + 0.01)                   # asymmetric: min != -max
        if len(lim) > 2:
            out.append(lim)
    return out


def _orientation(rng, phi0):
    """Orientation limits (2.3) around phi0 within [-180, 180] deg; 40% narrow (2-20 deg)."""
    width = math.radians(rng.uniform(2, 20) if rng.uniform() < 0.4 else rng.uniform(20, 270))
    f = rng.uniform(0.1, 0.9)
    lo, hi = phi0 - f * width, phi0 + (1 - f) * width
    shift = max(0.0, -math.pi - lo) - max(0.0, hi - math.pi)
    return [_deg(lo + shift), _deg(hi + shift)], width


def _narrow_strokes(rng, lengths, ranges, arm):
    """The leg ranges scaled about the nominal lengths so that W = L / arm (L the mean stroke,
    casws.problems.orientation_scale) is a random value in [0.1, 0.9] (family ``wide-platform``)."""
    mean = float(np.mean([hi - lo for lo, hi in ranges]))
    k = rng.uniform(0.1, 0.9) * arm / mean
    if k >= 1.0:
        return ranges
    return [(n - k * (n - lo), n + k * (hi - n)) for n, (lo, hi) in zip(lengths, ranges)]


def _num(v) -> float:
    return float(f"{float(v):.12g}")


def _deg(rad) -> str:
    return f"{math.degrees(rad):.10g}deg"


# ------------------------------------------------------------------ one design
def draw(seed: int, index: int, family: str, attempt: int = 0):
    """One candidate design: ``(data, info)``, the model mapping and what was drawn.

    Parameters
    ----------
    seed, index, attempt : int
        The draw comes from ``numpy.random.default_rng([seed, index, attempt])``.
    family : str
        One of :data:`FAMILIES`.
    """
    if family == "singularity":
        return _singular(seed, index, attempt)
    if family.startswith("spatial"):
        import spatial_designs
        return spatial_designs.draw(seed, index, family, attempt)
    if family not in FAMILIES + ("wide-platform",):
        raise ValueError(f"family: must be one of {', '.join(FAMILIES + EXTRA_FAMILIES)}, got {family!r}")
    rng = np.random.default_rng([seed, index, attempt])
    size, base, base_shape, plat, legs, yaml_platform, pdesc = _geometry(rng, family)
    pose = (*(np.mean(list(base.values()), axis=0) + rng.uniform(-0.5, 0.5, 2) * size),
            rng.uniform(-math.pi, math.pi))
    lengths = [float(np.hypot(*d)) for d in _leg_vectors(base, plat, legs, pose)]
    style, ranges = _leg_ranges(rng, lengths)
    if family == "wide-platform":
        ranges = _narrow_strokes(rng, lengths, ranges, max(np.hypot(*v) for v in plat.values()))
    data = {"name": f"rd{seed}-{index:03d}-{family}", "description": "",
            "base": {n: [_num(v[0]), _num(v[1])] for n, v in base.items()}, **yaml_platform,
            "legs": [{"name": f"l{k + 1}", "base": b, "platform": p, "min": _num(lo), "max": _num(hi)}
                     for k, ((b, p), (lo, hi)) in enumerate(zip(legs, ranges))]}
    extra = ""
    if family == "joints":
        data["joint_limits"] = _joint_limits(rng, base, plat, legs, pose)
        extra = f"; {len(data['joint_limits'])} passive-joint limits"
    elif family == "orientation":
        data["orientation"], width = _orientation(rng, pose[2])
        extra = f"; orientation limits {math.degrees(width):.3g} deg wide"
    ratios = [hi / lo for lo, hi in ranges]
    data["description"] = (f"family {family}: random design {index} of scripts/random_designs.py --seed {seed} "
                           f"(attempt {attempt}); base {base_shape}, size {size:.3g}; {pdesc}; leg ranges {style}, "
                           f"max/min {min(ratios):.3g}-{max(ratios):.3g}{extra}.")
    info = {"family": family, "scale": size, "base_shape": base_shape, "leg_style": style,
            "nominal_pose": [float(t) for t in pose], "attempt": attempt}
    return data, info


def _singular(seed, index, attempt):
    """A ``singularity`` design: the base family's draw with a ``singularity`` entry (module docstring)."""
    base = SINGULAR_BASES[index % len(SINGULAR_BASES)]
    data, info = draw(seed, index, base, attempt)
    rng = np.random.default_rng([seed, index, attempt, 23])
    x, y, phi = info["nominal_pose"]
    kappa = model_from_dict(data, source=data["name"]).pose(x, y, phi)["kappa"]
    both = rng.uniform() < 0.5
    frac = 0.0 if (not both and rng.uniform() < 0.25) else rng.uniform(0.05, 0.6)
    entry = {"min": _num(frac * abs(kappa))}
    if not both:
        entry["sign"] = "positive" if kappa >= 0 else "negative"
    data["singularity"] = entry
    data["name"] = f"rd{seed}-{index:03d}-singularity"
    aspect = "both aspects" if both else f"the {entry['sign']} aspect"
    data["description"] = (data["description"].replace(f"family {base}:", "family singularity:", 1).rstrip(".")
                           + f"; kappa.min {entry['min']:.3g} ({aspect}; |kappa| {abs(kappa):.3g} at the nominal pose).")
    return data, {**info, "family": "singularity", "base_family": base, "kappa_nominal": float(kappa),
                  "singularity": entry}


def to_yaml(data: dict) -> str:
    """The model file text of a design mapping (flow style for joints, legs and limits)."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)


def screen(model):
    """Why a design is rejected, or None: empty reach, or an exact-grid area below
    :data:`MIN_AREA_FRACTION` of the legs' reach box (grid of :data:`SCREEN_N` nodes on that box)."""
    try:
        box = default_bbox(model)
    except ValueError as exc:
        return str(exc)
    g = grid_workspace(model, n=SCREEN_N, bbox=box)
    box_area = (box[1] - box[0]) * (box[3] - box[2])
    if g.area < MIN_AREA_FRACTION * box_area:
        return f"grid area {g.area:.3g} below {MIN_AREA_FRACTION:g} of the reach box ({box_area:.3g})"
    return None


def _phi_domain(model):
    lo, hi = model.orientation or (-math.pi, math.pi)
    return max(lo, -math.pi), min(hi, math.pi)


def _fit(centre, width, lo=-math.pi, hi=math.pi):
    """[centre - width/2, centre + width/2] shifted into [lo, hi] (clipped when wider)."""
    a, b = centre - width / 2, centre + width / 2
    shift = max(0.0, lo - a) - max(0.0, b - hi)
    return max(lo, a + shift), min(hi, b + shift)


def class_spec(model, rng, bbox):
    """A random class specification: constant PHI, inclusive and total ranges (radians).

    The orientations at 5 degree steps whose constant-orientation workspace has members on a
    :data:`CLASS_N`-node grid of ``bbox`` are the candidate centres; PHI is one of them moved by up
    to 2.5 degrees, each range is centred on one (up to 2.5 degrees off) with a width of 5-60
    degrees; the total range is drawn again (up to 6 times) until its coarse grid has members.
    """
    xs, ys = np.linspace(bbox[0], bbox[1], CLASS_N), np.linspace(bbox[2], bbox[3], CLASS_N)
    X, Y = np.meshgrid(xs, ys)
    lo, hi = _phi_domain(model)
    phis = np.arange(lo, hi + 1e-12, math.radians(5.0))
    counts = [int(class_membership(model, X, Y, "constant", float(p)).sum()) for p in phis]
    good = [float(p) for p, c in zip(phis, counts) if c > 0] or [float(phis[int(np.argmax(counts))])]

    def centre():
        return min(hi, max(lo, float(rng.choice(good)) + math.radians(rng.uniform(-2.5, 2.5))))

    def members(workspace, phi=None, rng_=None):
        return int(class_membership(model, X, Y, workspace, phi, rng_).sum())

    phi = centre()
    if members("constant", phi) == 0:
        phi = float(rng.choice(good))
    inclusive = _fit(centre(), math.radians(rng.uniform(5, 60)))
    for _ in range(6):
        total = _fit(centre(), math.radians(rng.uniform(5, 60)))
        if members("total", rng_=total) > 0:
            break
    return {"phi": phi, "inclusive": list(inclusive), "total": list(total),
            "coarse_members": {"constant": members("constant", phi), "inclusive": members("inclusive", rng_=inclusive),
                               "total": members("total", rng_=total)}}


def keep_design(seed: int, index: int, family: str, progress=None):
    """The first acceptable draw of design ``index``: ``(text, model, info)``.

    Raises
    ------
    GenerationError
        After :data:`MAX_ATTEMPTS` rejected draws, with the last reason.
    """
    reason = None
    for attempt in range(MAX_ATTEMPTS):
        data, info = draw(seed, index, family, attempt)
        text = to_yaml(data)
        try:
            model = model_from_dict(yaml.safe_load(text), source=data["name"])
        except ModelError as exc:          # a generator bug: say so instead of skipping silently
            raise GenerationError(f"design {index} ({family}), attempt {attempt}: invalid model: {exc}") from None
        reason = _screen(model, info)
        if reason is None:
            return text, model, info
        if progress:
            progress(f"design {index} ({family}) attempt {attempt} rejected: {reason}")
    raise GenerationError(f"design {index} ({family}): no acceptable draw in {MAX_ATTEMPTS} attempts "
                          f"(last: {reason})")


def _screen(model, info):
    if info["family"].startswith("spatial"):
        import spatial_designs
        return spatial_designs.screen(model, info)
    return screen(model)


# ------------------------------------------------------------------ the set
def _entry(model, path: Path, info: dict, rng) -> dict:
    """The manifest entry of a kept design: its summary grid and class specification (a spatial
    design: its planes, and the slice's members on the screening grid as its grid)."""
    if info["family"].startswith("spatial"):
        frac = info["planes"][0]["area_fraction"]
        return {"name": model.name, "file": path.name, **info, "classes": None,
                "grid": {"n": 64, "area": frac, "components": 0, "voids": 0}}
    g = grid_workspace(model, n=SUMMARY_N, bbox="tight")
    return {"name": model.name, "file": path.name, **info,
            "grid": {"n": SUMMARY_N, "area": g.area, "components": g.n_components, "voids": g.n_voids,
                     "bbox": list(g.bbox)},
            "classes": class_spec(model, rng, g.bbox)}


def generate(seed: int, n: int, out, with_cuik: bool = True, progress=None, pick=None, families=FAMILIES) -> dict:
    """Draw ``n`` designs (``families`` in turn), write them and ``designs.json`` into ``out``.

    ``pick``: only the designs of these indices (each is the same as in the whole set).

    Returns
    -------
    dict
        The manifest (schema :data:`SCHEMA`).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    entries = []
    for i in range(n):
        if pick is not None and i not in pick:
            continue
        family = families[i % len(families)]
        text, model, info = keep_design(seed, i, family)
        path = out / f"{model.name}.yaml"
        path.write_text(text)
        entries.append(_entry(model, path, info, np.random.default_rng([seed, i, info["attempt"], 1])))
        if progress:
            g = entries[-1]["grid"]
            total = n if pick is None else len(pick)
            progress(f"[{len(entries)}/{total}] {model.name}: attempt {info['attempt']}, grid area {g['area']:.4g}, "
                     f"{g['components']} components, {g['voids']} voids")
    if with_cuik:
        path = out / "cuik-planar-parallel.yaml"
        path.write_text(CUIK_TEXT)
        model = model_from_dict(yaml.safe_load(CUIK_TEXT), source=str(path))
        info = {"family": "cuik", "scale": 2.0, "base_shape": "collinear", "leg_style": "mixed",
                "nominal_pose": None, "attempt": 0}
        entries.append(_entry(model, path, info, np.random.default_rng([seed, n, 0, 2])))
    manifest = {"schema": SCHEMA, "seed": seed, "n": n, "with_cuik": with_cuik,
                "pick": None if pick is None else sorted(pick),
                "generator": "scripts/random_designs.py", "families": list(families),
                "seconds": time.perf_counter() - t0, "designs": entries}
    (out / "designs.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def summary(manifest: dict) -> str:
    """Per family: designs, re-draws, and how many have several components or voids (grid, n = 200)."""
    lines = [f"{len(manifest['designs'])} designs (seed {manifest['seed']}), grid n = {SUMMARY_N}, "
             f"{manifest['seconds']:.0f} s:"]
    order = FAMILIES + EXTRA_FAMILIES
    for fam in sorted({e["family"] for e in manifest["designs"]}, key=lambda f: order.index(f) if f in order else len(order)):
        es = [e for e in manifest["designs"] if e["family"] == fam]
        lines.append(f"  {fam:12s} {len(es):4d} designs, {sum(e['attempt'] for e in es):4d} re-draws, "
                     f"{sum(e['grid']['components'] > 1 for e in es):3d} with several components, "
                     f"{sum(e['grid']['voids'] > 0 for e in es):3d} with voids, "
                     f"{sum((e['classes'] or {}).get('coarse_members', {}).get('total', 1) == 0 for e in es):3d} "
                     "with an empty coarse total class")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/random_designs.py", description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, required=True, help="seed of numpy's Generator")
    ap.add_argument("--n", type=int, required=True, help="number of random designs (families in turn)")
    ap.add_argument("--out", required=True, help="directory for the YAML files and designs.json")
    ap.add_argument("--with-cuik", dest="cuik", action="store_true", default=True,
                    help="add CuikSuite's PlanarParallel example (default)")
    ap.add_argument("--no-cuik", dest="cuik", action="store_false", help="leave the CuikSuite example out")
    ap.add_argument("--pick", type=int, nargs="+", metavar="I",
                    help="write only the designs of these indices (the same as in the whole set)")
    ap.add_argument("--families", nargs="+", default=list(FAMILIES), choices=FAMILIES + EXTRA_FAMILIES,
                    metavar="F", help="families taken in turn (default: " + " ".join(FAMILIES) + "; also "
                    + " ".join(EXTRA_FAMILIES) + ")")
    ap.add_argument("--quiet", action="store_true", help="no progress lines (the summary is still printed)")
    args = ap.parse_args(argv)
    if args.n < 0 or args.seed < 0:
        print("random_designs: error: --n and --seed must be non-negative", file=sys.stderr)
        return 2

    def progress(msg):
        print(msg, file=sys.stderr, flush=True)

    try:
        manifest = generate(args.seed, args.n, args.out, args.cuik, None if args.quiet else progress,
                            None if args.pick is None else set(args.pick), tuple(args.families))
    except GenerationError as exc:
        print(f"random_designs: error: {exc}", file=sys.stderr)
        return 1
    print(summary(manifest), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
