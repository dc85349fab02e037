"""ProMP conditioning (Paraschos et al. 2013, eq. (5)-(6)): closed forms, limits, and the movement_primitives peer."""

import numpy as np
import pytest

from mpadapt import Gaussian, RBFBasis
from mpadapt.conditioning import (
    TaskViaPoint,
    ViaPoint,
    condition_equality,
    condition_linear,
    condition_task_points,
    joint_via_points,
    posterior_moments,
    selection_rows,
)
from mpadapt.tasks.planar import forward_kinematics, forward_kinematics_jacobian


def _prior(dim, seed=0, scale=0.3):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(dim, dim)) * scale
    return Gaussian(rng.normal(size=dim), a @ a.T / dim + 0.05 * np.eye(dim))


class _Moments:
    def __init__(self, mean, cov):
        self.mean, self.cov = mean, cov


def _marginal(basis, n_dofs, policy, phase, derivative=0):
    """Mean and covariance of the joints (or their velocities) at ``phase``, written out here (eq. A.3)."""
    vals = basis._evaluate(np.array([phase]))[derivative][0]  # (n_basis,)
    psi = np.zeros((n_dofs, n_dofs * basis.n_basis))
    for j in range(n_dofs):
        psi[j, j * basis.n_basis:(j + 1) * basis.n_basis] = vals
    return psi @ policy.mean, psi @ policy.cov @ psi.T


def test_exact_joint_via_points_pass_through_with_zero_variance():
    """Exact via-points (Sigma_y = 0) at two phases, a velocity at one: the posterior's marginals there have the
    via-point mean to 1e-9 and the given (zero) covariance, in one joint update."""
    basis, n_dofs = RBFBasis(8, 50), 3
    prior = _prior(24)
    vias = [ViaPoint(0.3, [0.1, -0.2, 0.5]), ViaPoint(0.8, [1.0, 0.0, -1.0], velocity=[0.5, 0.5, 0.0])]
    post = _Moments(*posterior_moments(prior.mean, prior.cov, *joint_via_points(basis, n_dofs, vias)))
    for vp in vias:
        m, c = _marginal(basis, n_dofs, post, vp.phase)
        np.testing.assert_allclose(m, vp.position, atol=1e-9)
        np.testing.assert_allclose(c, 0.0, atol=1e-9)
    m, c = _marginal(basis, n_dofs, post, 0.8, derivative=1)
    np.testing.assert_allclose(m, [0.5, 0.5, 0.0], atol=1e-9)
    np.testing.assert_allclose(c, 0.0, atol=1e-9)
    m_prior, c_prior = _marginal(basis, n_dofs, prior, 0.55)
    m_post, c_post = _marginal(basis, n_dofs, post, 0.55)  # between the via-points: still a distribution
    assert np.all(np.diag(c_post) > 1e-4) and np.all(np.diag(c_post) < np.diag(c_prior))
    with pytest.raises(ValueError, match="exact via-points .* give them a covariance > 0"):
        condition_linear(prior, *joint_via_points(basis, n_dofs, vias))  # singular: no Gaussian to sample


def test_noisy_via_point_is_the_product_of_gaussians():
    """One noisy via-point N(y*, Sigma_y): the posterior marginal at its phase is the product of the prior marginal
    and the via-point, in information form (an independent formula): C = (S^-1 + Sigma_y^-1)^-1,
    m = C (S^-1 m0 + Sigma_y^-1 y*)."""
    basis, n_dofs = RBFBasis(6, 30), 2
    prior = _prior(12, seed=3)
    y_star, sig = np.array([0.4, -0.7]), np.array([[0.02, 0.005], [0.005, 0.01]])
    post = condition_linear(prior, *joint_via_points(basis, n_dofs, [ViaPoint(0.5, y_star, cov=sig)]))
    m0, s0 = _marginal(basis, n_dofs, prior, 0.5)
    c = np.linalg.inv(np.linalg.inv(s0) + np.linalg.inv(sig))
    m = c @ (np.linalg.solve(s0, m0) + np.linalg.solve(sig, y_star))
    mp, cp = _marginal(basis, n_dofs, post, 0.5)
    np.testing.assert_allclose(mp, m, atol=1e-12)
    np.testing.assert_allclose(cp, c, atol=1e-12)


def test_joint_update_equals_the_chain_of_single_updates():
    """Bayes with independent observation noise: conditioning on two noisy via-points at once equals conditioning
    on one and then the other (the joint update is one solve, the chain two)."""
    basis, n_dofs = RBFBasis(7, 40), 2
    prior = _prior(14, seed=5)
    a, b = ViaPoint(0.2, [0.1, 0.2], cov=0.01), ViaPoint(0.9, [-0.3, 0.4], cov=[0.02, 0.03])
    joint = condition_linear(prior, *joint_via_points(basis, n_dofs, [a, b]))
    chain = condition_linear(condition_linear(prior, *joint_via_points(basis, n_dofs, [a])),
                             *joint_via_points(basis, n_dofs, [b]))
    np.testing.assert_allclose(joint.mean, chain.mean, atol=1e-10)
    np.testing.assert_allclose(joint.cov, chain.cov, atol=1e-10)


def test_equality_is_the_zero_noise_limit_of_a_noisy_observation():
    """A w = 0 for the last joint's weights (a broken joint): the exact conditioning equals the limit of
    conditioning on the observation 0 = A w + N(0, s^2 I) as s -> 0.  The reference is built here from the joint
    Gaussian of (w, A w + noise) and Gaussian.condition, sharing no code with condition_equality; its distance to
    the limit shrinks like s^2 (1e-8 at s = 1e-4), within the stated 1e-6."""
    n_dofs, n_basis = 3, 5
    prior = _prior(n_dofs * n_basis, seed=7)
    mask = np.zeros((n_dofs, n_basis), bool)
    mask[-1] = True
    mask = mask.reshape(-1)
    a = selection_rows(mask)
    exact = condition_equality(prior, a)
    assert np.all(exact.mean[mask] == 0.0) and np.all(exact.cov[mask] == 0.0)  # pinned exactly
    assert np.array_equal(exact.support, ~mask)
    for s in (1e-2, 1e-3, 1e-4):
        sig = prior.cov
        joint_cov = np.block([[sig, sig @ a.T], [a @ sig, a @ sig @ a.T + s * s * np.eye(a.shape[0])]])
        joint = Gaussian(np.concatenate([prior.mean, a @ prior.mean]), joint_cov)
        noisy = joint.condition(np.arange(prior.dim, prior.dim + a.shape[0]), np.zeros(a.shape[0]))
        err = max(np.abs(noisy.mean - exact.mean).max(), np.abs(noisy.cov - exact.cov).max())
        assert err < 50 * s * s  # O(s^2)
    assert err < 1e-6
    # the KL of the exact conditional to the prior is the KL conditioned on the pinned values: zero
    assert exact.kl(prior) == pytest.approx(0.0, abs=1e-9)


def test_general_equality_holds_exactly():
    """A non-selecting equality (the sum of two weights fixed): every posterior sample satisfies it to 1e-9."""
    prior = _prior(6, seed=2)
    a = np.array([[1.0, 1.0, 0, 0, 0, 0], [0, 0, 1.0, -2.0, 0, 0]])
    mean, cov = posterior_moments(prior.mean, prior.cov, a, [0.5, 0.1], np.zeros((2, 2)))
    np.testing.assert_allclose(a @ mean, [0.5, 0.1], atol=1e-12)
    np.testing.assert_allclose(a @ cov @ a.T, 0.0, atol=1e-12)
    assert np.linalg.matrix_rank(cov, tol=1e-9) == 4
    with pytest.raises(ValueError, match="singular"):
        condition_equality(prior, a, [0.5, 0.1])


def test_degenerate_via_points_are_refused():
    basis = RBFBasis(5, 20)
    prior = _prior(5, seed=1)
    twice = [ViaPoint(0.5, [0.0]), ViaPoint(0.5, [1.0])]
    with pytest.raises(ValueError, match="degenerate"):
        condition_linear(prior, *joint_via_points(basis, 1, twice))
    with pytest.raises(ValueError, match=r"phase=1.5 must be in \[0, 1\]"):
        joint_via_points(basis, 1, [ViaPoint(1.5, [0.0])])
    with pytest.raises(ValueError, match="must give 1 values, got 2"):
        joint_via_points(basis, 1, [ViaPoint(0.5, [0.0, 1.0])])


def _planar(lengths):
    def kin(q, via):
        return forward_kinematics(q, lengths)[-1], forward_kinematics_jacobian(q, lengths)[-1]
    return kin


def test_task_point_of_a_linear_map_is_one_exact_update():
    """With f(q) = M q the linearisation is exact: one iteration, and the result equals eq. (5)-(6) with
    H = M Psi_t^T."""
    basis, n_dofs = RBFBasis(6, 30), 3
    prior = _prior(18, seed=4)
    m = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, -1.0]])
    res = condition_task_points(prior, basis, n_dofs, lambda q, v: (m @ q, m),
                                [TaskViaPoint(0.4, [0.3, 0.2], cov=0.001, tolerance=1.0)])
    h, _, _ = joint_via_points(basis, n_dofs, [ViaPoint(0.4, np.zeros(3))])
    ref = condition_linear(prior, m @ h, [0.3, 0.2], 0.001)
    assert res.iterations == 1 and res.converged
    np.testing.assert_allclose(res.policy.mean, ref.mean, atol=1e-12)
    np.testing.assert_allclose(res.policy.cov, ref.cov, atol=1e-12)


def test_task_point_through_planar_kinematics_converges():
    """An exact tip via-point of a 3-link planar arm, 0.6 m from the prior mean's tip: iterated linearisation
    brings the posterior mean's tip within 1e-6 m, where one linearisation alone misses it by centimetres."""
    lengths = np.array([1.0, 1.0, 1.0])
    basis, n_dofs = RBFBasis(6, 40), 3
    rng = np.random.default_rng(8)
    mean = np.repeat([0.5, 0.6, 0.4], 6) + rng.normal(scale=0.05, size=18)
    prior = Gaussian(mean, 0.04 * np.eye(18))
    h, _, _ = joint_via_points(basis, n_dofs, [ViaPoint(0.5, np.zeros(3))])
    tip0 = forward_kinematics(h @ mean, lengths)[-1]
    target = tip0 + np.array([-0.5, 0.33])
    one = condition_task_points(prior, basis, n_dofs, _planar(lengths), [TaskViaPoint(0.5, target)], max_iter=1)
    res = condition_task_points(prior, basis, n_dofs, _planar(lengths), [TaskViaPoint(0.5, target, tolerance=1e-6)])
    assert res.converged and res.residual < 1e-6 and res.iterations > 1
    assert one.residual > 1e-2
    tip = forward_kinematics(h @ res.mean, lengths)[-1]
    np.testing.assert_allclose(tip, target, atol=1e-6)


def test_task_point_with_an_equality_in_one_update():
    """The broken joint's case: its weights equal zero and the tip at a target, conditioned jointly; the zero
    joint is pinned exactly and the tip converges."""
    lengths = np.array([1.0, 1.0, 1.0])
    basis, n_dofs = RBFBasis(5, 40), 3
    prior = Gaussian(np.repeat([0.6, 0.4, 0.3], 5), 0.05 * np.eye(15))
    mask = np.zeros((3, 5), bool)
    mask[2] = True
    mask = mask.reshape(-1)
    a = selection_rows(mask)
    res = condition_task_points(prior, basis, n_dofs, _planar(lengths), [TaskViaPoint(1.0, [1.2, 1.8], tolerance=1e-6)],
                                linear=(a, np.zeros(a.shape[0]), 0.0))
    assert res.converged
    assert np.all(res.mean[mask] == 0.0) and np.all(res.cov[mask] == 0.0) and np.all(res.pinned == mask)
    h, _, _ = joint_via_points(basis, n_dofs, [ViaPoint(1.0, np.zeros(3))])
    np.testing.assert_allclose(forward_kinematics(h @ res.mean, lengths)[-1], [1.2, 1.8], atol=1e-6)
    noisy = condition_task_points(prior, basis, n_dofs, _planar(lengths),
                                  [TaskViaPoint(1.0, [1.2, 1.8], cov=1e-4, tolerance=0.02)],
                                  linear=(a, np.zeros(a.shape[0]), 0.0))
    assert noisy.converged and np.array_equal(noisy.policy.support, ~mask)  # a sampleable Gaussian


# ---------------------------------------------------------------- peer: movement_primitives 0.9
def _mp_matching_basis(n_weights, n_steps, overlap=0.7):
    """Our RBFBasis built as movement_primitives' ProMP builds its own: centres on [0, 1], normalised,
    exp(-(t - c)^2 / (2 h)) with h = -1 / (8 n^2 log(overlap))."""
    h = -1.0 / (8.0 * n_weights ** 2 * np.log(overlap))
    return RBFBasis(n_weights, n_steps, width=1.0 / (2.0 * h), centers=np.linspace(0, 1, n_weights), normalized=True)


def test_peer_movement_primitives_condition_position():
    """movement_primitives 0.9.1's ProMP.condition_position (eq. (5)-(6)) on the same prior and basis gives our
    posterior to 1e-10, with and without via-point noise, and the same trajectory means."""
    mp = pytest.importorskip("movement_primitives.promp",
                             reason="optional peer: pip install 'mpadapt[peers]' (movement-primitives 0.9.1)")
    n_dofs, n_weights, n_steps = 3, 8, 101
    basis = _mp_matching_basis(n_weights, n_steps)
    prior = _prior(n_dofs * n_weights, seed=11)
    promp = mp.ProMP(n_dofs, n_weights).from_weight_distribution(prior.mean, prior.cov)
    t = np.linspace(0, 1, n_steps)
    np.testing.assert_allclose(promp.mean_trajectory(t.copy()), basis.trajectories(prior.mean, n_dofs), atol=1e-12)
    for cov in (None, 0.01 * np.eye(n_dofs)):
        y = np.array([0.3, -0.2, 0.1])
        theirs = promp.condition_position(y, y_cov=cov, t=0.35)
        obs = joint_via_points(basis, n_dofs, [ViaPoint(0.35, y, 0.0 if cov is None else cov)])
        mean, c = posterior_moments(prior.mean, prior.cov, *obs)
        np.testing.assert_allclose(mean, theirs.weight_mean, atol=1e-10)
        np.testing.assert_allclose(c, theirs.weight_cov, atol=1e-10)
