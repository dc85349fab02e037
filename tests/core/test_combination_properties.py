"""Properties of the combination of eq. 2.10 for every activation (hypothesis): activation 0 is pi_d, 1 is pi*,
sample by sample and as Gaussians, and with EndStatePin every combined sample starts and ends (positions and
velocities) where its sample of pi_d does."""

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="pip install '.[dev]' (hypothesis)")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from mpadapt import Gaussian  # noqa: E402
from mpadapt.combination import EndStatePin, combine  # noqa: E402
from mpadapt.primitives import RBFBasis  # noqa: E402

SETTINGS = settings(max_examples=40)


def _gaussian(rng, d):
    a = rng.standard_normal((d, d))
    return Gaussian(rng.normal(size=d), a @ a.T / d + 0.1 * np.eye(d))


@st.composite
def problems(draw):
    """(basis, n_dofs, pi_star, pi_d, activation (d,), rng) with 4..12 basis functions and 1..3 joints."""
    n_basis, n_dofs = draw(st.integers(4, 12)), draw(st.integers(1, 3))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    d = n_basis * n_dofs
    kind = draw(st.sampled_from(["uniform", "binary", "constant"]))
    act = {"uniform": lambda: rng.uniform(0, 1, d), "binary": lambda: (rng.random(d) < 0.5).astype(float),
           "constant": lambda: np.full(d, rng.uniform())}[kind]()
    return RBFBasis(n_basis, draw(st.integers(20, 60))), n_dofs, _gaussian(rng, d), _gaussian(rng, d), act, rng


@SETTINGS
@given(problems())
def test_activation_zero_is_pi_d_and_one_is_pi_star(problem):
    """As Gaussians: combine(pi*, pi_d, 0) is pi_d and combine(pi*, pi_d, 1) is pi*, exactly; as samples,
    A w* + (1 - A) w_d with A = 0 returns w_d and with A = 1 returns w* bit for bit, and for any A the Gaussian is
    the one of the samples' linear map, ``[A, I - A] blockdiag(Sigma*, Sigma_d) [A, I - A]^T`` (1e-12)."""
    _, _, pi_star, pi_d, act, rng = problem
    for a, ref in ((0.0, pi_d), (1.0, pi_star), (np.zeros(pi_d.dim), pi_d), (np.ones(pi_d.dim), pi_star)):
        g = combine(pi_star, pi_d, a)
        np.testing.assert_array_equal(g.mean, ref.mean)
        np.testing.assert_array_equal(g.cov, ref.cov)
    w_star, w_d = pi_star.sample(5, rng), pi_d.sample(5, rng)
    for a, ref in ((0.0, w_d), (1.0, w_star)):
        np.testing.assert_array_equal(a * w_star + (1 - a) * w_d, ref)
    d = pi_d.dim
    lin = np.hstack([np.diag(act), np.eye(d) - np.diag(act)])
    joint = np.block([[pi_star.cov, np.zeros((d, d))], [np.zeros((d, d)), pi_d.cov]])
    g = combine(pi_star, pi_d, act)
    np.testing.assert_allclose(g.mean, lin @ np.r_[pi_star.mean, pi_d.mean], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g.cov, lin @ joint @ lin.T, rtol=1e-12, atol=1e-12)


@SETTINGS
@given(problems())
def test_pinned_ends_hold_for_any_activation(problem):
    """With EndStatePin, every corrected sample has its pi_d sample's position and velocity at the first and the
    last step, joint by joint (1e-10 of the scale), for any activation; activation 0 leaves w_d unchanged; the
    Gaussian combine(pi*, pi_d, pin.matrix(A)) has the samples' mean map and pi_d's covariance at the ends."""
    basis, n_dofs, pi_star, pi_d, act, rng = problem
    pin = EndStatePin(basis, n_dofs)
    w_star, w_d = pi_star.sample(7, rng), pi_d.sample(7, rng)
    w_plus = pin.apply(act * w_star + (1 - act) * w_d, w_d)
    ends = np.stack([basis.phi[0], basis.dphi[0], basis.phi[-1], basis.dphi[-1]])  # (4, n_basis)

    def end_states(w):
        return np.einsum("cs,njs->njc", ends, w.reshape(w.shape[0], n_dofs, basis.n_basis))

    scale = 1e-10 * (1 + np.abs(end_states(w_d)).max() + np.abs(end_states(w_star)).max())
    np.testing.assert_allclose(end_states(w_plus), end_states(w_d), rtol=0, atol=scale)
    np.testing.assert_allclose(pin.apply(w_d, w_d), w_d, rtol=0, atol=1e-12 * (1 + np.abs(w_d).max()))
    m = pin.matrix(act)
    np.testing.assert_allclose(w_plus, w_star @ m.T + w_d @ (np.eye(pin.dim) - m).T, rtol=1e-9,
                               atol=1e-9 * (1 + np.abs(w_plus).max()))
    g = combine(pi_star, pi_d, m)
    big = np.kron(np.eye(n_dofs), ends)  # end states of all joints, (4 n_dofs, d)
    np.testing.assert_allclose(big @ g.cov @ big.T, big @ pi_d.cov @ big.T, rtol=1e-8,
                               atol=1e-9 * np.abs(big @ pi_d.cov @ big.T).max())
    np.testing.assert_allclose(big @ g.mean, big @ pi_d.mean, rtol=1e-9, atol=1e-9 * (1 + np.abs(pi_d.mean).max()))


@SETTINGS
@given(st.integers(2, 8), st.integers(0, 2**32 - 1), st.floats(0.0, 1.0))
def test_dimensions_pinned_in_both_stay_pinned(d, seed, a):
    """A dimension with zero variance in pi* and pi_d (a broken joint's weight) has zero variance in the
    combination for any activation, and its mean is the activation's mix of the two means."""
    rng = np.random.default_rng(seed)
    mask = rng.random(d) < 0.4
    mask[0] = True

    def pinned(g):
        mean, cov = g.mean.copy(), g.cov.copy()
        cov[mask, :] = 0.0
        cov[:, mask] = 0.0
        return Gaussian(mean, cov)

    ps, pd = pinned(_gaussian(rng, d)), pinned(_gaussian(rng, d))
    act = rng.uniform(0, 1, d) * a
    g = combine(ps, pd, act)
    assert np.all(g.cov[mask] == 0.0) and np.array_equal(g.support, ~mask)
    np.testing.assert_allclose(g.mean[mask], (act * ps.mean + (1 - act) * pd.mean)[mask], rtol=1e-15)
