"""Basis functions, ridge fits and trajectory distributions."""

import numpy as np
import pytest

from mpadapt import Gaussian, RBFBasis, fit_weights, learn_demo_policy
from mpadapt.primitives import demo_covariance, shrinkage_intensity, trajectory_kl


def test_basis_is_eq_2_1():
    b = RBFBasis(5, 11, width=7.0, centers=np.linspace(0, 1, 5))
    t = np.linspace(0, 1, 11)
    np.testing.assert_allclose(b.phi, np.exp(-7.0 * (t[:, None] - np.linspace(0, 1, 5)) ** 2), rtol=1e-14)


@pytest.mark.parametrize("normalized", [False, True])
def test_analytic_derivatives_match_finite_differences(normalized):
    b = RBFBasis(8, 2001, normalized=normalized, duration=2.0)
    dt = 2.0 / 2000
    fd1 = np.gradient(b.phi, dt, axis=0)
    fd2 = np.gradient(b.dphi, dt, axis=0)
    scale1, scale2 = np.abs(b.dphi).max(), np.abs(b.ddphi).max()
    np.testing.assert_allclose(b.dphi[5:-5], fd1[5:-5], atol=1e-4 * scale1)
    np.testing.assert_allclose(b.ddphi[5:-5], fd2[5:-5], atol=1e-4 * scale2)
    if normalized:
        np.testing.assert_allclose(b.phi.sum(1), 1.0, rtol=1e-12)


def test_fit_reproduces_representable_trajectory_exactly():
    b = RBFBasis(10, 100)
    w_true = np.random.default_rng(0).normal(size=30)
    y = b.trajectories(w_true, 3)
    np.testing.assert_allclose(fit_weights(b, y, ridge=1e-12), w_true, atol=1e-5)


def test_fitted_demonstrations_reproduce_smooth_demos():
    b = RBFBasis(10, 200)
    t = np.linspace(0, 1, 200)
    shifts = np.linspace(-0.2, 0.2, 6)
    demos = np.stack([np.stack([np.sin(np.pi * t) + s, np.cos(0.5 * np.pi * t) * (1 + s)], 1) for s in shifts])
    w = fit_weights(b, demos)
    err = np.abs(b.trajectories(w, 2) - demos).max()
    assert err < 2e-2  # stated tolerance: 2 cm-rad for smooth demos, 10 basis functions


def test_weights_are_joint_major():
    b = RBFBasis(4, 20)
    w = np.zeros(8)
    w[4:] = 1.0  # only joint 1
    y = b.trajectories(w, 2)
    assert np.all(y[:, 0] == 0) and np.all(y[:, 1] > 0)


def test_learn_demo_policy_and_band():
    b = RBFBasis(6, 50)
    rng = np.random.default_rng(1)
    w = rng.normal(size=(400, 12))
    pd = learn_demo_policy(b, b.trajectories(w, 2), ridge=1e-10, prior="ridge", cov_reg=0.0)
    np.testing.assert_allclose(pd.mean, w.mean(0), atol=1e-6)
    np.testing.assert_allclose(pd.cov, np.cov(w.T), atol=1e-5)
    mean, std = b.trajectory_distribution(pd, 2)
    samples = b.trajectories(pd.sample(20000, rng), 2)
    np.testing.assert_allclose(samples.mean(0), mean, atol=0.05)
    np.testing.assert_allclose(samples.std(0), std, rtol=0.03)


def test_bad_demo_shape():
    with pytest.raises(ValueError, match="n_demos >= 2"):
        learn_demo_policy(RBFBasis(3, 10), np.zeros((10, 2)))


def test_integer_weights_give_float_trajectories():
    b = RBFBasis(5, 20)
    np.testing.assert_allclose(b.trajectories(np.arange(5), 1), b.trajectories(np.arange(5.0), 1))
    assert np.abs(b.trajectories(np.arange(5), 1)).max() > 1.0


# ------------------------------------------------------------ demonstration prior
def _few_demos(n_demos=10, n_basis=10, n_dofs=5, seed=0):
    """Fewer demonstrations than weights: a rank-(n_demos - 1) sample covariance."""
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(n_demos, 3))
    mix = rng.normal(size=(3, n_dofs * n_basis))
    return z @ mix + 0.05 * rng.normal(size=(n_demos, n_dofs * n_basis))


def test_shrinkage_keeps_variances_and_shrinks_correlations():
    """(1 - rho) S + rho diag(S): the diagonal equals S's, off-diagonals are (1 - rho) S, full rank."""
    w = _few_demos()
    s = np.cov(w.T)
    cov, rho = demo_covariance(w, 5, "shrinkage", 0.3, cov_reg=0.0)
    assert rho == 0.3
    np.testing.assert_allclose(np.diag(cov), np.diag(s), rtol=1e-12)
    off = ~np.eye(50, dtype=bool)
    np.testing.assert_allclose(cov[off], 0.7 * s[off], rtol=1e-12)
    assert np.linalg.eigvalsh(cov).min() >= 0.3 * np.diag(s).min() * 0.999  # rho diag(S) floors the spectrum


def test_shrinkage_intensity_estimate():
    """Schaefer-Strimmer rho: near 0 for plentiful correlated data, near 1 for independent weights."""
    rng = np.random.default_rng(3)
    corr = rng.normal(size=(2000, 1)) @ np.ones((1, 6)) + 0.3 * rng.normal(size=(2000, 6))
    assert shrinkage_intensity(corr) < 0.01
    indep = rng.normal(size=(30, 6))
    assert shrinkage_intensity(indep) > 0.5
    assert 0.0 <= shrinkage_intensity(_few_demos()) <= 1.0
    assert shrinkage_intensity(np.ones((5, 4))) == 1.0  # nothing varies


def test_floor_adds_a_fraction_of_each_joints_mean_variance():
    """S + f v_j I on joint j's block, v_j = mean diagonal of S over that block."""
    w = _few_demos()
    s = np.cov(w.T)
    cov, f = demo_covariance(w, 5, "floor", 0.1, cov_reg=0.0)
    v = np.diag(s).reshape(5, 10).mean(1)
    np.testing.assert_allclose(cov - s, np.diag(np.repeat(0.1 * v, 10)), atol=1e-15)


def test_prior_kl_scale_is_set_by_the_demonstrations_not_the_regulariser():
    """Widening 30 of 50 variances 4x costs tens of nats under the shrinkage prior, thousands under a 1e-6 ridge."""
    from mpadapt import scale_variances
    w = _few_demos()
    b = RBFBasis(10, 50)
    demos = b.trajectories(w, 5)
    factors = np.ones((5, 10))
    factors[:, 2:8] = 4.0
    kls = {}
    for prior in ("shrinkage", "ridge"):
        pd = learn_demo_policy(b, demos, ridge=1e-10, prior=prior)
        kls[prior] = scale_variances(pd, factors.ravel()).kl(pd)
    assert 10 < kls["shrinkage"] < 100
    assert kls["ridge"] > 1000


@pytest.mark.parametrize("kwargs, match", [
    ({"prior": "lw"}, r"task.prior='lw' is unknown; allowed: shrinkage, floor, ridge"),
    ({"prior": "shrinkage", "prior_strength": 1.5}, r"task.prior_strength=1.5 must be a number in \[0, 1\]"),
    ({"prior": "floor", "prior_strength": "auto"}, r"task.prior_strength='auto' must be a number > 0 for prior=floor"),
    ({"prior": "floor", "prior_strength": 0.0}, r"must be a number > 0 for prior=floor"),
])
def test_bad_prior_keys(kwargs, match):
    with pytest.raises(ValueError, match=match):
        learn_demo_policy(RBFBasis(4, 20), np.random.default_rng(0).normal(size=(5, 20, 2)), **kwargs)


# ------------------------------------------------------------ trajectory KL
def _per_step_kl_loop(phi, p, q, n_dofs):
    """Reference: build each step's marginal Gaussian and use Gaussian.kl (eq. A.5)."""
    kls = []
    for t in range(phi.shape[0]):
        m = np.kron(np.eye(n_dofs), phi[t][None, :])  # (n_dofs, n_dofs * n_basis): y_t = M w
        kls.append(Gaussian(m @ p.mean, m @ p.cov @ m.T).kl(Gaussian(m @ q.mean, m @ q.cov @ m.T)))
    return float(np.mean(kls))


def test_trajectory_kl_equals_per_step_loop():
    """Batch over steps equals a loop of per-step Gaussian KLs; zero for equal policies."""
    rng = np.random.default_rng(2)
    b = RBFBasis(6, 30)
    a1, a2 = rng.normal(size=(18, 18)), rng.normal(size=(18, 18))
    p = Gaussian(rng.normal(size=18), a1 @ a1.T / 18 + 0.1 * np.eye(18))
    q = Gaussian(rng.normal(size=18), a2 @ a2.T / 18 + 0.1 * np.eye(18))
    np.testing.assert_allclose(trajectory_kl(b.phi, p, q, 3), _per_step_kl_loop(b.phi, p, q, 3), rtol=1e-10)
    assert abs(trajectory_kl(b.phi, p, p, 3)) < 1e-10


def test_trajectory_kl_does_not_grow_with_the_basis():
    """The same 1-D trajectory offset costs the same trajectory KL with 5 or 20 basis functions."""
    kls = []
    for n_basis in (5, 20):
        b = RBFBasis(n_basis, 100, normalized=True)
        q = Gaussian(np.zeros(n_basis), 0.04 * np.eye(n_basis))
        p = Gaussian(0.1 * np.ones(n_basis), 0.04 * np.eye(n_basis))  # normalised basis: y shifts by 0.1 everywhere
        kls.append(trajectory_kl(b.phi, p, q, 1))
        w_kl = p.kl(q)
        assert w_kl == pytest.approx(n_basis * 0.125)  # the weight-space KL grows with n_basis
    assert kls[0] == pytest.approx(kls[1], rel=0.5)


def test_trajectory_kl_of_a_pinned_joint_conditions_the_target():
    """A joint pinned at 0 in p: the KL is over the other joints of q conditioned on it (per-step loop)."""
    rng = np.random.default_rng(4)
    b = RBFBasis(5, 20)
    a = rng.normal(size=(10, 10))
    q = Gaussian(rng.normal(size=10), a @ a.T / 10 + 0.2 * np.eye(10))
    p_full = Gaussian(rng.normal(size=10), 0.3 * np.eye(10))
    from mpadapt.gaussian import pin_dimensions
    mask = np.r_[np.zeros(5, bool), np.ones(5, bool)]
    p = pin_dimensions(p_full, mask)
    expected = []
    for t in range(b.n_steps):
        m = np.kron(np.eye(2), b.phi[t][None, :])
        mq, cq = m @ q.mean, m @ q.cov @ m.T
        gain = cq[0, 1] / cq[1, 1]
        cond = Gaussian([mq[0] + gain * (0.0 - mq[1])], [[cq[0, 0] - gain * cq[1, 0]]])
        expected.append(Gaussian([b.phi[t] @ p.mean[:5]], [[b.phi[t] @ p.cov[:5, :5] @ b.phi[t]]]).kl(cond))
    np.testing.assert_allclose(trajectory_kl(b.phi, p, q, 2), np.mean(expected), rtol=1e-10)
