"""algorithm=cmaes at its edges: the iteration counter, from_task's keys, the weights-only search's activations,
the embedding of forced zeros, with pycma driven by hand as the reference."""

from types import SimpleNamespace

import numpy as np
import pytest

from mpadapt.cmaes import CMAES
from mpadapt.gaussian import Gaussian


def _quadratic(x):
    return -np.sum((x - 0.5) ** 2, axis=1)


def test_iteration_counts_the_tells():
    """``iteration`` is 0 after construction and one more after each tell (not after an ask).  Kills: the counter
    starting at 1, ``+= 1`` as ``= 1``, ``-= 1`` or ``+= 2``."""
    opt = CMAES(Gaussian(np.zeros(2), np.eye(2)))
    assert opt.iteration == 0
    rng = np.random.default_rng(0)
    for k in range(1, 4):
        x = opt.ask(6, rng)
        assert opt.iteration == k - 1
        opt.tell(x, _quadratic(x))
        assert opt.iteration == k


def _task(with_a=True):
    rng = np.random.default_rng(5)
    a = rng.standard_normal((3, 3))
    init_w = Gaussian(rng.standard_normal(3), a @ a.T + 0.5 * np.eye(3))
    init_a = Gaussian(np.array([0.2, 0.7]), np.diag([0.01, 0.04])) if with_a else None
    return SimpleNamespace(init_policy_w=lambda: init_w, init_policy_a=lambda: init_a,
                           demo_policy=Gaussian(np.ones(3), 2.0 * np.eye(3)),
                           forced_zero=np.array([False, True, False]))


@pytest.mark.parametrize("search", ["weights", "joint"])
def test_from_task_passes_every_key_on(search):
    """from_task equals the constructor given the task's initial policies, pi_d as the target, its forced zeros and
    the algorithm keys: the same samples and infos from the same generator (sigma0 = 0.3, not the default 1).
    Kills: any of target_w, forced_zero, sigma0 or search dropped or replaced by None in from_task."""
    task = _task()
    opt = CMAES.from_task(task, gamma=0.0, sigma0=0.3, search=search)
    ref = CMAES(task.init_policy_w(), task.init_policy_a(), task.demo_policy, forced_zero=task.forced_zero,
                sigma0=0.3, search=search)
    assert opt.sigma0 == 0.3 and opt.search == search and opt.joint == (search == "joint")
    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    for _ in range(3):
        w, a = opt.ask(8, r1)
        w_ref, a_ref = ref.ask(8, r2)
        np.testing.assert_array_equal(w, w_ref)
        np.testing.assert_array_equal(a, a_ref)
        assert np.all(w[:, 1] == 0.0)  # the forced zero
        reward = _quadratic(w) - np.sum(a ** 2, axis=1)
        info, info_ref = opt.tell(w, a, reward), ref.tell(w_ref, a_ref, reward)
        assert info["kl_target"] == info_ref["kl_target"] and np.isfinite(info["kl_target"])
        assert info["sigma"] == info_ref["sigma"]
    # the first step's spread is sigma0 times the initial policy's (pycma's step size starts at sigma0)
    first = CMAES.from_task(task, gamma=0.0, sigma0=0.3, search=search)
    w, _ = first.ask(4000, np.random.default_rng(0))
    free = [0, 2]
    cov0 = task.init_policy_w().cov[np.ix_(free, free)]
    np.testing.assert_allclose(np.cov(w[:, free].T), 0.09 * cov0, rtol=0.1, atol=0.01)


def test_from_task_refuses_a_kl_penalty_with_one_line():
    """gamma != 0 is refused in from_task itself, the value as typed.  Kills: the condition inverted or moved
    (``gamma == 0``, ``gamma != 1``) and any change of the message."""
    with pytest.raises(ValueError, match=r"^gamma=0\.25 is not allowed with algorithm=cmaes \(CMA-ES has no KL "
                                         r"penalty\); allowed: gamma=0$"):
        CMAES.from_task(_task(), gamma=0.25)
    with pytest.raises(ValueError, match=r"^gamma=1 is not allowed"):
        CMAES.from_task(_task(), gamma=1)
    assert CMAES.from_task(_task(), gamma=0).sigma0 == 1.0


def test_initial_policies_are_the_given_ones_with_the_forced_zeros_pinned():
    """Before any tell, policy_w is init_w with the forced weights at 0 (mean and covariance rows exactly 0) and
    policy_a is init_a (the a marginal of the joint search, or init_a itself when searching weights only); sigma0
    is kept as a float.  Kills: the initial _set_policy, the embedding of the forced zeros, ``float(sigma0)``."""
    task = _task()
    init_w, init_a = task.init_policy_w(), task.init_policy_a()
    for search in ("joint", "weights"):
        opt = CMAES(init_w, init_a, forced_zero=task.forced_zero, sigma0=2, search=search)
        assert type(opt.sigma0) is float and opt.sigma0 == 2.0
        free = [0, 2]
        np.testing.assert_array_equal(opt.policy_w.mean, [init_w.mean[0], 0.0, init_w.mean[2]])
        np.testing.assert_array_equal(opt.policy_w.cov[np.ix_(free, free)], init_w.cov[np.ix_(free, free)])
        assert np.all(opt.policy_w.cov[1] == 0.0) and np.all(opt.policy_w.cov[:, 1] == 0.0)
        assert opt.policy is opt.policy_w
        np.testing.assert_array_equal(opt.policy_a.mean, init_a.mean)
        np.testing.assert_array_equal(opt.policy_a.cov, init_a.cov)
        assert (opt.policy_a is init_a) == (search == "weights")
    plain = CMAES(init_w)
    assert plain.policy_a is None and not plain.joint
    np.testing.assert_array_equal(plain.policy_w.cov, init_w.cov)


def test_a_nearly_singular_initial_covariance_is_whitened_with_the_trace_ridge():
    """A nearly rank-1 initial covariance (eigenvalues 6, 1e-10, 1e-10): the whitening factor is the Cholesky factor
    of Sigma_0 + 1e-12 tr(Sigma_0) / d I, where the ridge (2e-12) moves the small pivots by about 1 %; every sample
    is mu_0 + L z for pycma's z, driven by hand with the same generator.  Kills: the ridge's sign, its size
    (1e-12 -> 1.000000000001), ``/ d`` as ``* d``, ``* tr`` as ``/ tr`` (each moves the samples by > 1e-8)."""
    from .test_cmaes import _reference_es

    v = np.array([1.0, 2.0, -1.0])
    init = Gaussian(np.array([0.5, 0.0, -0.5]), np.outer(v, v) + 1e-10 * np.eye(3))
    tr = np.trace(init.cov)
    L = np.linalg.cholesky(init.cov + 1e-12 * tr / 3 * np.eye(3))
    opt = CMAES(init)
    es = _reference_es(3, 1.0, 6, np.random.default_rng(11))
    x = opt.ask(6, np.random.default_rng(11))
    z = np.asarray(es.ask(), float)
    np.testing.assert_allclose(x, init.mean + z @ L.T, rtol=0, atol=1e-13)
    for ridge in (-1e-12 * tr / 3, 1e-12 * tr * 3, 1e-12 / tr / 3, 2e-12 * tr / 3):  # the mutants' factors
        other = np.linalg.cholesky(init.cov + ridge * np.eye(3))
        assert np.abs(z @ (other - L).T).max() > 1e-8


def test_tell_needs_a_new_ask_each_time_and_the_smallest_population_is_two():
    """A second tell on the same samples is "tell before ask" (the samples are consumed); n = 2 is allowed.  Kills:
    the consumed samples not reset to None, the population bound moved to 3."""
    opt = CMAES(Gaussian(np.zeros(2), np.eye(2)))
    rng = np.random.default_rng(0)
    x = opt.ask(2, rng)
    assert x.shape == (2, 2)
    opt.tell(x, _quadratic(x))
    with pytest.raises(ValueError, match=r"^tell before ask$"):
        opt.tell(x, _quadratic(x))
    x = opt.ask(2, rng)
    assert opt.tell(x, _quadratic(x))["update"] == "ok"


def test_a_run_prints_nothing_and_warns_nothing(capfd, tmp_path, monkeypatch):
    """pycma stays silent: no output, no warning, no file over a run.  Kills: ``verbose`` -9 as +9 (pycma then
    warns that its seed option is unused; at verbose < -8 it also forces verb_log and verb_disp to 0)."""
    import warnings

    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        opt = CMAES(Gaussian(np.zeros(3), np.eye(3)))
        rng = np.random.default_rng(1)
        for _ in range(3):
            x = opt.ask(6, rng)
            opt.tell(x, _quadratic(x))
    assert [str(w.message) for w in caught] == []
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert list(tmp_path.iterdir()) == []


def test_the_policy_carries_pycmas_coordinate_scaling():
    """On an ill-conditioned ellipsoid pycma moves the coordinate scaling out of C into sigma_vec (its condition
    alleviation, after ~60 iterations here); the policy's covariance stays sigma^2 L (s C s) L^T of pycma's state
    driven by hand.  Kills: ``C / s`` for ``C * s`` (invisible while s = 1, as in the shorter tests)."""
    from .test_cmaes import _reference_es

    init = Gaussian(np.zeros(2), np.eye(2))
    L = np.linalg.cholesky(init.cov + 1e-12 * np.eye(2))
    opt = CMAES(init)
    es = _reference_es(2, 1.0, 6, np.random.default_rng(2))
    rng = np.random.default_rng(2)
    scaled = False
    for _ in range(90):
        x = opt.ask(6, rng)
        z = np.asarray(es.ask(), float)
        r = -(x[:, 0] ** 2 + 1e10 * x[:, 1] ** 2)
        opt.tell(x, r)
        es.tell(list(z), list(-r))
        sv = np.asarray(es.sigma_vec * np.ones(2))
        scaled |= not np.allclose(sv, 1.0)
        cov_z = es.sigma ** 2 * (sv[:, None] * np.asarray(es.sm.covariance_matrix) * sv[None, :])
        np.testing.assert_allclose(opt.policy.cov, L @ cov_z @ L.T, rtol=1e-10, atol=0)
    assert scaled


def test_forced_zero_is_read_as_a_mask_also_from_a_list_of_integers():
    """``forced_zero=[0, 1, 0]`` is a mask (weight 1 pinned), not the indices 0, 1, 0.  Kills: ``np.asarray(
    forced_zero, bool)`` without its dtype (integers would index weights 0 and 1)."""
    init = Gaussian(np.ones(3), np.eye(3))
    opt = CMAES(init, forced_zero=[0, 1, 0])
    x = opt.ask(6, np.random.default_rng(0))
    assert np.all(x[:, 1] == 0.0) and np.all(x[:, 0] != 0.0) and np.all(x[:, 2] != 0.0)
    np.testing.assert_array_equal(opt.policy_w.mean, [1.0, 0.0, 1.0])


def test_tell_refuses_other_samples_with_the_exact_message():
    """The whole line, anchored: "CMA-ES: tell needs the samples of the last ask, unchanged and in the same order (got
    shape ..., asked ...)".  Kills: any change of its first part's text or case."""
    opt = CMAES(Gaussian(np.zeros(2), np.eye(2)))
    x = opt.ask(4, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"^CMA-ES: tell needs the samples of the last ask, unchanged and in the same "
                                         r"order \(got shape \(4, 2\), asked \(4, 2\)\)$"):
        opt.tell(x + 1.0, _quadratic(x))
