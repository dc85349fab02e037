"""The 1-D trajectory task of Figures 2.1 and 3.4: demonstrations, rectangle, reward terms, activations, pinned ends."""

import inspect
from pathlib import Path

import numpy as np
import pytest
import yaml

from mpadapt import tasks
from mpadapt.runner import execute
from mpadapt.tasks import toy_traj1d as tt

CONF = Path(__file__).resolve().parents[2] / "conf" / "task" / "toy_traj1d.yaml"


@pytest.fixture(scope="module")
def task():
    return tasks.make("toy_traj1d")


def test_registry_dimensions_and_conf_defaults(task):
    """The registry builds it; the conf file's keys are the constructor's, with the same defaults."""
    assert isinstance(task, tt.ToyTraj1D) and task.name == "toy_traj1d"
    assert (task.dim_w, task.dim_a, task.n_dofs, task.basis.n_basis, task.n_steps) == (15, 2, 1, 15, 100)
    assert task.has_collisions and task.activation.kind == "sigmoid_diff" and task.activation.pinned_ends == (
        "start", "end")
    conf = yaml.safe_load(CONF.read_text())
    params = inspect.signature(tt.ToyTraj1D).parameters
    assert set(conf) == set(params)
    for key, value in conf.items():
        if key == "name":
            continue
        default = params[key].default
        if isinstance(default, tuple):
            default = list(default)
        assert value == default, key
    assert tuple(conf["obstacle"]) == tt.DEFAULT_OBSTACLE


def test_demos_are_seeded_cached_and_collide(task):
    """Demonstrations depend on demo_seed only, are cached, and every one of them runs into the rectangle."""
    again = tasks.make("toy_traj1d")
    assert again.demos is task.demos and not task.demos.flags.writeable
    assert not np.allclose(tasks.make("toy_traj1d", demo_seed=1).demos, task.demos)
    assert task.demos.shape == (8, 100, 1)
    assert task.step_collisions(task.demos[:, :, 0]).any(1).all()
    assert task.describe()["demo_collision_free"] == 0.0
    # pi_d's mean passes through the rectangle; at most a few percent of the replayed pi_d's samples miss it
    out = task.evaluate(task.demo_policy.mean[None, :])
    assert out["collision"][0] and 0.2 < out["collision_fraction"][0] < 0.31
    free = 1 - task.evaluate(task.demo_replay.sample(2000, np.random.default_rng(0)))["collision"].mean()
    assert free < 0.02


def test_reward_terms_of_hand_made_trajectories(task):
    """A flat line below the rectangle is free (reward = -acc only); one through it pays the penalty plus the
    step fraction, which is the share of steps with t in [0.35, 0.65]."""
    w = np.linalg.lstsq(task.basis.phi, np.full(100, 0.3), rcond=None)[0]
    w_hit = np.linalg.lstsq(task.basis.phi, np.full(100, 1.0), rcond=None)[0]
    out = task.evaluate_weights(np.stack([w, w_hit]))
    assert not out["collision"][0] and out["collision"][1]
    frac = np.mean((task.basis.t >= 0.35) & (task.basis.t <= 0.65))
    assert out["collision_fraction"][1] == pytest.approx(frac)
    acc = out["acc_cost"]
    np.testing.assert_allclose(out["reward"], -np.array([0.0, 1.0 + 4.0 * frac]) - 1e-4 * acc, rtol=1e-12)


def test_acceleration_cost_is_the_mean_squared_second_derivative(task):
    """acc_cost equals 1/T sum_t ydd_t^2 from the analytic basis derivative (float64)."""
    w = task.demo_policy.sample(5, np.random.default_rng(1))
    ydd = w @ task.basis.ddphi.T
    np.testing.assert_allclose(task.evaluate_weights(w)["acc_cost"], np.mean(ydd ** 2, axis=1), rtol=1e-10)


def test_batch_equals_loop(task):
    w = task.init_policy_w().sample(7, np.random.default_rng(2))
    batch = task.evaluate_weights(w)
    for i in range(7):
        one = task.evaluate_weights(w[i:i + 1])
        for key in batch:
            np.testing.assert_allclose(batch[key][i], one[key][0])


def test_pinned_ends_make_pi_plus_match_pi_d_exactly(task):
    """With pin_ends every combined sample starts and ends (position, velocity) where its pi_d sample does,
    and the Gaussian pi+ has pi_d's mean there, whatever pi* and the activations are."""
    rng = np.random.default_rng(3)
    w = task.init_policy_w().sample(50, rng) + 0.5  # far from pi_d
    a = np.tile([0.05, 0.95], (50, 1))
    w_d = task.demo_replay.sample(50, np.random.default_rng(4))
    plus = task.end_state_pin.apply(task.activation(a) * w + (1 - task.activation(a)) * w_d, w_d)
    for rows in (task.basis.phi[[0, -1]], task.basis.dphi[[0, -1]]):
        np.testing.assert_allclose(plus @ rows.T, w_d @ rows.T, atol=1e-10)
    pi_star = tasks.make("toy_traj1d").init_policy_w()
    pi_plus = task.combined_policy(type(pi_star)(pi_star.mean + 0.5, pi_star.cov), np.array([0.2, 0.8]))
    ends = task.basis.phi[[0, -1]]
    np.testing.assert_allclose(ends @ pi_plus.mean, ends @ task.demo_replay.mean, atol=1e-10)
    np.testing.assert_allclose(task.basis.phi[50] @ pi_plus.mean, task.basis.phi[50] @ (pi_star.mean + 0.5),
                               atol=0.02)  # in the middle pi+ is pi*


def test_activation_curve_is_a_difference_of_sigmoids(task):
    """Near 1 between t_on and t_off, near 0 outside, 0.5 at a switch (for a wide window)."""
    curve = task.activation_curve(np.array([0.2, 0.8]))
    t = task.basis.t
    assert curve.shape == (100,)
    assert np.all(curve[(t > 0.4) & (t < 0.6)] > 0.99) and np.all(curve[(t < 0.02) | (t > 0.98)] < 0.01)
    assert task.activation_curve(np.array([0.2, 0.8]), np.array([0.2]))[0] == pytest.approx(0.5, abs=0.01)
    used = task.activation.per_basis(np.array([[0.2, 0.8]]))[0]  # what pi+ uses, at the basis centres
    at_centres = task.activation_curve(np.array([[0.2, 0.8]]), task.basis.centers)[0]
    np.testing.assert_allclose(at_centres[1:-1], used[1:-1], atol=1e-12)
    assert used[0] == used[-1] == 0.0  # pinned ends

def test_without_activations():
    """use_activation=false: no lambda(a), dim_a 0, the combined policy is pi* itself; the Adapter refuses it."""
    t = tasks.make("toy_traj1d", use_activation=False)
    assert t.activation is None and t.dim_a == 0 and t.end_state_pin is None
    pol = t.init_policy_w()
    assert t.combined_policy(pol, np.zeros(0)) is pol
    with pytest.raises(ValueError, match="algorithm=adapter needs activations"):
        execute({"name": "toy_traj1d", "use_activation": False}, {"name": "adapter"}, 0.1, 0.5, 0.5, 0.0, 10, 1, 0, 0)


def test_optimisers_clear_the_rectangle():
    """A short REPS run (gamma = 0.01) and the Adapter (gamma = 0.1) make most samples of pi* and pi+ free,
    from a replayed pi_d of which under 2 % are; pi+'s mean starts and ends at pi_d's (seeded, 20 iterations)."""
    cfg = {"name": "toy_traj1d", "use_activation": False}
    res = execute(cfg, {"name": "reps"}, 0.01, 0.5, 0.5, 0.0, 100, 20, 0, 0, eval_samples=200)
    ev = {e["policy"]: e for e in res.evaluation}
    assert ev["optimized"]["collision_free_rate"] > 0.8 and ev["demo_replay"]["collision_free_rate"] < 0.05
    res = execute({"name": "toy_traj1d"}, {"name": "adapter"}, 0.1, 0.5, 0.5, 0.0, 100, 20, 0, 0, eval_samples=200)
    ev = {e["policy"]: e for e in res.evaluation}
    assert ev["combined"]["collision_free_rate"] > 0.8
    assert ev["combined"]["start_deviation_at_mean"] < 1e-9 and ev["combined"]["end_deviation_at_mean"] < 1e-9
    assert ev["optimized"]["start_deviation_at_mean"] > 0.05  # pi* itself moved its start


@pytest.mark.parametrize("key, value, match", [
    ("n_basis", 3, r"task.n_basis=3 must be an integer >= 5"),
    ("obstacle", [0.6, 0.7, 0.3, 2.0], r"task.obstacle=.* must have x_min < x_max"),
    ("activation_init_std", [0.1, 0.0], r"task.activation_init_std=.* must be a list of 2 positive numbers"),
    ("activation_steepness", 0, r"task.activation_steepness=0 must be a finite number > 0.0"),
    ("pin_ends", "middle", r"task.pin_ends='middle' is not allowed"),
    ("prior", "magic", r"task.prior='magic' is unknown; allowed: "),
    ("init_scale", 0.5, r"task.init_scale=0.5 must be a finite number >= 1.0"),
])
def test_bad_values_name_key_value_and_range(key, value, match):
    with pytest.raises(ValueError, match=match):
        tasks.make("toy_traj1d", **{key: value})


def test_a_config_name_must_be_this_task():
    with pytest.raises(ValueError, match=r"task.name='toy_gamma' does not match this task"):
        tt.ToyTraj1D(name="toy_gamma")
