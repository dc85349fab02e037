"""Library errors name the config key, the value and what is allowed (the CLI passes them on as they are)."""

import numpy as np
import pytest

from mpadapt import ActivationMap, Adapter, Gaussian, tasks
from mpadapt.runner import algorithm_options, build_optimizer

PD = Gaussian([0.0], [[1.0]])


@pytest.mark.parametrize("kwargs, match", [
    ({"reward_estimator": "best"}, r"^algorithm\.reward_estimator='best' is unknown; known: joint, mean$"),
    ({"reward_estimator": None}, r"^algorithm\.reward_estimator=None is unknown; known: joint, mean$"),
    ({"expectation_term": "maybe"}, r"^algorithm\.expectation_term='maybe' is not allowed; allowed: true or false$"),
    ({"delta_a": 1.5}, r"^algorithm\.delta_a=1\.5 must lie in \[0, 1\)$"),
    ({"gamma": -1.0}, r"^gamma=-1\.0 must lie in \[0, 1e\+100\]$"),
    ({"gamma": 1e101}, r"^gamma=1e\+101 must lie in \[0, 1e\+100\]$"),
    ({"epsilon_a": 0.0}, r"^epsilon_a=0\.0 must be > 0$"),
])
def test_adapter_errors(kwargs, match):
    args = {"gamma": 0.0, "epsilon_w": 0.5, "epsilon_a": 0.5, **kwargs}
    with pytest.raises(ValueError, match=match):
        Adapter(PD, PD, PD, **args)


def test_adapter_accepts_numpy_bool():
    Adapter(PD, PD, PD, 0.0, 0.5, 0.5, expectation_term=np.bool_(False))


def test_unknown_activation_kind():
    with pytest.raises(ValueError, match=r"^task\.activation_kind='rbf' is unknown; allowed: per_weight, per_basis, "
                                         r"sigmoid_diff, constant$"):
        ActivationMap("rbf", 1, 1)
    with pytest.raises(ValueError, match=r"^task\.activation_kind='per_joint' is unknown; allowed: per_weight"):
        tasks.make("hole_reach", activation_kind="per_joint")


def test_algorithm_options_of_an_unknown_method():
    """(What the options are: tests/methods/test_protocol.py.)"""
    known = "adapter, reps, cmaes, conditioning, cpromp"
    with pytest.raises(ValueError, match=rf"^algorithm='cma' is unknown; known: {known}$"):
        algorithm_options("cma")


@pytest.mark.parametrize("task_kwargs, algorithm, match", [
    ({}, {"name": "cma"}, r"^algorithm='cma' is unknown; known: adapter, reps, cmaes, conditioning, cpromp$"),
    ({}, {"name": "adapter", "reward_estimatr": "mean"},
     r"^algorithm\.reward_estimatr is not a key of algorithm=adapter; known: delta_a, reward_estimator, "
     r"expectation_term, gamma_a \(algorithm=adapter reads gamma, epsilon_w, epsilon_a, delta, n_samples, "
     r"n_iterations of the top-level keys\)$"),
    ({}, {"name": "reps", "delta_a": 0.1}, r"^algorithm\.delta_a is not a key of algorithm=reps; known: \(none\) "
     r"\(algorithm=reps reads gamma, epsilon_w, delta, n_samples, n_iterations of the top-level keys, not "
     r"epsilon_a\)$"),
    ({}, {"name": "cmaes", "epsilon": 0.5}, r"^algorithm\.epsilon is not a key of algorithm=cmaes; known: sigma0, "
     r"search \(algorithm=cmaes reads gamma, n_samples, n_iterations of the top-level keys, not epsilon, "
     r"epsilon_w, epsilon_a, delta\)$"),
    ({}, {"name": "adapter", "reward_estimator": "best"}, r"^algorithm\.reward_estimator='best' is unknown"),
    ({"use_activation": False}, {"name": "adapter"},
     r"^algorithm=adapter needs activations and task='hole_reach' has none; allowed: algorithm=reps"),
])
def test_build_optimizer_errors(task_kwargs, algorithm, match):
    task = tasks.make("hole_reach", **task_kwargs)
    with pytest.raises(ValueError, match=match):
        build_optimizer(task, algorithm, 0.0, 0.5, 0.5, 0.0)


def test_build_optimizer_passes_the_options():
    task = tasks.make("toy_gamma")
    opt = build_optimizer(task, {"name": "adapter", "reward_estimator": "mean", "delta_a": 0.2,
                                 "expectation_term": False}, 0.5, 0.4, 0.3, 0.1)
    assert (opt.reward_estimator, opt.delta_a, opt.expectation_term) == ("mean", 0.2, False)
    assert (opt.gamma, opt.epsilon_w, opt.epsilon_a, opt.delta) == (0.5, 0.4, 0.3, 0.1)
