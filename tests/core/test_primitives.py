"""Basis functions, ridge fits and trajectory distributions."""

import numpy as np
import pytest

from mpadapt import Gaussian, RBFBasis, fit_weights, learn_demo_policy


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
    pd = learn_demo_policy(b, b.trajectories(w, 2), ridge=1e-10, cov_reg=0.0)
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
