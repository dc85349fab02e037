"""Combination (eq. 2.10), activation maps, ProMP blending (A.10-A.11)."""

import numpy as np
import pytest

from mpadapt import ActivationMap, Gaussian, blend, combine


def _pair():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 4, 4))
    return Gaussian(rng.normal(size=4), a @ a.T + np.eye(4)), Gaussian(rng.normal(size=4), b @ b.T + np.eye(4))


def test_combine_extremes_are_exact():
    star, demo = _pair()
    assert combine(star, demo, 0.0) == demo
    assert combine(star, demo, 1.0) == star


def test_combine_matches_sum_of_independent_scaled_gaussians():
    star, demo = _pair()
    act = np.array([0.2, 0.9, 0.5, 0.0])
    c = combine(star, demo, act)
    rng = np.random.default_rng(1)
    x = act * star.sample(200_000, rng) + (1 - act) * demo.sample(200_000, rng)  # eq. A.2/A.3
    np.testing.assert_allclose(x.mean(0), c.mean, atol=0.02)
    np.testing.assert_allclose(np.cov(x.T), c.cov, atol=0.05)


def test_combine_rejects_activation_outside_unit_interval():
    star, demo = _pair()
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        combine(star, demo, 1.5)


def test_activation_map_kinds():
    m = ActivationMap("per_basis", n_dofs=2, n_basis=4, binarize=True, pin_ends=True)
    out = m(np.array([[0.9, 0.7, 0.2, 0.8]]))
    np.testing.assert_array_equal(out, [[0, 1, 0, 0, 0, 1, 0, 0]])
    c = ActivationMap("constant", 2, 3)
    np.testing.assert_allclose(c([[1.7]]), np.ones((1, 6)))  # clipped
    s = ActivationMap("sigmoid_diff", 1, 5, steepness=200.0)
    np.testing.assert_allclose(s([[0.3, 0.7]]), [[0, 0, 1, 0, 0]], atol=1e-4)  # sigmoid(-10) = 4.5e-5
    pw = ActivationMap("per_weight", 2, 2)
    assert pw.dim == 4
    with pytest.raises(ValueError, match="known: per_weight, per_basis"):
        ActivationMap("rbf", 1, 1)


def test_blend_closed_form_and_equal_weights():
    means = np.array([[[0.0], [1.0]], [[2.0], [3.0]]])  # 2 primitives, 2 steps, 1-D
    covs = np.array([[[[1.0]], [[1.0]]], [[[3.0]], [[1.0]]]])
    act = np.array([[1.0, 1.0], [1.0, 0.5]])
    mean, cov = blend(means, covs, act)
    # step 0: precisions 1 and 1/3 -> var 3/4, mean 3/4 (0*1 + 2/3) = 0.5
    assert cov[0, 0, 0] == pytest.approx(0.75) and mean[0, 0] == pytest.approx(0.5)
    # step 1: precisions 1 and 0.5 -> var 2/3, mean 2/3 (1 + 1.5) = 5/3
    assert cov[1, 0, 0] == pytest.approx(2 / 3) and mean[1, 0] == pytest.approx(5 / 3)
    with pytest.raises(ValueError, match="at least one activation"):
        blend(means, covs, np.zeros((2, 2)))


def test_toy_task_combined_policy_is_the_optimised_one():
    from mpadapt import tasks
    from mpadapt.runner import execute

    res = execute({"name": "toy_gamma"}, {"name": "adapter"}, 0.0, 0.5, 0.5, 0.0, 100, 15, 0, 0, eval_samples=10)
    assert res.policies["combined"] == res.policies["optimized"]
    # gamma = 0 reaches the optimum (2, 2) of the toy reward (Fig 3.3a)
    np.testing.assert_allclose(res.policies["optimized"].mean, tasks.make("toy_gamma").optimum, atol=0.05)
    assert res.metrics[-1]["reward_policy_mean"] > -0.01
