"""Gaussian: KL against hand-derived values, fits against numpy, sampling statistics, pinning."""

import numpy as np
import pytest

from mpadapt import Gaussian
from mpadapt.gaussian import pin_dimensions, repair_covariance, weighted_moments

from .references import kl_dense


def test_kl_hand_derived_diagonal():
    p = Gaussian([0.0, 0.0], np.diag([1.0, 2.0]))
    q = Gaussian([1.0, 0.0], np.diag([2.0, 1.0]))
    # 1/2 (log 2/2 + (1/2 + 2) + 1/2 - 2) = 0.5
    assert p.kl(q) == pytest.approx(0.5, abs=1e-12)
    # reverse: 1/2 (0 + (2 + 1/2) + 1 - 2) = 0.75
    assert q.kl(p) == pytest.approx(0.75, abs=1e-12)


def test_kl_univariate_closed_form():
    m1, s1, m2, s2 = 0.3, 0.7, -1.2, 1.9
    ref = np.log(s2 / s1) + (s1**2 + (m1 - m2) ** 2) / (2 * s2**2) - 0.5
    assert Gaussian([m1], [[s1**2]]).kl(Gaussian([m2], [[s2**2]])) == pytest.approx(ref, rel=1e-12)


def test_kl_full_covariance_against_monte_carlo():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(3, 3))
    p = Gaussian([0.1, -0.2, 0.3], a @ a.T + np.eye(3))
    b = rng.normal(size=(3, 3))
    q = Gaussian([0.0, 0.5, -0.1], b @ b.T + 2 * np.eye(3))
    x = p.sample(400_000, rng)
    mc = np.mean(p.logpdf(x) - q.logpdf(x))
    # MC standard error is about 2e-3 here; 5 sigma
    assert p.kl(q) == pytest.approx(mc, abs=1e-2)
    assert p.kl(p) == pytest.approx(0.0, abs=1e-12)


def test_sym_kl_matches_thesis_expression():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(2, 4, 4))
    s1, s2 = a @ a.T + np.eye(4), b @ b.T + np.eye(4)
    m1, m2 = rng.normal(size=(2, 4))
    p, q = Gaussian(m1, s1), Gaussian(m2, s2)
    i1, i2 = np.linalg.inv(s1), np.linalg.inv(s2)
    dm = m2 - m1
    thesis = 0.25 * (np.trace(i2 @ s1) + np.trace(i1 @ s2) + dm @ (i1 + i2) @ dm - 8)  # eq. A.6
    assert p.sym_kl(q) == pytest.approx(thesis, rel=1e-10)
    assert p.sym_kl(q) == pytest.approx(0.5 * (p.kl(q) + q.kl(p)), rel=1e-12)


def test_weighted_fit_uniform_equals_numpy():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(37, 4)) @ rng.normal(size=(4, 4))
    g = Gaussian.weighted_fit(x, np.full(37, 3.0))
    np.testing.assert_allclose(g.mean, x.mean(0), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(g.cov, np.cov(x.T), rtol=1e-12, atol=1e-14)


def test_weighted_fit_integer_weights_equal_repeated_samples():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(6, 2))
    counts = np.array([1, 3, 2, 1, 4, 2])
    mean, cov = weighted_moments(x, counts)
    # eq. 2.9's Z is the reliability-weights normaliser: np.cov with aweights
    np.testing.assert_allclose(cov, np.cov(x.T, aweights=counts), rtol=1e-12)
    np.testing.assert_allclose(mean, np.repeat(x, counts, 0).mean(0), rtol=1e-12)


def test_weighted_fit_guards_ess_near_one():
    x = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.5]])
    mean, cov = weighted_moments(x, [1.0, 1e-300, 0.0])
    assert np.all(np.isfinite(cov))
    np.testing.assert_allclose(mean, [0.0, 0.0], atol=1e-12)
    g = Gaussian.weighted_fit(x, [1.0, 1e-300, 0.0])  # repaired, not raising
    eig = np.linalg.eigvalsh(g.cov)
    assert eig[0] >= 1e-12 * eig[-1] * (1 - 1e-6)  # condition number guarded


def test_sampling_statistics_and_determinism():
    g = Gaussian([1.0, -2.0], [[2.0, 0.6], [0.6, 0.5]])
    x = g.sample(200_000, np.random.default_rng(5))
    np.testing.assert_allclose(x.mean(0), g.mean, atol=0.02)
    np.testing.assert_allclose(np.cov(x.T), g.cov, atol=0.03)
    np.testing.assert_array_equal(g.sample(5, np.random.default_rng(9)), g.sample(5, np.random.default_rng(9)))


def test_logpdf_against_scipy():
    from scipy.stats import multivariate_normal

    g = Gaussian([0.5, 1.0, -1.0], [[1.0, 0.2, 0.0], [0.2, 2.0, 0.3], [0.0, 0.3, 0.7]])
    x = np.random.default_rng(6).normal(size=(10, 3))
    np.testing.assert_allclose(g.logpdf(x), multivariate_normal(g.mean, g.cov).logpdf(x), rtol=1e-12)


def test_immutable():
    g = Gaussian([0.0], [[1.0]])
    with pytest.raises(ValueError, match="read-only"):
        g.mean[0] = 1.0
    with pytest.raises(AttributeError):
        g.foo = 1


def test_bad_input_messages():
    with pytest.raises(ValueError, match="shape"):
        Gaussian([0, 0], np.eye(3))
    with pytest.raises(ValueError, match="not positive definite"):
        Gaussian([0, 0], [[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(ValueError, match="symmetric"):
        Gaussian([0, 0], [[1.0, 0.5], [0.0, 1.0]])


def test_pinned_dimensions_sample_logpdf_and_conditional_kl():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(3, 3))
    full = Gaussian([0.3, -0.2, 0.5], a @ a.T + np.eye(3))
    pinned = pin_dimensions(full, [False, False, True])
    x = pinned.sample(100, rng)
    assert np.all(x[:, 2] == 0.0)
    marg = full.marginal([0, 1])
    np.testing.assert_allclose(pinned.logpdf(x), marg.logpdf(x[:, :2]), rtol=1e-12)
    assert np.all(np.isneginf(pinned.logpdf(x + [0, 0, 1e-3])))
    assert full.kl(pinned) == np.inf


def test_pinned_kl_is_the_kl_to_the_conditional_by_the_schur_complement():
    """KL of a pinned Gaussian (dims 1 and 3 at 0) to a full one equals the KL of its free marginal to the full
    one's conditional given those dims = 0, computed here by the Schur complement with explicit inverses (not by
    Gaussian.condition or Gaussian.kl), to 1e-10.  Fails if the KL is taken to the marginal of the full one
    instead (no conditioning: 1.8 instead of 8.6 nats here), if the conditional mean drops the gain term, or if the
    Schur complement is left out of its covariance."""
    rng = np.random.default_rng(17)
    a = rng.normal(size=(5, 5))
    full = Gaussian(rng.normal(size=5), a @ a.T + 0.5 * np.eye(5))
    p_free = rng.normal(size=(3, 3))
    mask = np.array([False, True, False, True, False])
    free, pin = np.flatnonzero(~mask), np.flatnonzero(mask)
    cov = np.zeros((5, 5))
    cov[np.ix_(free, free)] = p_free @ p_free.T + 0.3 * np.eye(3)
    mean = np.zeros(5)
    mean[free] = rng.normal(size=3)
    pinned = Gaussian(mean, cov)
    S, m = full.cov, full.mean
    gain = S[np.ix_(free, pin)] @ np.linalg.inv(S[np.ix_(pin, pin)])
    m_cond = m[free] + gain @ (0.0 - m[pin])  # the pinned values are 0
    s_cond = S[np.ix_(free, free)] - gain @ S[np.ix_(pin, free)]
    ref = kl_dense(mean[free], cov[np.ix_(free, free)], m_cond, s_cond)
    assert pinned.kl(full) == pytest.approx(ref, rel=1e-10)
    unconditioned = kl_dense(mean[free], cov[np.ix_(free, free)], m[free], S[np.ix_(free, free)])
    assert abs(unconditioned - ref) > 0.1  # the test tells the two apart
    # pinned where the other is pinned at the same value: conditioned on the rest only; a different value: inf
    other = pin_dimensions(full, [False, False, False, True, False])
    o_free = np.flatnonzero(other.support)
    k = [list(o_free).index(i) for i in free]  # pinned's free dims inside other's support
    j = list(o_free).index(1)  # dim 1: pinned in ``pinned`` only, conditioned on
    So, mo = other.cov[np.ix_(o_free, o_free)], other.mean[o_free]
    g2 = So[np.ix_(k, [j])] / So[j, j]
    ref2 = kl_dense(mean[free], cov[np.ix_(free, free)], mo[k] - g2[:, 0] * mo[j],
                     So[np.ix_(k, k)] - g2 @ So[np.ix_([j], k)])
    assert pinned.kl(other) == pytest.approx(ref2, rel=1e-10)
    moved = Gaussian(np.where(mask, [0, 0, 0, 0.5, 0], mean), cov)  # dim 3 pinned at 0.5, other's at 0
    assert moved.kl(other) == np.inf


def test_repair_covariance_adds_minimal_jitter():
    """The eigenvalue repair adds exactly ``min_rcond eig_max - eig_min``: 3e-12 for a rank-1 matrix of ones,
    1 + 3e-12 for the indefinite [[1, 2], [2, 1]] (eigenvalues -1, 3), so that the smallest eigenvalue of the
    result is min_rcond times the largest.  Fails with any other factor or sign, or if eig_min is ignored."""
    cov = np.ones((3, 3))  # rank 1
    fixed, rep = repair_covariance(cov)
    assert rep.action == "jitter" and rep.jitter == pytest.approx(3e-12, rel=1e-3)
    np.linalg.cholesky(fixed)
    fixed, rep = repair_covariance(np.array([[1.0, 2.0], [2.0, 1.0]]))
    assert rep.action == "jitter" and rep.jitter == pytest.approx(1.0 + 3e-12, rel=1e-15, abs=0)
    np.testing.assert_array_equal(fixed, np.array([[1.0, 2.0], [2.0, 1.0]]) + rep.jitter * np.eye(2))
    eig = np.linalg.eigvalsh(fixed)
    assert eig[0] == pytest.approx(1e-12 * 3.0, rel=1e-3)
    fixed, rep = repair_covariance(np.diag([4.0, 1.0]))  # well conditioned: untouched
    assert rep.action == "none" and rep.jitter == 0.0
    np.testing.assert_array_equal(fixed, np.diag([4.0, 1.0]))


def test_scale_variances_keeps_correlations():
    from mpadapt import scale_variances

    g = Gaussian([0.0, 1.0, 2.0], [[1.0, 0.5, 0.2], [0.5, 2.0, 0.3], [0.2, 0.3, 1.5]])
    s = scale_variances(g, [1.0, 4.0, 1.0])
    np.testing.assert_allclose(np.diag(s.cov), [1.0, 8.0, 1.5])
    corr = lambda c: c / np.sqrt(np.outer(np.diag(c), np.diag(c)))  # noqa: E731
    np.testing.assert_allclose(corr(s.cov), corr(g.cov), rtol=1e-12)
    np.testing.assert_array_equal(s.mean, g.mean)
    with pytest.raises(ValueError, match="factors must be > 0"):
        scale_variances(g, [1.0, 0.0, 1.0])
