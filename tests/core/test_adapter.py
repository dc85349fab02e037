"""Two-sub-policy Adapter (Algorithm 1): joint dual gradient, estimators, gamma effect."""

import numpy as np
import pytest

from mpadapt import Adapter, Gaussian
from mpadapt.adapter import joint_dual


@pytest.mark.parametrize("expectation_term", [True, False])
def test_joint_dual_gradient_matches_finite_differences(expectation_term):
    rng = np.random.default_rng(0)
    f, ra, rj = rng.normal(size=(3, 200))
    x = np.log([0.7, 0.3])
    args = (f, ra, rj, 0.5, 0.4, 0.2, expectation_term)
    _, grad = joint_dual(x, *args)
    h = 1e-6
    fd = [(joint_dual(x + h * e, *args)[0] - joint_dual(x - h * e, *args)[0]) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


def test_joint_dual_value_against_direct_formula():
    rng = np.random.default_rng(1)
    f, ra, rj = rng.normal(size=(3, 50))
    e1, e2, g = 0.6, 1.3, 0.4
    psi = np.exp(f / (g + e1) + ra / e2)  # eq. 2.8
    direct = (-(psi @ rj) / psi.sum() + e1 * 0.5 + e2 * 0.4 + (g + e1) * np.log(np.mean(np.exp(f / (g + e1))))
              + e2 * np.log(np.mean(np.exp(ra / e2))))  # eq. 2.6
    assert joint_dual(np.log([e1, e2]), f, ra, rj, 0.5, 0.4, g)[0] == pytest.approx(direct, rel=1e-12)


def test_without_expectation_term_steps_meet_both_epsilons():
    rng = np.random.default_rng(2)
    pd = Gaussian(np.zeros(3), np.eye(3))
    opt = Adapter(pd, Gaussian(np.full(2, 0.5), 0.1 * np.eye(2)), pd, gamma=0.0, epsilon_w=0.3, epsilon_a=0.2,
                  expectation_term=False)
    w, a = opt.ask(400, rng)
    info = opt.tell(w, a, -np.sum((w - 1) ** 2, 1) - np.sum((a - 1) ** 2, 1))
    assert info["kl_step_w_sample"] == pytest.approx(0.3, rel=1e-5)
    assert info["kl_step_a_sample"] == pytest.approx(0.2, rel=1e-5)


@pytest.mark.parametrize("estimator", ["joint", "mean"])
def test_adapter_learns_activation_and_weights(estimator):
    rng = np.random.default_rng(4)
    pd = Gaussian(np.zeros(2), np.eye(2))
    opt = Adapter(pd, Gaussian([0.0], [[1.0]]), pd, gamma=0.0, epsilon_w=0.5, epsilon_a=0.5,
                  reward_estimator=estimator)
    for _ in range(25):
        w, a = opt.ask(200, rng)
        assert w.shape[0] == 200 * opt.rows_per_pair()
        opt.tell(w, a, -np.sum((w - 1.5) ** 2, 1) - (a[:, 0] + 2.0) ** 2)
    np.testing.assert_allclose(opt.policy_w.mean, 1.5, atol=0.15)
    assert opt.policy_a.mean[0] == pytest.approx(-2.0, abs=0.15)


def test_gamma_pulls_towards_target():
    def final_kl(gamma):
        rng = np.random.default_rng(5)
        pd = Gaussian(np.zeros(2), 0.1 * np.eye(2))
        opt = Adapter(Gaussian(np.zeros(2), np.eye(2)), Gaussian([0.5], [[0.1]]), pd, gamma=gamma,
                      epsilon_w=0.5, epsilon_a=0.5)
        for _ in range(20):
            w, a = opt.ask(200, rng)
            info = opt.tell(w, a, -np.sum((w - 2) ** 2, 1))
        return info["kl_target"]

    k0, k1, k2 = final_kl(0.0), final_kl(0.5), final_kl(5.0)
    assert k0 > k1 > k2


def test_forced_zero_in_samples_and_policy():
    rng = np.random.default_rng(6)
    pd = Gaussian(np.ones(4), np.eye(4))
    mask = np.array([False, False, True, True])
    opt = Adapter(pd, Gaussian([0.5], [[0.1]]), pd, gamma=1.0, epsilon_w=0.5, epsilon_a=0.5, forced_zero=mask)
    for _ in range(3):
        w, a = opt.ask(100, rng)
        assert np.all(w[:, 2:] == 0)
        info = opt.tell(w, a, -np.sum(w**2, 1))
    assert np.all(opt.policy_w.mean[2:] == 0) and np.isfinite(info["kl_target"])


def test_bad_estimator_and_row_count():
    pd = Gaussian([0.0], [[1.0]])
    with pytest.raises(ValueError, match="reward_estimator='best' is unknown; known: joint, mean"):
        Adapter(pd, pd, pd, 0.0, 0.5, 0.5, reward_estimator="best")
    opt = Adapter(pd, pd, pd, 0.0, 0.5, 0.5, reward_estimator="mean")
    w, a = opt.ask(10, np.random.default_rng(0))
    with pytest.raises(ValueError, match="expects the 30 rows"):
        opt.tell(w[:10], a[:10], np.zeros(10))


def test_constant_activation_rewards_keep_the_expectation_term_finite():
    """With the "mean" estimator on a reward that ignores a, R(a_i) is constant: eta_a is held, eta_w optimised."""
    rng = np.random.default_rng(8)
    pd = Gaussian(np.zeros(2), np.eye(2))
    opt = Adapter(pd, Gaussian([0.5], [[0.1]]), pd, gamma=0.0, epsilon_w=0.5, epsilon_a=0.5, reward_estimator="mean")
    w, a = opt.ask(200, rng)
    info = opt.tell(w, a, -np.sum((w - 1) ** 2, 1))
    assert info["dual_status"] == "joint"
    assert info["eta_a"] > 1e8 and info["ess_a"] == pytest.approx(200, rel=1e-9)  # uniform weights
    assert np.all(np.isfinite(opt.policy_w.mean)) and info["eta_w"] > 1e-6


def test_joint_dual_optimum_is_stationary():
    """At the returned temperatures the joint dual's gradient vanishes (interior optimum, eq. 2.6)."""
    rng = np.random.default_rng(9)
    pd = Gaussian(np.zeros(3), np.eye(3))
    opt = Adapter(pd, Gaussian(np.zeros(2), np.eye(2)), pd, gamma=0.0, epsilon_w=0.3, epsilon_a=0.3)
    w, a = opt.ask(500, rng)
    r = -np.sum((w - 1) ** 2, 1) - np.sum((a + 1) ** 2, 1)
    info = opt.tell(w, a, r)
    assert info["dual_status"] == "joint"
    _, grad = joint_dual(np.log([info["eta_w"], info["eta_a"]]), r, r, r, 0.3, 0.3, 0.0)
    np.testing.assert_allclose(grad, 0.0, atol=1e-4)
    assert info["dual"] < joint_dual(np.log([info["eta_w"], info["eta_a"]]) + 0.1, r, r, r, 0.3, 0.3, 0.0)[0]
