"""Combination (eq. 2.10), activation maps, ProMP blending (A.10-A.11)."""

import numpy as np
import pytest

from mpadapt import ActivationMap, Gaussian, blend, combine


def _pair():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 4, 4))
    return Gaussian(rng.normal(size=4), a @ a.T + np.eye(4)), Gaussian(rng.normal(size=4), b @ b.T + np.eye(4))


def test_combine_extremes_are_exact():
    star, demo = _pair()
    assert combine(star, demo, 0.0) == demo
    assert combine(star, demo, 1.0) == star


def test_combine_matches_sum_of_independent_scaled_gaussians():
    star, demo = _pair()
    act = np.array([0.2, 0.9, 0.5, 0.0])
    c = combine(star, demo, act)
    rng = np.random.default_rng(1)
    x = act * star.sample(200_000, rng) + (1 - act) * demo.sample(200_000, rng)  # eq. A.2/A.3
    np.testing.assert_allclose(x.mean(0), c.mean, atol=0.02)
    np.testing.assert_allclose(np.cov(x.T), c.cov, atol=0.05)


def test_combine_rejects_activation_outside_unit_interval():
    star, demo = _pair()
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        combine(star, demo, 1.5)


def test_activation_map_kinds():
    m = ActivationMap("per_basis", n_dofs=2, n_basis=4, binarize=True, pin_ends=True)
    out = m(np.array([[0.9, 0.7, 0.2, 0.8]]))
    np.testing.assert_array_equal(out, [[0, 1, 0, 0, 0, 1, 0, 0]])
    c = ActivationMap("constant", 2, 3)
    np.testing.assert_allclose(c([[1.7]]), np.ones((1, 6)))  # clipped
    s = ActivationMap("sigmoid_diff", 1, 5, steepness=200.0)
    np.testing.assert_allclose(s([[0.3, 0.7]]), [[0, 0, 1, 0, 0]], atol=1e-4)  # sigmoid(-10) = 4.5e-5
    pw = ActivationMap("per_weight", 2, 2)
    assert pw.dim == 4
    with pytest.raises(ValueError, match=r"task\.activation_kind='rbf' is unknown; allowed: per_weight, per_basis, "
                                         r"sigmoid_diff, constant"):
        ActivationMap("rbf", 1, 1)


def test_blend_closed_form_and_equal_weights():
    means = np.array([[[0.0], [1.0]], [[2.0], [3.0]]])  # 2 primitives, 2 steps, 1-D
    covs = np.array([[[[1.0]], [[1.0]]], [[[3.0]], [[1.0]]]])
    act = np.array([[1.0, 1.0], [1.0, 0.5]])
    mean, cov = blend(means, covs, act)
    # step 0: precisions 1 and 1/3 -> var 3/4, mean 3/4 (0*1 + 2/3) = 0.5
    assert cov[0, 0, 0] == pytest.approx(0.75) and mean[0, 0] == pytest.approx(0.5)
    # step 1: precisions 1 and 0.5 -> var 2/3, mean 2/3 (1 + 1.5) = 5/3
    assert cov[1, 0, 0] == pytest.approx(2 / 3) and mean[1, 0] == pytest.approx(5 / 3)
    with pytest.raises(ValueError, match="at least one activation"):
        blend(means, covs, np.zeros((2, 2)))


def test_toy_task_combined_policy_is_the_optimised_one():
    from mpadapt import tasks
    from mpadapt.runner import execute

    res = execute({"name": "toy_gamma"}, {"name": "adapter"}, 0.0, 0.5, 0.5, 0.0, 100, 15, 0, 0, eval_samples=10)
    assert res.policies["combined"] == res.policies["optimized"]
    # gamma = 0 reaches the optimum (2, 2) of the toy reward (Fig 3.3a)
    np.testing.assert_allclose(res.policies["optimized"].mean, tasks.make("toy_gamma").optimum, atol=0.05)
    assert res.metrics[-1]["reward_policy_mean"] > -0.01


# ------------------------------------------------------- matrix form, end-state pin
def _basis():
    from mpadapt.primitives import RBFBasis

    return RBFBasis(8, 50)


def test_combine_with_a_diagonal_matrix_equals_the_vector_form():
    """combine(pi*, pi_d, diag(a)) equals combine(pi*, pi_d, a): means and covariances to 1e-12."""
    star, demo = _pair()
    act = np.array([0.2, 0.9, 0.5, 0.0])
    by_vector, by_matrix = combine(star, demo, act), combine(star, demo, np.diag(act))
    np.testing.assert_allclose(by_matrix.mean, by_vector.mean, rtol=0, atol=1e-12)
    np.testing.assert_allclose(by_matrix.cov, by_vector.cov, rtol=0, atol=1e-12)
    assert combine(star, demo, np.zeros((4, 4))) == demo  # M = 0 is pi_d, as for activation 0


def test_combine_with_a_matrix_matches_samples():
    """A full matrix M: moments of M w* + (I - M) w_d over 200000 samples match eq. A.3 (mean 0.02, cov 0.05)."""
    star, demo = _pair()
    m = np.random.default_rng(2).uniform(-0.5, 1.0, size=(4, 4))
    c = combine(star, demo, m)
    rng = np.random.default_rng(3)
    x = star.sample(200_000, rng) @ m.T + demo.sample(200_000, rng) @ (np.eye(4) - m).T
    np.testing.assert_allclose(x.mean(0), c.mean, atol=0.02)
    np.testing.assert_allclose(np.cov(x.T), c.cov, atol=0.05)


def test_combine_rejects_activations_of_the_wrong_shape():
    """A (3,) vector or a (4, 3) matrix for 4-dimensional primitives is a ValueError naming both shapes."""
    star, demo = _pair()
    with pytest.raises(ValueError, match=r"shape \(4,\).*got shape \(3,\)"):
        combine(star, demo, np.ones(3))
    with pytest.raises(ValueError, match=r"shape \(4, 4\).*got \(4, 3\)"):
        combine(star, demo, np.ones((4, 3)))


def test_end_state_pin_projector_and_exact_ends():
    """P = C^+ C is a symmetric projector with C P = C (1e-12).

    apply gives w_d's end positions and velocities (1e-10)."""
    from mpadapt.combination import EndStatePin

    basis = _basis()
    pin = EndStatePin(basis, n_dofs=3)
    p, c = pin.projector, pin.constraints
    assert p.shape == (8, 8) and c.shape == (4, 8) and pin.corrections.shape == (3, 8, 8)
    np.testing.assert_allclose(p, p.T, atol=1e-12)
    np.testing.assert_allclose(p @ p, p, atol=1e-12)
    np.testing.assert_allclose(c @ p, c, atol=1e-12)
    np.testing.assert_allclose(p, np.linalg.pinv(c) @ c, atol=1e-10)
    rng = np.random.default_rng(4)
    w_plus, w_d = rng.normal(size=(2, 6, 24))
    out = pin.apply(w_plus, w_d)
    np.testing.assert_allclose(out.reshape(6, 3, 8) @ c.T, w_d.reshape(6, 3, 8) @ c.T, atol=1e-10)
    # the correction is the smallest one: it lies in the row space of C (orthogonal to its null space)
    null = np.eye(8) - p
    np.testing.assert_allclose((out - w_plus).reshape(6, 3, 8) @ null, 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="n_basis >= 4"):
        from mpadapt.primitives import RBFBasis

        EndStatePin(RBFBasis(3, 20), 1)


def test_end_state_pin_batch_apply_equals_a_loop_and_the_matrix():
    """apply on a batch (n, d) equals a per-sample loop of the formula w+ + P (w_d - w+) per joint (1e-12),
    and equals M w* + (I - M) w_d with M = matrix(A) (1e-12)."""
    from mpadapt.combination import EndStatePin

    pin = EndStatePin(_basis(), n_dofs=3)
    rng = np.random.default_rng(5)
    w_star, w_d = rng.normal(size=(2, 7, 24))
    act = rng.uniform(size=24)
    w_plus = act * w_star + (1 - act) * w_d
    batch = pin.apply(w_plus, w_d)
    for i in range(7):
        loop = np.concatenate([w_plus[i, j * 8:(j + 1) * 8] + pin.projector @ (w_d[i, j * 8:(j + 1) * 8]
                                                                            - w_plus[i, j * 8:(j + 1) * 8])
                               for j in range(3)])
        np.testing.assert_allclose(batch[i], loop, rtol=0, atol=1e-12)
        np.testing.assert_allclose(pin.apply(w_plus[i], w_d[i]), loop, rtol=0, atol=1e-12)
    m = pin.matrix(act)
    np.testing.assert_allclose(w_star @ m.T + w_d @ (np.eye(24) - m).T, batch, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(pin.apply(w_plus, w_d[0]), pin.apply(w_plus, np.broadcast_to(w_d[0], (7, 24))))


def test_end_state_pin_leaves_frozen_weights_alone():
    """A fully frozen joint is not corrected (exactly); the other joints still get w_d's end states (1e-10)."""
    from mpadapt.combination import EndStatePin

    frozen = np.zeros((3, 8), bool)
    frozen[1] = True
    pin = EndStatePin(_basis(), n_dofs=3, frozen=frozen.reshape(-1))
    np.testing.assert_array_equal(pin.corrections[1], 0.0)
    rng = np.random.default_rng(6)
    w_plus, w_d = rng.normal(size=(2, 5, 24))
    w_plus[:, 8:16] = 0.0
    out = pin.apply(w_plus, w_d).reshape(5, 3, 8)
    assert np.all(out[:, 1] == 0.0)
    np.testing.assert_allclose(out[:, [0, 2]] @ pin.constraints.T, w_d.reshape(5, 3, 8)[:, [0, 2]] @ pin.constraints.T,
                               atol=1e-10)
    m = pin.matrix(np.ones(24))
    np.testing.assert_array_equal(m[8:16], np.eye(24)[8:16])  # the frozen rows of M are those of I
