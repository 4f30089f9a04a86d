"""The exact gradient of a traced workspace's area with respect to design parameters.

Every boundary point of a trace is the solution of an NLP whose constraints
are the model's margins g_k(u, phi; theta) >= 0 (u = (x, y)), and casws's
model graphs take the design parameters theta as an input
(:class:`casws.design.Design`), so their derivatives are exact.  When theta
moves, the boundary moves along its outward normal n at a speed s(theta), and

    dA/dtheta = integral of s over every boundary loop,

outer loops and voids alike, with n pointing out of the workspace (into a
void on a void's boundary): that is the speed integrated along every outer
loop minus along every void, the void's speed measured out of the void.

**The speed** at a boundary point with active constraints S.  The boundary
point is a KKT point of the ray problem in the direction of n, maximize
n . u subject to g >= 0, over (u, phi) for the classes where phi is free:

    n + sum_k lambda_k grad_u g_k = 0,    sum_k lambda_k dg_k/dphi = 0.

By the envelope theorem its optimal value moves at
ds = sum_k lambda_k dg_k/dtheta (the derivative of the Lagrangian in theta).

* One active constraint g: lambda = 1 / |grad_u g| and n = -grad_u g / |grad_u g|,
  so s = (dg/dtheta) / |grad_u g|, with phi at its optimum (dg/dphi = 0) in the
  maximal and inclusive classes, phi fixed in the constant one.
* Two active constraints, phi free (a bifurcation path of the maximal
  workspace, 3.3): the path's tangent in (x, y, phi) is
  t = grad g_1 x grad g_2; n is normal to its projection (t_x, t_y), oriented
  out of the traced polygon, and lambda solves J^T lambda = -(n, 0) with
  J = [grad g_1; grad g_2] (3 equations, consistent since (n, 0) is normal to t).
  Then s = lambda . dg/dtheta.  The same formula with one constraint gives the
  first case.
* A corner (as many active constraints as the coordinates: a bifurcation
  point) has no normal; it moves, but a point has no length: it contributes
  nothing.  Each segment next to it takes the speed of its own arc (below).
* Total and dextrous classes: a point belongs when the worst orientation of
  the range satisfies every constraint, min over phi of g_k >= 0.  By
  Danskin's theorem the derivatives of that minimum in u and theta are those
  of g_k at the worst phi, which every boundary point of these classes
  records, so the first case holds there with phi fixed at the worst phi.
  Where the worst phi jumps (two minima), the boundary has a corner.
* Inclusive: the maximal workspace of the model whose orientation limits are
  those of the model intersected with the class's range, so ``phi.min`` and
  ``phi.max`` are max(MIN, model's phi.min) and min(MAX, model's phi.max).

**The quadrature.**  Along every segment of a loop's chord polygon between
points a and b, the arc's active set is the constraints active at both ends
(a corner's segments take the set of the arc they lie on).  The speeds at a
and b for that set are averaged (trapezoid rule) over the arc length, which
is the chord length corrected by the angle alpha between the exact normals
at a and b: c (alpha / 2) / sin(alpha / 2), exact for a circular arc.  (The
chord length alone, the derivative of the polygon's own area, is low by a
relative alpha^2 / 24 plus the trapezoid's error.)  A segment whose ends
share no active constraint (a P-I point, or a bifurcation point the trace did
not insert) takes each end's own set for its half; such segments are counted
in the statistics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from .fastcall import FastCall

__all__ = ["SUPPORTED", "GradientError", "AreaGradient", "area_gradient"]

#: The workspace classes whose area gradient is supported (module docstring).
SUPPORTED = ("maximal", "constant", "inclusive", "total", "dextrous")
#: Largest angle between the end normals of a segment on one smooth arc (radians).
KINK = 1.0
#: Scaled margin (length / L, radians) below which a constraint counts as active at a point.
ACTIVE_TOL = 1e-6
#: A jump of the worst orientation (radians) between the ends of a segment of one active set that
#: marks a corner between two minima (total, dextrous), not one arc.
PHI_JUMP = 0.1
#: Relative size of |t_xy| below which a bifurcation path is vertical in phi (no normal).
_FLAT = 1e-9


class GradientError(ValueError):
    """The gradient cannot be computed from this result (class, completeness, model)."""


@dataclass
class AreaGradient:
    """The area gradient of one traced workspace.

    Attributes
    ----------
    gradient : dict
        dA/dkey for every design parameter, in the model's units (radians for angles).
    keys : tuple of str
    stats : dict
        Segments: ``segments`` (of non-zero length), ``simpson`` (3-point rule),
        ``trapezoid`` (the midpoint could not be put on the arc), ``unmatched`` (ends sharing
        no active constraint: half a chord per end), ``corner_segments`` (both ends one
        corner), ``kinked`` (end normals more than :data:`KINK` apart: chord length used);
        ends: ``no_speed`` (a corner or a vertical bifurcation path, unmatched segments only),
        ``outward_mismatch`` (a single constraint's normal -grad g points into the polygon);
        ``open_loops`` (skipped, with ``allow_incomplete``).
    by_constraint : dict
        dA/dkey split by the arc's active set (``"l1.max"``, ``"l1.max+l2.min"``).
    """

    gradient: dict
    keys: tuple
    stats: dict = field(default_factory=dict)
    by_constraint: dict = field(default_factory=dict)

    @property
    def vector(self) -> np.ndarray:
        return np.array([self.gradient[k] for k in self.keys])


def _design_of(params):
    from .design import Design
    if isinstance(params, Design):
        return params
    design = getattr(params, "parameters", None)
    if isinstance(design, Design):
        return design
    raise TypeError("area_gradient needs a casws.design.Design (or a model with declared design parameters), "
                    f"got {type(params).__name__}")


# ------------------------------------------------------------------ the class's margins
@dataclass(frozen=True, eq=False)
class _Class:
    """The margins of a workspace class as one CasADi Function of (u, w, theta).

    ``mode``: ``free`` (phi is a coordinate of the configuration: maximal, inclusive),
    ``worst`` (phi at the worst orientation of ``window``: total; ``window`` None for the
    whole circle, dextrous), ``fixed`` (constant, or a model without phi).
    """

    names: tuple
    scale: np.ndarray
    F: ca.Function     # (u, w, theta) -> m, m_u, m_w, m_theta, m_wu, m_ww (dense)
    mode: str
    window: tuple | None
    nw: int
    nt: int
    _maps: dict = field(default_factory=dict)

    @property
    def dof(self) -> int:
        return 3 if self.mode == "free" else 2

    def batch(self, U, PHI, theta) -> "_Batch":
        """Margins and derivatives at configurations (U (m, 2), PHI (m,))."""
        U = np.asarray(U, float).reshape(-1, 2)
        m = len(U)
        f = self._maps.get(m)
        if f is None:
            f = self._maps[m] = FastCall(self.F.map(m))
        W = np.asarray(PHI, float).reshape(1, m) if self.nw else np.zeros((0, m))
        out = f(U.T, W, np.repeat(np.asarray(theta, float).reshape(-1, 1), m, axis=1))
        nc = len(self.names)

        def arr(v, k):                  # (nc, k*m) column-major -> (m, nc, k)
            return v.reshape((nc, k, m), order="F").transpose(2, 0, 1)
        return _Batch(U, np.asarray(PHI, float).reshape(-1) if self.nw else np.full(m, np.nan),
                      arr(out[0], 1)[..., 0], arr(out[1], 2), arr(out[2], 1)[..., 0], arr(out[3], self.nt),
                      arr(out[4], 2), arr(out[5], 1)[..., 0])


@dataclass
class _Batch:
    """The class's margins g and their derivatives at m configurations."""

    U: np.ndarray        # (m, 2)
    PHI: np.ndarray      # (m,), NaN without phi
    g: np.ndarray        # (m, nc)
    gu: np.ndarray       # (m, nc, 2)
    gw: np.ndarray       # (m, nc)     dg/dphi
    gt: np.ndarray       # (m, nc, nt) dg/dtheta
    gwu: np.ndarray      # (m, nc, 2)  d2g/dphi du
    gww: np.ndarray      # (m, nc)     d2g/dphi2


@lru_cache(maxsize=16)
def _class(design, workspace, phi_range) -> _Class:
    model = design.model
    u, w = model.symbols()
    th = ca.SX.sym("theta", design.n)
    m = model.margin_expr(u, w, th)
    names = list(model.constraint_names)
    units = list(model.constraint_units)
    if workspace == "inclusive" and model.has_w:
        lo, hi = phi_range
        if model.orientation is not None:              # the model's phi rows replaced by the class's
            geo = model.geometry(th)
            m, names, units = m[:len(names) - 2], names[:-2], units[:-2]
            lo, hi = ca.fmax(lo, geo.orientation[0]), ca.fmin(hi, geo.orientation[1])
        m = ca.vertcat(m, w[0] - lo, hi - w[0])         # (2.3) with the class's limits
        names, units = names + ["phi.min", "phi.max"], units + ["angle", "angle"]
    if not model.has_w or workspace == "constant":
        mode = "fixed"
    elif workspace in ("total", "dextrous"):
        mode = "worst"
    else:
        mode = "free"
    nc = m.numel()
    mw = ca.jacobian(m, w) if model.has_w else ca.SX.zeros(nc, 1)
    mww = ca.jacobian(mw, w) if model.has_w else ca.SX.zeros(nc, 1)
    outs = [m, ca.jacobian(m, u), mw, ca.jacobian(m, th), ca.jacobian(mw, u), mww]
    F = ca.Function("class_margin_derivatives", [u, w, th], [ca.densify(o) for o in outs],
                    ["u", "w", "theta"], ["m", "m_u", "m_w", "m_theta", "m_wu", "m_ww"])
    scale = np.array([model.length_scale if un == "length" else 1.0 for un in units])
    return _Class(tuple(names), scale, F, mode, None if workspace == "dextrous" else phi_range, model.nw, design.n)


# ------------------------------------------------------------------ speeds
@dataclass
class _Ends:
    """Points of arcs: per entry a configuration index into a batch and the arc's one or two
    active constraints (``s2 = -1`` for one)."""

    pt: np.ndarray
    s1: np.ndarray
    s2: np.ndarray

    def rows(self, B: _Batch, name):
        """The values of ``name`` (a _Batch field) of the first and second constraint."""
        a = getattr(B, name)
        two = self.s2 >= 0
        return a[self.pt, self.s1], np.where(two.reshape((-1,) + (1,) * (a.ndim - 2)),
                                             a[self.pt, np.maximum(self.s2, 0)], 0)


def _speeds(B: _Batch, E: _Ends):
    """Speeds ds/dtheta (m, nt), unit normals (m, 2), ``intrinsic`` (normal outward by construction)
    and ``ok`` (m,) at the points E of their arcs (module docstring).

    One constraint: n = -grad_u g / |grad_u g|, s = (dg/dtheta) / |grad_u g|.  Two (phi free): n
    normal to the projected path t = grad g_1 x grad g_2 (its sign fixed later by the polygon,
    :func:`_orient`), lambda from the normal equations of J^T lambda = -(n, 0), s = lambda . dg/dtheta.
    """
    (a, b), (a3, b3), (ta, tb) = E.rows(B, "gu"), E.rows(B, "gw"), E.rows(B, "gt")
    two = E.s2 >= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        ng = np.hypot(a[:, 0], a[:, 1])
        n1 = -a / ng[:, None]
        s1 = ta / ng[:, None]
        tx, ty = a[:, 1] * b3 - a3 * b[:, 1], a3 * b[:, 0] - a[:, 0] * b3
        nt = np.hypot(tx, ty)
        p11 = (a * a).sum(1) + a3 * a3
        p22 = (b * b).sum(1) + b3 * b3
        p12 = (a * b).sum(1) + a3 * b3
        n2 = np.column_stack([ty, -tx]) / nt[:, None]
        r1, r2 = -(a * n2).sum(1), -(b * n2).sum(1)
        det = p11 * p22 - p12 * p12
        lam1, lam2 = (p22 * r1 - p12 * r2) / det, (p11 * r2 - p12 * r1) / det
        s2 = lam1[:, None] * ta + lam2[:, None] * tb
    ok = np.where(two, nt > _FLAT * np.sqrt(p11 * p22), ng > 0)
    speed = np.where(two[:, None], s2, s1)
    normal = np.where(two[:, None], n2, n1)
    ok &= np.isfinite(speed).all(1) & np.isfinite(normal).all(1)
    return np.where(ok[:, None], speed, 0.0), np.where(ok[:, None], normal, 0.0), ~two, ok


def _orient(speed, normal, intrinsic, ok, nu, stats):
    """Normals pointing out of the polygon (segment normals ``nu``): a bifurcation path's normal
    (and its speed) is flipped; a single constraint's, outward by construction, is counted
    when it disagrees (the trace and the margins then disagree)."""
    inward = ok & ((normal * nu).sum(1) < 0)
    stats["outward_mismatch"] += int((inward & intrinsic).sum())
    flip = np.where(inward & ~intrinsic, -1.0, 1.0)
    return speed * flip[:, None], normal * flip[:, None]


def _gauss_newton_phi(C: _Class, U, phi, E: _Ends, theta):
    """The orientations where the arcs' constraints are active at the fixed points U, from
    ``phi`` (Gauss-Newton on phi), and whether each converged."""
    phi = np.array(phi, float)
    done = np.zeros(len(U), bool)
    rows = _Ends(np.arange(len(U)), E.s1, E.s2)
    for _ in range(30):
        live = np.flatnonzero(~done)
        if len(live) == 0:
            break
        B = C.batch(U[live], phi[live], theta)
        sub = _Ends(np.arange(len(live)), rows.s1[live], rows.s2[live])
        (g1, g2), (p1, p2) = sub.rows(B, "g"), sub.rows(B, "gw")
        sc1, sc2 = C.scale[sub.s1], C.scale[np.maximum(sub.s2, 0)]
        r1, r2, q1, q2 = g1 / sc1, g2 / sc2, p1 / sc1, p2 / sc2
        conv = np.maximum(np.abs(r1), np.abs(r2)) <= ACTIVE_TOL
        done[live[conv]] = True
        den = q1 * q1 + q2 * q2
        step = np.where(den > 0, (r1 * q1 + r2 * q2) / np.where(den > 0, den, 1.0), np.nan)
        phi[live[~conv]] -= step[~conv]
        bad = ~np.isfinite(phi)
        if bad.any():
            done[bad] = False
            phi[bad] = 0.0
            break
    return phi, done


def _project(C: _Class, U0, NU, PHI0, E: _Ends, free_phi, reach, theta):
    """The points of the arcs on the lines U0 + t NU (|t| <= reach), by Newton on (t, phi):
    ``(batch at the solutions, ok)``.

    Equations: the arc's constraints g_1 (= 0) and, where phi is an unknown (``free_phi``),
    g_2 (two constraints) or dg_1/dphi (one: the optimum of the maximal class, the worst
    orientation of total and dextrous).
    """
    m = len(U0)
    t, ph = np.zeros(m), (np.array(PHI0, float) if C.nw else np.zeros(m))
    done, ok = np.zeros(m, bool), np.zeros(m, bool)
    for _ in range(25):
        live = np.flatnonzero(~done)
        if len(live) == 0:
            break
        B = C.batch(U0[live] + t[live, None] * NU[live], ph[live], theta)
        sub = _Ends(np.arange(len(live)), E.s1[live], E.s2[live])
        nu = NU[live]
        (g1, g2), (gu1, gu2), (gw1, gw2) = sub.rows(B, "g"), sub.rows(B, "gu"), sub.rows(B, "gw")
        gwu1, gww1 = B.gwu[sub.pt, sub.s1], B.gww[sub.pt, sub.s1]
        sc1, sc2 = C.scale[sub.s1], C.scale[np.maximum(sub.s2, 0)]
        two = sub.s2 >= 0
        r1 = g1 / sc1
        j11, j12 = (gu1 * nu).sum(1) / sc1, gw1 / sc1
        r2 = np.where(two, g2 / sc2, gw1 / sc1)
        j21 = np.where(two, (gu2 * nu).sum(1) / sc2, (gwu1 * nu).sum(1) / sc1)
        j22 = np.where(two, gw2 / sc2, gww1 / sc1)
        fp = free_phi[live]
        res = np.where(fp, np.maximum(np.abs(r1), np.abs(r2)), np.abs(r1))
        conv = res <= 1e-3 * ACTIVE_TOL
        ok[live[conv]] = np.abs(t[live[conv]]) <= reach[live[conv]]
        done[live[conv]] = True
        det = j11 * j22 - j12 * j21
        solve2 = fp & (np.abs(det) > 1e-12 * (np.abs(j11 * j22) + np.abs(j12 * j21) + 1e-300))
        with np.errstate(divide="ignore", invalid="ignore"):
            dt2 = (-r1 * j22 + r2 * j12) / det
            dp2 = (-r2 * j11 + r1 * j21) / det
            dt1 = -r1 / j11                            # phi fixed (or a singular phi equation)
        dt = np.where(solve2, dt2, dt1)
        dp = np.where(solve2, dp2, 0.0)
        idx = live[~conv]
        t[idx] += dt[~conv]
        ph[idx] += dp[~conv]
        lost = ~np.isfinite(t) | (~np.isfinite(ph) if C.nw else False) | (np.abs(t) > 2 * reach)
        if C.mode == "worst" and C.window is not None:
            lost |= (ph < C.window[0] - 1e-9) | (ph > C.window[1] + 1e-9)
        done |= lost
        t[lost] = 0.0
    U = U0 + t[:, None] * NU
    return C.batch(U, ph, theta), ok


# ------------------------------------------------------------------ quadrature
def _arcs(chord, na, nb):
    """Arc lengths of segments from their chords and the unit normals at their ends (exact for
    circular arcs), NaN where the normals are more than :data:`KINK` apart (no smooth arc)."""
    alpha = np.arctan2(np.abs(na[:, 0] * nb[:, 1] - na[:, 1] * nb[:, 0]), (na * nb).sum(1))
    half = 0.5 * alpha
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(half < 1e-8, 1.0, half / np.sin(half))
    return np.where(alpha <= KINK, chord * ratio, np.nan)


def _phi_unknown(C: _Class, pa, pb):
    """Per segment, whether phi is an unknown of its arc's points (with its equation, see
    :func:`_project`); False: phi fixed (constant class, or the worst orientation of a total
    class at an end of the range at both ends of the segment)."""
    if C.mode == "fixed":
        return np.zeros(len(pa), bool)
    if C.mode == "worst" and C.window is not None:
        lo, hi = C.window
        at_end = [np.minimum(np.abs(p - lo), np.abs(p - hi)) <= 1e-7 for p in (pa, pb)]
        return ~(at_end[0] & at_end[1])
    return np.ones(len(pa), bool)


def _arc_segments(C: _Class, B0, seg, S1, S2, xy, theta, stats):
    """Contributions (m, nt) of the segments ``seg`` on the arcs (S1, S2) and whether each was
    computed (False: no end has a speed there).

    Both ends are put on the arc (a P-I point's other path: :func:`_gauss_newton_phi`), the
    chord's midpoint is projected onto it (:func:`_project`), and the speeds at the three
    points are integrated by the 3-point rule over the arc lengths of the two halves
    (:func:`_arcs`); the trapezoid rule where the midpoint fails, half a chord per end where
    only one end has a speed.
    """
    n, m = len(xy), len(seg)
    a, b = seg, (seg + 1) % n
    d = xy[b] - xy[a]
    chord = np.hypot(d[:, 0], d[:, 1])
    nu = np.column_stack([d[:, 1], -d[:, 0]]) / chord[:, None]   # out of the region, on the left of travel
    E = _Ends(np.concatenate([a, b]), np.concatenate([S1, S1]), np.concatenate([S2, S2]))
    phi_e = B0.PHI[E.pt].copy()
    if C.mode == "free":
        (g1, g2) = E.rows(B0, "g")
        off = np.maximum(np.abs(g1) / C.scale[E.s1], np.abs(g2) / C.scale[np.maximum(E.s2, 0)]) > ACTIVE_TOL
        fix = np.flatnonzero(off)
        if len(fix):
            hint = B0.PHI[np.concatenate([b, a])][fix]
            phi_e[fix], conv = _gauss_newton_phi(C, xy[E.pt[fix]], hint, _Ends(fix, E.s1[fix], E.s2[fix]), theta)
            phi_e[fix[~conv]] = np.nan
    Be = C.batch(xy[E.pt], np.nan_to_num(phi_e), theta)
    sp, nr, intr, ok = _speeds(Be, _Ends(np.arange(2 * m), E.s1, E.s2))
    ok &= np.isfinite(phi_e) | (C.nw == 0)
    nu2 = np.concatenate([nu, nu])
    sp, nr = _orient(sp, nr, intr, ok, nu2, stats)
    sa, sb, na, nb, oka, okb = sp[:m], sp[m:], nr[:m], nr[m:], ok[:m], ok[m:]
    pa, pb = Be.PHI[:m], Be.PHI[m:]
    both = oka & okb
    out = np.zeros((m, C.nt))
    # midpoints
    mid = np.flatnonzero(both)
    simpson = np.zeros(m, bool)
    if len(mid):
        dphi = pb[mid] - pa[mid] if C.nw else np.zeros(len(mid))
        if C.window is None and C.nw:                   # the shorter way round the circle
            dphi = (dphi + np.pi) % (2 * np.pi) - np.pi
        phi0 = pa[mid] + 0.5 * dphi
        Em = _Ends(np.arange(len(mid)), S1[mid], S2[mid])
        Bm, okm = _project(C, 0.5 * (xy[a[mid]] + xy[b[mid]]), nu[mid], phi0, Em,
                           _phi_unknown(C, pa[mid], pb[mid]), 0.5 * chord[mid], theta)
        sm, nm, intm, okm2 = _speeds(Bm, Em)
        okm &= okm2
        sm, nm = _orient(sm, nm, intm, okm, nu[mid], stats)
        la = _arcs(np.hypot(*(Bm.U - xy[a[mid]]).T), na[mid], nm)
        lb = _arcs(np.hypot(*(xy[b[mid]] - Bm.U).T), nm, nb[mid])
        good = okm & np.isfinite(la) & np.isfinite(lb) & (la > 0) & (lb > 0)
        L = la + lb
        with np.errstate(divide="ignore", invalid="ignore"):
            w_a, w_m, w_b = (L / 6) * (2 - lb / la), (L / 6) * (L * L / (la * lb)), (L / 6) * (2 - la / lb)
        val = w_a[:, None] * sa[mid] + w_m[:, None] * sm + w_b[:, None] * sb[mid]
        out[mid[good]] = val[good]
        simpson[mid[good]] = True
    stats["simpson"] += int(simpson.sum())
    trap = both & ~simpson
    stats["trapezoid"] += int(trap.sum())
    arc = _arcs(chord, na, nb)
    stats["kinked"] += int((trap & ~np.isfinite(arc)).sum())
    arc = np.where(np.isfinite(arc), arc, chord)
    out[trap] = 0.5 * arc[trap, None] * (sa[trap] + sb[trap])
    one = oka ^ okb
    out[one] = 0.5 * chord[one, None] * np.where(oka[one, None], sa[one], sb[one])
    return out, oka | okb


def _distinct(xy, points, rel=1e-9):
    """The loop without points within ``rel`` of its extent of the point kept before them (a
    ray trace can give one boundary point several times): their segments have no direction."""
    tol = rel * max(float(np.ptp(xy, axis=0).max()), 1e-300)
    keep = [0]
    for k in range(1, len(xy)):
        if math.hypot(*(xy[k] - xy[keep[-1]])) > tol:
            keep.append(k)
    while len(keep) > 1 and math.hypot(*(xy[keep[-1]] - xy[keep[0]])) <= tol:
        keep.pop()
    return xy[keep], [points[k] for k in keep]


def _corner_segment(C: _Class, B0, k, j, Sk, Sj, xy, stats):
    """A segment k -> j across a corner that no point marks: its ends lie on different arcs (active
    sets Sk, Sj; or one set whose worst orientation jumps, :data:`PHI_JUMP`).  The corner is
    where the tangents at the ends meet, and each piece takes the speed of its end; without a
    meeting point ahead of both ends, half the chord each (both second order in the chord,
    against first order for half chords at a corner)."""
    d = xy[j] - xy[k]
    chord = float(math.hypot(*d))
    nu = np.array([[d[1], -d[0]]]) / chord
    res = []
    for i, S in ((k, Sk), (j, Sj)):
        if not 0 < len(S) < C.dof:
            res.append(None)
            continue
        E = _Ends(np.array([i]), np.array([S[0]]), np.array([S[1] if len(S) > 1 else -1]))
        sp, nr, intr, ok = _speeds(B0, E)
        sp, nr = _orient(sp, nr, intr, ok, nu, stats)
        res.append((sp[0], nr[0]) if ok[0] else None)
    if res[0] is None or res[1] is None:
        stats["no_speed"] += (res[0] is None) + (res[1] is None)
        return 0.5 * chord * sum(r[0] for r in res if r is not None) if any(res) else np.zeros(C.nt)
    (sa, na), (sb, nb) = res
    det = na[0] * nb[1] - na[1] * nb[0]            # the tangent lines n_a.(c - a) = 0, n_b.(c - b) = 0
    if abs(det) > 1e-6:
        c = xy[k] + np.linalg.solve(np.array([na, nb]), np.array([0.0, float(nb @ d)]))
        t = float((c - xy[k]) @ d) / chord ** 2        # where the corner is along the chord
        if -0.25 <= t <= 1.25 and abs(float((c - xy[k]) @ nu[0])) <= chord:
            # a corner just beyond an end: that end is the corner (the trace put it there)
            la = float(math.hypot(*(c - xy[k]))) if 0 < t < 1 else (chord if t >= 1 else 0.0)
            lb = float(math.hypot(*(xy[j] - c))) if 0 < t < 1 else (chord if t <= 0 else 0.0)
            stats["corners"] += 1
            return la * sa + lb * sb
    stats["unmatched"] += 1
    return 0.5 * chord * (sa + sb)


def _jumps(C: _Class, B0):
    """Segments of one active set whose worst orientation (total, dextrous) jumps by more than
    :data:`PHI_JUMP` between the ends: a corner between two minima, not one arc."""
    if C.mode != "worst":
        return np.zeros(len(B0.PHI), bool)
    dphi = np.roll(B0.PHI, -1) - B0.PHI
    if C.window is None:
        dphi = (dphi + np.pi) % (2 * np.pi) - np.pi
    return np.abs(dphi) > PHI_JUMP


def _loop_gradient(C: _Class, lp, index, theta, stats, by):
    """dA/dtheta contributed by one closed loop (module docstring, the quadrature)."""
    xy, points = _distinct(lp.xy, lp.points)
    n = len(xy)
    if n < 3:
        return np.zeros(C.nt)
    B0 = C.batch(xy, [p.phi if C.nw else np.nan for p in points], theta)
    # The recorded active sets, with every constraint whose margin is zero at the point: a corner
    # where more constraints meet than its label names (Haug's design at (1, 1)) then gives each of
    # its segments the arc it lies on.
    zero = np.abs(B0.g) / C.scale <= ACTIVE_TOL
    active = [tuple(sorted({index[a] for a in p.active} | set(np.flatnonzero(zero[k]).tolist())))
              for k, p in enumerate(points)]
    chord = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)
    commons = [tuple(sorted(set(active[k]) & set(active[(k + 1) % n]))) for k in range(n)]
    jump = _jumps(C, B0)
    seg = np.array([k for k in range(n) if chord[k] > 0 and 0 < len(commons[k]) < C.dof and not jump[k]], int)
    stats["segments"] += int((chord > 0).sum())
    parts = np.zeros((n, C.nt))
    # Two points of one corner (a bifurcation point located twice, 1e-8 apart): no arc between them.
    done = np.array([len(c) >= C.dof for c in commons])
    stats["corner_segments"] += int((done & (chord > 0)).sum())
    label = [commons[k] if 0 < len(commons[k]) < C.dof else "(corner)" for k in range(n)]
    if len(seg):
        S1 = np.array([commons[k][0] for k in seg])
        S2 = np.array([commons[k][1] if len(commons[k]) > 1 else -1 for k in seg])
        val, okk = _arc_segments(C, B0, seg, S1, S2, xy, theta, stats)
        parts[seg[okk]], done[seg[okk]] = val[okk], True
    for k in np.flatnonzero((chord > 0) & ~done):      # a corner between the ends, or no arc found
        j = (k + 1) % n
        # one active set on both sides of a jump of its worst orientation; else each end's own
        Sk, Sj = (commons[k], commons[k]) if 0 < len(commons[k]) < C.dof else (active[k], active[j])
        parts[k] = _corner_segment(C, B0, k, j, Sk, Sj, xy, stats)
        label[k] = "(corner)"
    for k in range(n):
        if chord[k] > 0:
            by[label[k]] = by.get(label[k], np.zeros(C.nt)) + parts[k]
    return parts.sum(axis=0)


def area_gradient(ws, params, allow_incomplete=False) -> AreaGradient:
    """dA/dtheta of a traced workspace (module docstring).

    Parameters
    ----------
    ws : casws.result.Workspace
        A traced result of the design's model (``ws.model`` is its name).
    params : casws.design.Design
        The design parameters (or a model with declared parameters).
    allow_incomplete : bool
        Compute it for an incomplete result too (its missing parts are missing from
        the integral); by default that is an error.

    Returns
    -------
    AreaGradient

    Raises
    ------
    GradientError
        An unsupported class, an incomplete result, an open loop, a result of another model,
        or points without an orientation where the class needs one.
    """
    design = _design_of(params)
    model = design.model
    if ws.workspace not in SUPPORTED:
        raise GradientError(f"the area gradient of the {ws.workspace!r} workspace is not supported "
                            f"(supported: {', '.join(SUPPORTED)})")
    if ws.model != model.name:
        raise GradientError(f"the result is of model {ws.model!r}, the parameters of {model.name!r}")
    if not ws.complete and not allow_incomplete:
        raise GradientError("the result is incomplete (" + "; ".join(ws.missing) + "): its area has no gradient")
    rng = (ws.orientation or {}).get("phi_range")
    if ws.workspace in ("inclusive", "total") and rng is None:
        raise GradientError(f"a {ws.workspace} result needs its orientation range (orientation.phi_range)")
    C = _class(design, ws.workspace, None if rng is None else tuple(float(t) for t in rng))
    index = {nm: i for i, nm in enumerate(C.names)}
    stats = {"segments": 0, "simpson": 0, "trapezoid": 0, "corners": 0, "unmatched": 0, "corner_segments": 0,
             "kinked": 0, "no_speed": 0, "outward_mismatch": 0, "open_loops": 0}
    by, total = {}, np.zeros(design.n)
    for lp in ws.loops:
        if not lp.closed:
            if not allow_incomplete:
                raise GradientError(f"a {lp.kind} loop of component {lp.component} is not closed")
            stats["open_loops"] += 1
            continue
        if len(lp.points) < 3:
            continue
        if model.has_w and any(p.phi is None for p in lp.points):
            raise GradientError("boundary points without an orientation (phi) in a model that has one")
        unknown = {a for p in lp.points for a in p.active if a not in index}
        if unknown:
            raise GradientError(f"active constraints {sorted(unknown)} are not constraints of {model.name!r}")
        total += _loop_gradient(C, lp, index, design.theta, stats, by)
    by_name = {k if isinstance(k, str) else "+".join(C.names[i] for i in k):
               dict(zip(design.keys, map(float, v))) for k, v in by.items()}
    return AreaGradient(gradient=dict(zip(design.keys, map(float, total))), keys=design.keys, stats=stats,
                        by_constraint=by_name)

