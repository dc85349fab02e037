"""task=custom by import path and the Task protocol."""

import numpy as np
import pytest

from mpadapt import tasks
from mpadapt.experiment import ConfigError, identity, normalise
from mpadapt.gaussian import Gaussian
from mpadapt.tasks.protocol import TaskProtocol, check_task

from .conftest import ROOT


class Bowl:
    """Not a Task subclass: only the protocol's required members."""

    name = "bowl"

    def __init__(self, dim=2, centre=1.0):
        self.dim_w = int(dim)
        self.centre = float(centre)
        self.demo_policy = Gaussian(np.zeros(self.dim_w), np.eye(self.dim_w))

    def evaluate(self, w, a=None, rng=None):
        d = np.linalg.norm(np.asarray(w) - self.centre, axis=1)
        return {"reward": -d ** 2, "distance": d, "success": d < 0.2}


class NotBatched(Bowl):
    def evaluate(self, w, a=None, rng=None):
        return {"reward": 0.0}


def make_bowl(dim=3):
    return Bowl(dim=dim)


TARGET = f"{__name__}:Bowl"


def _cfg(task):
    return dict(gamma=0.0, epsilon=0.5, epsilon_w=0.5, epsilon_a=0.5, delta=0.0, n_samples=20, n_iterations=2,
                eval_samples=20, seed=0, repeats=1, n_jobs=1, dask_address=None, results_dir="/tmp/unused",
                verbose=0, experiment=None, report=None, task=task, algorithm={"name": "reps"})


def test_custom_loads_by_import_path_with_params():
    task = tasks.make("custom", target=TARGET, params={"dim": 4, "centre": 2.0})
    assert isinstance(task, tasks.Task) and task.dim_w == 4 and isinstance(task, TaskProtocol)
    out = task.evaluate(np.full((3, 4), 2.0))
    assert np.allclose(out["reward"], 0) and out["success"].all()
    assert tasks.make("custom", target=f"{__name__}:make_bowl").dim_w == 3


def test_custom_errors_name_the_key():
    with pytest.raises(ValueError, match="task.target is missing"):
        tasks.make("custom")
    with pytest.raises(ValueError, match="did you mean centre"):
        tasks.make("custom", target=TARGET, params={"centr": 1})
    with pytest.raises(ValueError, match="cannot import"):
        tasks.make("custom", target="no_such_module_xyz:Task")
    with pytest.raises(ValueError, match="has no 'Nope'"):
        tasks.make("custom", target=f"{__name__}:Nope")
    with pytest.raises(ValueError, match="not an import path"):
        tasks.make("custom", target="a:b:c")
    with pytest.raises(ValueError, match="not batched"):
        tasks.make("custom", target=f"{__name__}:NotBatched")


def test_custom_target_may_name_a_registered_task():
    task = tasks.make("custom", target="toy_gamma", params={"target_std": 0.5})
    assert task.name == "toy_gamma"


def test_normalise_accepts_custom_and_the_params_are_in_the_identity():
    cfg = normalise(_cfg({"name": "custom", "target": TARGET, "params": {"centre": 2.0}}))
    other = normalise(_cfg({"name": "custom", "target": TARGET, "params": {"centre": 3.0}}))
    assert identity(cfg, 0) != identity(other, 0)
    with pytest.raises(ConfigError, match="task.params.centr is not a parameter"):
        normalise(_cfg({"name": "custom", "target": TARGET, "params": {"centr": 2.0}}))
    with pytest.raises(ConfigError, match="did you mean target"):
        normalise(_cfg({"name": "custom", "targt": TARGET}))


def test_check_task_names_what_is_missing():
    class Empty:
        pass

    with pytest.raises(ValueError, match="lacks name, dim_w, demo_policy, evaluate"):
        check_task(Empty())


@pytest.mark.slow
def test_custom_runs_from_the_command_line(tmp_path, cli):
    out = cli(["run", "task=custom", f"task.target={TARGET}", "task.params.centre=2.0", "algorithm=reps",
               "n_iterations=3", "n_samples=20", "eval_samples=20", "verbose=0"], ROOT, tmp_path)
    assert out.returncode == 0
    ls = cli(["ls"], tmp_path, tmp_path).stdout
    assert "custom" in ls and "complete" in ls
    bad = cli(["run", "task=custom", f"task.target={TARGET}", "task.params.centr=2.0", "verbose=0"],
              ROOT, tmp_path, check=False)
    assert bad.returncode == 2 and "did you mean centre" in bad.stderr


class Exploding(Bowl):
    def __init__(self, dim=2):
        raise RuntimeError("the robot is not plugged in")


class LosesRewards(Bowl):
    """Passes the two-sample probe, then returns one reward too few (a batching bug in a user's task)."""

    def evaluate(self, w, a=None, rng=None):
        out = super().evaluate(w, a, rng)
        return out if len(w) <= 2 else {**out, "reward": out["reward"][:-1]}


class NaNRewards(Bowl):
    def evaluate(self, w, a=None, rng=None):
        out = super().evaluate(w, a, rng)
        return out if len(w) <= 2 else {**out, "reward": np.full(len(w), np.nan)}


def test_a_users_task_that_fails_is_one_line():
    """A constructor that raises is a ValueError naming task.target (exit 2 in the CLI); rewards that do not fit
    the samples stop the run with a TaskOutputError naming the task (exit 1), not a traceback from the optimiser."""
    from mpadapt.runner import TaskOutputError, execute

    with pytest.raises(ValueError, match=r"task.target='.*:Exploding': building the task raised RuntimeError: "
                                         r"the robot is not plugged in"):
        tasks.make("custom", target=f"{__name__}:Exploding")
    for cls, match in ((LosesRewards, r"rewards of shape \(19,\) for 20 samples"),
                       (NaNRewards, r"returned 20 non-finite rewards of 20")):
        with pytest.raises(TaskOutputError, match=match):
            execute({"name": "custom", "target": f"{__name__}:{cls.__name__}"}, {"name": "reps"}, 0.0, 0.5, 0.5,
                    0.0, 20, 2, 0, 0, eval_samples=10)
