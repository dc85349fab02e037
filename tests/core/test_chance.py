"""The incomplete gamma derivatives, the Gamma-matched mass and the unscented transform."""

import numpy as np
import pytest
from scipy.special import gammainc
from scipy.stats import gamma as gamma_dist

from mpadapt.chance import (
    _continued_fraction,
    _series,
    gamma_mass,
    gammainc_grad,
    sigma_points,
    unscented_moments,
    ut_weights,
)


def _richardson_da(a, x):
    """dP/da by Richardson-extrapolated central differences of scipy's P (error about 1e-10 here)."""
    h = 1e-5 * a
    d1 = (gammainc(a + h, x) - gammainc(a - h, x)) / (2 * h)
    d2 = (gammainc(a + 2 * h, x) - gammainc(a - 2 * h, x)) / (4 * h)
    return (4 * d1 - d2) / 3


def test_dp_da_matches_differences_over_five_decades_of_shape():
    """dP/da from the recurrences (a <= 10) and the quadrature (a > 10) against differences of scipy's P, for
    shapes 0.05 .. 5e5 and x within a few standard deviations of the mean (where it is not negligible)."""
    rng = np.random.default_rng(0)
    a = np.exp(rng.uniform(np.log(0.05), np.log(5e5), 6000))
    x = a * np.exp(rng.normal(scale=3 / np.sqrt(a) + 0.01, size=a.size))
    p, dpa, dpx = gammainc_grad(a, x)
    np.testing.assert_allclose(p, gammainc(a, x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(dpa, _richardson_da(a, x), rtol=0, atol=2e-9)
    np.testing.assert_allclose(dpx, gamma_dist.pdf(x, a), rtol=1e-9, atol=1e-300)


def test_series_and_continued_fraction_reproduce_p():
    """Our recurrences give scipy's P too (so their derivatives differentiate the right function)."""
    rng = np.random.default_rng(1)
    a = rng.uniform(0.05, 10, 3000)
    x = rng.uniform(0.01, 30, 3000)
    s, cf = x < a + 1, x >= a + 1
    np.testing.assert_allclose(_series(a[s], x[s])[0], gammainc(a[s], x[s]), atol=1e-13)
    np.testing.assert_allclose(_continued_fraction(a[cf], x[cf])[0], gammainc(a[cf], x[cf]), atol=1e-13)


def test_gamma_mass_is_the_moment_matched_cdf_and_its_gradient():
    rng = np.random.default_rng(2)
    m, v, r = rng.uniform(0.5, 3, 500), rng.uniform(0.01, 2, 500), rng.uniform(0.1, 5, 500)
    mass, dm, dv = gamma_mass(m, v, r)
    np.testing.assert_allclose(mass, gamma_dist.cdf(r, m * m / v, scale=v / m), atol=1e-13)
    e = 1e-6
    np.testing.assert_allclose(dm, (gamma_mass(m + e, v, r)[0] - gamma_mass(m - e, v, r)[0]) / (2 * e), atol=1e-7)
    np.testing.assert_allclose(dv, (gamma_mass(m, v + e, r)[0] - gamma_mass(m, v - e, r)[0]) / (2 * e), atol=1e-7)


def test_bad_arguments():
    with pytest.raises(ValueError, match="finite a > 0 and x >= 0"):
        gammainc_grad([-1.0], [1.0])


def test_unscented_transform_is_exact_for_quadratics():
    """For g(x) = x^T A x + b^T x of a Gaussian, the UT mean is exact (tr(A S) + m^T A m + b^T m) for any
    parameters, and with alpha = 1, beta = 2, kappa = 0 so is the variance of a linear g."""
    rng = np.random.default_rng(3)
    n = 4
    mean = rng.normal(size=n)
    r = np.tril(rng.normal(size=(n, n))) + 2 * np.eye(n)
    cov = r @ r.T
    a = rng.normal(size=(n, n))
    a = a + a.T
    b = rng.normal(size=n)
    wm, wc, spread = ut_weights(n)
    assert wm.sum() == pytest.approx(1.0) and spread == pytest.approx(np.sqrt(n))
    pts = sigma_points(mean, r, spread)
    g = np.einsum("pi,ij,pj->p", pts, a, pts) + pts @ b
    m, _ = unscented_moments(g, wm, wc)
    assert m == pytest.approx(np.trace(a @ cov) + mean @ a @ mean + b @ mean, rel=1e-12)
    _, v = unscented_moments(pts @ b, wm, wc)
    assert v == pytest.approx(b @ cov @ b, rel=1e-12)
