"""Constrained ProMPs: exact gradients against finite differences, the KL, pinned weights, and the solver."""

import numpy as np
import pytest

from mpadapt import Gaussian, RBFBasis, tasks
from mpadapt.cpromp import ChanceConstraint, Problem, cholesky_adjoint, solve
from mpadapt.tasks import hole_reach_rivals


def _central(f, x, idx, e=1e-6):
    return np.array([(f(x + e * np.eye(x.size)[i]) - f(x - e * np.eye(x.size)[i])) / (2 * e) for i in idx])


def _point(centre):
    centre = np.asarray(centre, float)

    def quantity(q):
        d = q - centre
        u = np.sqrt(np.sum(d * d, axis=-1))
        return u, d / u[..., None]
    return quantity


def _toy(seed=0):
    rng = np.random.default_rng(seed)
    basis = RBFBasis(5, 30)
    a = rng.normal(size=(10, 10)) * 0.2
    prior = Gaussian(rng.normal(size=10) * 0.3, a @ a.T + 0.05 * np.eye(10))
    cons = [ChanceConstraint("obstacle", "repeller", np.arange(30), _point([0.2, 0.1]), 0.3, 0.05),
            ChanceConstraint("goal", "waypoint", [29], _point([0.5, -0.5]), 0.2, 0.1)]
    return basis, prior, cons


def test_cholesky_adjoint_matches_differences():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(3, 4, 4))
    s = a @ np.swapaxes(a, 1, 2) + np.eye(4)
    r = np.linalg.cholesky(s)
    rb = np.tril(rng.normal(size=(3, 4, 4)))
    sb = cholesky_adjoint(r, rb)
    e = rng.normal(size=(3, 4, 4))
    e = e + np.swapaxes(e, 1, 2)
    h = 1e-6
    fd = (np.sum(rb * np.linalg.cholesky(s + h * e), axis=(1, 2))
          - np.sum(rb * np.linalg.cholesky(s - h * e), axis=(1, 2))) / (2 * h)
    np.testing.assert_allclose(np.sum(sb * e, axis=(1, 2)), fd, rtol=1e-7)


def test_lagrangian_gradient_matches_differences_on_a_toy():
    basis, prior, cons = _toy()
    pb = Problem(prior, basis.phi, 2, cons)
    rng = np.random.default_rng(1)
    x = pb.initial() + rng.normal(size=pb.n_params) * 0.05
    lam = rng.uniform(0.5, 3.0, size=pb.n_constraint_values)
    _, grad, _ = pb.lagrangian(x, lam)
    idx = np.arange(pb.n_params)
    fd = _central(lambda z: pb.lagrangian(z, lam, want_grad=False)[0], x, idx)
    np.testing.assert_allclose(grad, fd, atol=1e-6)


@pytest.mark.parametrize("name", ["hole_reach", "hole_reach_broken_joint"])
def test_lagrangian_gradient_on_the_hole_scenes(name):
    """The repellers (block, ground and its walls: links x boxes x sigma points) and the goal waypoint through
    the planar kinematics: exact gradient against central differences in 20 random directions of the 1,325
    (broken joint: 1,100) parameters, at a point away from pi_d where the constraints are active."""
    task = tasks.make(name)
    cons = hole_reach_rivals.chance_constraints(task, alpha=0.05)
    cons = [ChanceConstraint(c.name, c.kind, np.asarray(c.steps)[60:100:4] if np.size(c.steps) > 1 else c.steps,
                             c.quantity, c.threshold, c.alpha) for c in cons]  # 10 steps around the block
    pb = Problem(task.demo_policy, task.basis.phi, task.n_dofs, cons, pinned=task.forced_zero)
    rng = np.random.default_rng(2)
    x = pb.initial() + rng.normal(size=pb.n_params) * 0.01
    lam = rng.uniform(0.5, 2.0, size=pb.n_constraint_values)
    value, grad, info = pb.lagrangian(x, lam)
    assert np.isfinite(value) and np.any(info["c"] > -0.04)  # some constraint is not idle
    e = 1e-6
    for _ in range(20):
        v = rng.normal(size=pb.n_params)
        hi, lo = pb.lagrangian(x + e * v, lam, want_grad=False)[0], pb.lagrangian(x - e * v, lam, want_grad=False)[0]
        fd = (hi - lo) / (2 * e)
        assert grad @ v == pytest.approx(fd, rel=1e-5, abs=1e-6)


def test_kl_is_the_gaussian_kl_with_pinned_weights():
    """With a broken joint pinned, the problem's KL equals Gaussian.kl of the full q (zeros pinned) to pi_d,
    which conditions pi_d on the pinned values; at the start (pi_d conditioned) it is zero."""
    task = tasks.make("hole_reach_broken_joint")
    pb = Problem(task.demo_policy, task.basis.phi, 5, [], pinned=task.forced_zero)
    x0 = pb.initial()
    assert pb.kl(*pb.unpack(x0))[0] == pytest.approx(0.0, abs=1e-8)
    x = x0 + np.random.default_rng(3).normal(size=pb.n_params) * 0.02
    q = pb.gaussian(x)
    assert np.array_equal(q.support, ~task.forced_zero)
    assert pb.kl(*pb.unpack(x))[0] == pytest.approx(q.kl(task.demo_policy), rel=1e-9)


@pytest.mark.slow
def test_solver_meets_the_constraints_on_a_toy():
    """L-BFGS + multiplicative multipliers: every constrained step holds (c <= c_tol) with the KL above zero,
    and 200,000 samples of q obey each step's alpha within its 99 % binomial margin (the UT is exact for the
    linear map of this toy; the Gamma is an approximation)."""
    basis, prior, cons = _toy()
    pb = Problem(prior, basis.phi, 2, cons)
    sol = solve(pb)
    assert sol.c.max() <= 1e-3 and sol.kl > 0.5
    y = basis.trajectories(sol.policy.sample(200000, np.random.default_rng(4)), 2)
    n = y.shape[0]
    rep = (np.linalg.norm(y - [0.2, 0.1], axis=-1) <= 0.3).mean(0)
    wp = (np.linalg.norm(y[:, -1] - [0.5, -0.5], axis=-1) > 0.2).mean()
    assert np.all(rep <= 0.05 + 2.576 * np.sqrt(0.05 * 0.95 / n))
    assert wp <= 0.1 + 2.576 * np.sqrt(0.1 * 0.9 / n)


def test_bad_constraints_are_refused():
    with pytest.raises(ValueError, match="kind='attractor' is unknown; known: repeller, waypoint"):
        ChanceConstraint("x", "attractor", [0], _point([0, 0]), 0.1, 0.05)
    with pytest.raises(ValueError, match=r"alpha=1.5 must be in \(0, 1\)"):
        ChanceConstraint("x", "repeller", [0], _point([0, 0]), 0.1, 1.5)
    basis, prior, _ = _toy()
    with pytest.raises(ValueError, match=r"steps must be in \[0, 29\]"):
        Problem(prior, basis.phi, 2, [ChanceConstraint("x", "repeller", [30], _point([0, 0]), 0.1, 0.05)])
