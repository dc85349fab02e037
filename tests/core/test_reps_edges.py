"""REPS and its dual: exact contracts that surviving mutants showed untested (the public weighted_update,
from_task, the sample-count check, log_ratio with and without the normals, the dual's default gamma).  Each test
names the mutations it fails on (mutation testing: experiments/benchmarks/mutation.py --module reps)."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.special import logsumexp

from mpadapt import REPS, Gaussian
from mpadapt.reps import dual, weighted_update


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
