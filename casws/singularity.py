"""The Type II singularity constraint ``kappa.min`` in numbers: the index, its exact roots in phi, its slack.

kappa (:meth:`casws.manipulator.Manipulator.kappa_expr`) is the determinant of the rows
``[u_i^T, ((R p_i) x u_i) / rho]``, u_i = e_i / |e_i| the unit leg vectors, so that

    kappa = D / (rho |e_1| |e_2| |e_3|),    D = det [e_i^T, (R p_i) x e_i] = -det A  (A.3)-(A.4),

and, for the two-leg manipulator, ``kappa = (e_1 x e_2) / (|e_1| |e_2|)`` (rho = 1 below).

Exact membership
----------------
At a fixed working point, ``e_i(phi) = P - b_i + R(phi) p_i`` is a trigonometric polynomial of
degree 1 in phi and (R p_i) x e_i = (R p_i) x (P - b_i) too, so D is one of degree at most 3;
it is in fact of degree 2 (its third harmonic cancels: turning every platform joint about P
does not change the determinant's top harmonic, checked in the tests on random designs), with
at most 4 roots.  ``|kappa| >= t`` with t > 0 holds exactly where

    Q(phi) = D^2 - t^2 rho^2 |e_1|^2 |e_2|^2 |e_3|^2 >= 0,

a trigonometric polynomial of degree 4 (each |e_i|^2 has degree 1), at most 8 roots; and
``s kappa >= t`` (one aspect, s = +-1) changes sign only where Q = 0 too (its roots where
s D = -t rho prod |e_i| are harmless extra candidates).  :func:`trig_roots` finds every real
root: Q (or D) is sampled at 2n + 1 equally spaced orientations, its Fourier coefficients are
exact from those samples, and with tan(theta / 2) = t about a turn phi0 the polynomial
``Q (1 + t^2)^n`` of degree 2n has real coefficients, whose roots are the eigenvalues of its
companion matrix (batched over points).  phi0 puts t = infinity at the sample where |Q| is
largest, so the leading coefficient never vanishes; every eigenvalue within a loose tolerance
of the real axis is kept (an extra candidate costs one more test).  With |t| below :data:`SMALL` the roots of D stand for
those of Q (they differ by less than t / |dkappa/dphi|, the order of the membership's TOL).

The slack
---------
A member within r of P (same phi) has |e_i| >= l_i^min there, so along the segment to P
``|e_i| >= l_i^min - r``.  Row i moves by at most ``s_i |dP| / |e_i|`` with
``s_i = sqrt(1 + |p_i|^2 / rho^2)`` (|du_i| <= |dP| / |e_i|, and its third entry moves by
|p_i| / rho times that), and every row has norm at most s_i.  Multilinearity and Hadamard's
inequality give ``|dkappa| <= r sum_i (s_i / (l_i^min - r)) prod_{j != i} s_j``: the widened
threshold is EPS minus that (dropped where r >= min l_i^min, or where it leaves |kappa| >= 0),
the narrowed one EPS plus it with l_i^min in the denominators (a point that passes the
narrowed leg limits keeps |e_i| >= l_i^min within r).  For the two-leg manipulator s_i = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["KappaFamily", "trig_roots", "det_index", "SMALL"]

#: Thresholds |t| at most this use the roots of D for those of Q (module docstring).
SMALL = 1e-8
_IMAG = 1e-5          # relative imaginary part of an eigenvalue still taken for a real root
_TWO_PI = 2.0 * math.pi


def det_index(dx, dy, rpx, rpy):
    """D = det [e_i^T, (R p_i) x e_i] over the last axis (3 legs), or e_1 x e_2 (2 legs, rp None).

    Parameters
    ----------
    dx, dy : ndarray (..., k)
        The leg vectors e_i (from the base joint to the platform joint).
    rpx, rpy : ndarray (..., k) or None
        R(phi) p_i, the platform joints relative to P.
    """
    if rpx is None:
        return dx[..., 0] * dy[..., 1] - dy[..., 0] * dx[..., 1]
    z = rpx * dy - rpy * dx                                    # (R p_i) x e_i
    ex0, ex1, ex2 = dx[..., 0], dx[..., 1], dx[..., 2]
    ey0, ey1, ey2 = dy[..., 0], dy[..., 1], dy[..., 2]
    z0, z1, z2 = z[..., 0], z[..., 1], z[..., 2]
    return ex0 * (ey1 * z2 - z1 * ey2) - ey0 * (ex1 * z2 - z1 * ex2) + z0 * (ex1 * ey2 - ey1 * ex2)


def _maps(n):
    """``(F, T)`` for degree n: c = F @ samples gives the Fourier coefficients c_k (k = -n..n,
    complex) of a trigonometric polynomial from its values at phi_j = 2 pi j / (2n + 1); and
    row k + n of T the ascending coefficients in t of ``(1 + i t)^(n + k) (1 - i t)^(n - k)``,
    which is ``e^(i k theta) (1 + t^2)^n`` with t = tan(theta / 2)."""
    if n in _MAPS:
        return _MAPS[n]
    m = 2 * n + 1
    k = np.arange(-n, n + 1)
    phis = _TWO_PI * np.arange(m) / m
    F = np.exp(-1j * np.outer(k, phis)) / m
    T = np.zeros((m, m), complex)
    for row, kk in enumerate(k):
        poly = np.array([1.0 + 0j])
        for _ in range(n + kk):
            poly = np.convolve(poly, [1.0, 1j])
        for _ in range(n - kk):
            poly = np.convolve(poly, [1.0, -1j])
        T[row] = poly
    _MAPS[n] = (F, T, phis)
    return _MAPS[n]


_MAPS = {}


def trig_roots(samples, n, window=None) -> np.ndarray:
    """Every real root in phi of trigonometric polynomials of degree n from their samples.

    Parameters
    ----------
    samples : ndarray (N, 2n + 1)
        Values at phi_j = 2 pi j / (2n + 1) (:func:`sample_angles`).
    n : int
    window : (lo, hi), optional
        Only the roots in this window are needed: a polynomial proven to have none there
        (:func:`_root_free`) is not solved.

    Returns
    -------
    ndarray (N, 2n)
        The roots in [-pi, pi) (NaN for the missing ones), unsorted.  A polynomial that is
        zero at every sample has none.
    """
    F, T, phis = _maps(n)
    samples = np.asarray(samples, float)
    N = samples.shape[0]
    out = np.full((N, 2 * n), np.nan)
    c = samples @ F.T                                            # (N, 2n + 1): c_{-n}..c_n
    big = np.abs(samples).max(axis=1)
    ok = big > 0
    if window is not None and window[1] - window[0] < math.pi and ok.any():
        # (over half a turn or more the bound rarely proves anything: kappa changes sign there)
        ok[ok] = ~_root_free(c[ok], n, window)
    if not ok.any():
        return out
    c, samples = c[ok], samples[ok]
    # t = infinity (theta = pi) at the sample where |f| is largest: the leading coefficient is
    # (-1)^n f there, never small
    phi0 = phis[np.argmax(np.abs(samples), axis=1)] - math.pi
    k = np.arange(-n, n + 1)
    cr = c * np.exp(1j * np.outer(phi0, k))                       # coefficients of f(phi0 + theta)
    a = (cr @ T).real                                           # ascending powers of t
    M = np.zeros((len(a), 2 * n, 2 * n))
    M[:, 1:, :-1] = np.eye(2 * n - 1)
    M[:, :, -1] = -a[:, :-1] / a[:, -1:]
    ev = np.linalg.eigvals(M)
    real = np.abs(ev.imag) <= _IMAG * (1.0 + np.abs(ev.real))
    # (a simple root comes out of the eigenvalues to about 1e-14; Newton's method would not move a
    # near-double one, whose roots the eigenvalues give to about 1e-8, far inside TOL's band)
    phi = np.where(real, phi0[:, None] + 2.0 * np.arctan(ev.real), np.nan)
    out[ok] = np.mod(phi + math.pi, _TWO_PI) - math.pi
    return out


#: Half-width (radians) of the pieces of a window that :func:`_root_free` bounds one at a time.
_PIECE = 0.1


def _root_free(c, n, window) -> np.ndarray:
    """Mask of the polynomials (coefficients c, (N, 2n + 1)) proven to have no root in the window:
    on each piece of half-width delta <= :data:`_PIECE` about phi_c, |f(phi_c)| > delta^2 / 2
    sum k^2 |c_k| + delta |f'(phi_c)| (Taylor's bound with the second derivative's
    sup)."""
    lo, hi = window
    pieces = max(1, int(math.ceil((hi - lo) / (2.0 * _PIECE))))
    delta = 0.5 * (hi - lo) / pieces
    centres = lo + delta * (2.0 * np.arange(pieces) + 1.0)
    k = np.arange(-n, n + 1)
    e = np.exp(1j * np.outer(k, centres))                        # (2n + 1, pieces)
    f = (c @ e).real
    d1 = (c @ (1j * k[:, None] * e)).real
    bound2 = 0.5 * delta * delta * (np.abs(c) @ (k * k).astype(float))
    return np.all(np.abs(f) > bound2[:, None] + delta * np.abs(d1), axis=1)


def sample_angles(n) -> np.ndarray:
    """The 2n + 1 orientations :func:`trig_roots` samples at."""
    return _maps(n)[2]


@dataclass(frozen=True)
class KappaFamily:
    """The numbers of a model's singularity constraint, for :class:`casws.membership.Membership`.

    Attributes
    ----------
    eps : float
        EPS of ``kappa.min``.
    sign : int
        +1, -1 (one aspect) or 0 (both aspects: |kappa| >= EPS).
    pxy, bxy : ndarray (k, 2)
        Per leg its platform joint (platform frame) and base joint.
    rho : float
        max_i |p_i|; 1 for the two-leg manipulator.
    lmin : ndarray (k,)
        The legs' minima.
    has_w : bool
    """

    eps: float
    sign: int
    pxy: np.ndarray
    bxy: np.ndarray
    rho: float
    lmin: np.ndarray
    has_w: bool

    @staticmethod
    def of(model):
        """The family of a model, or None when it has no singularity constraint."""
        sg = model.singularity
        if sg is None:
            return None
        pxy = np.array([leg.platform_xy for leg in model.legs], float)
        rho = float(np.hypot(pxy[:, 0], pxy[:, 1]).max()) if model.has_w else 1.0
        return KappaFamily(eps=float(sg.min), sign=sg.factor, pxy=pxy,
                           bxy=np.array([leg.base_xy for leg in model.legs], float), rho=rho,
                           lmin=np.array([leg.min for leg in model.legs], float), has_w=model.has_w)

    # ------------------------------------------------------------ slack
    def lipschitz(self, r) -> float:
        """The bound on |dkappa| / |dP| within r of a member (module docstring): l_i^min - r in the
        denominators; inf where r >= min l_i^min."""
        if r >= float(self.lmin.min()):
            return math.inf
        s = np.sqrt(1.0 + (np.hypot(self.pxy[:, 0], self.pxy[:, 1]) / self.rho) ** 2) if self.has_w             else np.ones(len(self.lmin))
        # sum_i (s_i / (l_i^min - r)) prod_{j != i} s_j = prod_j s_j sum_i 1 / (l_i^min - r)
        return float(np.prod(s) * np.sum(1.0 / (self.lmin - r)))

    def threshold(self, slack, tol):
        """The threshold t of the test ``|kappa| >= t`` (or ``sign kappa >= t``) widened (slack > 0)
        or narrowed (slack < 0) and widened by ``tol``; None where the test holds everywhere."""
        r = abs(float(slack))
        if slack > 0:
            lip = self.lipschitz(r)
            if not math.isfinite(lip):
                return None
            t = self.eps - r * lip - tol
        else:
            t = self.eps + r * self.lipschitz(0.0) - tol
        if self.sign == 0 and t <= 0:
            return None                      # |kappa| >= t <= 0: every pose
        return t

    # ------------------------------------------------------------ values
    def parts(self, dx, dy, c, s):
        """``(D, rho^2 prod |e_i|^2)`` at poses with leg vectors (dx, dy) (..., k) and cos, sin of
        phi (..., 1)."""
        if self.has_w:
            px, py = self.pxy[:, 0], self.pxy[:, 1]
            D = det_index(dx, dy, c * px - s * py, s * px + c * py)
        else:
            D = det_index(dx, dy, None, None)
        return D, self.rho ** 2 * np.prod(dx * dx + dy * dy, axis=-1)

    def kappa(self, dx, dy, c, s):
        """kappa at the poses (see :meth:`parts`)."""
        D, P = self.parts(dx, dy, c, s)
        with np.errstate(divide="ignore", invalid="ignore"):
            return D / np.sqrt(P)

    def margin(self, kappa):
        """The margin of ``kappa.min``: |kappa| - EPS, or sign kappa - EPS."""
        return (np.abs(kappa) if self.sign == 0 else self.sign * kappa) - self.eps

    def holds(self, dx, dy, c, s, t):
        """Whether ``|kappa| >= t`` (``sign kappa >= t``) at the poses, exactly (no division)."""
        D, P = self.parts(dx, dy, c, s)
        if self.sign == 0:
            return D * D >= t * t * P
        sD = self.sign * D
        return sD >= t * np.sqrt(P) if t >= 0 else (sD >= 0) | (sD * sD <= t * t * P)

    # ------------------------------------------------------------- roots
    def roots(self, x, y, t, window=None) -> np.ndarray:
        """Every orientation in [-pi, pi) where the test of threshold t can change sign at the working
        points (x, y) (N,): the roots of Q, or of D for |t| <= :data:`SMALL`; (N, 8) or (N, 4),
        NaN-padded.  With ``window`` (lo, hi), those of the points proven to have none in it are
        left out."""
        n = 2 if abs(t) <= SMALL else 4
        ph = sample_angles(n)
        c, s = np.cos(ph)[None, :, None], np.sin(ph)[None, :, None]
        px, py = self.pxy[:, 0], self.pxy[:, 1]
        dx = (x[:, None, None] - self.bxy[:, 0]) + (c * px - s * py)      # (N, 2n + 1, k)
        dy = (y[:, None, None] - self.bxy[:, 1]) + (s * px + c * py)
        D, P = self.parts(dx, dy, c, s)
        return trig_roots(D if n == 2 else D * D - t * t * P, n, window)
