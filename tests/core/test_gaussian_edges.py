"""Gaussian and covariance repair: exact contracts at the edges (equality, messages, pinned supports, the repair's
verdicts, the eigenvalue bounds).  Each test names the mutations of the code it fails on (mutation testing:
experiments/benchmarks/mutation.py --module gaussian)."""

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
