"""The ProMP basis at its edges: default centres and widths, the refusals and their messages, the derivatives and
dtypes of the mappings, the shrinkage intensity against a loop over the pairs, the priors' keys, the constrained
projection against a null-space solve, the acceleration Gram matrix and the minimum-jerk warp in closed form."""

import numpy as np
import pytest
from scipy.linalg import null_space

from mpadapt import Gaussian
from mpadapt.gaussian import repair_covariance
from mpadapt.primitives import (
    RBFBasis,
    acceleration_gram,
    demo_covariance,
    fit_weights,
    learn_demo_policy,
    min_jerk,
    project_onto_basis,
    shrinkage_intensity,
    trajectory_kl,
    trajectory_moments,
)


# ------------------------------------------------------------------ the basis
@pytest.mark.parametrize("n_basis", [1, 2, 3, 6])
def test_default_centres_and_width(n_basis):
    """Centres evenly on [-h0/2, 1 + h0/2] with h0 = 1 / (S - 1) (one basis: the centre 0, h = 1), width
    1 / (2 h^2) with h their spacing, the phase linspace(0, 1, T).  Kills: the margin's 0.5 or its condition
    ``S > 1`` changed, ``max(S - 1, 1)`` with another floor, the single basis's margin or spacing, the width
    formula, the phase grid."""
    b = RBFBasis(n_basis, 7)
    if n_basis == 1:
        centres, h = np.array([0.0]), 1.0
    else:
        h0 = 1.0 / (n_basis - 1)
        centres = -0.5 * h0 + np.arange(n_basis) * (1.0 + h0) / (n_basis - 1)
        h = (1.0 + h0) / (n_basis - 1)
    np.testing.assert_allclose(b.centers, centres, rtol=0, atol=1e-15)
    assert b.width == pytest.approx(1.0 / (2.0 * h * h), rel=1e-13)
    np.testing.assert_allclose(b.t, np.arange(7) / 6.0, rtol=0, atol=1e-15)
    t = np.arange(7) / 6.0
    np.testing.assert_allclose(b.phi, np.exp(-b.width * (t[:, None] - centres[None, :]) ** 2), rtol=1e-13)
    assert b.n_basis == n_basis and b.n_steps == 7 and b.normalized is False and b.duration == 1.0


def test_neighbouring_basis_functions_cross_at_exp_minus_one_eighth():
    """The docstring's promise of the default width: phi_i = phi_{i+1} = exp(-1/8) half-way between centres."""
    b = RBFBasis(5, 3)
    mid = 0.5 * (b.centers[1] + b.centers[2])
    assert np.exp(-b.width * (mid - b.centers[1]) ** 2) == pytest.approx(np.exp(-1 / 8), rel=1e-13)


@pytest.mark.parametrize("args, kwargs, match", [
    ((0, 10), {}, r"^n_basis must be >= 1, got 0$"),
    ((3, 1), {}, r"^n_steps must be >= 2, got 1$"),
    ((3, 10), {"centers": [0.0, 1.0]}, r"^centers must have shape \(3,\), got \(2,\)$"),
])
def test_basis_refuses_bad_sizes_with_one_line(args, kwargs, match):
    """Kills: the bounds moved (``< 2`` for n_basis, ``< 3`` for n_steps, checked below) and any change of the
    messages."""
    with pytest.raises(ValueError, match=match):
        RBFBasis(*args, **kwargs)


def test_smallest_sizes_are_allowed():
    """One basis function and two steps are allowed (the bounds are >= 1 and >= 2)."""
    b = RBFBasis(1, 2)
    assert b.phi.shape == (2, 1) and b.centers.tolist() == [0.0] and b.width == 0.5


def test_given_width_and_centres_and_the_duration_scale():
    """A given width and centres are used as given; the derivatives are per second (1 / duration, 1 / duration^2
    of the phase derivatives); normalized and duration are stored as bool and float."""
    c = np.array([0.1, 0.4, 0.8])
    b1 = RBFBasis(3, 9, width=5.0, centers=c)
    b3 = RBFBasis(3, 9, width=5.0, centers=c, duration=3, normalized=1)
    assert b1.width == 5.0 and np.array_equal(b1.centers, c)
    assert b3.duration == 3.0 and isinstance(b3.duration, float) and b3.normalized is True
    t = b1.t
    d = t[:, None] - c[None, :]
    phi = np.exp(-5.0 * d * d)
    np.testing.assert_allclose(b1.dphi, -10.0 * d * phi, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(b1.ddphi, (100.0 * d * d - 10.0) * phi, rtol=1e-13, atol=1e-15)
    b2 = RBFBasis(3, 9, width=5.0, centers=c, duration=3.0)
    np.testing.assert_allclose(b2.dphi, b1.dphi / 3.0, rtol=1e-14)
    np.testing.assert_allclose(b2.ddphi, b1.ddphi / 9.0, rtol=1e-14)


def test_normalized_basis_and_its_derivatives_in_closed_form():
    """Normalised: n = b / s, n' = (b' - n s') / s, n'' = (b'' - 2 n' s' - n s'') / s (quotient rule), checked
    against the rule written out per step.  Kills: the normaliser's sums and every term of the quotient rule."""
    b = RBFBasis(4, 6, normalized=True)
    raw = RBFBasis(4, 6)
    for t in range(6):
        p, dp, ddp = raw.phi[t], raw.dphi[t], raw.ddphi[t]
        s, ds, dds = p.sum(), dp.sum(), ddp.sum()
        n = p / s
        dn = dp / s - p * ds / s ** 2
        ddn = ddp / s - 2 * dp * ds / s ** 2 - p * dds / s ** 2 + 2 * p * ds ** 2 / s ** 3
        np.testing.assert_allclose(b.phi[t], n, rtol=1e-13)
        np.testing.assert_allclose(b.dphi[t], dn, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(b.ddphi[t], ddn, rtol=1e-11, atol=1e-11)


# ------------------------------------------------------------------ mappings
def test_trajectories_of_each_derivative_and_dtype():
    """derivative 0/1/2 map with phi/dphi/ddphi joint by joint; a single w gives (T, J); float32 weights give
    float32 trajectories (the basis is cast, not the weights).  Kills: the derivative index, the single-vector
    squeeze, the joint-major reshape, the dtype cast."""
    b = RBFBasis(4, 10, duration=2.0)
    rng = np.random.default_rng(0)
    w = rng.standard_normal((3, 8))
    for k, basis in enumerate((b.phi, b.dphi, b.ddphi)):
        y = b.trajectories(w, 2, derivative=k)
        assert y.shape == (3, 10, 2)
        for n in range(3):
            for j in range(2):
                np.testing.assert_allclose(y[n, :, j], basis @ w[n, 4 * j: 4 * j + 4], rtol=1e-13, atol=1e-14)
        np.testing.assert_array_equal(b.trajectories(w[1], 2, derivative=k), y[1])
    y32 = b.trajectories(w.astype(np.float32), 2)
    assert y32.dtype == np.float32
    np.testing.assert_allclose(y32, b.trajectories(w, 2), rtol=1e-5, atol=1e-6)
    assert b.n_params(3) == 12 and b.n_params("2") == 8


def test_trajectory_distribution_of_each_derivative():
    """The band of derivative k is the moments of phi^(k) (Var y_tj = phi_t Sigma_jj phi_t by a loop).  Kills:
    the derivative index of trajectory_distribution, the variance's block or the clamp at 0."""
    b = RBFBasis(3, 8)
    rng = np.random.default_rng(1)
    a = rng.standard_normal((6, 6))
    g = Gaussian(rng.standard_normal(6), a @ a.T + 0.1 * np.eye(6))
    for k, basis in enumerate((b.phi, b.dphi, b.ddphi)):
        mean, std = b.trajectory_distribution(g, 2, derivative=k)
        for j in range(2):
            blk = slice(3 * j, 3 * j + 3)
            np.testing.assert_allclose(mean[:, j], basis @ g.mean[blk], rtol=1e-12, atol=1e-13)
            var = np.array([basis[t] @ g.cov[blk, blk] @ basis[t] for t in range(8)])
            np.testing.assert_allclose(std[:, j], np.sqrt(var), rtol=1e-12, atol=1e-13)
    # a zero-variance direction: the variance rounds to +-1e-17, the std is exactly >= 0 and tiny
    flat = Gaussian(np.zeros(3), np.zeros((3, 3)))
    _, std = trajectory_moments(b.phi, flat, 1)
    assert np.all(std == 0.0)


# ------------------------------------------------------------------ fits
def test_fit_weights_is_the_ridge_solution_with_its_default():
    """w_j = (Phi^T Phi + ridge I)^-1 Phi^T y_j, the default ridge 1e-6, one or many demos.  Kills: the default
    ridge, the Gram matrix, the joint-major order, the single-demo squeeze."""
    b = RBFBasis(5, 12)
    rng = np.random.default_rng(2)
    y = rng.standard_normal((3, 12, 2))
    for ridge, w in ((1e-6, fit_weights(b, y)), (0.3, fit_weights(b, y, ridge=0.3))):
        gram = b.phi.T @ b.phi + ridge * np.eye(5)
        for n in range(3):
            ref = np.concatenate([np.linalg.solve(gram, b.phi.T @ y[n, :, j]) for j in range(2)])
            np.testing.assert_allclose(w[n], ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(fit_weights(b, y[1]), fit_weights(b, y)[1])


def test_fit_weights_refuses_another_number_of_steps():
    with pytest.raises(ValueError, match=r"^trajectories have 11 steps, the basis has 12$"):
        fit_weights(RBFBasis(5, 12), np.zeros((2, 11, 1)))
    with pytest.raises(ValueError, match=r"^trajectories have 13 steps, the basis has 12$"):
        fit_weights(RBFBasis(5, 12), np.zeros((13, 1)))


# ------------------------------------------------------------------ shrinkage
def _rho_loop(w):
    """Schaefer & Strimmer's target-D intensity by loops over the pairs (standardised with ddof = 1, constant
    weights left out), unclipped."""
    w = np.asarray(w, float)
    n = w.shape[0]
    cols = [i for i in range(w.shape[1]) if np.std(w[:, i]) > 0]
    x = np.array([(w[:, i] - w[:, i].mean()) / np.std(w[:, i], ddof=1) for i in cols]).T
    num = den = 0.0
    for i in range(len(cols)):
        for j in range(len(cols)):
            if i == j:
                continue
            wk = x[:, i] * x[:, j]
            r = n / (n - 1) * wk.mean()
            num += n / (n - 1) ** 3 * np.sum((wk - wk.mean()) ** 2)
            den += r * r
    return num / den


@pytest.mark.parametrize("n, p, seed", [(3, 2, 0), (4, 3, 1), (10, 5, 2), (40, 4, 3)])
def test_shrinkage_intensity_equals_the_pairwise_loop(n, p, seed):
    """rho against the loop, clipped to [0, 1].  Kills: ddof, the correlation's 1 / (n - 1), the variance's
    n / (n - 1)^3, the centring of the products, the off-diagonal mask, the smallest n (3), the clip bounds."""
    rng = np.random.default_rng(seed)
    mix = rng.standard_normal((p, p))
    w = rng.standard_normal((n, p)) @ mix
    ref = _rho_loop(w)
    assert shrinkage_intensity(w) == pytest.approx(min(max(ref, 0.0), 1.0), rel=1e-12)


def test_shrinkage_intensity_strictly_inside_and_clipped_at_one():
    """One data set with rho well inside (0, 1) and one whose unclipped estimate exceeds 1 (clipped to 1).  Kills:
    the clip's upper bound, a clip to [0, 0] or [1, 1]."""
    rng = np.random.default_rng(7)
    z = rng.standard_normal((60, 1))
    inside = np.hstack([z, z + 0.8 * rng.standard_normal((60, 1)), z + 0.8 * rng.standard_normal((60, 1))])
    assert 0.01 < _rho_loop(inside) < 0.99
    assert shrinkage_intensity(inside) == pytest.approx(_rho_loop(inside), rel=1e-12)
    above = np.random.default_rng(1).standard_normal((4, 2))  # nearly uncorrelated: sum r^2 < sum Var(r)
    assert _rho_loop(above) > 1.5
    assert shrinkage_intensity(above) == 1.0


def test_shrinkage_intensity_degenerate_cases():
    """1 for two demos, for fewer than two varying weights, and for exactly uncorrelated weights (sum r^2 = 0);
    constant weights are left out of the estimate.  Kills: ``n < 3`` as ``n < 2`` or ``n <= 3``, ``< 2`` varying
    as ``< 3`` or ``<= 2``, the ``denom <= 0`` guard (0 / 0 = nan) and ``vary`` as ``sd >= 0``."""
    rng = np.random.default_rng(4)
    assert shrinkage_intensity(rng.standard_normal((2, 4))) == 1.0
    one_varies = np.column_stack([rng.standard_normal(5), np.full(5, 2.0), np.full(5, -1.0)])
    assert shrinkage_intensity(one_varies) == 1.0
    two_vary = np.column_stack([rng.standard_normal(6), np.full(6, 2.0), rng.standard_normal(6)])
    assert shrinkage_intensity(two_vary) == pytest.approx(min(_rho_loop(two_vary), 1.0), rel=1e-12)
    three = rng.standard_normal((3, 2))
    assert shrinkage_intensity(three) == pytest.approx(min(_rho_loop(three), 1.0), rel=1e-12)
    orthogonal = np.array([[1.0, 1.0], [-1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])  # r_12 = 0 exactly
    assert shrinkage_intensity(orthogonal) == 1.0


# ------------------------------------------------------------------ priors
def _weights(n=8, d=6, seed=5):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((n, d)) @ rng.standard_normal((d, d))


def test_demo_covariance_of_each_prior_with_its_default_regulariser():
    """ridge: S + 1e-6 I and strength 0; shrinkage "auto" and None: rho of shrinkage_intensity; floor: S + f v_j I
    per joint block.  S is np.cov with ddof 1 by a loop.  Kills: the default cov_reg, the ridge's strength, None
    not read as "auto", the shrinkage combination, the floor's per-joint means and repeats."""
    w = _weights()
    n, d = w.shape
    centred = w - w.mean(0)
    s = sum(np.outer(c, c) for c in centred) / (n - 1)
    cov, used = demo_covariance(w, 2, "ridge")
    assert used == 0.0 and isinstance(used, float)
    np.testing.assert_allclose(cov, s + 1e-6 * np.eye(d), rtol=1e-12, atol=1e-15)
    rho = shrinkage_intensity(w)
    assert 0.0 < rho < 1.0
    for strength in ("auto", None):
        cov, used = demo_covariance(w, 2, "shrinkage", strength, cov_reg=0.0)
        assert used == rho
        np.testing.assert_allclose(cov, (1 - rho) * s + rho * np.diag(np.diag(s)), rtol=1e-12, atol=1e-15)
    cov, used = demo_covariance(w, 3, "floor", 0.5, cov_reg=0.25)
    v = [np.mean(np.diag(s)[2 * j: 2 * j + 2]) for j in range(3)]
    np.testing.assert_allclose(cov, s + np.diag(np.repeat(0.5 * np.array(v), 2)) + 0.25 * np.eye(d), rtol=1e-12)
    assert used == 0.5
    one = demo_covariance(w[:, :1], 1, "ridge", cov_reg=0.0)[0]  # one weight: np.cov's scalar as (1, 1)
    assert one.shape == (1, 1) and one[0, 0] == pytest.approx(np.var(w[:, 0], ddof=1), rel=1e-12)


@pytest.mark.parametrize("strength", [0.0, 1.0, "0.4"])
def test_shrinkage_strength_bounds_are_inclusive(strength):
    """A strength of exactly 0 or 1 (or a number as a string) is allowed for shrinkage.  Kills: ``v < lo`` as
    ``v <= lo``, ``v > hi`` as ``v >= hi``."""
    w = _weights()
    cov, used = demo_covariance(w, 2, "shrinkage", strength, cov_reg=0.0)
    s = np.cov(w.T)
    assert used == float(strength)
    np.testing.assert_allclose(cov, (1 - used) * s + used * np.diag(np.diag(s)), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("prior, strength, match", [
    ("shrinkage", -0.1, r"^task.prior_strength=-0.1 must be a number in \[0, 1\] or 'auto'$"),
    ("shrinkage", 1.5, r"^task.prior_strength=1.5 must be a number in \[0, 1\] or 'auto'$"),
    ("shrinkage", float("nan"), r"^task.prior_strength=nan must be a number in \[0, 1\] or 'auto'$"),
    ("shrinkage", "lots", r"^task.prior_strength='lots' must be a number in \[0, 1\] or 'auto'$"),
    ("shrinkage", [0.5], r"^task.prior_strength=\[0.5\] must be a number in \[0, 1\] or 'auto'$"),
    ("floor", None, r"^task.prior_strength=None must be a number > 0 for prior=floor$"),
    ("floor", "auto", r"^task.prior_strength='auto' must be a number > 0 for prior=floor$"),
    ("floor", 0.0, r"^task.prior_strength=0.0 must be a number > 0 for prior=floor$"),
    ("floor", -2, r"^task.prior_strength=-2 must be a number > 0 for prior=floor$"),
    ("floor", float("inf"), r"^task.prior_strength=inf must be a number > 0 for prior=floor$"),
    ("floor", {}, r"^task.prior_strength=\{\} must be a number > 0 for prior=floor$"),
    ("wishart", 0.5, r"^task.prior='wishart' is unknown; allowed: shrinkage, floor, ridge$"),
])
def test_prior_keys_are_refused_with_one_line(prior, strength, match):
    """Kills: each check's condition (finite, the bounds, TypeError and ValueError caught) and each message."""
    with pytest.raises(ValueError, match=match):
        demo_covariance(_weights(), 2, prior, strength)


def test_floor_accepts_large_strengths():
    """floor has no upper bound (a strength of 50 is allowed).  Kills: floor's ``hi=None`` replaced by a bound."""
    w = _weights()
    s = np.cov(w.T)
    cov, used = demo_covariance(w, 1, "floor", 50.0, cov_reg=0.0)
    assert used == 50.0
    np.testing.assert_allclose(cov, s + 50.0 * np.mean(np.diag(s)) * np.eye(6), rtol=1e-12)


def test_learn_demo_policy_passes_its_keys_on():
    """learn_demo_policy = mean of fit_weights and repair_covariance(demo_covariance(...)) with the given ridge,
    prior, strength and cov_reg; fewer than two demos or a 2-d array are refused.  Kills: any of the keys dropped
    or replaced, the repair, the refusal's conditions and message."""
    b = RBFBasis(4, 15)
    rng = np.random.default_rng(6)
    demos = b.trajectories(rng.standard_normal((5, 8)), 2) + 0.01 * rng.standard_normal((5, 15, 2))
    for kwargs in ({}, {"ridge": 0.5, "prior": "floor", "prior_strength": 0.2, "cov_reg": 0.01},
                   {"ridge": 1e-3, "prior": "shrinkage", "prior_strength": 0.7, "cov_reg": 0.0}):
        g = learn_demo_policy(b, demos, **kwargs)
        w = fit_weights(b, demos, kwargs.get("ridge", 1e-6))
        cov, _ = demo_covariance(w, 2, kwargs.get("prior", "shrinkage"), kwargs.get("prior_strength", "auto"),
                                 kwargs.get("cov_reg", 1e-6))
        np.testing.assert_allclose(g.mean, w.mean(0), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(g.cov, repair_covariance(cov)[0], rtol=1e-12, atol=1e-15)
    for bad in (demos[:1], demos[0]):
        with pytest.raises(ValueError, match=r"^demos must have shape \(n_demos >= 2, n_steps, n_dofs\), got "
                                             + re_shape(bad.shape) + "$"):
            learn_demo_policy(b, bad)
    assert learn_demo_policy(b, demos[:2], prior="ridge").dim == 8


def re_shape(shape):
    return str(shape).replace("(", r"\(").replace(")", r"\)")


# ------------------------------------------------------------------ trajectory KL, projection, Gram, warp
def test_trajectory_kl_is_inf_when_the_target_pins_a_free_joint():
    """q pinned on a joint where p is not: inf.  Kills: the check's mask (``&`` for ``|``, free for pinned) and
    its return value."""
    from mpadapt.gaussian import pin_dimensions

    b = RBFBasis(3, 10)
    p = Gaussian(np.zeros(6), np.eye(6))
    q = pin_dimensions(Gaussian(np.ones(6), np.eye(6)), np.r_[np.ones(3, bool), np.zeros(3, bool)])
    assert trajectory_kl(b.phi, p, q, 2) == float("inf")
    assert np.isfinite(trajectory_kl(b.phi, q, p, 2))  # p pinned where q is free: conditioned, finite


def _projection_loop(basis, y, t_heavy, heavy_weight, ridge=0.0):
    """Per demo and joint: minimise sum_t omega_t (Phi_t w - y_t)^2 + ridge |w|^2 on the affine set of the four end
    constraints, by a particular solution plus the constraints' null space (scipy), as one least-squares problem."""
    s = basis.n_basis
    cons = np.stack((basis.phi[0], basis.dphi[0], basis.phi[-1], basis.dphi[-1]))
    ns = null_space(cons)
    out = np.zeros((y.shape[0], y.shape[2] * s))
    for n in range(y.shape[0]):
        omega = np.array([1.0 + (heavy_weight - 1.0) / (1.0 + np.exp(-(t - t_heavy[n]) / 0.03)) for t in basis.t])
        for j in range(y.shape[2]):
            target = np.array([y[n, 0, j], 0.0, y[n, -1, j], 0.0])
            w0 = np.linalg.lstsq(cons, target, rcond=None)[0]
            a = np.vstack([np.sqrt(omega)[:, None] * (basis.phi @ ns), np.sqrt(ridge) * ns])
            rhs = np.concatenate([np.sqrt(omega) * (y[n, :, j] - basis.phi @ w0), -np.sqrt(ridge) * w0])
            out[n, j * s:(j + 1) * s] = w0 + ns @ np.linalg.lstsq(a, rhs, rcond=None)[0]
    return out


@pytest.mark.parametrize("heavy_weight", [None, 3.0])
def test_projection_is_the_constrained_weighted_fit(heavy_weight):
    """Against the null-space solve: exact start and end, zero end velocities, the weighting (default 10) rising
    at t_heavy.  Kills: the KKT blocks, the right-hand side's rows, the weights' formula and default."""
    b = RBFBasis(8, 40)
    rng = np.random.default_rng(8)
    t = b.t
    y = np.stack([np.column_stack([np.sin(3 * t + k), t ** 2 * (1 + k)]) for k in range(3)])
    y += 0.02 * rng.standard_normal(y.shape)
    t_heavy = np.array([0.3, 0.5, 0.8])
    w = project_onto_basis(b, y, t_heavy) if heavy_weight is None else project_onto_basis(b, y, t_heavy,
                                                                                            heavy_weight)
    ref = _projection_loop(b, y, t_heavy, 10.0 if heavy_weight is None else heavy_weight)
    traj, vel = b.trajectories(w, 2), b.trajectories(w, 2, derivative=1)
    np.testing.assert_allclose(traj[:, [0, -1]], y[:, [0, -1]], rtol=0, atol=1e-9)
    np.testing.assert_allclose(vel[:, [0, -1]], 0.0, atol=1e-8)
    np.testing.assert_allclose(traj, b.trajectories(ref, 2), rtol=0, atol=1e-7)


def test_acceleration_gram_and_minimum_jerk_in_closed_form():
    """G = Phi''^T Phi'' / T, so sum_j w_j G w_j is the mean squared acceleration; min_jerk(t) =
    10 t^3 - 15 t^4 + 6 t^5.  Kills: the Gram's normaliser, min_jerk's coefficients."""
    b = RBFBasis(5, 30, duration=1.5)
    w = np.random.default_rng(9).standard_normal(10)
    acc = b.trajectories(w, 2, derivative=2)
    g = acceleration_gram(b)
    assert g.shape == (5, 5)
    assert w[:5] @ g @ w[:5] + w[5:] @ g @ w[5:] == pytest.approx(np.sum(acc ** 2) / 30, rel=1e-12)
    t = np.linspace(-0.5, 1.5, 41)
    np.testing.assert_allclose(min_jerk(t), 10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5, rtol=1e-12, atol=1e-14)
    assert min_jerk(0.5) == 0.5 and min_jerk(1.0) == 1.0 and min_jerk([2]).dtype == float


def test_shrinkage_intensity_of_small_and_weakly_correlated_sets():
    """Three demos (the smallest n estimated) with rho < 1, two weights with rho < 1, and a weak correlation whose
    sum r^2 (0.67) is below 1 while rho is 0.02: each equals the loop.  Kills: the smallest n moved to 4 (``n < 4``,
    ``n <= 3``), two varying weights refused (``<= 2``), the guard ``denom <= 1``."""
    three = np.array([[0.0, 0.0, 0.1], [1.0, 1.1, 0.9], [2.0, 1.9, 2.2]])
    rng = np.random.default_rng(9)
    z = rng.standard_normal(200)
    pair = np.column_stack([z, 0.6 * z + 0.8 * rng.standard_normal(200)])
    for w, bound in ((three, 0.5), (pair, 0.05), (three[:, :2], 1.0)):
        ref = _rho_loop(w)
        assert ref < bound
        assert shrinkage_intensity(w) == pytest.approx(ref, rel=1e-12)


def test_given_integer_centres_are_stored_as_floats():
    """Kills: ``np.asarray(centers, dtype=float)`` without its dtype (integer centres would stay integers)."""
    b = RBFBasis(2, 5, centers=[0, 1])
    assert b.centers.dtype == np.float64 and b.width == 0.5


@pytest.mark.parametrize("pinned_joints", [[1], [0, 2]])
def test_trajectory_kl_conditions_on_pinned_joints_of_three(pinned_joints):
    """Three joints with one or two pinned in p (free and pinned blocks of different sizes): the per-step KL to q
    conditioned on the pinned joints taking p's values, by explicit inverses per step.  Kills: the gain's and the
    Schur complement's transposes (invisible with 1 x 1 blocks), the conditional mean's sign."""
    from mpadapt.gaussian import pin_dimensions

    rng = np.random.default_rng(14)
    b = RBFBasis(3, 12)
    a = rng.standard_normal((9, 9))
    q = Gaussian(rng.standard_normal(9), a @ a.T / 9 + 0.2 * np.eye(9))
    a2 = rng.standard_normal((9, 9))
    mask = np.zeros(9, bool)
    for j in pinned_joints:
        mask[3 * j:3 * j + 3] = True
    p = pin_dimensions(Gaussian(rng.standard_normal(9), a2 @ a2.T / 9 + 0.3 * np.eye(9)), mask)
    free = [j for j in range(3) if j not in pinned_joints]
    kls = []
    for t in range(b.n_steps):
        m = np.kron(np.eye(3), b.phi[t][None, :])
        mp, cp, mq, cq = m @ p.mean, m @ p.cov @ m.T, m @ q.mean, m @ q.cov @ m.T
        c, f = pinned_joints, free
        gain = cq[np.ix_(f, c)] @ np.linalg.inv(cq[np.ix_(c, c)])
        cond_mean = mq[f] + gain @ (mp[c] - mq[c])
        cond_cov = cq[np.ix_(f, f)] - gain @ cq[np.ix_(c, f)]
        sp, sq = cp[np.ix_(f, f)], cond_cov
        iq = np.linalg.inv(sq)
        dm = cond_mean - mp[f]
        kls.append(0.5 * (np.trace(iq @ sp) + dm @ iq @ dm - len(f) + np.log(np.linalg.det(sq) / np.linalg.det(sp))))
    np.testing.assert_allclose(trajectory_kl(b.phi, p, q, 3), np.mean(kls), rtol=1e-10)


def test_projection_keeps_its_small_tikhonov_term():
    """16 basis functions on 20 steps (the weighted Gram's smallest eigenvalue ~1e-3): the weights are the
    constrained fit with the 1e-10 |w|^2 term (to 1e-11; its sign alone moves them by 4e-8).  Kills: the
    regulariser's sign."""
    b = RBFBasis(16, 20)
    rng = np.random.default_rng(0)
    t = b.t
    y = np.stack([np.column_stack([np.sin(3 * t + k), t ** 2 * (1 + k)]) for k in range(2)])
    y += 0.02 * rng.standard_normal(y.shape)
    th = np.array([0.3, 0.6])
    w = project_onto_basis(b, y, th)
    np.testing.assert_allclose(w, _projection_loop(b, y, th, 10.0, ridge=1e-10), rtol=0, atol=1e-11)
    assert np.abs(w - _projection_loop(b, y, th, 10.0)).max() > 1e-9  # without the term: visibly different


def test_shrinkage_of_weights_that_never_vary_together_is_one():
    """Two weights that vary in disjoint demonstrations (``x_k1 x_k2 = 0`` for every k): the correlations and
    their variances are all zero, so the intensity is the documented 1, not 0 / 0.  Kills ``denom <= 0.0``
    made ``denom < 0.0`` (which returns NaN)."""
    w = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    with np.errstate(all="raise"):  # the 0 / 0 is never computed
        assert shrinkage_intensity(w) == 1.0


def test_demo_covariance_defaults_to_the_estimated_shrinkage():
    """``demo_covariance(w, n_dofs)`` is ``prior="shrinkage"`` with ``strength="auto"``: the sample covariance's
    correlations shrunk by the estimated intensity.  Kills the defaults of ``prior`` and ``strength`` changed
    (to a name that is not a prior, or an intensity that is not ``"auto"``)."""
    rng = np.random.default_rng(4)
    w = rng.normal(size=(12, 6)) @ rng.normal(size=(6, 6))
    cov, used = demo_covariance(w, 2)
    s = np.cov(w.T)
    rho = shrinkage_intensity(w)
    assert used == rho and 0.0 < rho < 1.0
    np.testing.assert_allclose(cov, (1 - rho) * s + rho * np.diag(np.diag(s)) + 1e-6 * np.eye(6), rtol=1e-13)


def test_single_precision_inputs_are_computed_in_double():
    """float32 weights and phases are read as float64 before any arithmetic: the shrinkage intensity of float32
    weights is exactly that of the same values in float64, and the minimum-jerk warp of float32 phases is a
    float64 array equal to the float64 warp.  Kills ``np.asarray(..., dtype=float)`` with the dtype dropped or
    ``None`` in ``shrinkage_intensity`` and ``min_jerk`` (both then compute in single precision)."""
    rng = np.random.default_rng(8)
    w32 = (rng.normal(size=(9, 5)) @ rng.normal(size=(5, 5))).astype(np.float32)
    assert shrinkage_intensity(w32) == shrinkage_intensity(w32.astype(np.float64))
    t32 = np.linspace(0, 1, 11, dtype=np.float32)
    warp = min_jerk(t32)
    assert warp.dtype == np.float64
    np.testing.assert_array_equal(warp, min_jerk(t32.astype(np.float64)))


def test_trajectory_kl_drops_a_joint_pinned_in_both_at_the_same_values():
    """p and q both pinned on joint 1 (two adaptations of the broken-joint task) at p's values: the joint drops
    out and the KL is that of the two free joints' marginals (computed on a two-joint problem), and it is
    ``inf`` if q is pinned there at other values; with every joint pinned equally it is 0.  Before, q's
    pinned block entered a solve as a zero matrix (numpy's "Singular matrix")."""
    from mpadapt.gaussian import pin_dimensions

    rng = np.random.default_rng(21)
    b = RBFBasis(3, 10)
    mask = np.zeros(9, bool)
    mask[3:6] = True
    a, a2 = rng.standard_normal((2, 9, 9))
    p = pin_dimensions(Gaussian(rng.standard_normal(9), a @ a.T / 9 + 0.3 * np.eye(9)), mask)
    q = pin_dimensions(Gaussian(rng.standard_normal(9), a2 @ a2.T / 9 + 0.2 * np.eye(9)), mask)  # at 0, as p
    keep = np.r_[0:3, 6:9]
    two = [Gaussian(g.mean[keep], g.cov[np.ix_(keep, keep)]) for g in (p, q)]
    np.testing.assert_allclose(trajectory_kl(b.phi, p, q, 3), trajectory_kl(b.phi, *two, 2), rtol=1e-12)
    elsewhere = q.mean.copy()
    elsewhere[4] = 0.1  # q.cov has no variance there: pinned at 0.1
    assert trajectory_kl(b.phi, p, Gaussian(elsewhere, q.cov), 3) == np.inf
    every = np.ones(9, bool)
    assert trajectory_kl(b.phi, pin_dimensions(p, every), pin_dimensions(p, every), 3) == 0.0
