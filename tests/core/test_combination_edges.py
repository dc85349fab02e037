"""Edges of mpadapt/combination.py that the main tests leave open: exact messages, defaults, the
sigmoid_diff map and its prior against formulas written out here, frozen-weight corrections against a
pseudo-inverse, and the blending's input checks.

Each test's docstring names the mutations (of the code under test) that it fails on.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from mpadapt import ActivationMap, Gaussian, blend, combine
from mpadapt.combination import EndStatePin, pinned_ends
from mpadapt.primitives import RBFBasis


def _pair(d=3):
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(2, d, d))
    return Gaussian(rng.normal(size=d), a @ a.T + np.eye(d)), Gaussian(rng.normal(size=d), b @ b.T + np.eye(d))


def _logistic(x):
    return 1.0 / (1.0 + np.exp(-x))


# --- combine ---------------------------------------------------------------------------------------------------


def test_combine_messages_are_exact():
    """Each of combine's refusals, matched whole (fails on a message replaced by None or wrapped in XX or
    upper-cased, and on ``ndim > 3`` for ``ndim > 2``: a (1, 1, d) activation then fails in numpy's
    broadcast instead)."""
    star, demo = _pair()
    with pytest.raises(ValueError, match=r"^pi_star has dimension 3, pi_d has 2$"):
        combine(star, Gaussian(np.zeros(2), np.eye(2)), 0.5)
    with pytest.raises(ValueError, match=r"^the combination matrix must be finite$"):
        combine(star, demo, np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match=r"^activations must lie in \[0, 1\]$"):
        combine(star, demo, [0.5, -0.1, 0.5])
    with pytest.raises(ValueError, match=r"^activation must be a scalar, shape \(3,\) or shape \(3, 3\) for "
                                         r"primitives of dimension 3, got shape \(1, 1, 3\)$"):
        combine(star, demo, np.full((1, 1, 3), 0.5))


# --- pinned_ends / EndStatePin ---------------------------------------------------------------------------------


def test_pinned_ends_message_is_exact():
    """The refusal lists the allowed values verbatim (fails on the list wrapped in XX or upper-cased)."""
    with pytest.raises(ValueError, match=r"^pin_ends='sometimes' is not allowed; allowed: true \(both\), false "
                                         r"\(none\), 'both', 'start', 'end', 'none'$"):
        pinned_ends("sometimes")


@pytest.mark.parametrize("ends, want", [(["end"], ("end",)), (["end", "start"], ("start", "end")),
                                        ("start", ("start",)), (True, ("start", "end"))])
def test_end_state_pin_accepts_lists_strings_and_bools(ends, want):
    """A list of ends becomes a tuple, a string or a bool goes to pinned_ends as it is (fails on the tuple()
    conversion skipped for lists, applied to strings, or applied to everything: tuple('start') or tuple(True))."""
    basis = RBFBasis(6, 30)
    pin = EndStatePin(basis, 2, ends=ends)
    assert pin.ends == want
    rows = {"start": [basis.phi[0], basis.dphi[0]], "end": [basis.phi[-1], basis.dphi[-1]]}
    np.testing.assert_array_equal(pin.constraints, np.stack([r for e in want for r in rows[e]]))


def test_end_state_pin_messages_are_exact():
    """EndStatePin's refusals matched whole (fails on each message replaced by None, wrapped in XX, lower- or
    upper-cased, and on the ends joined by 'XX and XX' or ' AND ')."""
    with pytest.raises(ValueError, match=r"^EndStatePin needs at least one end to pin \('start', 'end'\)$"):
        EndStatePin(RBFBasis(6, 30), 1, ends="none")
    with pytest.raises(ValueError, match=r"^pinning start and end states \(4 constraints per joint\) needs "
                                         r"n_basis >= 4, got 3$"):
        EndStatePin(RBFBasis(3, 30), 1)
    flat = SimpleNamespace(n_basis=5, phi=np.ones((10, 5)), dphi=np.zeros((10, 5)))  # C of rank 1
    with pytest.raises(ValueError, match=r"^the end-state constraints \(phi, phi' at the pinned steps\) are rank "
                                         r"deficient$"):
        EndStatePin(flat, 1)
    with pytest.raises(ValueError, match=r"^frozen must have shape \(12,\) \(n_dofs \* n_basis\), got \(5,\)$"):
        EndStatePin(RBFBasis(6, 30), 2, frozen=np.zeros(5, bool))
    pin = EndStatePin(RBFBasis(6, 30), 2)
    with pytest.raises(ValueError, match=r"^weights must have 12 columns, got \(12,\) and \(11,\)$"):
        pin.apply(np.zeros(12), np.zeros(11))
    with pytest.raises(ValueError, match=r"^weights must have 12 columns, got \(4, 11\) and \(12,\)$"):
        pin.apply(np.zeros((4, 11)), np.zeros(12))


def test_partly_frozen_joint_corrections_are_the_pseudo_inverse_fit():
    """For a joint with frozen weights K_j = E_f C_f^+ C (numpy's pinv here), zero for a wholly frozen joint and
    P for a free one; a 0/1 integer mask means the same as the bool mask; the mask is kept (fails on the
    lstsq solution replaced by None, lstsq of None, of C alone or returning its residuals, on the mask read
    without dtype=bool -- ~1 of an int is -2 -- and on ``self.frozen = None``)."""
    basis = RBFBasis(7, 40)
    mask = np.zeros(21, int)
    mask[[0, 3, 4]] = 1  # joint 0: three frozen weights
    mask[7:14] = 1  # joint 1: all frozen
    pin = EndStatePin(basis, 3, frozen=mask)
    c = pin.constraints
    free = mask[:7] == 0
    want = np.zeros((7, 7))
    want[free] = np.linalg.pinv(c[:, free]) @ c
    np.testing.assert_allclose(pin.corrections[0], want, atol=1e-10)
    assert np.array_equal(pin.corrections[1], np.zeros((7, 7)))
    np.testing.assert_allclose(pin.corrections[2], np.linalg.pinv(c) @ c, atol=1e-10)
    np.testing.assert_array_equal(pin.frozen, mask.astype(bool))
    assert pin.frozen.dtype == bool
    # the correction moves no frozen weight and fits the end states of joint 0 by least squares
    rng = np.random.default_rng(5)
    w_plus, w_d = rng.normal(size=(2, 4, 21))
    out = pin.apply(w_plus, w_d)
    np.testing.assert_array_equal(out[:, mask.astype(bool)], w_plus[:, mask.astype(bool)])
    np.testing.assert_allclose(out[:, 14:] @ c.T, w_d[:, 14:] @ c.T, atol=1e-10)


def test_apply_broadcasts_one_combined_weight_against_many_demonstration_samples():
    """``w_plus`` (d,) against ``w_d`` (n, d) gives n corrected rows (fails on the broadcast shape taken from
    ``w_plus`` alone)."""
    pin = EndStatePin(RBFBasis(6, 30), 2)
    rng = np.random.default_rng(6)
    w_plus, w_d = rng.normal(size=12), rng.normal(size=(3, 12))
    out = pin.apply(w_plus, w_d)
    want = np.stack([pin.apply(w_plus, row) for row in w_d])
    np.testing.assert_allclose(out, want, rtol=0, atol=1e-12)


# --- blend ------------------------------------------------------------------------------------------------------


def _blend_inputs():
    rng = np.random.default_rng(7)
    means = rng.normal(size=(2, 3, 3))
    a = rng.normal(size=(2, 3, 3, 3))
    covs = a @ np.swapaxes(a, -1, -2) + 0.5 * np.eye(3)
    return means, covs


def test_blend_messages_are_exact():
    """blend's refusals matched whole (fails on the shape check's ``or`` read as ``and``, the shape message
    replaced by None, the sign check dropped (``np.any(None)``), its message replaced or re-cased, the step sum
    taken over everything or over the primitives, and that message wrapped in XX)."""
    means, covs = _blend_inputs()
    good = np.full((2, 3), 0.5)
    with pytest.raises(ValueError, match=r"^shapes disagree: means \(2, 3, 3\), covs \(2, 3, 2, 2\) \(want \(2, 3, "
                                         r"3, 3\)\), activations \(2, 3\) \(want \(2, 3\)\)$"):
        blend(means, covs[..., :2, :2], good)
    with pytest.raises(ValueError, match=r"^activations must be non-negative$"):
        blend(means, covs, [[1.0, -0.5, 1.0], [1.0, 1.0, 1.0]])
    with pytest.raises(ValueError, match=r"^at every time step at least one activation must be positive$"):
        blend(means, covs, [[1.0, 0.0, 1.0], [1.0, 0.0, 1.0]])


def test_blend_small_activations_and_exact_symmetry():
    """Activations summing to less than 1 are fine and equal the direct formula of eq. A.10-A.11; the covariance
    is exactly symmetric (fails on the positivity check ``<= 1`` and on the symmetrisation dropped by
    ``swapaxes(cov, 2, 2)``)."""
    means, covs = _blend_inputs()
    act = np.array([[0.2, 0.3, 0.1], [0.1, 0.4, 0.3]])
    mean, cov = blend(means, covs, act)
    for t in range(3):
        lam = sum(act[i, t] * np.linalg.inv(covs[i, t]) for i in range(2))
        want_cov = np.linalg.inv(lam)
        np.testing.assert_allclose(cov[t], want_cov, rtol=1e-10)
        np.testing.assert_allclose(mean[t], want_cov @ sum(act[i, t] * np.linalg.solve(covs[i, t], means[i, t])
                                                            for i in range(2)), rtol=1e-10, atol=1e-12)
    assert np.array_equal(cov, np.swapaxes(cov, 1, 2))
    rng = np.random.default_rng(8)
    a = rng.normal(size=(3, 40, 4, 4))
    _, cov = blend(rng.normal(size=(3, 40, 4)), a @ np.swapaxes(a, -1, -2) + 0.1 * np.eye(4),
                   rng.uniform(0.1, 1.0, size=(3, 40)))
    assert np.array_equal(cov, np.swapaxes(cov, 1, 2))


# --- ActivationMap ---------------------------------------------------------------------------------------------


def test_activation_map_defaults():
    """The defaults: steepness 30, initial lambda(a) with mean 0.5 and std 0.25, its prior with std 0.25 (fails
    on steepness 31, init_mean 1.5, init_std 1.25)."""
    m = ActivationMap("sigmoid_diff", 1, 5)
    assert m.steepness == 30.0
    init = m.init_policy()
    np.testing.assert_array_equal(init.mean, [0.5, 0.5])
    np.testing.assert_array_equal(init.cov, np.diag([0.0625, 0.0625]))
    off = ActivationMap("per_basis", 1, 3).off_policy()
    np.testing.assert_array_equal(off.cov, np.diag(np.full(3, 0.0625)))


def test_init_and_off_policies_use_variances():
    """init_policy and off_policy have variances std ** 2 (fails on std * 2 and std ** 3 in either)."""
    m = ActivationMap("per_weight", 2, 2, init_mean=[0.1, 0.2, 0.3, 0.4], init_std=[0.3, 0.5, 0.7, 2.0])
    var = np.array([0.3, 0.5, 0.7, 2.0]) ** 2
    np.testing.assert_allclose(np.diag(m.init_policy().cov), var, rtol=1e-15)
    np.testing.assert_allclose(m.init_policy().mean, [0.1, 0.2, 0.3, 0.4], rtol=0)
    np.testing.assert_allclose(np.diag(m.off_policy().cov), var, rtol=1e-15)
    np.testing.assert_array_equal(m.off_policy().mean, np.zeros(4))


def test_sigmoid_diff_prior_in_centre_and_width_coordinates():
    """lambda_0 of sigmoid_diff: (t_on + t_off) / 2 ~ N(initial centre, 1) and t_off - t_on ~ N(0, std_on^2 +
    std_off^2), independent (mapped back by the inverse of the documented Jacobian; fails on the kind test's
    string mutated, on the centre as 0.5 / (...), 1.5 (...), the difference or mean[1] twice, on the width
    variance's std[0] * 2, std[1] twice, ** 3 or std[1] * 2, on each entry of the Jacobian, and on the
    centre's variance 2)."""
    m = ActivationMap("sigmoid_diff", 1, 5, init_mean=[0.2, 0.6], init_std=[0.3, 0.7])
    off = m.off_policy()
    to_cw = np.array([[0.5, 0.5], [-1.0, 1.0]])  # (t_on, t_off) -> (centre, width)
    np.testing.assert_allclose(to_cw @ off.mean, [0.4, 0.0], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(to_cw @ off.cov @ to_cw.T, np.diag([1.0, 0.3 ** 2 + 0.7 ** 2]), rtol=1e-14,
                               atol=1e-15)


def test_sigmoid_diff_activations_against_the_logistic():
    """act(c) = logistic(s (c - t_on)) - logistic(s (c - t_off)) at the centres (fails on s / (c - t_off),
    on the sigmoid's 2.0 + tanh or tanh(1.5 x))."""
    centers = np.array([0.0, 0.2, 0.45, 0.7, 1.0])
    m = ActivationMap("sigmoid_diff", 1, 5, centers=centers, steepness=7.0, clip=False)
    a = np.array([[0.3, 0.8], [0.1, 0.5]])
    want = _logistic(7.0 * (centers - a[:, :1])) - _logistic(7.0 * (centers - a[:, 1:2]))
    np.testing.assert_allclose(m.per_basis(a), want, rtol=1e-13, atol=1e-15)


def test_per_weight_and_constant_shapes_and_clipping():
    """per_weight returns one activation per weight (not tiled over the joints), constant repeats along the basis
    of each row, clipping cuts below 0, binarising keeps 0.5 on, pinned per-weight ends are per joint (fails on
    the kind test's string mutated, np.repeat without axis, the lower clip bound dropped, ``> 0.5``, and the
    ends reshaped to (n, 1, n_basis))."""
    pw = ActivationMap("per_weight", 2, 3)
    a = np.array([[-0.3, 0.2, 1.4, 0.5, 0.0, 0.9], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]])
    np.testing.assert_array_equal(pw(a), np.clip(a, 0.0, 1.0))
    const = ActivationMap("constant", 2, 3)
    np.testing.assert_array_equal(const.per_basis([[0.2], [0.7], [-1.0]]),
                                  [[0.2] * 3, [0.7] * 3, [0.0] * 3])
    np.testing.assert_array_equal(ActivationMap("per_basis", 1, 3, binarize=True).per_basis([[0.5, 0.49, 0.51]]),
                                  [[1.0, 0.0, 1.0]])
    pinned = ActivationMap("per_weight", 2, 3, pin_ends=True)
    np.testing.assert_array_equal(pinned(np.full((1, 6), 0.8)), [[0.0, 0.8, 0.0, 0.0, 0.8, 0.0]])


def test_per_basis_message_and_float_output():
    """Wrong column counts are named; integer parameters give float activations (fails on the message replaced
    by None or reading a.shape[2], and on the parameters read without dtype=float)."""
    m = ActivationMap("per_basis", 2, 3)
    with pytest.raises(ValueError, match=r"^activation parameters must have 3 columns, got 4$"):
        m.per_basis(np.zeros((2, 4)))
    for kind, dim in (("per_basis", 3), ("per_weight", 6)):
        out = ActivationMap(kind, 2, 3, clip=False).per_basis([[0, 1, 1, 0, 1, 0][:dim]])
        assert out.dtype == np.float64  # (clipping to [0.0, 1.0] would make floats of ints anyway)
        np.testing.assert_array_equal(out, [[0.0, 1.0, 1.0, 0.0, 1.0, 0.0][:dim]])
