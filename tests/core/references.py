"""Independent references for the core's tests: the textbook formulas, written without the package's code.

Each function computes what a test compares the package against by a different route than the package takes:
explicit inverses and ``slogdet`` instead of Cholesky factors, 40-digit arithmetic (mpmath) where float64 is
not accurate enough (KLs of jittered covariances, condition ~1e12), scipy's densities and Brent's method
instead of our Newton steps.
"""

import numpy as np


def kl_dense(m1, s1, m2, s2):
    """``KL(N(m1, s1) || N(m2, s2))`` of eq. A.5 with an explicit inverse and ``slogdet`` (float64)."""
    m1, s1, m2, s2 = (np.asarray(v, dtype=float) for v in (m1, s1, m2, s2))
    inv2 = np.linalg.inv(s2)
    dm = m2 - m1
    return 0.5 * (np.linalg.slogdet(s2)[1] - np.linalg.slogdet(s1)[1] + np.trace(inv2 @ s1) + dm @ inv2 @ dm
                  - len(m1))


def kl_exact(m1, s1, m2, s2, digits=40):
    """Eq. A.5 in ``digits``-digit arithmetic (mpmath), of the float64 matrices as given: the reference for KLs
    whose float64 evaluation loses digits (a jittered covariance has a condition number of ~1e12).

    ``log|S| = 2 sum log diag(L)``, ``tr(S2^-1 S1) = ||L2^-1 L1||_F^2`` and ``dm^T S2^-1 dm = ||L2^-1 dm||^2``
    with 40-digit Cholesky factors and forward substitution (about 0.2 s at d = 30).
    """
    import mpmath

    with mpmath.workdps(digits):
        d = len(m1)
        L1 = mpmath.cholesky(mpmath.matrix(np.asarray(s1, float).tolist()))
        L2 = mpmath.cholesky(mpmath.matrix(np.asarray(s2, float).tolist()))
        L2r = [[L2[i, j] for j in range(i + 1)] for i in range(d)]

        def forward(b):  # L2^-1 b for a list b
            y = []
            for i in range(d):
                y.append((b[i] - mpmath.fsum(L2r[i][j] * y[j] for j in range(i))) / L2r[i][i])
            return y

        cols = [forward([L1[i, k] for i in range(d)]) for k in range(d)]
        tr = mpmath.fsum(v * v for col in cols for v in col)
        u = forward([mpmath.mpf(float(b)) - mpmath.mpf(float(a)) for a, b in zip(m1, m2, strict=True)])
        quad = mpmath.fsum(v * v for v in u)
        logdet1 = 2 * mpmath.fsum(mpmath.log(L1[i, i]) for i in range(d))
        logdet2 = 2 * mpmath.fsum(mpmath.log(L2r[i][i]) for i in range(d))
        return float(0.5 * (logdet2 - logdet1 + tr + quad - d))


def logpdf(mean, cov, x):
    """scipy's multivariate normal log density, shape (n,)."""
    from scipy.stats import multivariate_normal

    return np.atleast_1d(multivariate_normal(mean, cov).logpdf(x))


def logpdf_exact(mean, cov, x, digits=40):
    """The log density (n,) in ``digits``-digit arithmetic (mpmath Cholesky), for covariances too ill-conditioned
    for scipy (a jittered one, condition ~1e12)."""
    import mpmath

    with mpmath.workdps(digits):
        d = len(mean)
        L = mpmath.cholesky(mpmath.matrix(np.asarray(cov, float).tolist()))
        rows = [[L[i, j] for j in range(i + 1)] for i in range(d)]
        logdet = 2 * mpmath.fsum(mpmath.log(rows[i][i]) for i in range(d))
        out = []
        for xi in np.atleast_2d(x):
            y = []
            for i in range(d):
                b = mpmath.mpf(float(xi[i])) - mpmath.mpf(float(mean[i]))
                y.append((b - mpmath.fsum(rows[i][j] * y[j] for j in range(i))) / rows[i][i])
            out.append(float(-0.5 * (mpmath.fsum(v * v for v in y) + logdet + d * mpmath.log(2 * mpmath.pi))))
        return np.array(out)


def dual_slope(eta, f, epsilon, gamma):
    """Eq. A.26 by scipy's logsumexp and softmax: ``epsilon + log(1/N sum exp(f / tau)) - sum_i p_i f_i / tau``."""
    from scipy.special import logsumexp, softmax

    tau = gamma + eta
    return epsilon + logsumexp(f / tau) - np.log(f.size) - softmax(f / tau) @ f / tau


def dual_value(eta, f, epsilon, gamma):
    """Eq. A.24 by scipy's logsumexp: ``eta epsilon + (gamma + eta) log(1/N sum exp(f / (gamma + eta)))``."""
    from scipy.special import logsumexp

    tau = gamma + eta
    return eta * epsilon + tau * (logsumexp(f / tau) - np.log(f.size))


def independent_eta(f, epsilon, gamma):
    """The root of eq. A.26 by Brent's method to machine precision (not :func:`mpadapt.reps.solve_dual`)."""
    from scipy.optimize import brentq

    f = np.asarray(f, dtype=float)
    lo, hi = 1e-6 * np.ptp(f), 1e6 * np.ptp(f)
    assert dual_slope(lo, f, epsilon, gamma) < 0.0 < dual_slope(hi, f, epsilon, gamma)  # active constraint
    return brentq(dual_slope, lo, hi, args=(f, epsilon, gamma), xtol=1e-300, rtol=4 * np.finfo(float).eps,
                  maxiter=1000)


def softmax_weights(f, temperature):
    """Normalised weights ``exp(f_i / temperature) / sum_j exp(f_j / temperature)`` (Algorithm 1)."""
    s = (np.asarray(f, float) - np.max(f)) / temperature
    return np.exp(s) / np.exp(s).sum()


def weighted_fit(x, p):
    """Eq. 2.9 by per-sample sums: ``mean = sum p_i x_i``, ``cov = sum p_i (x_i - mean)(x_i - mean)^T / (1 - sum
    p_i^2)`` for normalised weights ``p``."""
    x, p = np.asarray(x, float), np.asarray(p, float)
    mean = p @ x
    d = x - mean
    return mean, np.einsum("i,ij,ik->jk", p, d, d) / (1.0 - p @ p)
