"""Gaussian and covariance repair: exact contracts at the edges (equality, messages, pinned supports, the repair's
verdicts, the eigenvalue bounds).  Each test names the mutations of the code it fails on (mutation testing:
experiments/benchmarks/mutation.py --module gaussian)."""

from fractions import Fraction

import numpy as np
import pytest

from mpadapt import Gaussian
from mpadapt.gaussian import (
    PSDRepair,
    _covariance,
    factor_or_repair,
    lower_triangular_inverse,
    repair_covariance,
    weighted_moments,
)


def _rotated(eigenvalues, seed=0):
    """A symmetric matrix with the given eigenvalues in a random orthonormal basis."""
    d = len(eigenvalues)
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(d, d)))
    cov = q @ np.diag(eigenvalues) @ q.T
    return 0.5 * (cov + cov.T)


def test_equality_needs_the_same_mean_and_the_same_covariance():
    """Fails if ``==`` accepts an equal mean or an equal covariance alone (``and`` -> ``or``)."""
    g = Gaussian([0.0, 1.0], np.eye(2))
    assert g == Gaussian([0.0, 1.0], np.eye(2))
    assert not g == Gaussian([0.0, 1.0], 2.0 * np.eye(2))
    assert not g == Gaussian([0.0, 2.0], np.eye(2))
    assert g.__eq__("not a Gaussian") is NotImplemented


def test_weighted_fit_uses_the_weights_and_the_support():
    """weighted_fit with unequal weights is eq. 2.9's reliability-weights estimate (numpy's ``aweights``), and a
    dimension outside ``support`` is pinned at the weighted mean with zero variance.  Fails if weighted_fit drops
    the weights or the support when it calls weighted_moments, or the support when it repairs the covariance
    (the jitter then lifts the pinned dimension too)."""
    rng = np.random.default_rng(11)
    x = rng.normal(size=(9, 3))
    w = rng.uniform(0.1, 2.0, size=9)
    g = Gaussian.weighted_fit(x, w)
    np.testing.assert_allclose(g.mean, w @ x / w.sum(), rtol=1e-12)
    np.testing.assert_allclose(g.cov, np.cov(x.T, aweights=w), rtol=1e-12)
    support = np.array([True, False, True])
    g = Gaussian.weighted_fit(x, w, support=support)
    np.testing.assert_array_equal(g.support, support)
    assert g.mean[1] == pytest.approx(w @ x[:, 1] / w.sum(), rel=1e-12)
    np.testing.assert_array_equal(g.cov[1], 0.0)
    np.testing.assert_allclose(g.cov[np.ix_(support, support)], np.cov(x[:, support].T, aweights=w), rtol=1e-12)
    # two samples in two support dimensions: rank 1, repaired on the support only
    g = Gaussian.weighted_fit(x[:2], None, support=support)
    assert g.support.tolist() == [True, False, True]
    np.testing.assert_array_equal(g.cov[1], 0.0)


def test_scale_variances_message_is_exact():
    """Fails if the message of a non-positive factor changes (the test matches the whole line)."""
    from mpadapt import scale_variances

    with pytest.raises(ValueError, match=r"^variance factors must be > 0$"):
        scale_variances(Gaussian([0.0, 0.0], np.eye(2)), [1.0, -1.0])


def test_repair_covariance_reports_symmetrising_and_zeroes_what_is_pinned():
    """An asymmetric input is symmetrised and reported as ``"symmetrised"``; with a support, the rows and columns
    outside it are exactly zero whatever the input holds there, and the jitter goes into the support block only.
    Fails if the action is always ``"none"`` or misspelt, if the pinned rows or columns are set to 1 (or not
    set), if the support is ignored, or if the repaired block is written back to rows only (``np.ix_(s)``)."""
    fixed, rep = repair_covariance(np.array([[1.0, 0.3], [0.1, 1.0]]))
    assert rep == PSDRepair("symmetrised", 0.0)
    np.testing.assert_array_equal(fixed, [[1.0, 0.2], [0.2, 1.0]])
    cov = np.ones((3, 3))  # rank 1 on the support {0, 2}; row and column 1 non-zero in the input
    fixed, rep = repair_covariance(cov, support=np.array([True, False, True]))
    assert rep.action == "jitter" and rep.jitter == pytest.approx(2e-12, rel=1e-3)
    np.testing.assert_array_equal(fixed[1], 0.0)
    np.testing.assert_array_equal(fixed[:, 1], 0.0)
    np.testing.assert_allclose(fixed[np.ix_([0, 2], [0, 2])], np.ones((2, 2)) + rep.jitter * np.eye(2), rtol=0,
                               atol=1e-15)
    assert fixed[0, 0] > 1.0 and fixed[0, 2] == 1.0
    fixed, rep = repair_covariance(cov, support=[True, False, True])  # a list works as the mask
    np.testing.assert_array_equal(fixed[1], 0.0)


def test_repair_covariance_edges_all_pinned_and_a_borderline_spectrum():
    """All dimensions pinned: the zero matrix and ``"none"`` (no eigendecomposition of an empty block).  A spectrum
    whose smallest eigenvalue lies just above ``min_rcond eig_max`` (1.5e-12 against 1e-12) is not certified by
    the shifted Cholesky (it asks for 2e-12) but needs no jitter either: ``PSDRepair("none", 0.0)`` and the matrix
    unchanged.  Fails if the empty-block test is ``size == 1``, if either early return loses its action, or if
    the zero-jitter test compares with 1."""
    fixed, rep = repair_covariance(np.ones((3, 3)), support=np.zeros(3, dtype=bool))
    assert rep == PSDRepair("none", 0.0)
    np.testing.assert_array_equal(fixed, np.zeros((3, 3)))
    cov = np.diag([1.0, 1.5e-12])
    assert not _covariance._clearly_well_conditioned(cov, 1e-12)
    fixed, rep = repair_covariance(cov)
    assert rep == PSDRepair("none", 0.0)
    np.testing.assert_array_equal(fixed, cov)
    fixed, rep = repair_covariance(np.array([[2.0]]))  # a 1 x 1 block is repaired like any other
    assert rep == PSDRepair("none", 0.0)
    fixed, rep = repair_covariance(np.array([[1e-3, 0.0], [0.0, -1.0]]), support=[True, False])
    assert rep == PSDRepair("none", 0.0) and fixed[1, 1] == 0.0


def test_repair_covariance_messages():
    """Fails if the messages of a non-finite matrix or of one without a positive eigenvalue change, or if the zero
    matrix (largest eigenvalue exactly 0) is accepted (``<= 0`` -> ``< 0``)."""
    with pytest.raises(np.linalg.LinAlgError, match=r"^covariance has non-finite entries$"):
        repair_covariance(np.array([[1.0, np.nan], [np.nan, 1.0]]))
    with pytest.raises(np.linalg.LinAlgError, match=r"^covariance has no positive eigenvalue$"):
        repair_covariance(np.zeros((2, 2)))
    with pytest.raises(np.linalg.LinAlgError, match=r"^covariance has no positive eigenvalue$"):
        repair_covariance(-np.eye(2))


@pytest.mark.parametrize("smallest", [1e-10, 3e-12])
def test_factor_or_repair_certifies_an_ill_conditioned_matrix_that_needs_no_repair(smallest):
    """Eigenvalues 1, 0.5, 0.2 and ``smallest`` (condition 1e10 or 3.3e11): LAPACK's estimate is inconclusive
    (``"unsure"``), and the shifted Cholesky (``c = 2 min_rcond U``) proves that no repair is needed, so the
    matrix comes back unchanged with its own factor.  Fails if the shift is ``2 / min_rcond`` or the test ``c >
    1``, or if the factorisation's success is read as ``info == 1``: the matrix then gets a jitter it does not
    need."""
    cov = _rotated([1.0, 0.5, 0.2, smallest])
    assert _covariance._factor_check(cov, 1e-12)[1] == "unsure"
    fixed, chol, rep = factor_or_repair(cov)
    assert rep == PSDRepair("none", 0.0)
    assert fixed is cov
    np.testing.assert_allclose(chol @ chol.T, cov, rtol=0, atol=1e-14)


def test_start_vector_is_a_fixed_unit_vector():
    """The start vector of the eigenvalue bounds is the seeded normal vector scaled to unit length, read-only, and
    cached per length (the cache is cleared here so that the computation runs).  Fails on any change of the seed,
    of the normalisation (``*=``, ``=``, a norm of 2 at length 0) or of the caching."""
    cache = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_covariance, "_start_vectors", cache)
        x = _covariance._start_vector(5)
        ref = np.random.default_rng(20261215).standard_normal(5)
        np.testing.assert_allclose(x, ref / np.linalg.norm(ref), rtol=1e-15)
        assert float(x @ x) == pytest.approx(1.0, rel=1e-15)
        assert not x.flags.writeable
        assert cache[5] is x and _covariance._start_vector(5) is x
        empty = _covariance._start_vector(0)
        assert empty.shape == (0,) and cache[0] is empty


def test_eigenvalue_bounds_at_their_edges():
    """``_eig_min_upper`` of a 1 x 1 factor [[10]] is exactly eig(A) = 100; a factor so small that ``||L^-1 x||^2``
    overflows gives no bound (inf) and no crash; ``_eig_max_lower`` of the zero matrix is 0.  Fails if the
    overflow test uses ``and``, if it compares ``uu`` with 1, or if either loop's ``break`` returns None."""
    assert _covariance._eig_min_upper(np.array([[10.0]])) == pytest.approx(100.0, rel=1e-14)
    with np.errstate(over="ignore"):
        assert _covariance._eig_min_upper(np.array([[1e-300]])) == np.inf
    assert _covariance._eig_max_lower(np.zeros((2, 2))) == 0.0
    a = _rotated([4.0, 1.0, 0.25], seed=3)
    assert 1.0 <= _covariance._eig_max_lower(a) <= 4.0 * (1 + 1e-12)
    assert 0.25 * (1 - 1e-12) <= _covariance._eig_min_upper(np.linalg.cholesky(a)) <= 4.0


def test_weighted_moments_support_rows_are_zero():
    """weighted_moments zeroes the rows and columns outside ``support`` exactly (the mean stays the weighted
    mean)."""
    x = np.random.default_rng(2).normal(size=(6, 3))
    mean, cov = weighted_moments(x, np.arange(1.0, 7.0), support=[True, True, False])
    np.testing.assert_array_equal(cov[2], 0.0)
    np.testing.assert_array_equal(cov[:, 2], 0.0)
    assert mean[2] == pytest.approx(np.arange(1.0, 7.0) @ x[:, 2] / 21.0, rel=1e-12)


def test_precision_is_the_inverse_cached_and_refused_when_ill_conditioned():
    """``_precision`` is the exact inverse (1e-14), computed once (the same read-only array on the next call), and
    None when LAPACK's condition estimate is above 1e6 (variances 1 and 1e-7), not for 5e5.  Fails if the
    threshold moves (1e-6 -> 1.000001e-6 does not, a factor 2 or a flipped test does), if the refusal is not
    remembered, or if the array stays writeable."""
    g = Gaussian([0.0, 0.0, 0.0], [[2.0, 0.3, 0.1], [0.3, 1.0, 0.2], [0.1, 0.2, 0.5]])
    prec = g._precision()
    np.testing.assert_allclose(prec, np.linalg.inv(g.cov), rtol=1e-13, atol=1e-14)
    np.testing.assert_array_equal(prec, prec.T)
    assert g._precision() is prec and not prec.flags.writeable
    bad = Gaussian([0.0, 0.0], np.diag([1.0, 1e-7]))
    assert bad._precision() is None and bad._prec is False and bad._precision() is None
    assert Gaussian([0.0, 0.0], np.diag([1.0, 2e-6]))._precision() is not None
    # the KL takes the triangular solves then, with the same value as the dense formula
    p = Gaussian([0.1, 0.0], np.diag([0.5, 2e-7]))
    ref = 0.5 * (np.log(1.0 / 0.5) + np.log(1e-7 / 2e-7) + 0.5 + 2.0 + 0.01 - 2)  # eq. A.5, diagonal
    assert p.kl(bad) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("d, leaf", [(1, 64), (64, 64), (65, 64), (150, 64), (9, 2)])
def test_lower_triangular_inverse_against_numpy(d, leaf):
    """The blocked inverse equals numpy's to 1e-12 (relative to its largest entry), is exactly lower triangular
    and in Fortran order, for a single block (d <= leaf) and for one and several levels of recursion.  Fails
    on any change of the block formula's signs, sides or factors, of the output's order or triangle."""
    rng = np.random.default_rng(d)
    a = rng.normal(size=(d, d))
    chol = np.linalg.cholesky(a @ a.T + d * np.eye(d))
    inv = lower_triangular_inverse(chol, leaf)
    ref = np.linalg.inv(chol)
    np.testing.assert_allclose(inv, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    assert inv.flags.f_contiguous and inv.shape == (d, d)
    np.testing.assert_array_equal(np.triu(inv, 1), 0.0)


def test_lower_triangular_inverse_edges():
    """d = 0 gives a (0, 0) Fortran array; a singular factor raises the one-line message."""
    empty = lower_triangular_inverse(np.zeros((0, 0)))
    assert empty.shape == (0, 0) and empty.flags.f_contiguous
    with pytest.raises(np.linalg.LinAlgError, match=r"^triangular matrix is singular$"):
        lower_triangular_inverse(np.array([[1.0, 0.0], [1.0, 0.0]]))


def test_factor_check_verdicts():
    """``_factor_check``: the identity is ``"fine"`` with its factor; an indefinite matrix ``"repair"`` without a
    factor; a pivot ``L_ii^2 = 1e-14 < min_rcond max(diag)`` ``"repair"`` with the factor; condition 1e10
    ``"unsure"`` with the factor.  Fails if a verdict or its factor changes (a flipped test, a wrong
    threshold, a factor returned as None)."""
    chol, verdict = _covariance._factor_check(np.eye(3), 1e-12)
    assert verdict == "fine"
    np.testing.assert_array_equal(chol, np.eye(3))
    assert _covariance._factor_check(np.array([[1.0, 2.0], [2.0, 1.0]]), 1e-12) == (None, "repair")
    cov = np.diag([1.0, 1e-14, 1.0])
    chol, verdict = _covariance._factor_check(cov, 1e-12)
    assert verdict == "repair"
    np.testing.assert_allclose(chol @ chol.T, cov, rtol=1e-15, atol=0)
    cov = _rotated([1.0, 0.5, 0.2, 1e-10])
    chol, verdict = _covariance._factor_check(cov, 1e-12)
    assert verdict == "unsure"
    np.testing.assert_allclose(chol @ chol.T, cov, rtol=0, atol=1e-14)
    assert _covariance._factor_check(_rotated([1.0, 0.5, 0.2, 1e-3]), 1e-12)[1] == "fine"


def test_factor_or_repair_jitter_paths_agree():
    """A rank-deficient PSD matrix (eigenvalues 1, 1, 1, 0) gets the bounded jitter 1.1 min_rcond min(tr, inf, F)
    on every path: as it is, with ``suspect`` (repair tried first), and the factor is that of ``cov + c I``.  An
    indefinite matrix (eigenvalue -0.5) gets the eigenvalue repair, ``min_rcond eig_max - eig_min``.  Fails if a
    path changes the jitter, the returned matrix or its factor."""
    cov = _rotated([1.0, 1.0, 1.0, 0.0], seed=5)
    jitter = 1.1e-12 * min(np.trace(cov), np.abs(cov).sum(0).max(), np.linalg.norm(cov))
    for suspect in (False, True):
        fixed, chol, rep = factor_or_repair(cov, suspect=suspect)
        assert rep.action == "jitter" and rep.jitter == pytest.approx(jitter, rel=1e-12)
        np.testing.assert_array_equal(fixed, cov + rep.jitter * np.eye(4))
        np.testing.assert_allclose(chol @ chol.T, fixed, rtol=0, atol=1e-14)
        assert chol.flags.f_contiguous
    bad = _rotated([1.0, 2.0, -0.5], seed=6)
    for suspect in (False, True):
        fixed, chol, rep = factor_or_repair(bad, suspect=suspect)
        assert rep.action == "jitter" and rep.jitter == pytest.approx(0.5 + 2e-12, rel=1e-12)
        assert np.linalg.eigvalsh(fixed)[0] == pytest.approx(2e-12, rel=1e-3)
        np.testing.assert_allclose(chol @ chol.T, fixed, rtol=0, atol=1e-13)


def test_from_factor_equals_the_validating_constructor():
    """``Gaussian.from_factor`` keeps the arrays it is given (read-only), carries the jitter (0 by default), and equals
    ``Gaussian(mean, cov)`` in mean, covariance, factor, log-determinant and density."""
    cov = np.array([[2.0, 0.4], [0.4, 1.0]])
    chol = np.linalg.cholesky(cov)
    g = Gaussian.from_factor(np.array([1.0, -1.0]), cov.copy(), chol, jitter=3e-12)
    ref = Gaussian([1.0, -1.0], cov)
    assert g == ref and g.jitter == 3e-12 and ref.jitter == 0.0
    assert g.logdet == pytest.approx(np.log(np.linalg.det(cov)), rel=1e-14)
    np.testing.assert_array_equal(g.chol, ref.chol)
    assert all(not a.flags.writeable for a in (g.mean, g.cov, g.chol, g.support)) and g.support.all()
    x = np.array([[0.0, 0.0], [1.0, 2.0]])
    np.testing.assert_allclose(g.logpdf(x), ref.logpdf(x), rtol=1e-15)
    assert g.inverse_trace() == pytest.approx(np.trace(np.linalg.inv(cov)), rel=1e-14)
    assert Gaussian.from_factor(np.zeros(2), cov.copy(), chol.copy()).jitter == 0.0  # the default: no repair


def test_sample_normals_full_pinned_and_empty():
    """``x = mean + z L^T`` exactly for the returned normals ``z``, on a full and on a pinned support (pinned
    dimensions at their mean); zero samples or zero dimensions give empty arrays of the right shapes."""
    cov = np.array([[2.0, 0.4, 0.0], [0.4, 1.0, 0.0], [0.0, 0.0, 0.0]])
    for g in (Gaussian([1.0, 2.0, 3.0], cov + np.diag([0, 0, 1.0])), Gaussian([1.0, 2.0, 3.0], cov)):
        x, z = g.sample_normals(5, np.random.default_rng(0))
        k = int(g.support.sum())
        assert z.shape == (5, k) and x.shape == (5, 3)
        np.testing.assert_allclose(x[:, g.support], g.mean[g.support] + z @ g.chol.T, rtol=1e-14)
        np.testing.assert_array_equal(x[:, ~g.support], 3.0)
        np.testing.assert_array_equal(z, np.random.default_rng(0).standard_normal((5, k)))
        x, z = g.sample_normals(0, np.random.default_rng(0))
        assert x.shape == (0, 3) and z.shape == (0, k)
    empty = Gaussian.from_factor(np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0), order="F"))
    x, z = empty.sample_normals(4, np.random.default_rng(0))
    assert x.shape == (4, 0) and z.shape == (4, 0)


def test_frobenius_inner_in_every_memory_order():
    """``_frobenius_inner(a, b) = sum a_ij b_ij`` for C, Fortran and mixed orders and for non-square shapes, and
    ``_norm_inf`` is the largest absolute row sum."""
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(2, 4, 4))
    ref = float(np.sum(a * b))
    for x in (a, np.asfortranarray(a)):
        for y in (b, np.asfortranarray(b)):
            assert _covariance._frobenius_inner(x, y) == pytest.approx(ref, rel=1e-13)
    assert _covariance._frobenius_inner(a[:, :3], b[:, :3]) == pytest.approx(float(np.sum(a[:, :3] * b[:, :3])),
                                                                             rel=1e-13)
    assert _covariance._sum_of_squares(a) == pytest.approx(float(np.sum(a * a)), rel=1e-13)
    m = np.array([[1.0, -2.0], [-3.0, 0.5]])
    assert _covariance._norm_inf(m) == 4.0


def test_repr_names_the_dimension_and_the_pinned_count():
    """No other test executes ``__repr__`` (mutmut: "no tests"): the text is pinned here."""
    assert repr(Gaussian([0.0, 0.0, 0.0], np.eye(3))) == "Gaussian(dim=3)"
    assert repr(Gaussian([0.0, 0.0, 0.0], np.diag([1.0, 0.0, 1.0]))) == "Gaussian(dim=3, pinned=1)"


def test_logpdf_marks_only_the_points_off_the_pinned_values():
    """In a batch, only the points whose pinned coordinates differ from the mean get ``-inf``; the others keep the
    density of the support.  Fails if the test of being off is taken over the whole batch (``axis=None``)."""
    g = Gaussian([0.5, 2.0, -1.0], np.diag([1.0, 0.0, 4.0]))
    x = np.array([[0.0, 2.0, 0.0], [0.0, 2.5, 0.0], [1.0, 2.0, -1.0]])
    logp = g.logpdf(x)
    assert logp[1] == -np.inf
    ref = g.marginal([0, 2]).logpdf(x[[0, 2]][:, [0, 2]])
    np.testing.assert_allclose(logp[[0, 2]], ref, rtol=1e-14)


def test_factor_or_repair_suspect_does_not_repair_a_small_well_conditioned_matrix():
    """With ``suspect``, a matrix of small scale that needs no repair (eigenvalues 1e-3, 5e-4, 1e-10: condition
    1e7) is accepted as it is.  The proof of a repair compares the inverse-iteration bound with ``jitter +
    min_rcond eig_max``; fails if that is ``min_rcond / eig_max`` (1e-9 here, above eig_min: a repair "proven"
    for a matrix that needs none)."""
    cov = _rotated([1e-3, 5e-4, 1e-10], seed=8)
    for suspect in (False, True):
        fixed, chol, rep = factor_or_repair(cov, suspect=suspect)
        assert rep == PSDRepair("none", 0.0)
        np.testing.assert_array_equal(fixed, cov)


def test_factor_or_repair_repairs_an_unsure_matrix_that_needs_it():
    """Eigenvalues 1, 0.5, 0.2 and 1.5e-12 (just above min_rcond = 1e-12 times eig_max, but below what the
    shifted Cholesky can certify): LAPACK's estimate is ``"unsure"``, and the bounded jitter is added.  Fails if
    an ``"unsure"`` verdict is accepted without the shifted Cholesky (``and`` -> ``or``)."""
    cov = _rotated([1.0, 0.5, 0.2, 1.5e-12])
    assert _covariance._factor_check(cov, 1e-12)[1] == "unsure"
    fixed, chol, rep = factor_or_repair(cov)
    jitter = 1.1e-12 * min(np.trace(cov), np.abs(cov).sum(0).max(), np.linalg.norm(cov))
    assert rep.action == "jitter" and rep.jitter == pytest.approx(jitter, rel=1e-12)
    np.testing.assert_array_equal(fixed, cov + rep.jitter * np.eye(4))


def test_factor_or_repair_repairs_a_small_scale_matrix_that_needs_it():
    """Eigenvalues 1e-2 (1, 0.5, 0.2, 3e-13): condition 3.3e12, above 1 / min_rcond, at a scale where ``||cov||_inf``
    is 0.013.  LAPACK's estimate (1.5e-13) is far below ``margin min_rcond = 1e-9``, so the matrix gets the
    bounded jitter and comes back with ``eig_min >= min_rcond eig_max``.  Fails if factor_or_repair passes
    ``anorm`` where ``_factor_check`` takes the margin (``_factor_check(cov, min_rcond, anorm)``): the threshold
    is then ``0.013 min_rcond``, the estimate clears it, and the matrix is accepted unrepaired."""
    cov = 1e-2 * _rotated([1.0, 0.5, 0.2, 3e-13])
    assert _covariance._factor_check(cov, 1e-12)[1] == "repair"
    fixed, chol, rep = factor_or_repair(cov)
    jitter = 1.1e-12 * min(np.trace(cov), np.abs(cov).sum(0).max(), np.linalg.norm(cov))
    assert rep.action == "jitter" and rep.jitter == pytest.approx(jitter, rel=1e-12)
    np.testing.assert_array_equal(fixed, cov + rep.jitter * np.eye(4))
    eig = np.linalg.eigvalsh(fixed)
    assert eig[0] >= 1e-12 * eig[-1]


def test_constructor_reads_any_numeric_input_as_float_and_freezes_it():
    """A scalar mean is a 1-d mean; a mean and covariance of Fractions or integers are read as float64 and give the
    Gaussian of the same floats; mean, covariance, support and factor are read-only.  Fails if the mean is not
    flattened (``reshape(None)``), if either array keeps its own dtype (Fractions stay objects and the checks
    refuse them; integers stay integers) or if any array stays writeable."""
    g = Gaussian(2.0, [[4.0]])
    assert g.mean.shape == (1,) and g.chol.tolist() == [[2.0]]
    exact = Gaussian([Fraction(1, 2), 1], [[Fraction(1, 4), 0], [0, 1]])
    assert exact == Gaussian([0.5, 1.0], [[0.25, 0.0], [0.0, 1.0]])
    assert exact.mean.dtype == np.float64 and exact.cov.dtype == np.float64
    ints = Gaussian([1, 2], [[2, 1], [1, 2]])
    assert ints.mean.dtype == np.float64 and ints.cov.dtype == np.float64
    assert all(not a.flags.writeable for a in (ints.mean, ints.cov, ints.support, ints.chol))


def test_constructor_symmetry_tolerance_and_messages():
    """``cov`` is symmetric if ``|c_ij - c_ji| <= 1e-12 max(1, max|c|) + 1e-8 |c_ji|``: at scale 1 an asymmetry of
    1.5e-12 on a zero entry is refused, 0.5e-12 accepted; at scale 100 5e-11 is accepted; a relative asymmetry
    of 2e-7 is refused.  Every refusal is one whole line.  Fails if the tolerance's factors, its floor of 1, its
    relative part (numpy's default 1e-5 or 1.00000001) or any message change, or if a non-finite covariance
    with a finite mean passes (``and`` -> ``or``)."""
    with pytest.raises(ValueError, match=r"^cov must be symmetric$"):
        Gaussian([0.0, 0.0], [[1.0, 1.5e-12], [0.0, 1.0]])
    Gaussian([0.0, 0.0], [[1.0, 0.5e-12], [0.0, 1.0]])
    Gaussian([0.0, 0.0], [[100.0, 5e-11], [0.0, 100.0]])
    with pytest.raises(ValueError, match=r"^cov must be symmetric$"):
        Gaussian([0.0, 0.0], [[1.0, 0.5 + 1e-7], [0.5, 1.0]])
    with pytest.raises(ValueError, match=r"^mean and cov must be finite$"):
        Gaussian([0.0, 0.0], [[np.nan, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match=r"^mean and cov must be finite$"):
        Gaussian([np.inf, 0.0], np.eye(2))
    with pytest.raises(ValueError, match=r"^cov must have shape \(2, 2\) to match mean, got \(3, 3\)$"):
        Gaussian([0.0, 0.0], np.eye(3))
    with pytest.raises(ValueError, match=r"^a dimension with zero variance must have zero covariance with all "
                                         r"others$"):
        Gaussian([0.0, 0.0], [[1.0, 0.5], [0.5, 0.0]])
    with pytest.raises(ValueError, match=r"^cov is not positive definite \(use repair_covariance to fix it\)$"):
        Gaussian([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(ValueError, match=r"^Gaussians have different dimensions: 2 and 1$"):
        Gaussian([0.0, 0.0], np.eye(2)).kl(Gaussian([0.0], [[1.0]]))


def test_precision_uses_the_lower_factor_for_its_condition_estimate():
    """Variances 1 and correlation ``1 - 1.5e-6``: condition 1.3e6, so the precision is refused (LAPACK's estimate
    from the lower factor is 7.5e-7).  Fails if the estimate reads the factor's upper triangle (pocon's default
    ``uplo="U"``: only the diagonal, estimate 1.5e-6, accepted)."""
    delta = 1.5e-6
    g = Gaussian([0.0, 0.0], [[1.0, 1.0 - delta], [1.0 - delta, 1.0]])
    assert g._precision() is None
    assert Gaussian([0.0, 0.0], [[1.0, 1.0 - 3e-6], [1.0 - 3e-6, 1.0]])._precision() is not None


def test_sample_normals_scale_in_one_dimension_and_for_one_sample():
    """``x = mean + z L^T`` also for one dimension and for one sample (not ``z + mean``, which the empty cases
    return).  Fails if the shortcut for empty draws fires for d = 1 or n = 1."""
    g = Gaussian([1.0], [[4.0]])
    x, z = g.sample_normals(3, np.random.default_rng(1))
    np.testing.assert_allclose(x, 1.0 + 2.0 * z, rtol=1e-15)
    h = Gaussian([1.0, -1.0], [[4.0, 1.0], [1.0, 2.0]])
    x, z = h.sample_normals(1, np.random.default_rng(2))
    np.testing.assert_allclose(x, h.mean + z @ h.chol.T, rtol=1e-15)
    assert not np.allclose(x, h.mean + z)


def test_weighted_moments_edges_one_weight_exact_inputs_and_integer_support():
    """One non-zero weight: the mean is that sample and the covariance exactly zero (the normaliser's floor
    ``1 - 1/min_ess`` keeps ``Z`` above 0; ``unbiased_normaliser([1]) = 1 - 1/(1 + 1e-9)``).  Samples and
    weights given as Fractions give float64 moments equal to those of the floats; a support of 0/1 integers
    zeroes exactly the rows and columns of its zeros.  Fails if the floor's sign, factor or default change (a
    zero normaliser gives nan), if an input keeps its own dtype, or if the support is not read as bool
    (``~`` of integers indexes other rows)."""
    from mpadapt.gaussian import unbiased_normaliser

    assert unbiased_normaliser(np.array([1.0])) == pytest.approx(1.0 - 1.0 / (1.0 + 1e-9), rel=1e-12)
    x = np.array([[0.0, 1.0], [2.0, -1.0], [4.0, 3.0]])
    mean, cov = weighted_moments(x, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(mean, [2.0, -1.0])
    np.testing.assert_array_equal(cov, np.zeros((2, 2)))
    xf = [[Fraction(0), Fraction(1)], [Fraction(2), Fraction(-1)], [Fraction(4), Fraction(3)]]
    mean, cov = weighted_moments(xf, [Fraction(1), Fraction(2), Fraction(1)])
    ref_mean, ref_cov = weighted_moments(x, [1.0, 2.0, 1.0])
    assert mean.dtype == np.float64 and cov.dtype == np.float64
    np.testing.assert_allclose(mean, ref_mean, rtol=1e-15)
    np.testing.assert_allclose(cov, ref_cov, rtol=1e-15)
    x3 = np.random.default_rng(3).normal(size=(8, 3))
    mean, cov = weighted_moments(x3, None, support=[1, 1, 0])
    np.testing.assert_array_equal(cov[2], 0.0)
    np.testing.assert_array_equal(cov[:, 2], 0.0)
    np.testing.assert_allclose(cov[:2, :2], np.cov(x3[:, :2].T), rtol=1e-12)


def test_factor_or_repair_refuses_what_the_eigenvalue_repair_cannot_fix():
    """With ``min_rcond = 0`` the eigenvalue repair of diag(1, -1) lifts the smallest eigenvalue to exactly 0,
    which no Cholesky factorisation accepts: the whole message.  Fails if the failure is not detected or the
    message changes."""
    with pytest.raises(np.linalg.LinAlgError, match=r"^covariance is not positive definite after the repair$"):
        factor_or_repair(np.diag([1.0, -1.0]), min_rcond=0.0)


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_factor_or_repair_certifies_an_unsure_matrix_at_any_scale(scale):
    """Eigenvalues ``scale`` (1, 0.5, 0.2, 1e-10): condition 1e10, the estimate "unsure", no repair needed, at
    scales 1e-3 and 1e3.  The inverse-iteration test compares with ``min_rcond`` times a lower bound of
    ``eig_max``; fails if that is ``min_rcond / eig_max`` (at scale 1e-3 a repair is then "proven" for a matrix
    that needs none)."""
    cov = scale * _rotated([1.0, 0.5, 0.2, 1e-10])
    assert _covariance._factor_check(cov, 1e-12)[1] == "unsure"
    fixed, chol, rep = factor_or_repair(cov)
    assert rep == PSDRepair("none", 0.0) and fixed is cov


def test_a_zero_dimensional_gaussian_has_an_empty_precision_and_no_divergence():
    """A 0-d Gaussian (``from_factor``, as an optimiser over no weights builds it): its precision is the empty
    (0, 0) matrix, read-only (LAPACK's ``potri`` refuses a 0 x 0 factor, so the triangular-solve fallback
    makes it), its KL to itself is 0 and its density at a point of no coordinates is 1.  Fails if the
    condition estimate runs on the empty factor or reports a failure for it (the precision is then refused),
    or if the fallback is skipped or makes no array."""
    z = Gaussian.from_factor(np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0), order="F"))
    prec = z._precision()
    assert prec is not None and prec.shape == (0, 0) and not prec.flags.writeable
    assert z.kl(z) == 0.0
    np.testing.assert_array_equal(z.logpdf(np.zeros((2, 0))), [0.0, 0.0])


def test_inverse_factor_is_the_inverse_computed_once_and_read_only():
    """``_inverse_factor`` is ``L^-1`` (1e-13 of numpy's inverse), the same array on the next call, and read-only (a
    write raises), so that nothing can corrupt the cached factor that whitening reuses.  Fails if the cached
    inverse stays writeable (``writeable = False`` -> ``True``)."""
    g = Gaussian([0.0, 1.0, 2.0], [[2.0, 0.3, 0.1], [0.3, 1.0, 0.2], [0.1, 0.2, 0.5]])
    inv = g._inverse_factor()
    np.testing.assert_allclose(inv, np.linalg.inv(g.chol), rtol=0, atol=1e-13)
    assert g._inverse_factor() is inv and not inv.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        inv[0, 0] = 1.0


def test_kl_between_gaussians_pinned_on_the_same_dimension():
    """Both Gaussians pinned on dimension 0: at the same value the KL is that of the free marginals (eq. A.5,
    diagonal: by hand), at different values it is inf.  Fails if the test of the shared pinned dimensions
    looks at the dimensions pinned in ``self`` only and free in ``other`` (``& ~other._support`` ->
    ``& other._support``: the different values then give the marginals' finite KL)."""
    p = Gaussian([1.0, 0.2, -0.1], np.diag([0.0, 0.5, 2.0]))
    q = Gaussian([1.0, 0.0, 0.3], np.diag([0.0, 1.0, 1.5]))
    ref = 0.5 * (np.log(1.0 / 0.5) + np.log(1.5 / 2.0) + 0.5 / 1.0 + 2.0 / 1.5 + 0.2**2 / 1.0 + 0.4**2 / 1.5 - 2)
    assert p.kl(q) == pytest.approx(ref, rel=1e-12)
    moved = Gaussian([0.5, 0.0, 0.3], np.diag([0.0, 1.0, 1.5]))
    assert p.kl(moved) == np.inf


def test_weighted_moments_passes_its_normaliser_floor_on():
    """``min_ess = 2`` floors the normaliser ``1 - sum p^2`` at ``1 - 1/2``: weights 0.9 and 0.1 (``1 - sum p^2 =
    0.18``) give the covariance ``sum p_i (x_i - m)(x_i - m)^T / 0.5`` (a loop), the default floor ``/ 0.18``.
    Fails if weighted_moments does not pass ``min_ess`` to ``unbiased_normaliser``."""
    x = np.array([[1.0, 0.0], [3.0, -2.0]])
    p = np.array([0.9, 0.1])
    m = p @ x
    scatter = sum(pi * np.outer(xi - m, xi - m) for pi, xi in zip(p, x, strict=True))
    mean, cov = weighted_moments(x, [9.0, 1.0], min_ess=2.0)
    np.testing.assert_allclose(mean, m, rtol=1e-15)
    np.testing.assert_allclose(cov, scatter / 0.5, rtol=1e-14)
    _, cov = weighted_moments(x, [9.0, 1.0])
    np.testing.assert_allclose(cov, scatter / 0.18, rtol=1e-12)


def test_factor_or_repair_without_a_bounded_jitter_reports_no_repair_and_returns_cov():
    """Eigenvalues 1e-170 and 1e-181 (ratio 1e-11, no repair needed): ``||cov||_F^2`` underflows to 0, so the
    bounded jitter is 0 and the eigenvalues decide; their repair is 0 too (as repair_covariance's), and the
    result is ``cov`` itself, unshifted, with ``PSDRepair("none")``, on both paths.  Fails if the last step labels
    a zero eigenvalue jitter ``"jitter"`` or any other action than ``"none"``, or shifts (copies) ``cov`` by 0."""
    cov = np.diag([1e-170, 1e-181])
    assert _covariance._bounded_jitter(cov, 1e-12, _covariance._norm_inf(cov)) == 0.0
    assert repair_covariance(cov)[1] == PSDRepair("none", 0.0)
    for suspect in (False, True):
        with np.errstate(over="ignore"):  # the inverse iteration's vector overflows (1e181): it stops, no bound
            fixed, chol, rep = factor_or_repair(cov, suspect=suspect)
        assert rep == PSDRepair("none", 0.0) and rep.action == "none"
        assert fixed is cov
        np.testing.assert_allclose(chol @ chol.T, cov, rtol=1e-15, atol=0)


@pytest.mark.parametrize("scale", [1e-20, 1.0, 1e20])
def test_factor_or_repair_tiny_pivot_test_is_scale_free(scale):
    """Eigenvalues ``scale`` (1, 0.5, 1e-10): condition 1e10, no repair needed at any scale (repair_covariance
    agrees); at 1e20 the pivots are ``L_ii ~ 1e5``, far below ``min_rcond max(diag) ~ 1e8``, but ``L_ii^2 ~ 1e10``
    is not.  Fails if the tiny-pivot test compares ``2 L_ii`` instead of ``L_ii^2`` (a jitter is then added at
    scale 1e20)."""
    cov = scale * _rotated([1.0, 0.5, 1e-10], seed=3)
    assert repair_covariance(cov)[1] == PSDRepair("none", 0.0)
    assert _covariance._factor_check(cov, 1e-12)[1] == "unsure"
    fixed, chol, rep = factor_or_repair(cov)
    assert rep == PSDRepair("none", 0.0) and fixed is cov


def test_factor_check_pivot_exactly_at_the_threshold_proves_nothing():
    """diag(1, 2^-40) with ``min_rcond = 2^-40``: the pivot ``L_22^2 = 2^-40`` equals ``min_rcond max(diag)``
    exactly, and the eigenvalue ratio is exactly ``min_rcond``, which needs no repair (repair_covariance: none).
    With ``margin = 1`` LAPACK's exact estimate ``rcond = 2^-40`` accepts it ("fine"; factor_or_repair: no
    repair).  Fails if the tiny-pivot test is ``<=`` (it then proves a repair that is not needed)."""
    t = 2.0**-40
    cov = np.diag([1.0, t])
    assert repair_covariance(cov, min_rcond=t)[1] == PSDRepair("none", 0.0)
    chol, verdict = _covariance._factor_check(cov, t, margin=1.0)
    assert verdict == "fine" and float(chol[1, 1]) ** 2 == t
    fixed, _, rep = factor_or_repair(cov, min_rcond=t, margin=1.0)
    assert rep == PSDRepair("none", 0.0) and fixed is cov


@pytest.mark.parametrize("d", [1, 2, 5])
def test_lower_triangular_inverse_with_leaves_of_one_row(d):
    """``leaf = 1`` recurses down to single rows, each inverted by LAPACK: the inverse equals numpy's (1e-13).
    Fails if a block of exactly ``leaf`` rows is split instead (``d <= leaf`` -> ``d < leaf``: a 1-row block
    splits into 0 and 1 rows forever, RecursionError)."""
    rng = np.random.default_rng(d)
    a = rng.normal(size=(d, d))
    chol = np.linalg.cholesky(a @ a.T + d * np.eye(d))
    np.testing.assert_allclose(lower_triangular_inverse(chol, 1), np.linalg.inv(chol), rtol=0, atol=1e-13)


@pytest.mark.parametrize("leaf", [0, -3, 0.5, float("nan")])
def test_lower_triangular_inverse_refuses_a_leaf_below_one(leaf):
    """A leaf below 1 (or NaN) would never end the recursion: one line naming the value and what is allowed.
    Fails if the check is dropped or moved (RecursionError), or its message changes."""
    with pytest.raises(ValueError, match=rf"^leaf={leaf!r} is not allowed; allowed: a number >= 1$"):
        lower_triangular_inverse(2.0 * np.eye(3), leaf)
