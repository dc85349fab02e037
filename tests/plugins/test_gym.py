"""task=gym on the small black-box environments of tests/plugins/envs.py."""

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="pip install -e '.[gym]'")

from mpadapt import tasks  # noqa: E402
from mpadapt.experiment import ConfigError, identity, normalise  # noqa: E402
from mpadapt.runner import execute  # noqa: E402

ENV = "tests.plugins.envs:ParamTarget-v0"


def _run(gamma, n_iterations, **task):
    return execute({"name": "gym", "env_id": ENV, **task}, {"name": "reps"}, gamma, 0.5, 0.5, 0.0, 30,
                   n_iterations, 0, 0, eval_samples=50)


def test_gym_return_improves_over_a_reduced_run():
    res = _run(0.0, 12)
    first, last = res.metrics[0]["reward_mean"], res.metrics[-1]["reward_mean"]
    # seeded: the initial policy N(0, 2.5^2 I) averages about -25; 12 x 30 episodes get within about 1
    assert first < -12 and last > -2.0 and last > first + 10
    ev = {e["policy"]: e for e in res.evaluation}
    assert ev["optimized"]["success_rate"] > ev["demo"]["success_rate"]
    assert "episode_length_mean" in ev["optimized"]


def test_gym_kl_target_is_the_initial_policy_unless_given():
    task = tasks.make("gym", env_id=ENV)
    assert task.demo_policy is task.init_policy_w() and task.describe()["kl_target"] == "init"
    far = _run(0.0, 8)
    near = _run(10.0, 8)  # KL to the initial policy: stays near it
    assert near.metrics[-1]["kl_target"] < far.metrics[-1]["kl_target"]
    given = tasks.make("gym", env_id=ENV, demo_mean=[1.0, 1.5, 2.0], demo_std=0.1)
    assert np.allclose(given.demo_policy.mean, [1.0, 1.5, 2.0]) and given.init_policy_w() is given.demo_policy


def test_gym_kl_target_from_a_file_of_demonstrations(tmp_path):
    demos = np.random.default_rng(0).normal([1.0, 1.5, 2.0], 0.2, size=(8, 3))
    np.save(tmp_path / "demos.npy", demos)
    task = tasks.make("gym", env_id=ENV, demo_file=str(tmp_path / "demos.npy"), init_std=2.0)
    assert np.allclose(task.demo_policy.mean, demos.mean(0))
    assert np.allclose(np.diag(task.init_policy_w().cov), 4.0)
    np.savetxt(tmp_path / "bad.txt", demos[:, :2])
    with pytest.raises(ValueError, match="dimension 2"):
        tasks.make("gym", env_id=ENV, demo_file=str(tmp_path / "bad.txt"))


@pytest.mark.slow  # joblib's worker processes, 1.2-1.5 s
def test_gym_episodes_do_not_depend_on_n_jobs():
    w = np.random.default_rng(1).normal(size=(6, 3))
    serial = tasks.make("gym", env_id=ENV).evaluate(w)["reward"]
    par = tasks.make("gym", env_id=ENV, n_jobs=2, parallel_above_s=0.0)
    par._serial_s = 1.0  # as if a serial batch had been slow: the next one goes to joblib
    assert np.allclose(par.evaluate(w)["reward"], serial)


def test_gym_multi_step_episodes_repeat_the_action():
    task = tasks.make("gym", env_id="tests.plugins.envs:Walk-v0")
    out = task.evaluate(np.array([[1.0, 1.0], [0.0, 1.0]]))
    assert np.allclose(out["reward"], [0.0, -5.0]) and np.allclose(out["episode_length"], 5)


def _cfg(task):
    return dict(gamma=0.0, epsilon=0.5, epsilon_w=0.5, epsilon_a=0.5, delta=0.0, n_samples=20, n_iterations=2,
                eval_samples=20, seed=0, repeats=1, n_jobs=1, dask_address=None, results_dir="/tmp/unused",
                verbose=0, experiment=None, report=None, task=task, algorithm={"name": "reps"})


def test_gym_config_errors_and_identity():
    with pytest.raises(ConfigError, match="task.env_id is missing"):
        normalise(_cfg({"name": "gym"}))
    with pytest.raises(ConfigError, match="NoSuchEnv"):
        normalise(_cfg({"name": "gym", "env_id": "NoSuchEnv-v0"}))
    with pytest.raises(ConfigError, match="did you mean env_id"):
        normalise(_cfg({"name": "gym", "env_idd": ENV}))
    a = normalise(_cfg({"name": "gym", "env_id": ENV, "n_jobs": 1}))
    b = normalise(_cfg({"name": "gym", "env_id": ENV, "n_jobs": 2}))
    assert identity(a, 0) == identity(b, 0)  # processes per batch do not change results


def test_a_task_key_given_at_the_top_level_points_to_task_dot_key():
    cfg = dict(_cfg({"name": "gym", "env_id": ENV}), env_id=ENV)
    with pytest.raises(ConfigError, match="did you mean task.env_id"):
        normalise(cfg)


def test_a_non_numeric_gym_setting_names_its_key():
    with pytest.raises(ValueError, match=r"task.n_jobs='oops' is not allowed; allowed: an integer"):
        tasks.make("gym", env_id=ENV, n_jobs="oops")
