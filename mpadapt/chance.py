"""Chance constraints of Constrained ProMPs: the unscented transform and a Gamma matched to its moments.

Constrained ProMPs (Frank et al., T-RO 2021) bound the probability of an event of
one time step's marginal: the squared distance ``g = u^2`` of a robot point to an
obstacle or a goal is pushed through the kinematics with the unscented transform
(:func:`sigma_points`, :func:`unscented_moments`), and the distribution of ``g``
is approximated by the Gamma with the same mean ``m`` and variance ``v``::

    shape k = m^2 / v,   rate theta = m / v,   P(g <= r^2) = P(k, theta r^2)   (regularised lower incomplete gamma)

:func:`gamma_mass` returns that probability with its derivatives in ``m`` and
``v``; it needs ``dP/da`` of the incomplete gamma function, which scipy does not
provide, so :func:`gammainc_grad` computes it by the power series of ``P``
(``x < a + 1``) or the continued fraction of ``Q = 1 - P`` (Lentz's
algorithm), carrying the derivative in ``a`` through the same recurrences
(forward-mode differentiation, as in Moore's algorithm AS 187), and for large
shapes by quadrature of its integral.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import digamma, gammaln

__all__ = ["gammainc_grad", "gamma_mass", "K_MAX", "sigma_points", "unscented_moments", "ut_weights", "UT_ALPHA",
           "UT_BETA", "UT_KAPPA"]

#: Scaled unscented transform (Wan & van der Merwe 2000): spread, prior knowledge of the distribution (2: Gaussian),
#: secondary scaling.  alpha = 1, kappa = 0 puts the 2n points at +-sqrt(n) standard deviations, all with weight
#: 1 / (2n) for the mean (the centre point then only enters the variance, with weight 2).
UT_ALPHA, UT_BETA, UT_KAPPA = 1.0, 2.0, 0.0

_EPS = 1e-16
_TINY = 1e-30  # Lentz's guard against a zero denominator (Numerical Recipes' FPMIN)
_MAX_ITER = 5000  # never reached for a <= A_QUADRATURE (at most a few hundred terms)


def _series(a, x):
    """P(a, x) and dP/da by the power series ``P = x^a e^-x / Gamma(a + 1) sum_n x^n / ((a + 1) ... (a + n))``."""
    term = np.ones_like(a)
    dterm = np.zeros_like(a)
    s, ds = term.copy(), dterm.copy()
    n = 0.0
    live = np.ones(a.shape, bool)
    while live.any() and n < _MAX_ITER:
        n += 1.0
        r = x / (a + n)
        dterm = (dterm - term / (a + n)) * r  # d/da of term_n = term_{n-1} x / (a + n)
        term = term * r
        s = s + term
        ds = ds + dterm
        live = (np.abs(term) > _EPS * np.abs(s)) | (np.abs(dterm) > _EPS * (np.abs(ds) + _EPS * np.abs(s)))
    logpre = a * np.log(x) - x - gammaln(a + 1.0)
    pre = np.exp(logpre)
    return pre * s, pre * (s * (np.log(x) - digamma(a + 1.0)) + ds)


def _continued_fraction(a, x):
    """P(a, x) and dP/da from the continued fraction of ``Q = x^a e^-x / Gamma(a) (1 / (x + 1 - a - 1 (1 - a) /
    (x + 3 - a - ...)))`` by the modified Lentz algorithm, with the derivative carried through each step."""
    b = x + 1.0 - a
    db = -np.ones_like(a)
    c = np.full_like(a, 1.0 / _TINY)
    dc = np.zeros_like(a)
    d = 1.0 / b
    dd = -db * d * d
    h, dh = d.copy(), dd.copy()
    i = 0.0
    live = np.ones(a.shape, bool)
    while live.any() and i < _MAX_ITER:
        i += 1.0
        an, dan = -i * (i - a), i
        b = b + 2.0
        den = an * d + b
        dden = dan * d + an * dd + db
        den = np.where(np.abs(den) < _TINY, _TINY, den)
        d_new = 1.0 / den
        dd = -dden * d_new * d_new
        d = d_new
        c_new = b + an / c
        dc = db + dan / c - an * dc / (c * c)
        c = np.where(np.abs(c_new) < _TINY, _TINY, c_new)
        delta = d * c
        ddelta = dd * c + d * dc
        dh = dh * delta + h * ddelta
        h = h * delta
        rel = np.abs(dh / np.where(h == 0, 1, h))
        live = (np.abs(delta - 1.0) > 4 * _EPS) | (np.abs(ddelta) > 4 * _EPS * (rel + 1.0))
    logpre = a * np.log(x) - x - gammaln(a)
    pre = np.exp(logpre)
    q = pre * h
    dq = pre * (h * (np.log(x) - digamma(a)) + dh)
    return 1.0 - q, -dq


#: Above this shape, dP/da is a Gauss-Legendre quadrature of its integral (the series and the continued fraction need
#: O(sqrt(a)) terms near x = a); below it, the recurrences (at most about 30 terms).  Both agree with central
#: differences to 3e-11 from a = 5 on (tests/core/test_chance.py).
A_QUADRATURE = 10.0
#: Where P or 1 - P is below this, dP/da is taken as 0 (its size is below P's there)
_NEGLIGIBLE = 1e-30
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(96)
#: the quadrature covers the Gamma(a, 1) density within this many standard deviations of its mean
_Z_SPAN = 14.0


def _quadrature_da(a, x):
    """dP/da = int_0^x (log t - psi(a)) f_a(t) dt for large ``a`` (f_a the Gamma(a, 1) density), by Gauss-Legendre
    on ``t in [a - Z sqrt(a), min(x, a + Z sqrt(a))]``: outside it the density is below 1e-40."""
    sd = np.sqrt(a)
    lo = np.maximum(a - _Z_SPAN * sd, 0.0)
    hi = np.minimum(x, a + _Z_SPAN * sd)
    out = np.zeros(a.shape)
    ok = hi > lo
    if not ok.any():
        return out
    a_, lo_, hi_ = a[ok], lo[ok], hi[ok]
    half = 0.5 * (hi_ - lo_)
    t = (lo_ + half)[:, None] + half[:, None] * _NODES[None, :]  # (m, nodes)
    logf = (a_[:, None] - 1.0) * np.log(t) - t - gammaln(a_)[:, None]
    out[ok] = half * ((np.exp(logf) * (np.log(t) - digamma(a_)[:, None])) @ _WEIGHTS)
    return out


def gammainc_grad(a: ArrayLike, x: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The regularised lower incomplete gamma function ``P(a, x)`` and its partial derivatives.

    ``P`` is scipy's; ``dP/da`` comes from the recurrences of the module docstring for ``a <= A_QUADRATURE`` and
    from a 96-point Gauss-Legendre quadrature of ``int_0^x (log t - psi(a)) f_a(t) dt`` above (the density is
    smooth and concentrated there); both agree with central differences of scipy's ``P`` to about 1e-9.

    Parameters
    ----------
    a : array, shape (...)
        Shape, > 0.
    x : array, shape (...)
        >= 0.

    Returns
    -------
    p, dp_da, dp_dx : arrays, shape (...)
        ``dp_dx`` is the Gamma(a, 1) density ``x^(a-1) e^-x / Gamma(a)``.
    """
    from scipy.special import gammainc

    a, x = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(x, dtype=float))
    if np.any(a <= 0) or np.any(x < 0) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(x))):
        raise ValueError("gammainc_grad needs finite a > 0 and x >= 0")
    p = gammainc(a, x)
    dpa = np.zeros(a.shape)
    pos = (x > 0) & (p > _NEGLIGIBLE) & (p < 1.0 - _NEGLIGIBLE)
    small = pos & (a <= A_QUADRATURE)
    use_series = small & (x < a + 1.0)
    use_cf = small & ~use_series
    if use_series.any():
        dpa[use_series] = _series(a[use_series], x[use_series])[1]
    if use_cf.any():
        dpa[use_cf] = _continued_fraction(a[use_cf], x[use_cf])[1]
    large = pos & (a > A_QUADRATURE)
    if large.any():
        dpa[large] = _quadrature_da(a[large], x[large])
    with np.errstate(divide="ignore"):
        dpx = np.where(x > 0, np.exp((a - 1.0) * np.log(np.where(x > 0, x, 1.0)) - x - gammaln(a)), 0.0)
    return p, dpa, dpx


#: Largest Gamma shape used: a variance below mean^2 / K_MAX is taken as mean^2 / K_MAX (a relative spread of 1e-4;
#: the distribution is then all but a point mass, and the mass is its step at the mean)
K_MAX = 1e8


def gamma_mass(mean: ArrayLike, var: ArrayLike, threshold: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``P(g <= threshold)`` for ``g`` Gamma distributed with the given mean and variance, and its gradient.

    Shape ``k = m^2 / v`` and rate ``theta = m / v`` match the two moments; the mass is ``P(k, theta threshold)``.
    A mean of 0 (every sigma point at distance 0) is a point mass at 0: mass 1, no slope; a variance below
    ``m^2 / K_MAX`` is raised to it (and has no slope there).

    Parameters
    ----------
    mean, var : arrays, shape (...)
        >= 0.
    threshold : array, shape (...)
        >= 0.

    Returns
    -------
    mass, dmass_dmean, dmass_dvar : arrays, shape (...)
    """
    m, v, r = np.broadcast_arrays(np.asarray(mean, float), np.asarray(var, float), np.asarray(threshold, float))
    mass = np.ones(m.shape)
    dm = np.zeros(m.shape)
    dv = np.zeros(m.shape)
    ok = m > 0
    if not ok.any():
        return mass, dm, dv
    m, r, v_raw = m[ok], r[ok], v[ok]
    floor = m * m / K_MAX
    v = np.maximum(v_raw, floor)
    k = m * m / v
    theta = m / v
    p, dpa, dpx = gammainc_grad(k, theta * r)
    mass[ok] = p
    dm[ok] = dpa * (2.0 * m / v) + dpx * r / v  # dk/dm = 2m/v, d(theta r)/dm = r/v
    dv[ok] = np.where(v_raw > floor, dpa * (-k / v) + dpx * (-theta * r / v), 0.0)  # dk/dv = -k/v, d(theta r)/dv
    return mass, dm, dv


def ut_weights(n: int, alpha: float = UT_ALPHA, beta: float = UT_BETA,
               kappa: float = UT_KAPPA) -> tuple[np.ndarray, np.ndarray, float]:
    """Mean and covariance weights of the 2n + 1 sigma points, and the spread ``sqrt(n + lambda)``.

    ``lambda = alpha^2 (n + kappa) - n``; ``W0_m = lambda / (n + lambda)``, ``W0_c = W0_m + 1 - alpha^2 + beta``,
    ``Wi = 1 / (2 (n + lambda))``.

    Returns
    -------
    wm, wc : arrays, shape (2n + 1,)
        Point 0 is the mean, points 1..n are ``+`` the columns of the square root, n+1..2n ``-`` them.
    spread : float
    """
    lam = alpha * alpha * (n + kappa) - n
    wm = np.full(2 * n + 1, 0.5 / (n + lam))
    wc = wm.copy()
    wm[0] = lam / (n + lam)
    wc[0] = wm[0] + 1.0 - alpha * alpha + beta
    return wm, wc, float(np.sqrt(n + lam))


def sigma_points(mean: ArrayLike, root: ArrayLike, spread: float) -> np.ndarray:
    """Sigma points ``m, m + spread R e_j, m - spread R e_j``.

    Parameters
    ----------
    mean : array, shape (..., n)
    root : array, shape (..., n, n)
        A square root of the covariance (``R R^T = S``), e.g. its Cholesky factor.
    spread : float

    Returns
    -------
    points : array, shape (..., 2n + 1, n)
    """
    mean = np.asarray(mean, dtype=float)
    cols = spread * np.swapaxes(np.asarray(root, dtype=float), -1, -2)  # (..., n, n): row j = spread R e_j
    return np.concatenate([mean[..., None, :], mean[..., None, :] + cols, mean[..., None, :] - cols], axis=-2)


def unscented_moments(values: ArrayLike, wm: ArrayLike, wc: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance of a scalar function from its values at the sigma points.

    Parameters
    ----------
    values : array, shape (..., 2n + 1)
    wm, wc : arrays, shape (2n + 1,)

    Returns
    -------
    mean, var : arrays, shape (...)
    """
    g = np.asarray(values, dtype=float)
    mean = g @ wm
    dev = g - mean[..., None]
    return mean, (dev * dev) @ wc
