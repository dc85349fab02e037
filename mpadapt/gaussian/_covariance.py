"""Covariance certification and repair: is a symmetric matrix a well-conditioned covariance; if not, its fix.

The numerics behind :class:`mpadapt.gaussian.Gaussian` and the weighted updates of REPS and the Adapter:
:func:`factor_or_repair` proves with one Cholesky factorisation and LAPACK's condition estimate (and, when
that cannot tell, a few power and inverse iterations that bound the extreme eigenvalues) that a covariance
needs no repair, and otherwise adds a bounded jitter; :func:`repair_covariance` decides by the eigenvalues.
Private module: the public names are re-exported by :mod:`mpadapt.gaussian`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import blas, lapack


@dataclass(frozen=True)
class PSDRepair:
    """What :func:`repair_covariance` did to a covariance matrix.

    Attributes
    ----------
    action : str
        ``"none"`` (already positive definite), ``"symmetrised"`` or ``"jitter"``.
    jitter : float
        The multiple of the identity added (0 when none was needed).
    """

    action: str
    jitter: float = 0.0


def repair_covariance(cov, support=None, min_rcond=1e-12):
    """Symmetrise a covariance and lift its spectrum so that it is safely positive definite.

    A matrix whose smallest eigenvalue is below ``min_rcond`` times its largest
    (singular, indefinite or numerically collapsed, e.g. from fewer effective
    samples than dimensions) gets the smallest jitter ``c I`` that brings the
    smallest eigenvalue to ``min_rcond * max(eigenvalue)``.

    Parameters
    ----------
    cov : array, shape (d, d)
    support : array of bool, shape (d,), optional
        Dimensions that must be positive definite; the others stay pinned (zero).
    min_rcond : float
        Smallest admissible ratio of the smallest to the largest eigenvalue.

    Returns
    -------
    cov : array, shape (d, d)
        The repaired matrix.
    repair : PSDRepair
        What was done.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the matrix has non-finite entries or no positive eigenvalue.
    """
    cov = np.asarray(cov, dtype=float)
    d = cov.shape[0]
    s = np.ones(d, dtype=bool) if support is None else np.asarray(support, dtype=bool)
    sym = 0.5 * (cov + cov.T)
    action = "none" if np.array_equal(sym, cov) else "symmetrised"
    sym[~s, :] = 0.0
    sym[:, ~s] = 0.0
    block = sym[np.ix_(s, s)]
    if not np.all(np.isfinite(block)):
        raise np.linalg.LinAlgError("covariance has non-finite entries")
    if block.size == 0:
        return sym, PSDRepair(action)
    if _clearly_well_conditioned(block, min_rcond):
        return sym, PSDRepair(action)  # what eigvalsh would conclude, for the price of one Cholesky
    jitter = _eigen_jitter(block, min_rcond)
    if jitter == 0.0:
        return sym, PSDRepair(action)
    block = block + jitter * np.eye(block.shape[0])
    sym[np.ix_(s, s)] = block
    return sym, PSDRepair("jitter", float(jitter))


def _eigen_jitter(block, min_rcond):
    """The smallest ``c >= 0`` with ``eig_min(block + c I) >= min_rcond * eig_max(block)`` (eigenvalues)."""
    eig = np.linalg.eigvalsh(block)
    if eig[-1] <= 0.0:
        raise np.linalg.LinAlgError("covariance has no positive eigenvalue")
    floor = min_rcond * eig[-1]
    if eig[0] >= floor:
        return 0.0
    return float(floor - eig[0])


def _clearly_well_conditioned(block, min_rcond, anorm=None):
    """Whether a Cholesky attempt proves ``eig_min >= min_rcond * eig_max`` (no eigendecomposition needed).

    ``U = min(||block||_inf, ||block||_F) >= eig_max`` (:func:`_eig_max_upper`), so if ``block - c I`` with
    ``c = 2 min_rcond U`` is positive definite (its Cholesky factorisation succeeds), ``eig_min > c >= 2
    min_rcond eig_max``; the factor 2 covers the rounding of the factorisation.  A failed attempt proves
    nothing; the caller then decides with the eigenvalues.
    """
    c = 2.0 * min_rcond * _eig_max_upper(block, anorm=anorm)
    if not c > 0.0:
        return False
    shifted = _shifted(block, -c)
    _, info = lapack.dpotrf(shifted.T, lower=1, clean=0, overwrite_a=1)  # the same matrix, Fortran order: no copy
    return info == 0


def _eig_max_upper(a, psd=False, anorm=None):
    """An upper bound of ``eig_max`` of a symmetric matrix: ``min(||a||_inf, ||a||_F)``, and ``tr(a)`` if
    ``psd``; ``anorm``: ``||a||_inf`` if already known.  For a spectrum dominated by a few eigenvalues (a
    collapsing covariance) the Frobenius norm is within a few per cent of ``eig_max``."""
    if anorm is None:
        anorm = _norm_inf(a)
    bound = min(anorm, math.sqrt(_sum_of_squares(a)))
    return min(bound, float(np.trace(a))) if psd else bound


def _sum_of_squares(a):
    """float: ``||a||_F^2`` (:func:`_frobenius_inner` of ``a`` with itself)."""
    return _frobenius_inner(a, a)


def _frobenius_inner(a, b):
    """float: ``sum_ij a_ij b_ij = tr(a^T b)`` without a temporary, in the arrays' own memory order.

    ``np.vdot`` copies a Fortran-ordered matrix into C order first (40x slower than the sum itself at
    d = 400), and ``np.sum(a * b)`` makes a d x d temporary; when both arrays are C- or both
    Fortran-contiguous their flat views line up and one dot product answers.
    """
    if a.shape == b.shape and ((a.flags.c_contiguous and b.flags.c_contiguous)
                               or (a.flags.f_contiguous and b.flags.f_contiguous)):
        order = "C" if a.flags.c_contiguous and b.flags.c_contiguous else "F"
        return float(np.dot(a.ravel(order=order), b.ravel(order=order)))  # views, no copies
    return float(np.sum(np.multiply(a, b)))


def factor_or_repair(cov, min_rcond=1e-12, margin=1e3, suspect=False):
    """Cholesky factor of a covariance from :func:`weighted_moments`, with the cheapest repair that is safe.

    The fast path of :func:`mpadapt.reps.weighted_update`.  The matrix is accepted as it is when
    :func:`_factor_check` shows that it needs no repair, or, if that estimate is not
    conclusive, when a shifted Cholesky factorisation proves it (:func:`_clearly_well_conditioned`).
    Otherwise it gets the jitter

        c = 1.1 min_rcond U,    U = min(tr(cov), ||cov||_inf, ||cov||_F) >= eig_max

    (:func:`_eig_max_upper`; all three bound ``eig_max`` of a positive semi-definite matrix), so that
    ``eig_min(cov + c I) >= c >= 1.1 min_rcond eig_max`` without an eigendecomposition; the 10 % cover
    ``min_rcond c`` and negative eigenvalues of rounding size.  The smallest sufficient jitter, which
    :func:`repair_covariance` computes from the eigenvalues, is about ``min_rcond eig_max``: this one is
    1.1 ``U / eig_max`` times that (at most ``1.1 sqrt(d)``; 1.1-2 for a collapsing covariance, whose
    Frobenius norm is near ``eig_max``), a relative change of the covariance of order ``1e-12``.  It
    assumes that ``cov`` is positive semi-definite up to rounding, as the syrk output of
    :func:`weighted_moments` is (and its mix with a positive definite old covariance); if the jittered
    factorisation fails all the same, the eigenvalues decide (:func:`_eigen_jitter`).

    With ``suspect`` (the previous covariance of the same optimiser needed a repair, as every step of a
    REPS run with fewer effective samples than dimensions does), the jittered matrix is factorised first
    and the repair proven from its factor: ``eig_min(cov) = eig_min(cov + c I) - c``, and up to six steps of
    inverse iteration bound ``eig_min(cov + c I)`` from above (:func:`_eig_min_upper`).  That
    skips the factorisation of ``cov`` itself and its condition estimate; the result is the same as
    without ``suspect`` (a repair that is certain is made on every path, with the same jitter).  If the
    bound proves nothing, the usual path decides, reusing the jittered factor.

    Parameters
    ----------
    cov : array, shape (d, d)
        Exactly symmetric, finite, full support.
    min_rcond, margin : float
        As :func:`_factor_check`.
    suspect : bool
        Try the repair first.

    Returns
    -------
    cov : array, shape (d, d)
        ``cov``, or ``cov + c I``.
    chol : array, shape (d, d)
        Its lower Cholesky factor (Fortran order).
    repair : PSDRepair

    Raises
    ------
    numpy.linalg.LinAlgError
        If no jitter makes the matrix positive definite.
    """
    anorm = _norm_inf(cov)  # = ||cov||_1 (symmetric): pocon's norm, and a bound of eig_max
    jittered = None  # (cov + jitter I, its factor, LAPACK's info), factorised at most once
    jitter = _bounded_jitter(cov, min_rcond, anorm) if suspect else None
    if suspect and jitter > 0.0:
        jittered = _jittered(cov, jitter)
        fixed, chol, info = jittered
        # eig_min(cov) = eig_min(cov + c I) - c <= bound - c < min_rcond * (lower bound of eig_max): certain
        if info == 0:
            below = jitter + min_rcond * _eig_max_lower(cov)
            if _eig_min_upper(chol, iterations=6, below=below) < below:
                return fixed, chol, PSDRepair("jitter", jitter)
    chol, verdict = _factor_check(cov, min_rcond, margin, anorm)
    if verdict == "fine" or (verdict == "unsure" and _clearly_well_conditioned(cov, min_rcond, anorm)):
        return cov, chol, PSDRepair("none")
    if jitter is None:
        jitter = _bounded_jitter(cov, min_rcond, anorm)
    if jitter > 0.0:
        fixed, chol, info = jittered if jittered is not None else _jittered(cov, jitter)
        if info == 0:
            return fixed, chol, PSDRepair("jitter", jitter)
    jitter = _eigen_jitter(cov, min_rcond)  # indefinite beyond rounding: the eigenvalues decide
    fixed = _shifted(cov, jitter) if jitter > 0.0 else cov
    chol, info = _potrf(fixed)
    if info != 0:
        raise np.linalg.LinAlgError("covariance is not positive definite after the repair")
    return fixed, chol, PSDRepair("jitter", jitter) if jitter > 0.0 else PSDRepair("none")


def _bounded_jitter(cov, min_rcond, anorm):
    """``1.1 min_rcond min(tr, ||cov||_inf, ||cov||_F)``, the repair of :func:`factor_or_repair`."""
    return 1.1 * min_rcond * _eig_max_upper(cov, psd=True, anorm=anorm)


def _shifted(a, c):
    """``a + c I`` as a new array: ``c`` added to a copy's diagonal (no identity matrix)."""
    out = a.copy()
    out.flat[:: a.shape[0] + 1] += c
    return out


def _jittered(cov, jitter):
    """``(cov + jitter I, its lower Cholesky factor, LAPACK's info)``."""
    fixed = _shifted(cov, jitter)
    chol, info = _potrf(fixed)
    return fixed, chol, info


def _potrf(sym):
    """LAPACK ``potrf`` of an exactly symmetric matrix: (lower factor in Fortran order, info).

    ``sym.T`` is the same matrix in Fortran order, so the copy LAPACK works on is a plain memory copy
    (f2py would transpose a C-ordered input).
    """
    return lapack.dpotrf(sym.T.copy(order="F"), lower=1, clean=1, overwrite_a=1)


def _factor_check(cov, min_rcond, margin=1e3, anorm=None):
    """``(chol, verdict)``: the lower Cholesky factor of ``cov`` (None if it failed) and what it shows.

    One Cholesky factorisation (LAPACK ``potrf``) and LAPACK's condition estimate from it (``pocon``,
    O(d^2)) answer what :func:`repair_covariance` asks with an eigendecomposition, ``eig_min >= min_rcond *
    eig_max``.  For a symmetric matrix ``eig_max / eig_min = cond_2 <= cond_1``, and ``pocon`` estimates
    ``1 / cond_1`` from above (its estimate of ``||cov^-1||_1`` is a lower bound, in practice within a
    factor of a few); the estimate must clear the threshold by ``margin`` (1000) for ``"fine"``.  A pivot
    ``L_ii^2 < min_rcond * max(diag)`` proves at once that a repair is needed (``L_ii^2 >= eig_min``).

    Parameters
    ----------
    cov : array, shape (d, d)
        Exactly symmetric, finite.
    min_rcond, margin : float
    anorm : float, optional
        ``||cov||_1`` if the caller has it.

    Returns
    -------
    chol : array, shape (d, d) or None
        Lower triangular with ``chol chol^T = cov`` (Fortran order, the factor :class:`Gaussian` would
        compute); None if the factorisation failed.
    verdict : str
        ``"fine"`` (no repair needed), ``"repair"`` (a repair is certainly needed) or ``"unsure"`` (the
        estimate cannot tell; :func:`factor_or_repair` then decides with a shifted Cholesky).
    """
    chol, info = _potrf(cov)
    if info != 0:
        return None, "repair"  # not positive definite
    # L_ii^2 >= eig_min and max(diag) <= eig_max: a tiny pivot proves that a repair is needed
    if float(chol.diagonal().min()) ** 2 < min_rcond * float(cov.diagonal().max()):
        return chol, "repair"
    anorm = _norm_inf(cov) if anorm is None else anorm  # = ||cov||_1 (symmetric), as pocon needs it
    rcond, info = lapack.dpocon(chol, anorm, uplo="L")
    if info == 0 and rcond >= margin * min_rcond:
        return chol, "fine"
    # pocon's estimate of ||cov^-1||_1 is a lower bound, so rcond >= 1 / cond_1 >= 1 / (d cond_2):
    # below min_rcond / d, eig_min / eig_max = 1 / cond_2 < min_rcond and a repair is certain
    if info == 0 and rcond < min_rcond / cov.shape[0]:
        return chol, "repair"
    # eig_min <= (inverse-iteration bound) < min_rcond * (lower bound of eig_max): certain as well
    below = min_rcond * _eig_max_lower(cov)
    if _eig_min_upper(chol, below=below) < below:
        return chol, "repair"
    return chol, "unsure"


def _norm_inf(a):
    """``||a||_inf``, the largest absolute row sum (of a symmetric matrix: also ``||a||_1``)."""
    return float(np.abs(a).sum(axis=0).max())


#: seed of the start vectors of :func:`_eig_min_upper` and :func:`_eig_max_lower`
_ITERATION_SEED = 20261215
_start_vectors = {}


def _start_vector(d):
    """A fixed pseudo-random unit vector of length ``d`` (deterministic; cached per length)."""
    x = _start_vectors.get(d)
    if x is None:
        x = np.random.default_rng(_ITERATION_SEED).standard_normal(d)
        x /= np.sqrt(float(x @ x)) if d else 1.0
        x.flags.writeable = False
        _start_vectors[d] = x
    return x


def _eig_max_lower(a, iterations=3):
    """A lower bound of ``eig_max(a)`` (symmetric): the largest diagonal entry or a power iteration's
    Rayleigh quotient ``x^T a x / x^T x``, whichever is larger; O(d^2) per iteration."""
    x = _start_vector(a.shape[0])
    bound = float(np.max(np.diag(a)))
    for _ in range(iterations):
        ax = a @ x
        bound = max(bound, float(x @ ax))  # Rayleigh quotient of a unit vector
        norm = np.sqrt(float(ax @ ax))
        if not norm > 0.0:
            break
        x = ax / norm
    return bound


def _eig_min_upper(chol, iterations=3, below=None):
    """An upper bound of ``eig_min(L L^T)`` from a few steps of inverse iteration, O(d^2) each.

    For any ``x``, ``x^T A^-1 x <= ||x||^2 / eig_min``, so ``eig_min <= ||x||^2 / ||L^-1 x||^2``; inverse
    iteration (``x <- A^-1 x``, two triangular solves) turns ``x`` towards the eigenvectors of the
    smallest eigenvalues, where the bound is tight.  Together with a lower bound of ``eig_max``
    (:func:`_eig_max_lower`) it can prove that a matrix needs a repair, at a fraction of the
    cost of a factorisation.

    Parameters
    ----------
    chol : array, shape (d, d)
        Lower Cholesky factor of ``A``.
    iterations : int
    below : float, optional
        Stop as soon as the bound is below this (what the caller wants to prove), saving the
        remaining iterations; the answer to ``bound < below`` is the same.

    Returns
    -------
    float
    """
    x = _start_vector(chol.shape[0])
    bound = np.inf
    for _ in range(iterations):
        u = blas.dtrsv(chol, x, lower=1)  # L^-1 x
        uu = float(u @ u)
        if not uu > 0.0 or not np.isfinite(uu):
            break
        bound = min(bound, float(x @ x) / uu)
        if below is not None and bound < below:
            break
        x = blas.dtrsv(chol, u, lower=1, trans=1)  # A^-1 x = L^-T L^-1 x
        x /= np.sqrt(float(x @ x))
    return bound


def lower_triangular_inverse(chol, leaf=64):
    """The inverse of a lower triangular matrix, by 2 x 2 blocks and BLAS ``trmm`` (``d^3 / 3`` flops).

    ``[[A, 0], [B, C]]^-1 = [[A^-1, 0], [-C^-1 B A^-1, C^-1]]``, recursively down to blocks of at most
    ``leaf`` rows (LAPACK ``trtri``).  The same arithmetic as ``trtri``, arranged as matrix products,
    which BLAS runs about twice as fast as ``trtri`` itself at d = 400 (one thread).

    Parameters
    ----------
    chol : array, shape (d, d)
        Lower triangular, non-singular.
    leaf : int
        At least 1.

    Returns
    -------
    inv : array, shape (d, d)
        Lower triangular, Fortran order.

    Raises
    ------
    ValueError
        If ``leaf`` is below 1 or NaN (no block would be small enough to end the recursion).
    numpy.linalg.LinAlgError
        If ``chol`` is singular.
    """
    if not leaf >= 1:
        raise ValueError(f"leaf={leaf!r} is not allowed; allowed: a number >= 1")
    d = chol.shape[0]
    if d == 0:
        return np.zeros((0, 0), order="F")
    if d <= leaf:
        inv, info = lapack.dtrtri(chol, lower=1)
        if info != 0:
            raise np.linalg.LinAlgError("triangular matrix is singular")
        return np.asfortranarray(np.tril(inv))
    k = d // 2
    a_inv = lower_triangular_inverse(chol[:k, :k], leaf)
    c_inv = lower_triangular_inverse(chol[k:, k:], leaf)
    b_a = blas.dtrmm(1.0, a_inv, chol[k:, :k], side=1, lower=1)  # B A^-1
    out = np.zeros((d, d), order="F")
    out[:k, :k] = a_inv
    out[k:, k:] = c_inv
    out[k:, :k] = blas.dtrmm(-1.0, c_inv, b_a, side=0, lower=1, overwrite_b=1)  # -C^-1 B A^-1
    return out


def _precision_from_chol(chol):
    """``(L L^T)^-1`` from a lower Cholesky factor (LAPACK ``potri``), symmetrised; None if singular."""
    inv, info = lapack.dpotri(chol, lower=1)
    if info != 0:
        return None
    lower = np.tril(inv)
    lower += np.tril(inv, -1).T
    return lower
