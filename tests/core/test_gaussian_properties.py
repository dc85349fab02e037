"""Properties of the Gaussian algebra that hold for every input (hypothesis), checked against scipy and
closed forms: KL >= 0 and KL(p || p) = 0, KL of marginals at most the joint's, conditioning and marginalising
commute, logpdf is scipy's, and the weighted fit of eq. 2.9 is the unbiased reliability-weights estimator."""

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="pip install '.[dev]' (hypothesis)")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from mpadapt import Gaussian  # noqa: E402
from mpadapt.gaussian import weighted_moments  # noqa: E402

from .references import kl_dense, logpdf  # noqa: E402

SETTINGS = settings(max_examples=60)


@st.composite
def gaussians(draw, dim=None, max_dim=6):
    """A Gaussian of dimension 1..max_dim with condition number at most ~1e4 (seeded from hypothesis's data)."""
    d = draw(st.integers(1, max_dim)) if dim is None else dim
    seed = draw(st.integers(0, 2**32 - 1))
    log_scale = draw(st.floats(-3.0, 3.0))
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((d, d)))
    eig = np.exp(log_scale + rng.uniform(-4.5, 4.5, d))  # spectrum within 1e4
    cov = (q * eig) @ q.T
    mean = rng.normal(0.0, 3.0 * np.exp(log_scale / 2), d)
    return Gaussian(mean, 0.5 * (cov + cov.T))


@st.composite
def pairs(draw, max_dim=6):
    d = draw(st.integers(1, max_dim))
    return draw(gaussians(dim=d)), draw(gaussians(dim=d))


@SETTINGS
@given(pairs())
def test_kl_is_non_negative_zero_to_itself_and_the_textbook_value(pq):
    """KL(p || q) >= 0 (up to rounding), KL(p || p) = 0, and KL equals eq. A.5 by explicit inverses (1e-8)."""
    p, q = pq
    kl = p.kl(q)
    ref = kl_dense(p.mean, p.cov, q.mean, q.cov)
    assert kl == pytest.approx(ref, rel=1e-8, abs=1e-9)
    assert kl >= -1e-9
    assert abs(p.kl(p)) < 1e-9
    assert p.sym_kl(q) == pytest.approx(0.5 * (kl + q.kl(p)), rel=1e-12)


@SETTINGS
@given(pairs(max_dim=6), st.data())
def test_kl_of_marginals_is_at_most_the_joints(pq, data):
    """Marginalising both Gaussians onto any subset of dimensions never increases their KL (data processing)."""
    p, q = pq
    d = p.dim
    idx = sorted(data.draw(st.sets(st.integers(0, d - 1), min_size=1, max_size=d)))
    assert p.marginal(idx).kl(q.marginal(idx)) <= p.kl(q) + 1e-9 * (1 + abs(p.kl(q)))


@SETTINGS
@given(gaussians(max_dim=6).filter(lambda g: g.dim >= 3), st.data())
def test_conditioning_then_marginalising_equals_marginalising_then_conditioning(g, data):
    """For disjoint A (given values) and B (kept): the marginal over B of g | x_A equals the conditional given x_A
    of g's marginal over A and B (1e-9), and the conditional matches the Schur complement by explicit inverses."""
    d = g.dim
    perm = data.draw(st.permutations(range(d)))
    n_a = data.draw(st.integers(1, d - 2))
    n_b = data.draw(st.integers(1, d - n_a))
    a, b = sorted(perm[:n_a]), sorted(perm[n_a:n_a + n_b])
    values = g.mean[a] + data.draw(st.lists(st.floats(-3, 3), min_size=n_a, max_size=n_a)) * g.std[a]
    rest = [i for i in range(d) if i not in a]
    cond = g.condition(a, values)  # over ``rest``, in order
    left = cond.marginal([rest.index(i) for i in b])
    ab = sorted(a + b)
    right = g.marginal(ab).condition([ab.index(i) for i in a], values)
    np.testing.assert_allclose(left.mean, right.mean, rtol=1e-9, atol=1e-9 * (1 + np.abs(g.mean).max()))
    np.testing.assert_allclose(left.cov, right.cov, rtol=1e-8, atol=1e-10 * np.abs(g.cov).max())
    S = g.cov
    gain = S[np.ix_(b, a)] @ np.linalg.inv(S[np.ix_(a, a)])
    np.testing.assert_allclose(left.mean, g.mean[b] + gain @ (values - g.mean[a]), rtol=1e-8,
                               atol=1e-8 * (1 + np.abs(g.mean).max()))
    np.testing.assert_allclose(left.cov, S[np.ix_(b, b)] - gain @ S[np.ix_(a, b)], rtol=1e-7,
                               atol=1e-9 * np.abs(S).max())


@SETTINGS
@given(gaussians(), st.integers(1, 40), st.integers(0, 2**32 - 1))
def test_logpdf_is_scipys(g, n, seed):
    """logpdf of any points (samples and far-away points) equals scipy's multivariate_normal.logpdf (1e-10)."""
    rng = np.random.default_rng(seed)
    x = np.concatenate([g.sample(n, rng), g.mean + 10 * g.std * rng.standard_normal((3, g.dim))])
    ref = logpdf(g.mean, g.cov, x)
    np.testing.assert_allclose(g.logpdf(x), ref, rtol=1e-10, atol=1e-10 * (1 + np.abs(ref).max()))


@SETTINGS
@given(st.integers(2, 30), st.integers(1, 5), st.integers(0, 2**32 - 1), st.floats(0.0, 8.0))
def test_weighted_fit_is_the_unbiased_reliability_weights_estimator(n, d, seed, spread):
    """For any non-negative weights (need not be normalised, zeros allowed, at least two positive), eq. 2.9's
    covariance is ``X^T (diag(p) - p p^T) X / (1 - sum p^2)`` (1e-10), whose expectation under i.i.d. samples is
    exactly Sigma (tr(diag(p) - p p^T) = 1 - sum p^2): unbiased.  It equals numpy's aweights covariance, and
    scaling the weights or adding zero-weight samples changes nothing."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, d)) * rng.uniform(0.1, 3.0, d) + rng.normal(size=d)
    w = np.exp(spread * rng.standard_normal(n))
    w[rng.random(n) < 0.3] = 0.0
    if np.count_nonzero(w) < 2:
        w[:2] = 1.0
    p = w / w.sum()
    mean, cov = weighted_moments(x, w)
    m = np.diag(p) - np.outer(p, p)
    scale = 1e-10 * (1 + np.abs(x).max() ** 2)
    np.testing.assert_allclose(mean, p @ x, rtol=1e-12, atol=1e-12 * (1 + np.abs(x).max()))
    np.testing.assert_allclose(cov, x.T @ m @ x / (1.0 - p @ p), rtol=1e-9, atol=scale)
    assert np.trace(m) == pytest.approx(1.0 - p @ p, rel=1e-12)  # E[X^T M X] = tr(M) Sigma for i.i.d. rows
    np.testing.assert_allclose(cov, np.atleast_2d(np.cov(x.T, aweights=w)), rtol=1e-9, atol=scale)
    mean2, cov2 = weighted_moments(np.vstack([x, rng.normal(size=(3, d))]), np.r_[7.5 * w, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(mean2, mean, rtol=1e-12, atol=1e-12 * (1 + np.abs(x).max()))
    np.testing.assert_allclose(cov2, cov, rtol=1e-10, atol=scale)


def test_weighted_fit_is_unbiased_in_a_seeded_monte_carlo():
    """Averaged over 4,000 seeded draws of 8 samples with fixed uneven weights (ESS 3.5), the fitted covariance is
    Sigma within 5 standard errors entry by entry; the biased normaliser (1 instead of 1 - sum p^2) is 29 % low
    and fails this."""
    rng = np.random.default_rng(99)
    sigma = np.array([[2.0, 0.6], [0.6, 0.5]])
    chol = np.linalg.cholesky(sigma)
    w = np.array([5.0, 3.0, 1.0, 1.0, 0.5, 0.5, 0.2, 0.1])
    fits = np.array([weighted_moments(rng.standard_normal((8, 2)) @ chol.T + [1.0, -2.0], w)[1]
                     for _ in range(4000)])
    se = fits.std(axis=0) / np.sqrt(len(fits))
    assert np.all(np.abs(fits.mean(axis=0) - sigma) < 5 * se)
