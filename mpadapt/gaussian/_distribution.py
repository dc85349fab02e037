"""Immutable multivariate Gaussians: sampling, densities, KL divergences, weighted fits (the distribution).

A :class:`Gaussian` may be *pinned* along coordinate axes: a dimension whose
variance is exactly zero (and whose row and column of the covariance are zero)
is a point mass at its mean.  That is how a broken joint (thesis 4.1.2) is
represented: its weights are always zero, in samples and in the policy.
Everything else works on the remaining *support* dimensions.

Private module: the public names are re-exported by :mod:`mpadapt.gaussian`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import blas, cho_solve, lapack, solve_triangular

from ._covariance import (
    _frobenius_inner,
    _norm_inf,
    _precision_from_chol,
    _sum_of_squares,
    lower_triangular_inverse,
    repair_covariance,
)

_LOG_2PI = np.log(2.0 * np.pi)


class Gaussian:
    """An immutable multivariate normal distribution N(mean, cov).

    The Cholesky factor of the covariance is computed once, at construction;
    sampling and densities reuse it.

    Parameters
    ----------
    mean : array, shape (d,)
    cov : array, shape (d, d)
        Symmetric; positive definite on its support.  Dimensions with exactly
        zero variance and zero covariance are pinned at their mean.

    Raises
    ------
    ValueError
        If the shapes disagree, entries are not finite, the matrix is not
        symmetric, or the support block is not positive definite.
    """

    __slots__ = ("_mean", "_cov", "_support", "_chol", "_logdet", "_prec", "_inv_chol", "_jitter")

    def __init__(self, mean: ArrayLike, cov: ArrayLike) -> None:
        mean = np.array(mean, dtype=float).reshape(-1)
        cov = np.array(cov, dtype=float)
        d = mean.shape[0]
        if cov.shape != (d, d):
            raise ValueError(f"cov must have shape ({d}, {d}) to match mean, got {cov.shape}")
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
            raise ValueError("mean and cov must be finite")
        if not np.allclose(cov, cov.T, rtol=1e-8, atol=1e-12 * max(1.0, np.abs(cov).max())):
            raise ValueError("cov must be symmetric")
        cov = 0.5 * (cov + cov.T)
        support = np.diag(cov) > 0.0
        if np.any(cov[~support, :] != 0.0):
            raise ValueError("a dimension with zero variance must have zero covariance with all others")
        try:
            # Fortran order, as LAPACK returns it on the fast path: BLAS calls with it copy nothing
            chol = np.asfortranarray(np.linalg.cholesky(cov[np.ix_(support, support)]))
        except np.linalg.LinAlgError:
            raise ValueError("cov is not positive definite (use repair_covariance to fix it)") from None
        mean.flags.writeable = False
        cov.flags.writeable = False
        support.flags.writeable = False
        chol.flags.writeable = False
        self._mean, self._cov, self._support, self._chol = mean, cov, support, chol
        self._logdet = 2.0 * float(np.sum(np.log(np.diag(chol))))
        self._prec = None
        self._inv_chol = None
        self._jitter = 0.0

    @classmethod
    def from_factor(cls, mean: ArrayLike, cov: np.ndarray, chol: np.ndarray, jitter: float = 0.0) -> Gaussian:
        """A full-support Gaussian from a checked factorisation (no validation; the fast path).

        ``cov`` must be exactly symmetric and finite and ``chol`` its lower Cholesky factor, e.g. from
        :func:`factor_or_repair`; ``jitter`` is the repair it made (the next update then tries a repair
        first: ``suspect``).  The result equals ``Gaussian(mean, cov)``.  It takes ownership of the
        arrays (no copies; they are made read-only): pass fresh ones.
        """
        self = cls.__new__(cls)
        mean = np.asarray(mean, dtype=float).reshape(-1)
        cov = np.asarray(cov, dtype=float)
        support = np.ones(mean.shape[0], dtype=bool)
        for a in (mean, cov, support, chol):
            a.flags.writeable = False
        self._mean, self._cov, self._support, self._chol = mean, cov, support, chol
        self._logdet = 2.0 * float(np.sum(np.log(np.diag(chol))))
        self._prec = None
        self._inv_chol = None
        self._jitter = float(jitter)
        return self

    def _precision(self):
        """array (d, d) or None: the inverse covariance of a full-support Gaussian, computed once.

        None if the covariance's condition number (LAPACK's estimate) exceeds ``1e6``: an explicit
        inverse would lose more than about ``1e-10`` of relative accuracy, and :meth:`kl` keeps the
        triangular solves.
        """
        if self._prec is None:
            anorm = _norm_inf(self._cov) if self.dim else 0.0
            rcond, info = lapack.dpocon(self._chol, anorm, uplo="L") if self.dim else (1.0, 0)
            if info != 0 or not rcond >= 1e-6:
                self._prec = False
                return None
            prec = _precision_from_chol(self._chol)
            if prec is None:  # cannot happen for a valid factor; keep the triangular-solve path
                prec = solve_triangular(self._chol, solve_triangular(self._chol, np.eye(self.dim), lower=True),
                                        lower=True, trans="T")
            prec.flags.writeable = False
            self._prec = prec
        return self._prec if self._prec is not False else None

    def _inverse_factor(self):
        """array (k, k): ``L^-1`` of the support block's Cholesky factor (Fortran order), computed once.

        Whitening many samples with it (BLAS ``trmm``) is about three times faster than triangular
        solves (``trsm``) with ``L``, and repeated whitening against a fixed Gaussian (``pi_d`` in
        every iteration of eq. A.24) pays for it once.
        """
        if self._inv_chol is None:
            inv = lower_triangular_inverse(self._chol)
            inv.flags.writeable = False
            self._inv_chol = inv
        return self._inv_chol

    def inverse_trace(self) -> float:
        """float: ``tr(Sigma^-1) = ||L^-1||_F^2`` of the support block."""
        return _sum_of_squares(self._inverse_factor())

    @property
    def chol(self) -> np.ndarray:
        """array, shape (k, k): the lower Cholesky factor ``L`` of the covariance on the ``k`` support dimensions
        (read-only; ``L L^T = cov[support][:, support]``)."""
        return self._chol

    @property
    def logdet(self) -> float:
        """float: ``log det`` of the covariance on the support dimensions (from :attr:`chol`)."""
        return self._logdet

    @property
    def jitter(self) -> float:
        """float: the diagonal repair this covariance carries (:meth:`from_factor`; 0 for one given as it is)."""
        return self._jitter

    # ------------------------------------------------------------------ basics
    @property
    def mean(self) -> np.ndarray:
        """array, shape (d,): the mean (read-only)."""
        return self._mean

    @property
    def cov(self) -> np.ndarray:
        """array, shape (d, d): the covariance (read-only)."""
        return self._cov

    @property
    def dim(self) -> int:
        """int: number of dimensions d."""
        return self._mean.shape[0]

    @property
    def support(self) -> np.ndarray:
        """array of bool, shape (d,): dimensions that are not pinned."""
        return self._support

    @property
    def std(self) -> np.ndarray:
        """array, shape (d,): marginal standard deviations."""
        return np.sqrt(np.diag(self._cov))

    def __repr__(self) -> str:
        pinned = int(np.sum(~self._support))
        extra = f", pinned={pinned}" if pinned else ""
        return f"Gaussian(dim={self.dim}{extra})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Gaussian):
            return NotImplemented
        return np.array_equal(self._mean, other._mean) and np.array_equal(self._cov, other._cov)

    __hash__ = None

    # -------------------------------------------------------- sampling, density
    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw samples.

        Parameters
        ----------
        n : int
        rng : numpy.random.Generator

        Returns
        -------
        x : array, shape (n, d)
            Pinned dimensions equal the mean exactly.
        """
        return self.sample_normals(n, rng)[0]

    def sample_normals(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`sample` and the standard normals behind it: ``(x, z)``, ``x[:, support] = mean + z L^T``.

        Returns
        -------
        x : array, shape (n, d)
        z : array, shape (n, k)
            ``k`` support dimensions; what the O(n d) shortcuts of ``tell`` reuse (:class:`mpadapt.reps.AskedNormals`).
        """
        z = rng.standard_normal((int(n), self._chol.shape[0]))
        if self._chol.shape[0] == self.dim:  # full support: x = mean + z L^T, L triangular (BLAS trmm)
            if self.dim == 0 or int(n) == 0:
                return z + self._mean, z
            x = blas.dtrmm(1.0, self._chol, z.T, side=0, lower=1).T  # (L z^T)^T
            x += self._mean
            return x, z
        x = np.broadcast_to(self._mean, (int(n), self.dim)).copy()
        x[:, self._support] += z @ self._chol.T
        return x, z

    def _whiten(self, x):
        """Return L^{-1}(x - mean) on the support; x : (n, d) -> (n, d_support).

        With at least as many samples as dimensions, or with ``L^-1`` already computed, this multiplies
        by ``L^-1`` (:meth:`_inverse_factor`, BLAS ``trmm``); otherwise it solves with ``L`` (``trsm``).
        """
        diff = x - self._mean
        if self._chol.shape[0] != self.dim:
            diff = diff[:, self._support]
        k = self._chol.shape[0]
        if k and (self._inv_chol is not None or diff.shape[0] >= k):
            return blas.dtrmm(1.0, self._inverse_factor(), diff.T, side=0, lower=1).T  # (L^-1 diff^T)^T
        return solve_triangular(self._chol, diff.T, lower=True).T  # trsm on the transposed view, no copy

    def logpdf(self, x: ArrayLike) -> np.ndarray:
        """Log density.

        For a pinned Gaussian this is the density on its support (the affine
        subspace where it lives); points off the pinned values get ``-inf``.

        Parameters
        ----------
        x : array, shape (n, d) or (d,)

        Returns
        -------
        logp : array, shape (n,)
        """
        x = np.atleast_2d(np.asarray(x, dtype=float))
        u = self._whiten(x)
        k = self._chol.shape[0]
        logp = -0.5 * (squared_norms(u) + self._logdet + k * _LOG_2PI)
        if not np.all(self._support):
            off = np.any(x[:, ~self._support] != self._mean[~self._support], axis=1)
            logp = np.where(off, -np.inf, logp)
        return logp

    # ------------------------------------------------------------- structure
    def marginal(self, dims: ArrayLike) -> Gaussian:
        """The marginal over ``dims`` (index array or boolean mask) as a Gaussian."""
        idx = np.arange(self.dim)[dims]
        return Gaussian(self._mean[idx], self._cov[np.ix_(idx, idx)])

    def condition(self, dims: ArrayLike, values: ArrayLike) -> Gaussian:
        """The conditional of the other dimensions given ``x[dims] = values``.

        Parameters
        ----------
        dims : array of int or bool mask
        values : array, shape (len(dims),)

        Returns
        -------
        Gaussian
            Over the remaining dimensions, in their original order.
        """
        idx = np.arange(self.dim)[dims]
        rest = np.setdiff1d(np.arange(self.dim), idx)
        s11 = self._cov[np.ix_(rest, rest)]
        s12 = self._cov[np.ix_(rest, idx)]
        s22 = self._cov[np.ix_(idx, idx)]
        c22 = np.linalg.cholesky(s22)
        gain = cho_solve((c22, True), s12.T).T
        mean = self._mean[rest] + gain @ (np.asarray(values, float) - self._mean[idx])
        cov = s11 - gain @ s12.T
        return Gaussian(mean, 0.5 * (cov + cov.T))

    # ------------------------------------------------------------- divergences
    def kl(self, other: Gaussian) -> float:
        """KL divergence D(self || other), eq. A.5.

        If ``self`` is pinned on some dimensions (the broken joint) and
        ``other`` is not, the full-space KL is infinite; this returns instead
        the KL of self's support marginal to ``other`` conditioned on the
        pinned dimensions taking self's pinned values.  That is the quantity
        the KL-regularised update minimises, since
        ``log pi_d(w) = log pi_d(w_pinned) + log pi_d(w_free | w_pinned)`` and
        the first term is a constant.  If ``other`` is pinned where ``self`` is
        not, or pinned at a different value, the result is ``inf``.

        Parameters
        ----------
        other : Gaussian

        Returns
        -------
        float
        """
        _check_same_dim(self, other)
        if np.any(self._support & ~other._support):
            return float("inf")
        pinned_self = ~self._support
        if np.any(pinned_self & ~other._support):
            both = pinned_self & ~other._support
            if not np.array_equal(self._mean[both], other._mean[both]):
                return float("inf")
        if np.all(self._support):
            prec = other._precision() if np.all(other._support) else None
            if prec is not None:  # eq. A.5 with the (cached) precision of other: O(d^2)
                dm = other._mean - self._mean
                tr = _frobenius_inner(prec, self._cov)  # tr(S2^-1 S1), both symmetric
                return 0.5 * (other._logdet - self._logdet + tr + float(dm @ prec @ dm) - self.dim)
            p, q = self, other
        else:
            p = self.marginal(self._support)
            cond_dims = pinned_self & other._support
            q = other.marginal(other._support)
            sub = cond_dims[other._support]
            if np.any(sub):
                q = q.condition(sub, self._mean[cond_dims])
        # eq. A.5: 1/2 (log|S2|/|S1| + tr(S2^-1 S1) + (m2-m1)^T S2^-1 (m2-m1) - n)
        a = solve_triangular(q._chol, p._chol, lower=True)
        dm = solve_triangular(q._chol, q._mean - p._mean, lower=True)
        n = p.dim
        return 0.5 * float(q._logdet - p._logdet + np.sum(a * a) + dm @ dm - n)

    def sym_kl(self, other: Gaussian) -> float:
        """Symmetrised KL, eq. A.6, normalised as the mean of both directions.

        The thesis writes ``1/4 (tr(S2^-1 S1) + tr(S1^-1 S2) + dm^T (S1^-1 + S2^-1) dm - 2n)``;
        the log-determinants cancel, and that expression equals
        ``(D(p||q) + D(q||p)) / 2``, which is what this returns.

        Returns
        -------
        float
        """
        return 0.5 * (self.kl(other) + other.kl(self))

    # ------------------------------------------------------------ estimation
    @classmethod
    def weighted_fit(cls, x: ArrayLike, weights: ArrayLike | None = None,
                     support: ArrayLike | None = None) -> Gaussian:
        """Weighted maximum-likelihood Gaussian with the unbiased covariance, eq. 2.9.

        Uniform weights give exactly ``np.mean(x, 0)`` and ``np.cov(x.T)``.  A
        covariance that is not positive definite (fewer effective samples than
        dimensions) is repaired with the smallest sufficient jitter.

        Parameters
        ----------
        x : array, shape (n, d)
        weights : array, shape (n,), optional
            Non-negative, need not be normalised.
        support : array of bool, shape (d,), optional
            Dimensions to fit; the others are pinned at their weighted mean.

        Returns
        -------
        Gaussian
        """
        mean, cov = weighted_moments(x, weights, support=support)
        cov, _ = repair_covariance(cov, support=support)
        return cls(mean, cov)


def squared_norms(z):
    """``||z_i||^2`` of the rows of ``z`` (n, k): array (n,)."""
    return np.einsum("ij,ij->i", z, z)


def unbiased_normaliser(p, min_ess=1.0 + 1e-9):
    """``Z / sum(phi) = 1 - sum p^2`` of eq. 2.9 for normalised weights ``p``, floored at ``1 - 1/min_ess``
    (see :func:`weighted_moments`)."""
    return max(1.0 - float(p @ p), 1.0 - 1.0 / min_ess)


def weighted_moments(x, weights=None, support=None, min_ess=1.0 + 1e-9):
    """Weighted mean and unbiased covariance, eq. 2.9.

    Parameters
    ----------
    x : array, shape (n, d)
    weights : array, shape (n,), optional
        Non-negative; need not be normalised.
    support : array of bool, shape (d,), optional
        Dimensions to fit; rows and columns of the others are set to zero.
    min_ess : float
        Guard for the unbiased normaliser: with normalised weights ``p``,
        ``Z / sum(phi) = 1 - sum p^2 = 1 - 1/ESS``; it is floored at
        ``1 - 1/min_ess`` so that an effective sample size near 1 cannot
        divide by zero.

    Returns
    -------
    mean : array, shape (d,)
    cov : array, shape (d, d)
        Symmetric; not checked for definiteness (see :func:`repair_covariance`).
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    p = w / np.sum(w)
    mean = p @ x  # eq. 2.9, mean
    z = unbiased_normaliser(p, min_ess)  # eq. 2.9, Z / sum(phi)
    diff = np.subtract(x, mean)
    np.multiply(diff, np.sqrt(p / z)[:, None], out=diff)  # rows sqrt(p_i / z) (x_i - mean)
    cov = diff.T @ diff  # eq. 2.9, unbiased covariance: one BLAS call (syrk, exactly symmetric)
    if support is not None:
        s = np.asarray(support, dtype=bool)
        cov[~s, :] = 0.0
        cov[:, ~s] = 0.0
    return mean, cov


def pin_dimensions(policy, mask):
    """The Gaussian with dimensions ``mask`` pinned at zero (mean 0, no variance).

    Parameters
    ----------
    policy : Gaussian, dimension d
    mask : array of bool, shape (d,)
        True for the dimensions to pin (e.g. the weights of a broken joint).

    Returns
    -------
    Gaussian
    """
    mask = np.asarray(mask, dtype=bool)
    if not np.any(mask):
        return policy
    mean, cov = policy.mean.copy(), policy.cov.copy()
    mean[mask] = 0.0
    cov[mask, :] = 0.0
    cov[:, mask] = 0.0
    return Gaussian(mean, cov)


def scale_variances(policy, factors):
    """Scale the variances of chosen dimensions, keeping the correlations: ``D Sigma D``.

    This is the widened initial covariance of thesis 4.1.1 ("only the variances
    belonging to the middle of the trajectory were scaled up").

    Parameters
    ----------
    policy : Gaussian, dimension d
    factors : array, shape (d,)
        Variance factor per dimension (1 keeps a dimension as it is); ``D = diag(sqrt(factors))``.

    Returns
    -------
    Gaussian
        Same mean; covariance ``D Sigma D``.
    """
    f = np.broadcast_to(np.asarray(factors, dtype=float), (policy.dim,))
    if np.any(f <= 0):
        raise ValueError("variance factors must be > 0")
    d = np.sqrt(f)
    return Gaussian(policy.mean, d[:, None] * policy.cov * d[None, :])


def _check_same_dim(p, q):
    if p.dim != q.dim:
        raise ValueError(f"Gaussians have different dimensions: {p.dim} and {q.dim}")
