"""Pinned ends that pin (issue 7 item 4): pi+ starts and ends where pi_d does.

``pin_ends`` clips the first and last activation (thesis 4.1.1) and adds the
exact end-state constraint of :class:`mpadapt.combination.EndStatePin`: every
sample of pi+ has the positions and velocities of its pi_d sample at the first
and the last step, so the mean of pi+ equals that of pi_d there.
"""

import numpy as np
import pytest

from mpadapt import Gaussian, combine, tasks

N_DOFS = 5


@pytest.fixture(scope="module")
def task():
    return tasks.make("hole_reach")


@pytest.fixture(scope="module")
def broken():
    return tasks.make("hole_reach_broken_joint")


def _far_policy(task):
    """pi*: the initial policy with its mean moved by +1 rad on the middle basis weights (2 .. n_basis - 3)."""
    s = task.basis.n_basis
    mean = task.demo_replay.mean.reshape(N_DOFS, s).copy()
    mean[:, 2:s - 2] += 1.0
    return Gaussian(mean.reshape(-1), task.init_policy_w().cov)


def _ends(task, w, derivative=0):
    """(start, end) joint positions (or velocities) of weights (..., dim_w) -> 2 x (..., n_dofs)."""
    basis = (task.basis.phi, task.basis.dphi)[derivative]
    wj = np.asarray(w).reshape(*np.shape(w)[:-1], N_DOFS, task.basis.n_basis)
    return wj @ basis[0], wj @ basis[-1]


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_mean_of_combined_policy_starts_and_ends_at_the_demo_mean(task, seed):
    """Random activations, pi* 1 rad off in the middle: the mean of pi+ at the first and last step equals
    pi_d's mean to 1e-3 rad (the requirement; measured ~1e-16), velocities to 1e-9 rad/s; the old
    diagonal combination misses the ends by more than 0.01 rad."""
    star = _far_policy(task)
    a_mean = np.random.default_rng(seed).uniform(0, 1, task.dim_a)
    plus = task.combined_policy(star, a_mean)
    for derivative, tol in ((0, 1e-3), (0, 1e-9), (1, 1e-9)):
        (s_plus, e_plus), (s_d, e_d) = _ends(task, plus.mean, derivative), _ends(task, task.demo_replay.mean,
                                                                                  derivative)
        assert np.abs(s_plus - s_d).max() < tol and np.abs(e_plus - e_d).max() < tol
    # the covariance of the end positions (all joints) is that of pi_d too: it is pi_d's end state (1e-9 rel.)
    c = np.kron(np.eye(N_DOFS), task.basis.phi[[0, -1]])  # (2 n_dofs, dim_w): start and end positions
    np.testing.assert_allclose(c @ plus.cov @ c.T, c @ task.demo_replay.cov @ c.T, rtol=1e-9, atol=1e-14)
    act = task.activation_matrix(a_mean[None])[0]
    old = combine(star, task.demo_replay, act)  # per-basis pinning only
    s_old, e_old = _ends(task, old.mean)
    s_d, e_d = _ends(task, task.demo_replay.mean)
    assert max(np.abs(s_old - s_d).max(), np.abs(e_old - e_d).max()) > 0.01


def test_every_combined_sample_starts_and_ends_at_its_demo_sample(task):
    """combined_weights with fresh pi_d samples: each of 2000 samples has its own pi_d sample's start and end
    positions (1e-9 rad) and velocities (1e-8 rad/s); the sampled start deviation from the demo mean start is
    that of pi_d (medians equal to 1e-9)."""
    rng = np.random.default_rng(10)
    star = _far_policy(task)
    w = star.sample(2000, rng)
    a = task.init_policy_a().sample(2000, rng)
    w_plus = task.combined_weights(w, a, np.random.default_rng(11))
    w_d = task.demo_replay.sample(2000, np.random.default_rng(11))  # the same pi_d samples
    for derivative, tol in ((0, 1e-9), (1, 1e-8)):
        (s_plus, e_plus), (s_d, e_d) = _ends(task, w_plus, derivative), _ends(task, w_d, derivative)
        assert np.abs(s_plus - s_d).max() < tol and np.abs(e_plus - e_d).max() < tol
    dev_plus = task.evaluate_weights(w_plus)["start_deviation"]
    dev_d = task.evaluate_weights(w_d)["start_deviation"]
    assert abs(np.median(dev_plus) - np.median(dev_d)) < 1e-9


def test_combined_weights_follow_the_linear_map_of_combined_policy(task):
    """Per sample, combined_weights is M w + (I - M) w_d with the M that combined_policy uses (1e-12)."""
    rng = np.random.default_rng(12)
    a_mean = rng.uniform(0, 1, task.dim_a)
    w = _far_policy(task).sample(50, rng)
    w_plus = task.combined_weights(w, np.broadcast_to(a_mean, (50, task.dim_a)), np.random.default_rng(13))
    w_d = task.demo_replay.sample(50, np.random.default_rng(13))
    m = task.end_state_pin.matrix(task.activation_matrix(a_mean[None])[0])
    np.testing.assert_allclose(w_plus, w @ m.T + w_d @ (np.eye(task.dim_w) - m).T, rtol=0, atol=1e-12)


def test_sampling_pi_plus_equals_combining_samples(task):
    """Empirical mean and covariance of 50000 combined_weights samples (a fixed at a_mean) match
    combined_policy within 6 standard errors per entry (mean: sqrt(S_ii / n); covariance:
    sqrt((S_ii S_jj + S_ij^2) / n))."""
    n = 50_000
    rng = np.random.default_rng(14)
    a_mean = rng.uniform(0, 1, task.dim_a)
    star = _far_policy(task)
    plus = task.combined_policy(star, a_mean)
    w_plus = task.combined_weights(star.sample(n, rng), np.broadcast_to(a_mean, (n, task.dim_a)), rng)
    var = np.diag(plus.cov)
    assert np.all(np.abs(w_plus.mean(0) - plus.mean) <= 6 * np.sqrt(var / n) + 1e-12)
    se = np.sqrt((np.outer(var, var) + plus.cov ** 2) / n)
    assert np.all(np.abs(np.cov(w_plus.T) - plus.cov) <= 6 * se + 1e-12)


def test_binary_activation_one_in_the_middle(task):
    """All activations 1 (binarised; ends clipped to 0), combined with the pi_d mean: the result is the
    diagonal combination plus the end-state correction (1e-12) and has pi_d's mean start and end (1e-9 rad)."""
    w = task.demo_replay.sample(4, np.random.default_rng(6)) + 0.1
    a = np.ones((4, task.dim_a))
    act = task.activation_matrix(a)
    np.testing.assert_array_equal(act.reshape(4, N_DOFS, -1)[:, :, [0, -1]], 0.0)
    diag = act * w + (1 - act) * task.demo_replay.mean
    comb = task.combined_weights(w, a)
    np.testing.assert_allclose(comb, task.end_state_pin.apply(diag, task.demo_replay.mean), rtol=0, atol=1e-12)
    (s_c, e_c), (s_d, e_d) = _ends(task, comb), _ends(task, task.demo_replay.mean)
    assert np.abs(s_c - s_d).max() < 1e-9 and np.abs(e_c - e_d).max() < 1e-9
    np.testing.assert_array_equal(task.evaluate(w, a)["reward"], task.evaluate_weights(comb)["reward"])


def test_broken_joint_weights_stay_exactly_zero(broken):
    """Broken joint: forced-zero weights are exactly 0 in combined samples (with fresh pi_d samples, which are
    not zero there) and in combined_policy's mean, with zero (co)variance; the working joints still start and
    end at pi_d (mean 1e-9 rad)."""
    rng = np.random.default_rng(15)
    fz = broken.forced_zero
    init = broken.init_policy_w()
    w = init.sample(500, rng)
    a = broken.init_policy_a().sample(500, rng)
    comb = broken.combined_weights(w, a, rng)
    assert np.all(comb[:, fz] == 0.0)
    a_mean = rng.uniform(0, 1, broken.dim_a)
    plus = broken.combined_policy(init, a_mean)
    assert np.all(plus.mean[fz] == 0.0)
    assert np.all(plus.cov[fz] == 0.0) and np.all(plus.cov[:, fz] == 0.0)
    np.testing.assert_array_equal(plus.support, ~fz)
    (s_p, _), (s_d, e_d) = _ends(broken, plus.mean), _ends(broken, broken.demo_replay.mean)
    working = [j for j in range(N_DOFS) if j != broken.broken_joint]
    assert np.abs((s_p - s_d)[working]).max() < 1e-9  # the start is pinned ...
    assert broken.activation.pinned_ends == ("start",)
    both = tasks.make("hole_reach_broken_joint", pin_ends=True)
    (s_b, e_b) = _ends(both, both.combined_policy(init, a_mean).mean)
    assert np.abs((e_b - e_d)[working]).max() < 1e-9  # ... the end only with pin_ends=true


def test_pin_start_only_leaves_the_end_free(task):
    """pin_ends='start': the start of pi+ is pi_d's (1e-9 rad), the end follows pi* (moved by > 0.01 rad)."""
    t = tasks.make("hole_reach", pin_ends="start")
    star = _far_policy(t)
    star = Gaussian(star.mean + 0.3, star.cov)  # move every weight, the last ones too
    plus = t.combined_policy(star, np.ones(t.dim_a))
    (s_p, e_p), (s_d, e_d) = _ends(t, plus.mean), _ends(t, t.demo_replay.mean)
    assert np.abs(s_p - s_d).max() < 1e-9
    assert np.abs(e_p - e_d).max() > 0.01
    assert t.end_state_pin.constraints.shape == (2, t.basis.n_basis)


@pytest.mark.parametrize("value", ["middle", 2])
def test_bad_pin_ends_value(value):
    with pytest.raises(ValueError, match=r"task\.pin_ends=.* is not allowed; allowed: true \(both\), false"):
        tasks.make("hole_reach", pin_ends=value)


def test_without_pin_ends_the_combination_is_the_old_diagonal_one():
    """pin_ends=False: no end-state pin; combined_weights and combined_policy equal the diagonal eq. 2.10 exactly."""
    t = tasks.make("hole_reach", pin_ends=False)
    assert t.end_state_pin is None
    rng = np.random.default_rng(16)
    star = _far_policy(t)
    w = star.sample(100, rng)
    a = t.init_policy_a().sample(100, rng)
    act = t.activation_matrix(a)
    np.testing.assert_array_equal(t.combined_weights(w, a), act * w + (1 - act) * t.demo_replay.mean)
    w_d = t.demo_replay.sample(100, np.random.default_rng(17))
    np.testing.assert_array_equal(t.combined_weights(w, a, np.random.default_rng(17)), act * w + (1 - act) * w_d)
    a_mean = rng.uniform(0, 1, t.dim_a)
    assert t.combined_policy(star, a_mean) == combine(star, t.demo_replay, t.activation_matrix(a_mean[None])[0])


def test_combined_policy_without_activations_and_for_the_toy_task():
    """No activations: combined_policy is pi* itself; toy task (activations all 1): pi* exactly."""
    t = tasks.make("hole_reach", use_activation=False)
    p = t.init_policy_w()
    assert t.combined_policy(p, np.zeros(0)) is p
    toy = tasks.make("toy_gamma")
    q = toy.init_policy_w()
    assert toy.end_state_pin is None and toy.combined_policy(q, np.array([0.3])) == q


def test_combined_policy_checks_the_activation_shape(task):
    """a_mean of the wrong shape is a ValueError naming the expected shape."""
    with pytest.raises(ValueError, match=r"a_mean must have shape \(10,\)"):
        task.combined_policy(task.demo_policy, np.zeros((1, 10)))
