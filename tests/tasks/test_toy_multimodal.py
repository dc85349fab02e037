"""The multimodal toy problem of Figure 3.2: equal optima, the one under pi_d removed, activations inert."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from mpadapt import tasks
from mpadapt.tasks.toy_multimodal import ToyMultimodal

CONF = Path(__file__).resolve().parents[2] / "conf" / "task" / "toy_multimodal.yaml"


@pytest.fixture
def task():
    return ToyMultimodal()


def test_every_present_optimum_is_equally_good_and_the_target_one_is_gone(task):
    """48 bumps of a 7 x 7 grid, each peak = height to 1e-4; at pi_d's mean the reward is below 1e-4."""
    assert task.centers.shape == (48, 2)
    peaks = task.evaluate(task.centers)["reward"]
    np.testing.assert_allclose(peaks, 1.0, atol=1e-4)
    assert peaks.max() - peaks.min() < 1e-4
    np.testing.assert_allclose(task.removed, [-2.0, 2.0])
    assert task.evaluate(task.demo_policy.mean[None])["reward"][0] < 1e-4
    # between two bumps the reward is low: the landscape is multimodal
    assert task.evaluate(np.array([[0.5, 0.5]]))["reward"][0] < 0.01  # 4 exp(-6.25)


def test_reward_is_the_sum_of_bumps_batch_equals_loop(task):
    rng = np.random.default_rng(0)
    w = rng.uniform(-4, 4, size=(64, 2))
    batch = task.evaluate(w)["reward"]
    loop = [sum(np.exp(-0.5 * np.sum((x - c) ** 2) / 0.2 ** 2) for c in task.centers) for x in w]
    np.testing.assert_allclose(batch, loop, rtol=1e-12)


def test_activations_do_not_act_and_terms_have_their_meaning(task):
    rng = np.random.default_rng(1)
    w = rng.normal(size=(10, 2))
    a = rng.normal(size=(10, 1))
    np.testing.assert_array_equal(task.evaluate(w, a, rng)["reward"], task.evaluate(w)["reward"])
    out = task.evaluate(np.array([[-2.0 + 0.6, 2.0], [-1.0, 2.0]]))
    np.testing.assert_allclose(out["target_mahalanobis"], [1.0, 1.0 / 0.6])  # target_std = 0.6
    np.testing.assert_allclose(out["bump_distance"], [0.4, 0.0], atol=1e-12)
    assert not out["collision"].any()


def test_initial_policy_is_wide_and_the_target_is_pi_d(task):
    np.testing.assert_allclose(task.init_policy_w().cov, 9.0 * np.eye(2))
    np.testing.assert_allclose(task.demo_policy.cov, 0.36 * np.eye(2))
    assert task.dim_w == 2 and task.dim_a == 1


def test_config_keys_are_the_constructor_arguments():
    cfg = yaml.safe_load(CONF.read_text())
    t = tasks.make(cfg.pop("name"), **cfg)
    np.testing.assert_allclose(t.demo_policy.mean, [-2.0, 2.0])


def test_bad_values_name_the_key():
    with pytest.raises(ValueError, match=r"task.target_mean=\[-2.5, 2.0\] must be a grid point"):
        ToyMultimodal(target_mean=(-2.5, 2.0))
    with pytest.raises(ValueError, match=r"task.width=0"):
        ToyMultimodal(width=0)
    with pytest.raises(ValueError, match=r"task.grid_size=1 must be an integer >= 2"):
        ToyMultimodal(grid_size=1)
