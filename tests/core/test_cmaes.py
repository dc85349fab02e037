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


def _reference_es(d, sigma0, popsize, rng):
    """pycma driven directly in whitened coordinates, with only what defines its search (population, step size,
    the run's generator); no files (verb_log=0), no output."""
    import cma

    opts = {"popsize": popsize, "randn": lambda *s: rng.standard_normal(s), "verbose": -9, "verb_log": 0}
    return cma.CMAEvolutionStrategy(np.zeros(d), sigma0, opts)


@pytest.mark.parametrize("sigma0", [1.0, 0.4])
def test_cmaes_is_pycma_in_the_whitened_coordinates_of_the_initial_policy(sigma0, tmp_path, monkeypatch):
    """Against pycma driven by hand: every sample is mu_0 + L z for pycma's z (L the Cholesky factor of Sigma_0 with
    its 1e-12 tr / d ridge), every policy is N(mu_0 + L m, sigma^2 L (s C s) L^T) of pycma's state, kl_step is
    the explicit-inverse KL of the step, ess is pycma's mu_eff (the recombination weights' 1 / sum w^2) and
    sigma its step size (1e-12).  Nothing is written to the working folder (pycma's log off).  Fails if the
    whitening, the embedding of the covariance, the reward's sign or the step size is wrong."""
    from .references import kl_dense

    monkeypatch.chdir(tmp_path)
    rng0 = np.random.default_rng(4)
    a = rng0.standard_normal((4, 4))
    init = Gaussian(rng0.standard_normal(4), a @ a.T + 0.3 * np.eye(4))
    L = np.linalg.cholesky(init.cov + 1e-12 * np.trace(init.cov) / 4 * np.eye(4))
    opt = CMAES(init, target_w=Gaussian(np.zeros(4), np.eye(4)), sigma0=sigma0)
    es = _reference_es(4, sigma0, 10, np.random.default_rng(7))
    rng = np.random.default_rng(7)
    for _ in range(6):
        old = opt.policy
        x = opt.ask(10, rng)
        z = np.asarray(es.ask(), float)
        np.testing.assert_allclose(x, init.mean + z @ L.T, rtol=0, atol=1e-12)
        r = -np.sum((x - 2.0) ** 2, axis=1)
        info = opt.tell(x, r)
        es.tell(list(z), list(-r))
        sv = np.asarray(es.sigma_vec * np.ones(4))
        cov_z = es.sigma ** 2 * (sv[:, None] * np.asarray(es.sm.covariance_matrix) * sv[None, :])
        np.testing.assert_allclose(opt.policy.mean, init.mean + L @ np.asarray(es.mean), rtol=0, atol=1e-12)
        np.testing.assert_allclose(opt.policy.cov, L @ cov_z @ L.T, rtol=1e-12, atol=1e-14)
        assert info["kl_step"] == pytest.approx(kl_dense(opt.policy.mean, opt.policy.cov, old.mean, old.cov),
                                                rel=1e-9)
        assert info["sigma"] == es.sigma
        w = np.log((10 + 1) / 2) - np.log(np.arange(1, 6))  # pycma's default positive weights, mu = 5
        assert info["ess"] == pytest.approx(w.sum() ** 2 / (w ** 2).sum(), rel=1e-12)
        assert info["update"] == "ok" and all(math.isnan(info[k]) for k in ("eta_w", "eta_a", "kl_step_sample"))
    assert list(tmp_path.iterdir()) == []


def test_cmaes_searches_weights_only_or_jointly_with_the_activations():
    """search="weights": a stays at init_a's mean in every ask and policy_a is init_a itself; search="joint": the
    first asks draw a from init_a (its mean and spread), and policy_a moves towards the reward's optimum."""
    init_w, init_a = Gaussian(np.zeros(2), np.eye(2)), Gaussian(np.array([0.3]), np.array([[0.04]]))
    for search in ("weights", "joint"):
        opt = CMAES(init_w, init_a, search=search)
        rng = np.random.default_rng(2)
        w, a = opt.ask(400, rng)
        if search == "weights":
            np.testing.assert_array_equal(a, np.full((400, 1), 0.3))
        else:
            assert a.mean() == pytest.approx(0.3, abs=0.03) and a.std() == pytest.approx(0.2, rel=0.15)
        for _ in range(15):
            opt.tell(w, a, -np.sum(w ** 2, 1) - (a[:, 0] - 1.0) ** 2)
            w, a = opt.ask(400, rng)
        if search == "weights":
            assert opt.policy_a is init_a and np.all(a == 0.3)
        else:
            assert opt.policy_a.mean[0] > 0.6 and opt.policy_a.dim == 1


@pytest.mark.parametrize("kwargs, match", [
    ({"sigma0": 0.0}, r"^algorithm.sigma0=0.0 is not allowed; allowed: a number > 0$"),
    ({"sigma0": -1}, r"^algorithm.sigma0=-1 is not allowed; allowed: a number > 0$"),
    ({"sigma0": float("nan")}, r"^algorithm.sigma0=nan is not allowed; allowed: a number > 0$"),
    ({"sigma0": True}, r"^algorithm.sigma0=True is not allowed; allowed: a number > 0$"),
    ({"search": "both"}, r"^algorithm.search='both' is unknown; known: joint, weights$"),
    ({"target_w": Gaussian(np.zeros(3), np.eye(3))}, r"^target_w has dimension 3, init_w has 2$"),
])
def test_cmaes_refuses_bad_arguments_with_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CMAES(Gaussian(np.zeros(2), np.eye(2)), **kwargs)


def test_cmaes_ask_and_tell_refuse_misuse():
    """n < 2, a population size that changes within a run, and tell before ask are ValueErrors naming the value."""
    opt = CMAES(Gaussian(np.zeros(2), np.eye(2)))
    with pytest.raises(ValueError, match=r"^tell before ask$"):
        opt.tell(np.zeros((4, 2)), np.zeros(4))
    with pytest.raises(ValueError, match=r"^n_samples=1 must be >= 2$"):
        opt.ask(1, np.random.default_rng(0))
    x = opt.ask(6, np.random.default_rng(0))
    opt.tell(x, -np.sum(x ** 2, 1))
    with pytest.raises(ValueError, match=r"^CMA-ES has population size 6; ask got n=8$"):
        opt.ask(8, np.random.default_rng(0))
