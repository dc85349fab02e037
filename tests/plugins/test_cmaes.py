"""algorithm=cmaes: pycma behind the ask/tell API, the same metrics in the store, KLs to pi_d recorded."""

import math

import numpy as np
import pytest

from mpadapt.cmaes import CMAES
from mpadapt.experiment import ConfigError, normalise
from mpadapt.gaussian import Gaussian
from mpadapt.runner import execute


def test_cmaes_minimises_a_quadratic_and_reports_the_info_keys():
    opt = CMAES(Gaussian(np.zeros(3), 4 * np.eye(3)), target_w=Gaussian(np.zeros(3), np.eye(3)))
    rng = np.random.default_rng(0)
    for _ in range(40):
        x = opt.ask(12, rng)
        info = opt.tell(x, -np.sum((x - 1.0) ** 2, axis=1))
    assert np.allclose(opt.policy.mean, 1.0, atol=0.05)
    assert set(info) >= {"eta_w", "eta_a", "kl_step", "kl_step_sample", "kl_target", "ess", "update"}
    # KL(N(m, S) || N(0, I)) in closed form, eq. A.5: (tr S + m.m - d - log det S) / 2
    m, cov = opt.policy.mean, opt.policy.cov
    closed = 0.5 * (np.trace(cov) + m @ m - 3 - np.linalg.slogdet(cov)[1])
    assert info["kl_target"] == pytest.approx(closed, rel=1e-9)
    assert info["kl_target"] > 1.4  # the mean at (1, 1, 1) alone gives about 3/2; the shrunken covariance more


def test_cmaes_first_samples_follow_the_initial_policy_and_the_seed():
    init = Gaussian(np.array([1.0, -2.0]), np.array([[4.0, 1.0], [1.0, 1.0]]))
    a = CMAES(init).ask(4000, np.random.default_rng(3))
    b = CMAES(init).ask(4000, np.random.default_rng(3))
    state = np.random.get_state()[1].copy()
    opt = CMAES(init)
    for _ in range(3):
        x = opt.ask(20, np.random.default_rng(1))
        opt.tell(x, -np.sum(x ** 2, 1))
    assert np.array_equal(a, b)  # pycma samples from the run's generator ...
    assert np.array_equal(state, np.random.get_state()[1])  # ... and never touches the global np.random
    assert np.allclose(a.mean(0), init.mean, atol=0.1) and np.allclose(np.cov(a.T), init.cov, atol=0.25)


def test_cmaes_keeps_forced_zeros_and_searches_activations_jointly():
    init_w = Gaussian(np.ones(3), np.eye(3))
    opt = CMAES(init_w, Gaussian(np.zeros(1), np.eye(1)), forced_zero=np.array([False, True, False]))
    rng = np.random.default_rng(0)
    for _ in range(3):
        w, a = opt.ask(10, rng)
        opt.tell(w, a, -np.sum(w ** 2, 1) - a[:, 0] ** 2)
    assert np.all(w[:, 1] == 0) and opt.policy_w.mean[1] == 0 and opt.policy_w.cov[1, 1] == 0
    assert opt.policy_a.dim == 1


def _cfg(**kw):
    cfg = dict(gamma=0.0, epsilon=0.5, epsilon_w=0.5, epsilon_a=0.5, delta=0.0, n_samples=20, n_iterations=3,
               eval_samples=20, seed=0, repeats=1, n_jobs=1, dask_address=None, results_dir="/tmp/unused",
               verbose=0, experiment=None, report=None, task={"name": "toy_gamma"}, algorithm={"name": "cmaes"})
    cfg.update(kw)
    return cfg


def test_cmaes_config_keys_are_checked():
    assert normalise(_cfg())["algorithm"] == {"name": "cmaes"}
    with pytest.raises(ConfigError, match="did you mean sigma0"):
        normalise(_cfg(algorithm={"name": "cmaes", "sigma": 1.0}))
    with pytest.raises(ConfigError, match=r"^gamma=0.1 is not allowed with algorithm=cmaes .*; allowed: gamma=0$"):
        normalise(_cfg(gamma=0.1))
    with pytest.raises(ConfigError, match=r"^gamma=1 is not allowed"):  # as typed: 1, not 1.0
        normalise(_cfg(gamma=1))
    with pytest.raises(ConfigError, match="algorithm.search"):
        normalise(_cfg(algorithm={"name": "cmaes", "search": "both"}))


def test_cmaes_run_has_the_metrics_of_reps_including_the_kls():
    args = ({"name": "hole_reach", "n_steps": 40}, 0.0, 0.5, 0.5, 0.0, 12, 2, 0, 0)
    ours = execute(args[0], {"name": "adapter"}, *args[1:], eval_samples=10)
    cma = execute(args[0], {"name": "cmaes"}, *args[1:], eval_samples=10)
    assert set(cma.metrics[-1]) == set(ours.metrics[-1])
    assert [e["policy"] for e in cma.evaluation] == [e["policy"] for e in ours.evaluation]
    last = cma.metrics[-1]
    for key in ("kl_target", "kl_combined", "kl_traj", "kl_traj_combined"):
        assert math.isfinite(last[key]) and last[key] > 0
    assert "activation" in cma.policies  # searched jointly with w: pi+ is scored, as for ours


def test_tell_refuses_samples_other_than_the_last_asks():
    """CMA-ES credits rewards to its own points: reordered or other samples are a ValueError, not a silent misfit."""
    opt = CMAES(Gaussian(np.zeros(3), np.eye(3)))
    x = opt.ask(8, np.random.default_rng(0))
    r = -np.sum(x ** 2, 1)
    with pytest.raises(ValueError, match="tell needs the samples of the last ask, unchanged and in the same order"):
        opt.tell(x[::-1].copy(), r)
    with pytest.raises(ValueError, match=r"got shape \(3, 7\), asked \(8, 3\)"):
        opt.tell(np.zeros((3, 7)), r)
    assert opt.tell(x, r)["update"] == "ok"
