"""REPS and its dual: exact contracts that surviving mutants showed untested (the public weighted_update,
from_task, the sample-count check, log_ratio with and without the normals, the dual's default gamma).  Each test
names the mutations it fails on (mutation testing: experiments/benchmarks/mutation.py --module reps)."""

import math
from decimal import Decimal
from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.special import logsumexp, softmax

from mpadapt import REPS, Gaussian
from mpadapt import dual as dual_module
from mpadapt.reps import GAMMA_MAX, check_hyperparameters, check_rewards, dual, sample_kl, solve_dual, weighted_update

from .references import dual_slope, dual_value, independent_eta


def test_weighted_update_is_eq_2_9_with_the_limiter_and_returns_the_policy_and_status():
    """``weighted_update(old, x, p)`` returns ``(new, status)``: the weighted mean and unbiased covariance of eq.
    2.9 (numpy's ``aweights``) with delta 0 by default, ``delta Sigma_old + (1 - delta) Sigma_fit`` with delta,
    and pinned dimensions outside ``support``.  Fails if any argument is dropped or replaced, if the default
    delta changes, or if the jitter is returned as a third element."""
    rng = np.random.default_rng(3)
    old = Gaussian([0.0, 1.0, -1.0], np.diag([1.0, 2.0, 0.5]))
    x = rng.normal(size=(20, 3))
    p = rng.uniform(0.1, 1.0, size=20)
    p /= p.sum()
    out = weighted_update(old, x, p)
    assert len(out) == 2
    new, status = out
    assert status == "ok"
    np.testing.assert_allclose(new.mean, p @ x, rtol=1e-12)
    np.testing.assert_allclose(new.cov, np.cov(x.T, aweights=p), rtol=1e-12)
    new, status = weighted_update(old, x, p, 0.25)
    np.testing.assert_allclose(new.cov, 0.25 * old.cov + 0.75 * np.cov(x.T, aweights=p), rtol=1e-12)
    support = np.array([True, False, True])
    new, status = weighted_update(old, x, p, 0.0, support)
    assert status == "ok" and new.support.tolist() == [True, False, True]
    np.testing.assert_array_equal(new.cov[1], 0.0)


def test_from_task_passes_every_key():
    """``REPS.from_task`` reads the task's initial policy, demonstration (the target), forced-zero mask and the
    keys epsilon_w, gamma and delta.  Fails if any of them is dropped or replaced."""
    init = Gaussian([0.0, 0.0, 0.0], np.eye(3))
    demo = Gaussian([1.0, 1.0, 1.0], 2.0 * np.eye(3))
    task = SimpleNamespace(init_policy_w=lambda: init, demo_policy=demo, forced_zero=np.array([False, True, False]))
    opt = REPS.from_task(task, gamma=0.3, epsilon_w=0.7, delta=0.2)
    assert (opt.epsilon, opt.gamma, opt.delta) == (0.7, 0.3, 0.2)
    assert opt.target is demo
    assert opt.policy.support.tolist() == [True, False, True]
    np.testing.assert_array_equal(opt.policy.mean, [0.0, 0.0, 0.0])


def test_ask_needs_two_samples_and_says_so():
    """Two samples are enough; one is refused with the whole message.  Fails if the bound moves to 3 or ``<=`` or
    the message changes."""
    opt = REPS(Gaussian([0.0], [[1.0]]), 0.5)
    assert opt.ask(2, np.random.default_rng(0)).shape == (2, 1)
    with pytest.raises(ValueError, match=r"^n_samples=1 must be >= 2$"):
        opt.ask(1, np.random.default_rng(0))


def test_log_ratio_with_and_without_the_normals():
    """``log_ratio(x)`` and ``log_ratio(x, z)`` (z the normals of ``ask``) are both ``log pi_d(x) - log q(x)``
    (scipy's densities, 1e-12), and zero for gamma = 0.  Fails if the normals are required when none are given
    (the test ``z is None`` inverted or dropped)."""
    from scipy.stats import multivariate_normal

    init = Gaussian([0.0, 0.5], [[1.0, 0.3], [0.3, 2.0]])
    demo = Gaussian([1.0, -1.0], [[0.5, 0.0], [0.0, 0.8]])
    opt = REPS(init, 0.5, target=demo, gamma=0.5)
    x, z = init.sample_normals(6, np.random.default_rng(1))
    ref = multivariate_normal(demo.mean, demo.cov).logpdf(x) - multivariate_normal(init.mean, init.cov).logpdf(x)
    np.testing.assert_allclose(opt.log_ratio(x), ref, rtol=1e-12)
    np.testing.assert_allclose(opt.log_ratio(x, z), ref, rtol=1e-12)
    np.testing.assert_array_equal(REPS(init, 0.5).log_ratio(x), 0.0)


def test_dual_default_gamma_is_plain_reps():
    """``dual(eta, f, epsilon)`` is eq. A.24 with gamma = 0: ``eta epsilon + eta log(1/n sum exp(f / eta))``, and
    its derivative matches a central difference.  Fails if the default gamma is not 0."""
    f = np.array([0.3, -1.2, 2.0, 0.7])
    eta, eps = 0.8, 0.4
    g, dg = dual(eta, f, eps)
    ref = eta * eps + eta * (logsumexp(f / eta) - np.log(f.size))
    assert g == pytest.approx(ref, rel=1e-13)
    h = 1e-6
    num = (dual(eta + h, f, eps)[0] - dual(eta - h, f, eps)[0]) / (2 * h)
    assert dg == pytest.approx(num, rel=1e-7)


def test_target_dimension_message_and_the_iteration_count():
    """A target of another dimension is refused with the whole message; ``iteration`` counts the tells from 0.
    Fails if the message changes or the count starts at 1 or steps by anything but 1."""
    with pytest.raises(ValueError, match=r"^target has dimension 2, init has 1$"):
        REPS(Gaussian([0.0], [[1.0]]), 0.5, target=Gaussian([0.0, 0.0], np.eye(2)))
    opt = REPS(Gaussian([0.0, 0.0], np.eye(2)), 0.5)
    assert opt.iteration == 0
    rng = np.random.default_rng(2)
    for k in (1, 2):
        x = opt.ask(10, rng)
        opt.tell(x, -np.sum(x**2, axis=1))
        assert opt.iteration == k


def test_asked_normals_belong_to_one_policy_and_update_with_kl_defaults():
    """The normals remembered at ``ask`` are handed out only for the same samples of the same policy (another
    policy, or edited samples, get None); ``update_with_kl(old, x, p)`` uses delta 0 by default and returns the
    KL of the new policy to the old one (eq. A.5).  Fails if ``of`` accepts another policy (``or`` -> ``and``)
    or if the default delta changes."""
    from mpadapt.reps import AskedNormals, update_with_kl

    a = Gaussian([0.0, 0.0], np.eye(2))
    b = Gaussian([0.0, 0.0], np.eye(2))
    x, z = a.sample_normals(8, np.random.default_rng(4))
    asked = AskedNormals()
    asked.remember(z, a, x)
    assert asked.of(x, b) is None
    assert asked.of(x + 1.0, a) is None
    assert asked.of(x, a) is z
    p = np.full(8, 1 / 8)
    new, status, kl = update_with_kl(a, x, p)
    np.testing.assert_allclose(new.cov, np.cov(x.T), rtol=1e-12)
    assert status == "ok" and kl == pytest.approx(new.kl(a), rel=1e-12)


def test_check_hyperparameters_at_the_ends_of_each_range():
    """The ends of the documented ranges: gamma 0 and GAMMA_MAX (1e100) and delta 0 are accepted, epsilon 0,
    delta 1 and gamma just above 1e100 refused; a key is judged by its last dotted part (``a.b.delta``), a None
    value is skipped without ending the check of the others, and a value that is no number or not finite is
    named.  Fails if the gamma range is open at 1e100, the key is split at its first dot, a None value stops
    the loop (``continue`` -> ``break``) or a message changes."""
    check_hyperparameters(epsilon=1e-300, gamma=0.0, delta=0.0)
    check_hyperparameters(gamma=GAMMA_MAX, delta=0.999)
    with pytest.raises(ValueError, match=r"^gamma=1\.0000001e\+100 must lie in \[0, 1e\+100\]$"):
        check_hyperparameters(gamma=1.0000001e100)
    with pytest.raises(ValueError, match=r"^a\.b\.delta=1\.0 must lie in \[0, 1\)$"):
        check_hyperparameters(**{"a.b.delta": 1.0})
    with pytest.raises(ValueError, match=r"^gamma=-1\.0 must lie in \[0, 1e\+100\]$"):
        check_hyperparameters(epsilon=None, gamma=-1.0)
    with pytest.raises(ValueError, match=r"^epsilon='abc' is not a number$"):
        check_hyperparameters(epsilon="abc")
    with pytest.raises(ValueError, match=r"^gamma=inf must be finite$"):
        check_hyperparameters(gamma=math.inf)
    with pytest.raises(ValueError, match=r"^epsilon_w=0 must be > 0$"):
        check_hyperparameters(epsilon_w=0)


def test_check_rewards_flattens_converts_and_says_what_is_wrong():
    """Rewards of shape (n, 1) are read as (n,), Python Decimals as floats; the wrong count and a non-finite reward
    are refused with their whole messages.  Fails if the rewards are not flattened (``reshape(None)``), not
    converted to float (Decimals stay objects, which ``isfinite`` refuses), or if a message changes."""
    r = check_rewards(np.arange(4.0)[:, None], 4)
    assert r.shape == (4,) and r.dtype == np.float64
    np.testing.assert_array_equal(check_rewards([Decimal("0.5"), Decimal("-1.25")], 2), [0.5, -1.25])
    with pytest.raises(ValueError, match=r"^got 3 rewards for 4 samples$"):
        check_rewards(np.zeros(3), 4)
    with pytest.raises(ValueError, match=r"^rewards must be finite$"):
        check_rewards([0.0, np.inf], 2)


def test_forced_zero_as_integers_pins_its_dimensions_and_a_wrong_shape_is_named():
    """A forced-zero mask of 0/1 integers pins the same dimensions as a boolean one, also after a tell; a mask of
    the wrong shape is refused with the whole message.  Fails if the mask is not read as bool (``~`` of integers
    is -1/-2: every dimension free after the first update) or if the message changes."""
    init = Gaussian(np.ones(3), np.eye(3))
    opt = REPS(init, 0.5, forced_zero=[0, 1, 0])
    rng = np.random.default_rng(5)
    x = opt.ask(20, rng)
    opt.tell(x, -np.sum(x**2, axis=1))
    assert opt.policy.support.tolist() == [True, False, True]
    assert opt.policy.mean[1] == 0.0 and np.all(opt.policy.cov[1] == 0.0)
    with pytest.raises(ValueError, match=r"^forced_zero must have shape \(3,\), got \(2,\)$"):
        REPS(init, 0.5, forced_zero=[True, False])


def test_sample_kl_skips_zero_weights_and_takes_exact_fractions():
    """``sum_i p_i log(n p_i)`` over the non-zero weights: (1/2, 1/2, 0) gives log(3/2); weights given as
    Fractions give the float answer.  Fails if zero weights enter the sum (``p >= 0``: 0 log 0 = nan) or if the
    weights are not converted to float."""
    assert sample_kl(np.array([0.5, 0.5, 0.0])) == pytest.approx(math.log(1.5), rel=1e-15)
    assert sample_kl([Fraction(1, 4), Fraction(3, 4)]) == pytest.approx(sample_kl([0.25, 0.75]), rel=1e-15)
    assert sample_kl(np.full(7, 1 / 7)) == pytest.approx(0.0, abs=1e-15)


def test_log_eta_bounds_are_the_span_around_the_spread():
    """``(log spread - 40, log spread + 25)``, the spread floored at 1e-250; None for constant values; non-finite
    values are refused with the whole message.  Fails on any change of the span's signs or ends, of the floor or
    of the test for a constant ``f`` (e.g. a spread of exactly 1 read as constant)."""
    lo, hi = dual_module.log_eta_bounds(np.array([0.0, 0.01, 0.004]))
    assert lo == pytest.approx(math.log(0.01) - 40.0, rel=1e-15)
    assert hi == pytest.approx(math.log(0.01) + 25.0, rel=1e-15)
    assert dual_module.log_eta_bounds(np.array([3.0, 2.0])) == (-40.0, 25.0)
    lo, hi = dual_module.log_eta_bounds(np.array([0.0, 1e-300]))
    assert lo == pytest.approx(math.log(1e-250) - 40.0, rel=1e-15) and hi == pytest.approx(math.log(1e-250) + 25.0)
    assert dual_module.log_eta_bounds(np.full(4, 2.5)) is None
    with pytest.raises(ValueError, match=r"^rewards \(and log densities\) must be finite$"):
        dual_module.log_eta_bounds(np.array([0.0, np.inf]))


@pytest.mark.parametrize("eta, gamma", [(0.3, 0.0), (1.5, 1.0), (40.0, 3.0)])
def test_dual_terms_value_slope_and_curvature_against_scipy(eta, gamma):
    """:func:`dual_terms` at ``tau = gamma + eta``: the value is eq. A.24 less ``max f`` (scipy's logsumexp), the
    slope eq. A.26, the curvature ``Var_p(f) / tau^3`` with ``p = softmax(f / tau)`` (1e-12); the same with and
    without a work buffer.  Fails on any change of a sign, factor, index or power of tau (``/ tau / tau * tau``
    and its kin), or of the moments' rows."""
    f = np.random.default_rng(7).normal(size=40) * 2.0
    fs = f - f.max()
    tau, eps = gamma + eta, 0.4
    moments = dual_module.dual_moments(fs)
    np.testing.assert_array_equal(moments, np.stack([np.ones_like(fs), fs, fs * fs]))
    p = softmax(f / tau)
    curvature = (p @ f**2 - (p @ f) ** 2) / tau**3
    for out in (None, np.empty(fs.size)):
        value, slope, curv = dual_module.dual_terms(tau, eta, moments, math.log(f.size), eps, out)
        assert value + f.max() == pytest.approx(dual_value(eta, f, eps, gamma), rel=1e-12)
        assert slope == pytest.approx(dual_slope(eta, f, eps, gamma), rel=1e-12, abs=1e-14)
        assert curv == pytest.approx(curvature, rel=1e-10)
    s, c = dual_module.dual_slope_and_curvature(math.log(eta), moments, math.log(f.size), eps, gamma)
    assert s == pytest.approx(dual_slope(eta, f, eps, gamma), rel=1e-12, abs=1e-14)
    assert c == pytest.approx(curvature, rel=1e-10)


def test_dual_slope_and_curvature_at_an_overflowing_log_eta():
    """At ``log eta = 800`` (``exp`` overflows) eta is infinite: the weights are uniform, the slope is epsilon and
    the curvature 0.  Fails if the overflow gives no eta (None)."""
    fs = np.array([0.0, -1.0, -3.0])
    s, c = dual_module.dual_slope_and_curvature(800.0, dual_module.dual_moments(fs), math.log(3), 0.25, 0.5)
    assert (s, c) == (0.25, 0.0)


@pytest.mark.parametrize("scale", [1.0, 1e3])
@pytest.mark.parametrize("epsilon, gamma", [(0.7, 0.0), (0.2, 0.5), (3.0, 0.0)])
def test_newton_finds_the_root_to_machine_precision(epsilon, gamma, scale):
    """newton_log_eta converges itself (no fallback: it returns a root, not None) to the independent root of eq.
    A.26 within 1e-14 (1 + |log eta|) (its last step is below 1e-8 and the error after it of order its square),
    for log eta near 0 and near 7, from its own start, from a warm start near the root and from one outside the
    bracket (ignored).  Fails if the iteration ends without converging or on a bisection bracket instead of a
    Newton step (a flipped or mis-scaled stopping test, a wrong step, a curvature threshold that turns Newton
    into bisection, a wrong bracket or start), or if its result is reported as inactive."""
    f = scale * np.random.default_rng(13).gumbel(size=50)
    fs = f - f.max()
    lo, hi = dual_module.log_eta_bounds(f)
    ref = math.log(independent_eta(f, epsilon, gamma * scale))
    for x0 in (None, ref + 0.3, ref - 2.0, hi + 1.0):
        found = dual_module.newton_log_eta(fs, epsilon, gamma * scale, lo, hi, x0)
        assert found is not None
        x, active = found
        assert active and abs(x - ref) <= 1e-14 * (1.0 + abs(ref))


def test_newton_reports_an_inactive_constraint_at_the_lower_end():
    """epsilon = 4.2 > log 50: the slope is positive (0.29) down to the lower end, so newton_log_eta returns ``(lo,
    False)`` and solve_dual ``(exp(lo), False)``.  Fails if the end is reported as active, or the test of its
    slope is skipped or taken at another point, of another quantity or against another threshold (1)."""
    f = np.random.default_rng(13).gumbel(size=50)
    lo, hi = dual_module.log_eta_bounds(f)
    assert dual_module.newton_log_eta(f - f.max(), 4.2, 0.0, lo, hi) == (lo, False)
    eta, active = solve_dual(f, 4.2)
    assert not active and eta == pytest.approx(math.exp(lo), rel=1e-15)


def test_solve_dual_on_huge_spreads_uses_brent_and_scales():
    """Rewards of spread 1e200 (``fs^2`` would overflow, so Newton hands over to Brent's method): eta is 1e200 times
    the eta of the unscaled rewards (1e-9, also with gamma > 0) and the independent root, active; with epsilon >
    log n the constraint is inactive at the lower end of the bracket, and with epsilon = 1e-30 the slope is
    negative even at its upper end (inactive, the upper end's eta).  Constant rewards give the uniform
    temperature, inactive; a warm start of 0 is ignored; rewards given as Decimals are read as floats.  Fails
    on any change of the Brent fallback's bracket, tolerances, slope (its gamma) or activity flags, or if the
    rewards are not converted to float."""
    g = np.random.default_rng(17).normal(size=30)
    for eps in (0.3, 1.0):
        eta, active = solve_dual(1e200 * g, eps)
        assert active
        assert eta == pytest.approx(1e200 * solve_dual(g, eps)[0], rel=1e-9)
        assert eta == pytest.approx(independent_eta(1e200 * g, eps, 0.0), rel=1e-9)
    eta, active = solve_dual(1e200 * g, 0.3, 0.5e200)  # gamma scales with the rewards
    assert active and eta == pytest.approx(1e200 * solve_dual(g, 0.3, 0.5)[0], rel=1e-9)
    lo, hi = dual_module.log_eta_bounds(1e200 * g)
    eta, active = solve_dual(1e200 * g, 4.0)  # log 30 = 3.4
    assert not active and eta == pytest.approx(math.exp(lo), rel=1e-12)
    eta, active = solve_dual(1e200 * g, 1e-30)  # the slope is still negative at the upper end: its eta, inactive
    assert not active and eta == pytest.approx(math.exp(hi), rel=1e-12)
    assert solve_dual(np.full(5, 1.5), 0.5) == (dual_module.UNIFORM_ETA, False)
    assert solve_dual(g, 0.5, eta0=0.0) == solve_dual(g, 0.5)
    assert solve_dual([Decimal(str(float(v))) for v in g], 0.5) == solve_dual(g, 0.5)  # read as floats


def test_weighted_update_refuses_and_labels_each_path():
    """Identical samples (a zero covariance: no jitter can repair it) and a non-finite sample are refused, keeping
    the old policy, with and without a support, and so are samples so far apart that the covariance overflows
    while the mean is finite; two samples in a two-dimensional support need a jitter, and so do two samples in
    full support, whose jitter the new Gaussian carries (the next update's ``suspect``).  Fails if a status
    string changes on any path, if a repair is labelled "ok", if the jitter is not passed to the new Gaussian,
    or if an update is refused only when both the mean and the covariance are non-finite (``and`` -> ``or``)."""
    from mpadapt.reps import _weighted_update

    old = Gaussian([0.0, 0.0, 0.0], np.eye(3))
    support = np.array([True, False, True])
    same = np.ones((5, 3))
    bad = np.random.default_rng(1).normal(size=(5, 3))
    bad[0, 0] = np.inf
    p = np.full(5, 0.2)
    for s in (None, support):
        assert weighted_update(old, same, p, 0.0, s) == (old, "refused")
        with np.errstate(invalid="ignore"):
            assert weighted_update(old, bad, p, 0.0, s) == (old, "refused")
    huge = np.array([[1.7e308, 0.0, 0.0], [-1.7e308, 1.0, 0.0], [0.0, 2.0, 1.0]])  # finite mean, covariance inf
    with np.errstate(over="ignore", invalid="ignore"):
        assert weighted_update(old, huge, np.full(3, 1 / 3)) == (old, "refused")
    two = np.random.default_rng(2).normal(size=(2, 3))
    new, status, jitter = _weighted_update(old, two, np.array([0.5, 0.5]))
    assert status == "jitter" and jitter > 0.0 and new.jitter == jitter
    new, status = weighted_update(old, two, np.array([0.5, 0.5]), 0.0, support)
    assert status == "jitter" and new.support.tolist() == [True, False, True]


def test_newton_starts_at_the_small_step_estimate():
    """Without a warm start newton_log_eta starts at ``log(std(f) / sqrt(2 epsilon))`` (KL ~ Var(f) / (2 eta^2)):
    for every ``max_iter`` from 0 to 12 (None until it converges, then the root) it returns exactly what it returns
    from that point given as ``x0``; at epsilon = 0.01 the estimate is within 10 % of the independent root.  Rewards
    of std 0.13 (below 1).  Fails if the start changes: ``std * sqrt(2 eps)``, ``sqrt(2 / eps)``, ``sqrt(3 eps)``
    or a floor of 1 on the std."""
    f = 0.1 * np.random.default_rng(13).gumbel(size=50)
    fs = f - f.max()
    lo, hi = dual_module.log_eta_bounds(f)
    for eps in (0.01, 0.05, 0.7):
        x0 = math.log(float(np.std(fs)) / math.sqrt(2.0 * eps))
        assert lo < x0 < hi
        for k in range(13):
            assert dual_module.newton_log_eta(fs, eps, 0.0, lo, hi, max_iter=k) == \
                dual_module.newton_log_eta(fs, eps, 0.0, lo, hi, x0, max_iter=k)
        assert dual_module.newton_log_eta(fs, eps, 0.0, lo, hi, max_iter=12) is not None
    assert math.exp(math.log(float(np.std(f)) / math.sqrt(0.02))) == pytest.approx(independent_eta(f, 0.01, 0.0),
                                                                                   rel=0.1)


def test_newton_returns_a_start_of_exactly_zero_slope_as_the_active_root():
    """Rewards (0, -1, -2.5) and, for each of 41 starts in [-1, 1], an epsilon (a float or two around minus the
    rest of eq. A.26) for which the slope at the start is exactly 0.0 in floating point (found at run time through
    the public dual_slope_and_curvature; at least 10 exist): newton_log_eta returns the start itself, active, with
    ``max_iter=0`` and with the default.  Fails if such a start is reported inactive, or if the test of a zero
    slope at the start takes another value (1.0) and steps on."""
    fs = np.array([0.0, -1.0, -2.5])
    moments, log_n = dual_module.dual_moments(fs), math.log(3)
    lo, hi = dual_module.log_eta_bounds(fs)
    zeros = []
    for x0 in np.linspace(-1.0, 1.0, 41):
        eps = -dual_module.dual_slope_and_curvature(x0, moments, log_n, 0.0, 0.0)[0]
        for e in (eps + k * np.spacing(eps) for k in (0, -1, 1, -2, 2, -3, 3)):
            if dual_module.dual_slope_and_curvature(x0, moments, log_n, e, 0.0)[0] == 0.0:
                zeros.append((float(x0), float(e)))
                break
    assert len(zeros) >= 10
    for x0, eps in zeros:
        assert dual_module.newton_log_eta(fs, eps, 0.0, lo, hi, x0, max_iter=0) == (x0, True)
        assert dual_module.newton_log_eta(fs, eps, 0.0, lo, hi, x0) == (x0, True)


@pytest.mark.parametrize("epsilon, offset", [(2.5, -0.5), (2.5, -0.2), (0.7, 0.5), (0.7, 0.2)])
def test_newton_bisects_a_step_that_lands_on_an_end_of_the_bracket(epsilon, offset):
    """A Newton step counts only if it lands strictly inside the bracket (else the bracket would not shrink): with
    the bracket's end set exactly at the first Newton point (the upper end from a start below the root at epsilon
    2.5, where the slope is convex and the step overshoots; the lower end from above at 0.7, concave), the first
    iteration is a bisection.  So for every ``max_iter = k + 1`` (k = 0..9) the result is that of a fresh search
    started at the midpoint with the bracket the bisection leaves (``k`` iterations).  Fails if a step onto the
    lower (``a <= x_new``) or the upper end (``x_new <= b``) is taken."""
    f = np.random.default_rng(13).gumbel(size=50)
    fs = f - f.max()
    lo0, hi0 = dual_module.log_eta_bounds(f)
    moments, log_n = dual_module.dual_moments(fs), math.log(50)
    x0 = math.log(independent_eta(f, epsilon, 0.0)) + offset
    s, c = dual_module.dual_slope_and_curvature(x0, moments, log_n, epsilon, 0.0)
    t = x0 - s / (math.exp(x0) * c)  # the first Newton point
    assert (s < 0.0) == (offset < 0.0) and (dual_module.dual_slope_and_curvature(t, moments, log_n, epsilon, 0.0)[0]
                                            > 0.0) == (offset < 0.0)  # t overshoots the root: a valid bracket
    lo, hi = (lo0, t) if offset < 0.0 else (t, hi0)
    a, b = (x0, t) if offset < 0.0 else (t, x0)
    for k in range(10):
        assert dual_module.newton_log_eta(fs, epsilon, 0.0, lo, hi, x0, max_iter=k + 1) == \
            dual_module.newton_log_eta(fs, epsilon, 0.0, a, b, 0.5 * (a + b), max_iter=k)


def test_newton_bisection_stops_when_the_bracket_is_below_its_tolerance():
    """Rewards (0, -1e5) with epsilon 1 > log 2: for eta up to e^1.65 the far sample has weight exp(-2e4) = 0, so the
    curvature is 0 (every iteration bisects) and the slope is positive (inactive) down to the lower end.  With the
    lower end 0 and ``x0 = 1.5e-12 2^40`` the bracket ``[0, x0]`` halves exactly, to 1.5e-12 after 40 iterations
    (above the tolerance ``1e-12 (1 + |x|)``) and 0.75e-12 after 41: with ``max_iter=40`` no result, with 41 ``(0,
    False)``.  With the lower end -10 (tolerance 1.1e-11) the number of halvings is counted by a loop.  Fails if
    the tolerance is loosened to ``1e-12 (2 + |x|)`` or tightened to ``1e-12 / (1 + |x|)``."""
    fs = np.array([0.0, -1e5])
    x0 = 1.5e-12 * 2.0**40
    assert dual_module.newton_log_eta(fs, 1.0, 0.0, 0.0, 65.0, x0, max_iter=40) is None
    assert dual_module.newton_log_eta(fs, 1.0, 0.0, 0.0, 65.0, x0, max_iter=41) == (0.0, False)
    lo, x0 = -10.0, -1.0
    b, k = x0, 0
    while b - lo > 1e-12 * (1.0 + abs(b)):
        b, k = 0.5 * (lo + b), k + 1
    assert k == 40
    assert dual_module.newton_log_eta(fs, 1.0, 0.0, lo, 65.0, x0, max_iter=k - 1) is None
    assert dual_module.newton_log_eta(fs, 1.0, 0.0, lo, 65.0, x0, max_iter=k) == (lo, False)


def test_newton_ignores_a_warm_start_on_an_end_of_the_bracket():
    """A start exactly on ``lo`` or ``hi`` is not inside the bracket: newton_log_eta takes its own start instead,
    so for every ``max_iter`` from 0 to 12 it returns what it returns without ``x0``.  Fails if a start on either
    end is taken (``lo <= x0``, ``x0 <= hi``)."""
    f = np.random.default_rng(13).gumbel(size=50)
    fs = f - f.max()
    lo, hi = dual_module.log_eta_bounds(f)
    for x0 in (lo, hi):
        for k in range(13):
            assert dual_module.newton_log_eta(fs, 0.7, 0.0, lo, hi, x0, max_iter=k) == \
                dual_module.newton_log_eta(fs, 0.7, 0.0, lo, hi, max_iter=k)


def test_newton_closing_onto_a_lower_end_of_negative_slope_is_an_active_root():
    """Epsilon 2.5 (the slope is convex near the root, so Newton steps from above stay above it) and a lower end
    4e-13 below the independent root, where the slope is negative: from starts 1e-7 to 1e-3 above the root every
    iterate has a positive slope and the bracket closes onto the lower end, which is not the answer (its slope is
    negative): the result is the last iterate, within 1e-12 (1 + |log eta|) of the root, active.  Fails if the
    lower end's curvature (always >= 0) is tested instead of its slope (``(lo, False)``), or if the closed
    bracket's root is reported inactive."""
    f = np.random.default_rng(13).gumbel(size=50)
    fs = f - f.max()
    hi = dual_module.log_eta_bounds(f)[1]
    ref = math.log(independent_eta(f, 2.5, 0.0))
    lo = ref - 4e-13
    assert dual_module.dual_slope_and_curvature(lo, dual_module.dual_moments(fs), math.log(50), 2.5, 0.0)[0] < 0.0
    for dx in (1e-7, 3e-7, 1e-6, 1e-3):
        x, active = dual_module.newton_log_eta(fs, 2.5, 0.0, lo, hi, ref + dx)
        assert active and x > lo and abs(x - ref) <= 1e-12 * (1.0 + abs(ref))


def test_solve_dual_starts_newton_at_the_warm_start():
    """solve_dual's eta from ``eta0`` is exp of newton_log_eta's root from ``log eta0`` (the same float, active):
    warm starts 2 and 0.5 e-folds below and 0.3 and 2 above the root, each within 1e-12 (1 + |log eta|) of the
    independent root (each start ends on its own float, a few ulps apart).  Fails if eta0 is ignored (the default
    start), or used only above 1."""
    f = np.random.default_rng(13).gumbel(size=50)
    fs = f - f.max()
    lo, hi = dual_module.log_eta_bounds(f)
    ref = math.log(independent_eta(f, 0.7, 0.0))
    for dx in (-2.0, -0.5, 0.3, 2.0):
        eta0 = math.exp(ref + dx)
        x, active = dual_module.newton_log_eta(fs, 0.7, 0.0, lo, hi, math.log(eta0))
        assert active and abs(x - ref) <= 1e-12 * (1.0 + abs(ref))
        assert solve_dual(f, 0.7, eta0=eta0) == (math.exp(x), True)


def test_tell_starts_each_dual_at_the_last_eta():
    """Plain REPS (gamma = 0, so ``f`` is the rewards): the first tell's eta is solve_dual's from its own start and
    every later one solve_dual's warm-started at the eta before (the same float; warm and cold starts end a few
    ulps apart, so six tells tell them apart).  Fails if tell forgets the last eta or does not pass it on."""
    opt = REPS(Gaussian([0.0, 0.0], np.eye(2)), 0.5)
    rng = np.random.default_rng(5)
    last = None
    for _ in range(6):
        x = opt.ask(20, rng)
        r = -np.sum((x - 1.0) ** 2, axis=1)
        info = opt.tell(x, r)
        assert (info["eta_w"], info["active"]) == solve_dual(r, 0.5, 0.0, eta0=last)
        last = info["eta_w"]


def test_newton_does_not_stop_at_an_iterate_of_slope_exactly_one():
    """Rewards (0, -1, -2.5), for x1 in 1.125..1.75 an epsilon near 1.05 at which the slope at ``x1`` is exactly
    1.0 in floating point (found at run time; at least 2 exist), and the bracket ``[x1 - 4, upper end]`` searched
    from ``x1 + 4``: the first Newton step leaves the bracket, so the first iterate is the midpoint ``x1`` (slope
    1).  The search goes on to the independent root (1e-13), active.  Fails if the test of a zero slope at an
    iterate takes another value (1.0) and returns that iterate."""
    fs = np.array([0.0, -1.0, -2.5])
    moments, log_n = dual_module.dual_moments(fs), math.log(3)
    hi = dual_module.log_eta_bounds(fs)[1]
    ones = []
    for x1 in (1.125, 1.25, 1.375, 1.5, 1.625, 1.75):
        eps = 1.0 - dual_module.dual_slope_and_curvature(x1, moments, log_n, 0.0, 0.0)[0]
        for e in (eps + k * np.spacing(eps) for k in (0, -1, 1, -2, 2, -3, 3)):
            if dual_module.dual_slope_and_curvature(x1, moments, log_n, e, 0.0)[0] == 1.0:
                ones.append((x1, float(e)))
                break
    assert len(ones) >= 2
    for x1, eps in ones:
        ref = math.log(independent_eta(fs, eps, 0.0))
        x, active = dual_module.newton_log_eta(fs, eps, 0.0, x1 - 4.0, hi, x1 + 4.0)
        assert active and abs(x - ref) <= 1e-13
