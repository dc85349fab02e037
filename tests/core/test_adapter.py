"""Two-sub-policy Adapter (Algorithm 1): joint dual gradient, estimators, gamma effect."""

import numpy as np
import pytest

from mpadapt import Adapter, Gaussian
from mpadapt.adapter import joint_dual


def _direct_dual(eta1, eta2, f, fa, rj, eps_w, eps_a, gamma_w, gamma_a, expectation_term=True):
    """eq. 2.6 with 2.8 (and the activation prior's gamma_a), written out without any shift or log-sum-exp."""
    t1, t2 = gamma_w + eta1, gamma_a + eta2
    psi = np.exp(f / t1 + fa / t2)  # eq. 2.8 / A.41
    g = (eta1 * eps_w + eta2 * eps_a + t1 * np.log(np.mean(np.exp(f / t1)))
         + t2 * np.log(np.mean(np.exp(fa / t2))))  # eq. 2.6
    return g - (psi @ rj) / psi.sum() if expectation_term else g


@pytest.mark.parametrize("expectation_term", [True, False])
@pytest.mark.parametrize("gamma_a", [0.0, 0.3])
def test_joint_dual_gradient_and_hessian_match_finite_differences(expectation_term, gamma_a):
    """The gradient and Hessian in y = log(gamma + eta) equal central differences of the value (1e-6)."""
    rng = np.random.default_rng(0)
    f, fa, rj = rng.normal(size=(3, 200))
    y = np.log([0.2 + 0.7, gamma_a + 0.3])
    args = (f, fa, rj, 0.5, 0.4, 0.2, gamma_a, expectation_term)
    _, grad, hess = joint_dual(y, *args)
    h = 1e-5
    for i, e in enumerate(h * np.eye(2)):
        up, down = joint_dual(y + e, *args), joint_dual(y - e, *args)
        assert grad[i] == pytest.approx((up[0] - down[0]) / (2 * h), rel=1e-6, abs=1e-9)
        np.testing.assert_allclose(hess[:, i], (up[1] - down[1]) / (2 * h), rtol=1e-6, atol=1e-9)
    assert np.array_equal(hess, hess.T)
    if not expectation_term:
        assert hess[0, 1] == 0.0  # two independent REPS duals


@pytest.mark.parametrize("expectation_term", [True, False])
def test_joint_dual_value_against_direct_formula(expectation_term):
    rng = np.random.default_rng(1)
    f, fa, rj = rng.normal(size=(3, 50))
    e1, e2, g, ga = 0.6, 1.3, 0.4, 0.25
    direct = _direct_dual(e1, e2, f, fa, rj, 0.5, 0.4, g, ga, expectation_term)
    value = joint_dual(np.log([g + e1, ga + e2]), f, fa, rj, 0.5, 0.4, g, ga, expectation_term)[0]
    assert value == pytest.approx(direct, rel=1e-12)


def test_without_expectation_term_steps_meet_both_epsilons():
    rng = np.random.default_rng(2)
    pd = Gaussian(np.zeros(3), np.eye(3))
    opt = Adapter(pd, Gaussian(np.full(2, 0.5), 0.1 * np.eye(2)), pd, gamma=0.0, epsilon_w=0.3, epsilon_a=0.2,
                  expectation_term=False)
    w, a = opt.ask(400, rng)
    info = opt.tell(w, a, -np.sum((w - 1) ** 2, 1) - np.sum((a - 1) ** 2, 1))
    assert info["kl_step_sample"] == pytest.approx(0.3, rel=1e-5)
    assert info["kl_step_a_sample"] == pytest.approx(0.2, rel=1e-5)


@pytest.mark.parametrize("estimator", ["joint", "mean"])
def test_adapter_learns_activation_and_weights(estimator):
    rng = np.random.default_rng(4)
    pd = Gaussian(np.zeros(2), np.eye(2))
    opt = Adapter(pd, Gaussian([0.0], [[1.0]]), pd, gamma=0.0, epsilon_w=0.5, epsilon_a=0.5,
                  reward_estimator=estimator)
    for _ in range(25):
        w, a = opt.ask(200, rng)
        assert w.shape[0] == 200 * opt.rows_per_pair()
        opt.tell(w, a, -np.sum((w - 1.5) ** 2, 1) - (a[:, 0] + 2.0) ** 2)
    np.testing.assert_allclose(opt.policy_w.mean, 1.5, atol=0.15)
    assert opt.policy_a.mean[0] == pytest.approx(-2.0, abs=0.15)


def test_gamma_pulls_towards_target():
    def final_kl(gamma):
        rng = np.random.default_rng(5)
        pd = Gaussian(np.zeros(2), 0.1 * np.eye(2))
        opt = Adapter(Gaussian(np.zeros(2), np.eye(2)), Gaussian([0.5], [[0.1]]), pd, gamma=gamma,
                      epsilon_w=0.5, epsilon_a=0.5)
        for _ in range(20):
            w, a = opt.ask(200, rng)
            info = opt.tell(w, a, -np.sum((w - 2) ** 2, 1))
        return info["kl_target"]

    k0, k1, k2 = final_kl(0.0), final_kl(0.5), final_kl(5.0)
    assert k0 > k1 > k2


def test_forced_zero_in_samples_and_policy():
    rng = np.random.default_rng(6)
    pd = Gaussian(np.ones(4), np.eye(4))
    mask = np.array([False, False, True, True])
    opt = Adapter(pd, Gaussian([0.5], [[0.1]]), pd, gamma=1.0, epsilon_w=0.5, epsilon_a=0.5, forced_zero=mask)
    for _ in range(3):
        w, a = opt.ask(100, rng)
        assert np.all(w[:, 2:] == 0)
        info = opt.tell(w, a, -np.sum(w**2, 1))
    assert np.all(opt.policy_w.mean[2:] == 0) and np.isfinite(info["kl_target"])


def test_bad_estimator_and_row_count():
    pd = Gaussian([0.0], [[1.0]])
    with pytest.raises(ValueError, match="reward_estimator='best' is unknown; known: joint, mean"):
        Adapter(pd, pd, pd, 0.0, 0.5, 0.5, reward_estimator="best")
    opt = Adapter(pd, pd, pd, 0.0, 0.5, 0.5, reward_estimator="mean")
    w, a = opt.ask(10, np.random.default_rng(0))
    with pytest.raises(ValueError, match="expects the 30 rows"):
        opt.tell(w[:10], a[:10], np.zeros(10))


def test_constant_activation_rewards_keep_the_expectation_term_finite():
    """With the "mean" estimator on a reward that ignores a, R(a_i) is constant: eta_a is held, eta_w optimised."""
    rng = np.random.default_rng(8)
    pd = Gaussian(np.zeros(2), np.eye(2))
    opt = Adapter(pd, Gaussian([0.5], [[0.1]]), pd, gamma=0.0, epsilon_w=0.5, epsilon_a=0.5, reward_estimator="mean")
    w, a = opt.ask(200, rng)
    info = opt.tell(w, a, -np.sum((w - 1) ** 2, 1))
    assert info["dual_status"] == "joint"
    assert info["eta_a"] > 1e8 and info["ess_a"] == pytest.approx(200, rel=1e-9)  # uniform weights
    assert np.all(np.isfinite(opt.policy_w.mean)) and info["eta_w"] > 1e-6


def test_joint_dual_optimum_is_stationary():
    """At the returned temperatures the joint dual's gradient vanishes (interior optimum, eq. 2.6)."""
    rng = np.random.default_rng(9)
    pd = Gaussian(np.zeros(3), np.eye(3))
    opt = Adapter(pd, Gaussian(np.zeros(2), np.eye(2)), pd, gamma=0.0, epsilon_w=0.3, epsilon_a=0.3)
    w, a = opt.ask(500, rng)
    r = -np.sum((w - 1) ** 2, 1) - np.sum((a + 1) ** 2, 1)
    info = opt.tell(w, a, r)
    assert info["dual_status"] == "joint"
    y = np.log([info["eta_w"], info["eta_a"]])  # gamma = 0: tau = eta
    _, grad, _ = joint_dual(y, r, r, r, 0.3, 0.3)
    np.testing.assert_allclose(grad, 0.0, atol=1e-4)
    assert info["dual"] < joint_dual(y + 0.1, r, r, r, 0.3, 0.3)[0]


def _toy_run(c=1.0, shift=0.0, expectation_term=True, reward_estimator="joint", iterations=5, seed=10):
    """Adapter on a 6-D toy (Gaussian target pi_d, 2-D activation) fed rewards ``c R + shift`` and gamma ``0.5 c``."""
    rng = np.random.default_rng(seed)
    opt = Adapter(Gaussian(np.zeros(6), np.eye(6)), Gaussian(np.zeros(2), np.eye(2)),
                  Gaussian(np.zeros(6), 0.5 * np.eye(6)), gamma=0.5 * c, epsilon_w=0.5, epsilon_a=0.4,
                  reward_estimator=reward_estimator, expectation_term=expectation_term)
    infos = []
    for _ in range(iterations):
        w, a = opt.ask(100, rng)
        r = -np.sum((w - 1) ** 2, 1) - np.sum((a + 1) ** 2, 1) - 0.5 * w[:, 0] * a[:, 0]
        infos.append(opt.tell(w, a, c * r + shift))
    return opt, infos


def _max_rel(actual, expected):
    """Largest deviation relative to the largest entry of ``expected``."""
    return float(np.max(np.abs(np.asarray(actual) - expected)) / np.max(np.abs(expected)))


@pytest.mark.parametrize("estimator", ["joint", "mean"])
@pytest.mark.parametrize("expectation_term", [True, False])
@pytest.mark.parametrize("c", [1e-3, 1e3])
def test_scaling_rewards_and_gamma_leaves_the_update_unchanged(c, expectation_term, estimator):
    """Rewards and gamma times c: after 5 seeded iterations both policies agree to 1e-8, eta_w, eta_a are c times."""
    ref, ref_infos = _toy_run(1.0, expectation_term=expectation_term, reward_estimator=estimator)
    opt, infos = _toy_run(c, expectation_term=expectation_term, reward_estimator=estimator)
    assert [i["dual_status"] for i in infos] == [i["dual_status"] for i in ref_infos]
    assert {i["dual_status"] for i in infos} == {"joint" if expectation_term else "separate"}
    assert ref.policy_w.kl(Gaussian(np.zeros(6), np.eye(6))) > 1.0  # the policy did move
    for new, old in ((opt.policy_w, ref.policy_w), (opt.policy_a, ref.policy_a)):
        assert _max_rel(new.mean, old.mean) < 1e-8
        assert _max_rel(new.cov, old.cov) < 1e-8
    for key in ("eta_w", "eta_a"):
        np.testing.assert_allclose([i[key] for i in infos], [c * i[key] for i in ref_infos], rtol=1e-8)
    assert _max_rel([i["dual"] for i in infos], [c * i["dual"] for i in ref_infos]) < 1e-8


@pytest.mark.parametrize("estimator", ["joint", "mean"])
@pytest.mark.parametrize("expectation_term", [True, False])
def test_shifting_rewards_leaves_the_update_unchanged(expectation_term, estimator):
    """Rewards plus 100: after 5 seeded iterations both policies and eta_w, eta_a agree to 1e-8.

    The shift is kept at 100 because adding a constant rounds the rewards (at
    1e4 by about 1e-12 of their spread of ~10), and five iterations amplify
    such input rounding to about 1e-8 whatever the solver does.
    """
    ref, ref_infos = _toy_run(expectation_term=expectation_term, reward_estimator=estimator)
    opt, infos = _toy_run(shift=100.0, expectation_term=expectation_term, reward_estimator=estimator)
    for new, old in ((opt.policy_w, ref.policy_w), (opt.policy_a, ref.policy_a)):
        assert _max_rel(new.mean, old.mean) < 1e-8
        assert _max_rel(new.cov, old.cov) < 1e-8
    for key in ("eta_w", "eta_a"):
        np.testing.assert_allclose([i[key] for i in infos], [i[key] for i in ref_infos], rtol=1e-8)


@pytest.mark.parametrize("expectation_term", [True, False])
def test_reported_dual_is_the_joint_dual_in_reward_units(expectation_term):
    """info["dual"] is joint_dual at (eta_w, eta_a) on the raw f_w, r_a, r_joint (solved in normalised units)."""
    rng = np.random.default_rng(11)
    pd = Gaussian(np.zeros(3), 0.5 * np.eye(3))
    opt = Adapter(Gaussian(np.ones(3), np.eye(3)), Gaussian(np.zeros(1), np.eye(1)), pd, gamma=2.0,
                  epsilon_w=0.4, epsilon_a=0.3, reward_estimator="mean", expectation_term=expectation_term)
    w, a = opt.ask(300, rng)
    r = 1e3 * (5.0 - np.sum((w - 1) ** 2, 1) - (a[:, 0] + 1) ** 2)
    f_w = r[300:600] + 2.0 * (pd.logpdf(w[:300]) - opt.policy_w.logpdf(w[:300]))
    info = opt.tell(w, a, r)
    g = joint_dual(np.log([2.0 + info["eta_w"], info["eta_a"]]), f_w, r[600:], r[:300], 0.4, 0.3, 2.0, 0.0,
                   expectation_term)[0]
    assert info["dual"] == pytest.approx(g, rel=1e-10)


def test_joint_optimum_is_stationary_in_eta_with_gamma():
    """With gamma > 0 the returned temperatures make dg/deta vanish to 1e-9 (relative to the reward spread)."""
    rng = np.random.default_rng(12)
    pd = Gaussian(np.zeros(4), 0.5 * np.eye(4))
    opt = Adapter(Gaussian(np.zeros(4), np.eye(4)), Gaussian(np.zeros(2), np.eye(2)), pd, gamma=0.3,
                  epsilon_w=0.3, epsilon_a=0.3)
    w, a = opt.ask(500, rng)
    r = -np.sum((w - 1) ** 2, 1) - np.sum((a + 1) ** 2, 1)
    f_w = r + 0.3 * (pd.logpdf(w) - opt.policy_w.logpdf(w))
    info = opt.tell(w, a, r)
    assert info["dual_status"] == "joint"
    tau = np.array([0.3 + info["eta_w"], info["eta_a"]])
    _, grad, _ = joint_dual(np.log(tau), f_w, r, r, 0.3, 0.3, 0.3)
    np.testing.assert_allclose(grad / tau, 0.0, atol=1e-9)  # dg/dtau = dg/deta


def test_constant_weight_rewards_keep_eta_w_and_optimise_eta_a():
    """With the "mean" estimator on a reward that ignores w (gamma = 0), eta_w is held and eta_a optimised."""
    rng = np.random.default_rng(13)
    pd = Gaussian(np.zeros(2), np.eye(2))
    opt = Adapter(pd, Gaussian([0.5], [[1.0]]), pd, gamma=0.0, epsilon_w=0.5, epsilon_a=0.5, reward_estimator="mean")
    w, a = opt.ask(200, rng)
    info = opt.tell(w, a, -(a[:, 0] - 1) ** 2)
    assert info["dual_status"] == "joint"
    assert info["ess"] == pytest.approx(200, rel=1e-9)  # uniform weights on w
    assert 1e-6 < info["eta_a"] < 1e3 and np.isfinite(opt.policy_a.mean[0])


@pytest.mark.parametrize("seed", range(12))
def test_newton_joint_dual_equals_the_quasi_newton_search(seed, monkeypatch):
    """The Newton steps on the joint dual reach the temperatures of L-BFGS-B + difference-Hessian polish
    (the solver before them) to 1e-7, over gammas, sample counts and both estimators; where the dual is not
    convex they hand over to that search."""
    import mpadapt.adapter as adapter_module

    rng = np.random.default_rng(seed)
    dw, da = int(rng.integers(2, 30)), int(rng.integers(1, 6))
    gamma = [0.0, 0.01, 0.5, 5.0][seed % 4]
    n = int(rng.choice([20, 50, 250]))
    estimator = ["joint", "mean"][seed % 2]
    coef = rng.standard_normal()
    pd = Gaussian(0.3 * rng.standard_normal(dw), 0.5 * np.eye(dw))
    newton_calls = []
    real = adapter_module._projected_newton

    def spy(*args, **kwargs):
        out = real(*args, **kwargs)
        newton_calls.append(out is not None)
        return out

    results = {}
    for mode in ("newton", "quasi-newton"):
        monkeypatch.setattr(adapter_module, "_projected_newton", spy if mode == "newton" else lambda *a, **k: None)
        opt = Adapter(Gaussian(np.zeros(dw), np.eye(dw)), Gaussian(np.full(da, 0.5), 0.1 * np.eye(da)), pd,
                      gamma=gamma, epsilon_w=0.5, epsilon_a=0.3, reward_estimator=estimator)
        w, a = opt.ask(n, np.random.default_rng(seed + 100))
        r = -np.sum((w - 1) ** 2, 1) - 3 * np.sum((a - 0.8) ** 2, 1) - coef * w[:, 0] * a[:, 0]
        info = opt.tell(w, a, r)
        results[mode] = (info["eta_w"], info["eta_a"], info["dual"], info["dual_status"])
    (ew, ea, g, status), (ew_ref, ea_ref, g_ref, status_ref) = results["newton"], results["quasi-newton"]
    assert status == status_ref
    assert ew == pytest.approx(ew_ref, rel=1e-7) and ea == pytest.approx(ea_ref, rel=1e-7)
    assert g == pytest.approx(g_ref, rel=1e-12, abs=1e-12)
    assert len(newton_calls) == (1 if status == "joint" else 0)


def test_newton_joint_dual_gives_up_where_the_dual_is_not_convex():
    """_projected_newton returns None at a saddle (indefinite Hessian) and the minimiser of a convex quadratic."""
    from mpadapt.adapter import _projected_newton

    lo, hi = np.full(2, -10.0), np.full(2, 10.0)

    def saddle(y):
        return float(y[0] ** 2 - y[1] ** 2), np.array([2 * y[0], -2 * y[1]]), np.diag([2.0, -2.0])

    def bowl(y):
        a = np.array([[3.0, 1.0], [1.0, 2.0]])
        return float(0.5 * y @ a @ y - y @ [1.0, 1.0]), a @ y - 1.0, a

    assert _projected_newton(saddle, np.array([0.5, 0.5]), lo, hi) is None
    np.testing.assert_allclose(_projected_newton(bowl, np.array([5.0, -5.0]), lo, hi),
                               np.linalg.solve([[3.0, 1.0], [1.0, 2.0]], [1.0, 1.0]), rtol=1e-12)
    # the minimiser outside the box: the bound holds the coordinate
    y = _projected_newton(bowl, np.array([0.0, 0.0]), np.array([0.5, -10.0]), hi)
    assert y[0] == 0.5 and y[1] == pytest.approx((1.0 - 0.5) / 2.0, rel=1e-12)


def test_activation_prior_pulls_activations_without_signal_to_the_prior():
    """A reward that ignores a: with gamma_a > 0 lambda(a)'s mean moves from 0.5 to the prior's 0 (within 0.1 after
    30 iterations); with gamma_a = 0 it random-walks (the R(a_i) of the joint estimator is the noise of w), and ends
    far from the prior: the drift behind scattered activations."""
    def final(gamma_a):
        rng = np.random.default_rng(30)
        pd = Gaussian(np.zeros(2), np.eye(2))
        prior = Gaussian(np.zeros(4), 0.0625 * np.eye(4))
        opt = Adapter(pd, Gaussian(np.full(4, 0.5), 0.0625 * np.eye(4)), pd, gamma=0.1, epsilon_w=0.5, epsilon_a=0.5,
                      gamma_a=gamma_a, prior_a=prior)
        for _ in range(30):
            w, a = opt.ask(200, rng)
            opt.tell(w, a, -np.sum((w - 1) ** 2, 1))
        return opt.policy_a

    with_prior, without = final(0.05), final(0.0)
    np.testing.assert_allclose(with_prior.mean, 0.0, atol=0.1)
    assert np.max(np.abs(without.mean - 0.5)) > 0.3
    assert with_prior.kl(Gaussian(np.zeros(4), 0.0625 * np.eye(4))) < 0.2 * without.kl(
        Gaussian(np.zeros(4), 0.0625 * np.eye(4)))


@pytest.mark.parametrize("c", [1e-3, 1e3])
def test_scaling_rewards_and_both_gammas_leaves_the_update_unchanged(c):
    """With the activation prior: rewards, gamma and gamma_a times c give the same policies (1e-8), eta times c."""
    def run(scale):
        rng = np.random.default_rng(31)
        opt = Adapter(Gaussian(np.zeros(4), np.eye(4)), Gaussian(np.full(3, 0.5), np.eye(3)),
                      Gaussian(np.zeros(4), 0.5 * np.eye(4)), gamma=0.5 * scale, epsilon_w=0.5, epsilon_a=0.4,
                      gamma_a=0.2 * scale, prior_a=Gaussian(np.zeros(3), 0.3 * np.eye(3)))
        infos = []
        for _ in range(4):
            w, a = opt.ask(100, rng)
            infos.append(opt.tell(w, a, scale * (-np.sum((w - 1) ** 2, 1) - np.sum((a - 1) ** 2, 1))))
        return opt, infos

    (ref, ref_infos), (opt, infos) = run(1.0), run(c)
    for new, old in ((opt.policy_w, ref.policy_w), (opt.policy_a, ref.policy_a)):
        assert _max_rel(new.mean, old.mean) < 1e-8 and _max_rel(new.cov, old.cov) < 1e-8
    np.testing.assert_allclose([i["eta_a"] for i in infos], [c * i["eta_a"] for i in ref_infos], rtol=1e-8)


def test_activation_prior_needs_a_prior_of_the_right_size():
    pd = Gaussian(np.zeros(2), np.eye(2))
    with pytest.raises(ValueError, match=r"algorithm.gamma_a=0.1 > 0 needs an activation prior"):
        Adapter(pd, Gaussian([0.5], [[0.1]]), pd, 0.0, 0.5, 0.5, gamma_a=0.1)
    with pytest.raises(ValueError, match=r"prior_a has dimension 2, init_a has 1"):
        Adapter(pd, Gaussian([0.5], [[0.1]]), pd, 0.0, 0.5, 0.5, gamma_a=0.1, prior_a=pd)
    with pytest.raises(ValueError, match=r"algorithm.gamma_a=-1 must lie in \[0, 1e\+100\]"):
        Adapter(pd, Gaussian([0.5], [[0.1]]), pd, 0.0, 0.5, 0.5, gamma_a=-1)
