"""REPS with KL penalty: dual against finite differences, KL of a step, invariances, gamma effects."""

import numpy as np
import pytest

from mpadapt import REPS, Gaussian
from mpadapt.reps import dual, normalised_weights, sample_kl, solve_dual

from .references import independent_eta, logpdf, softmax_weights, weighted_fit


def _quadratic(x, centre=2.0):
    return -np.sum((x - centre) ** 2, axis=1)


@pytest.mark.parametrize("gamma", [0.0, 0.3, 5.0])
@pytest.mark.parametrize("eta", [0.05, 1.0, 40.0])
def test_dual_gradient_matches_finite_differences(gamma, eta):
    f = np.random.default_rng(0).normal(size=300) * 3.0
    h = 1e-6 * eta
    g_plus, _ = dual(eta + h, f, 0.4, gamma)
    g_minus, _ = dual(eta - h, f, 0.4, gamma)
    _, dg = dual(eta, f, 0.4, gamma)
    assert dg == pytest.approx((g_plus - g_minus) / (2 * h), rel=1e-5, abs=1e-8)


def test_dual_value_against_direct_formula():
    f = np.array([0.1, -0.4, 2.0, 0.7])
    eta, eps, gamma = 0.8, 0.3, 0.5
    direct = eta * eps + (gamma + eta) * np.log(np.mean(np.exp(f / (gamma + eta))))  # eq. A.23
    assert dual(eta, f, eps, gamma)[0] == pytest.approx(direct, rel=1e-13)


@pytest.mark.parametrize("epsilon", [0.05, 0.5, 1.5])
@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e6])
def test_sample_kl_of_step_equals_epsilon_at_every_reward_scale(epsilon, scale):
    r = np.random.default_rng(1).normal(size=500) * scale
    eta, active = solve_dual(r, epsilon)
    assert active
    assert sample_kl(normalised_weights(r, eta)) == pytest.approx(epsilon, rel=1e-6)


def test_weights_invariant_to_reward_shift():
    rng = np.random.default_rng(2)
    init = Gaussian(np.zeros(3), np.eye(3))
    x = init.sample(200, rng)
    r = _quadratic(x)
    a = REPS(init, 0.5, target=init, gamma=0.7)
    b = REPS(init, 0.5, target=init, gamma=0.7)
    ia, ib = a.tell(x, r), b.tell(x, r + 1e5)
    assert ia["eta_w"] == pytest.approx(ib["eta_w"], rel=1e-7)
    np.testing.assert_allclose(a.policy.mean, b.policy.mean, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(a.policy.cov, b.policy.cov, rtol=1e-7, atol=1e-10)


@pytest.mark.parametrize("c", [1e-3, 1e3])
def test_scaling_rewards_and_gamma_leaves_the_update_unchanged(c):
    """Rewards and gamma times c: after 5 seeded iterations the policy agrees to 1e-8 and eta is c times."""
    def run(scale):
        rng = np.random.default_rng(8)
        opt = REPS(Gaussian(np.zeros(6), np.eye(6)), 0.5, target=Gaussian(np.zeros(6), 0.5 * np.eye(6)),
                   gamma=0.5 * scale)
        etas = []
        for _ in range(5):
            x = opt.ask(100, rng)
            etas.append(opt.tell(x, scale * _quadratic(x, 1.0))["eta_w"])
        return opt, np.array(etas)

    ref, ref_eta = run(1.0)
    opt, eta = run(c)
    assert ref.policy.kl(Gaussian(np.zeros(6), np.eye(6))) > 1.0  # the policy did move
    for new, old in ((opt.policy.mean, ref.policy.mean), (opt.policy.cov, ref.policy.cov)):
        assert np.max(np.abs(new - old)) < 1e-8 * np.max(np.abs(old))
    np.testing.assert_allclose(eta, c * ref_eta, rtol=1e-8)


@pytest.mark.parametrize("gamma", [0.0, 0.5, 5.0])
def test_tell_takes_the_dual_optimum_of_an_independent_root_find(gamma):
    """eta of a tell equals an independent, machine-precision root of the dual's derivative (eq. A.26) to 1e-9
    relative, with ``f = R + gamma (log pi_d - log q)`` from scipy's multivariate_normal; the new mean and the
    unbiased covariance (eq. 2.9) are those of the weights at that eta (1e-9), and the sample KL of the step is
    epsilon.  Fails if the solver stops early (a Newton tolerance of 1e-2 instead of 1e-8 moves eta by ~1e-4),
    if the log-density ratio enters with the wrong sign or without gamma, if the weights use eta instead of
    gamma + eta, or if the covariance is the biased one (normaliser 1 instead of 1 - sum p^2)."""
    rng = np.random.default_rng(12)
    init = Gaussian(np.zeros(3), np.diag([1.5, 1.0, 0.6]))
    target = Gaussian(np.full(3, 0.5), 0.4 * np.eye(3) + 0.1)
    opt = REPS(init, 0.4, target=target, gamma=gamma)
    x = opt.ask(150, rng)
    r = _quadratic(x, 1.0)
    info = opt.tell(x, r)
    f = r + gamma * (logpdf(target.mean, target.cov, x) - logpdf(init.mean, init.cov, x))
    eta = independent_eta(f, 0.4, gamma)
    assert info["active"] and info["eta_w"] == pytest.approx(eta, rel=1e-9)
    p = softmax_weights(f, gamma + eta)
    mean, cov = weighted_fit(x, p)  # eq. 2.9, unbiased
    np.testing.assert_allclose(opt.policy.mean, mean, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(opt.policy.cov, cov, rtol=1e-9, atol=1e-12)
    assert info["kl_step_sample"] == pytest.approx(np.sum(p * np.log(p.size * p)), rel=1e-9)
    assert info["kl_step_sample"] == pytest.approx(0.4, rel=1e-7)


@pytest.mark.parametrize("scale", [1e-8, 1.0, 1e8])
def test_solve_dual_root_at_every_reward_scale(scale):
    """solve_dual's eta equals the independent root to 1e-9 relative for rewards of any scale (eta scales with
    them), from a cold start and from a far-off warm start."""
    f = np.random.default_rng(13).gumbel(size=400) * scale
    eta_ref = independent_eta(f, 0.7, 0.0)
    assert eta_ref == pytest.approx(scale * independent_eta(f / scale, 0.7, 0.0), rel=1e-9)
    for eta0 in (None, 1e3 * eta_ref, 1e-3 * eta_ref):
        eta, active = solve_dual(f, 0.7, eta0=eta0)
        assert active and eta == pytest.approx(eta_ref, rel=1e-9)


def _run(gamma, seed=4, iterations=25):
    rng = np.random.default_rng(seed)
    target = Gaussian(np.zeros(2), 0.05 * np.eye(2))
    opt = REPS(Gaussian(np.zeros(2), 4 * np.eye(2)), 0.5, target=target, gamma=gamma)
    for _ in range(iterations):
        x = opt.ask(200, rng)
        info = opt.tell(x, _quadratic(x, 2.0))
    return opt, info


def test_larger_gamma_gives_lower_kl_to_target():
    runs = {g: _run(g) for g in (0.0, 0.3, 3.0)}
    kls = [info["kl_target"] for _, info in runs.values()]
    assert kls[0] > kls[1] > kls[2]
    # gamma = 0 reaches the optimum (2, 2); gamma = 3 stays near the target (0, 0)
    assert np.allclose(runs[0.0][0].policy.mean, 2.0, atol=0.1)
    assert np.all(np.abs(runs[3.0][0].policy.mean) < 1.0)


def test_seeded_determinism():
    a, _ = _run(0.3, seed=11)
    b, _ = _run(0.3, seed=11)
    np.testing.assert_array_equal(a.policy.mean, b.policy.mean)
    np.testing.assert_array_equal(a.policy.cov, b.policy.cov)


def test_fewer_samples_than_dimensions_stays_finite():
    rng = np.random.default_rng(5)
    d = 400
    opt = REPS(Gaussian(np.zeros(d), np.eye(d)), 1.0, target=Gaussian(np.zeros(d), np.eye(d)), gamma=0.1)
    for _ in range(3):
        x = opt.ask(50, rng)
        info = opt.tell(x, -np.sum(x**2, 1))
    assert np.all(np.isfinite(opt.policy.cov)) and np.isfinite(info["kl_target"])
    assert info["update"] == "jitter" and info["ess"] < 50


def test_delta_limits_covariance_shrinkage():
    rng = np.random.default_rng(6)
    init = Gaussian(np.zeros(2), np.eye(2))
    x = init.sample(300, rng)
    r = _quadratic(x, 0.0)
    plain, limited = REPS(init, 1.0), REPS(init, 1.0, delta=0.9)
    plain.tell(x, r)
    limited.tell(x, r)
    np.testing.assert_allclose(limited.policy.cov, 0.9 * init.cov + 0.1 * plain.policy.cov, rtol=1e-10)


def test_forced_zero_dimensions_stay_zero():
    rng = np.random.default_rng(7)
    mask = np.array([False, True, False])
    opt = REPS(Gaussian(np.ones(3), np.eye(3)), 0.5, target=Gaussian(np.ones(3), np.eye(3)), gamma=0.5,
               forced_zero=mask)
    for _ in range(5):
        x = opt.ask(100, rng)
        assert np.all(x[:, 1] == 0.0)
        info = opt.tell(x, -np.sum(x**2, 1))
    assert opt.policy.mean[1] == 0.0 and np.all(opt.policy.cov[1] == 0.0)
    assert np.isfinite(info["kl_target"])


@pytest.mark.parametrize("kwargs, match", [
    ({"epsilon": 0.0}, "epsilon=0.0 must be > 0"),
    ({"epsilon": 0.5, "gamma": -1.0}, r"gamma=-1.0 must lie in \[0, 1e\+100\]"),
    ({"epsilon": 0.5, "delta": 1.0}, r"delta=1.0 must lie in \[0, 1\)"),
    ({"epsilon": 0.5, "gamma": 1.0}, "needs a target"),
])
def test_bad_hyperparameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        REPS(Gaussian([0.0], [[1.0]]), **kwargs)


def test_rewards_must_match_samples():
    opt = REPS(Gaussian([0.0], [[1.0]]), 0.5)
    x = opt.ask(10, np.random.default_rng(0))
    with pytest.raises(ValueError, match="got 9 rewards for 10 samples"):
        opt.tell(x, np.zeros(9))
    with pytest.raises(ValueError, match="finite"):
        opt.tell(x, np.full(10, np.nan))


def test_info_schema_is_shared_with_the_adapter():
    from mpadapt import Adapter
    from mpadapt.reps import ADAPTER_INFO_KEYS, INFO_KEYS, REPS_INFO_KEYS

    rng = np.random.default_rng(0)
    pd = Gaussian(np.zeros(2), np.eye(2))
    reps = REPS(pd, 0.5, target=pd, gamma=0.1)
    x = reps.ask(50, rng)
    info_r = reps.tell(x, _quadratic(x))
    adapter = Adapter(pd, Gaussian([0.5], [[0.1]]), pd, 0.1, 0.5, 0.5)
    w, a = adapter.ask(50, rng)
    info_a = adapter.tell(w, a, _quadratic(w) - (a[:, 0] - 1.0) ** 2)
    assert set(info_r) == set(INFO_KEYS) | set(REPS_INFO_KEYS)
    assert set(info_a) == set(INFO_KEYS) | set(ADAPTER_INFO_KEYS)
    assert np.isnan(info_r["eta_a"]) and info_a["eta_a"] > 0
    assert info_r["kl_step_sample"] == pytest.approx(0.5, rel=1e-6)  # the bound, active
    for info in (info_r, info_a):
        assert info["eta_w"] > 0 and info["ess"] > 1 and info["update"] == "ok"
        assert info["kl_step"] > 0 and info["kl_step_sample"] > 0
        assert np.isfinite(info["kl_target"])
    assert np.isnan(REPS(pd, 0.5).tell(x, _quadratic(x))["kl_target"])  # no target


def test_samples_edited_in_place_after_ask_are_not_scored_with_their_old_normals():
    """tell reuses ask's normals only for unchanged samples: an in-place edit (here orthogonal to any fixed
    probe direction) gives the same update as telling an edited copy."""
    def run(edit_in_place):
        rng = np.random.default_rng(3)
        target = Gaussian(np.zeros(3), np.eye(3))
        opt = REPS(Gaussian(np.zeros(3), np.eye(3)), 0.5, target=target, gamma=1.0)
        x = opt.ask(50, rng)
        u = np.linalg.svd(np.cos(np.arange(3))[None, :])[2][1]  # orthogonal to cos(arange(d))
        if edit_in_place:
            x += 5 * u
        else:
            x = x + 5 * u
        info = opt.tell(x, -np.sum((x - 1.0) ** 2, 1))
        return opt.policy.mean, info["kl_step"]

    (m_in, k_in), (m_copy, k_copy) = run(True), run(False)
    np.testing.assert_allclose(m_in, m_copy, rtol=1e-12, atol=1e-12)
    assert k_in == pytest.approx(k_copy, rel=1e-10)


def test_repair_jitter_is_pinned_exactly():
    """With fewer samples than dimensions the fitted covariance is singular; tell adds exactly
    ``1.1 min_rcond min(tr, ||.||_inf, ||.||_F)`` (min_rcond = 1e-12) of the fitted matrix to its diagonal, in the
    first step and in the next one (which tries the repair first), and nothing off the diagonal.  The jitter is
    measured as diag(new cov - fit) against the fit computed here from the independent eta (1 % tolerance: the
    fit's rounding is 1e-15 of 5e-12).  Fails with a factor of 1.6 or 1.0 instead of 1.1, or with the bound
    taken from the trace alone (more than 1.6x larger here)."""
    rng = np.random.default_rng(21)
    d, n = 60, 20
    init = Gaussian(np.zeros(d), np.diag(np.linspace(0.5, 2.0, d)))
    opt = REPS(init, 1.0)
    for step in range(2):
        old = opt.policy
        x = opt.ask(n, rng)
        r = _quadratic(x, 0.3)
        info = opt.tell(x, r)
        assert info["update"] == "jitter", step
        _, fit = weighted_fit(x, softmax_weights(r, independent_eta(r, 1.0, 0.0)))  # eq. 2.9, rank n - 1 < d
        bound = min(np.trace(fit), np.abs(fit).sum(axis=1).max(), np.linalg.norm(fit, "fro"))
        jitter = np.diag(opt.policy.cov - fit)
        np.testing.assert_allclose(jitter, 1.1e-12 * bound, rtol=1e-2)
        off = opt.policy.cov - fit - np.diag(jitter)
        assert np.abs(off).max() < 1e-3 * 1.1e-12 * bound
        assert bound < 0.6 * np.trace(fit)  # the Frobenius norm decides, not the trace
        assert old is not opt.policy
