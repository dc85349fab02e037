"""The REPS dual (eq. A.24-A.26) and its solver: the temperature ``eta`` of one sample-weighted update.

``g(eta) = eta epsilon + (gamma + eta) log(1/N sum_i exp(f_i / (gamma + eta)))`` with ``f_i = R_i + gamma
(log pi_d(w_i) - log q(w_i))`` is convex in ``eta``; :func:`solve_dual` finds its minimiser, the root of eq.
A.26, by safeguarded Newton steps in ``log eta`` (:func:`newton_log_eta`) with Brent's method as the fallback.
:func:`dual_terms` (the value, slope and curvature in one pass over the samples, from :func:`dual_moments`) is
what :class:`mpadapt.reps.REPS` and the Adapter's joint dual (:mod:`mpadapt.adapter`) build on, and
:func:`normalised_weights`, :func:`sample_kl` and :func:`effective_sample_size` are the weights and their
diagnostics.  Everything works on ``f`` in log space (log-sum-exp and exp-normalise), so rewards of any scale
are fine and the weights do not change when a constant is added to the rewards.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

__all__ = ["LOG_ETA_SPAN", "UNIFORM_ETA", "normalised_weights", "sample_kl", "effective_sample_size", "dual",
           "log_eta_bounds", "dual_terms", "dual_moments", "dual_slope_and_curvature", "newton_log_eta",
           "solve_dual"]

# log(eta) is searched within this many e-folds around log(spread of f)
LOG_ETA_SPAN = (-40.0, 25.0)


def normalised_weights(f, temperature):
    """Self-normalised weights ``softmax(f / temperature)`` (exp-normalise identity).

    Parameters
    ----------
    f : array, shape (n,)
    temperature : float, > 0

    Returns
    -------
    p : array, shape (n,), sums to 1
    """
    s = f / temperature
    s = s - np.max(s)
    e = np.exp(s)
    return e / np.sum(e)


def sample_kl(p):
    """Sample estimate of ``KL(pi_new || q)`` from self-normalised weights of samples of q.

    ``sum_i p_i log(N p_i)``: the KL of the re-weighted sample distribution to
    the uniform one.  At the optimum of the dual it equals epsilon when the
    constraint is active.

    Parameters
    ----------
    p : array, shape (n,), sums to 1

    Returns
    -------
    float
    """
    p = np.asarray(p, dtype=float)
    nz = p > 0
    return float(np.sum(p[nz] * np.log(p.size * p[nz])))


def effective_sample_size(p):
    """Kish's effective sample size ``1 / sum p_i^2`` of normalised weights (float in [1, n])."""
    return float(1.0 / np.sum(np.square(p)))


def dual(eta, f, epsilon, gamma=0.0):
    """The sample-based dual of eq. A.24 and its derivative, eq. A.26.

    Parameters
    ----------
    eta : float, > 0
    f : array, shape (n,)
        ``R_i + gamma (log pi_d(w_i) - log q(w_i))``.
    epsilon : float
    gamma : float, >= 0

    Returns
    -------
    g : float
        ``eta epsilon + (gamma + eta) (logsumexp(f / (gamma + eta)) - log n)``.
    dg : float
        ``epsilon + logsumexp(f / tau) - log n - sum_i p_i f_i / tau`` with
        ``tau = gamma + eta`` and ``p = softmax(f / tau)``.
    """
    tau = gamma + eta
    n = f.shape[0]
    f_max = float(np.max(f))
    fs = f - f_max  # shifted so that exponents are <= 0 and differences do not cancel
    e = np.exp(fs / tau)  # the largest term is exp(0) = 1, so the sum is >= 1 (log-sum-exp identity)
    total = float(np.sum(e))
    lse = np.log(total) - np.log(n)  # eq. A.24 (log-sum-exp), less f_max / tau
    g = eta * epsilon + f_max + tau * lse
    dg = epsilon + lse - float(e @ fs) / (total * tau)  # eq. A.26, with p = e / total
    return float(g), float(dg)


#: temperature used when all samples have the same value (the weights are uniform for any eta)
UNIFORM_ETA = float(np.exp(LOG_ETA_SPAN[1]))


def log_eta_bounds(f):
    """Search interval for ``log eta`` around the spread of ``f``, or None if ``f`` is constant.

    The spread is floored at 1e-250 so that ``exp(lower bound)`` stays a normal float.

    Raises
    ------
    ValueError
        If ``f`` has non-finite entries.
    """
    spread = float(np.ptp(f))
    if not np.isfinite(spread):
        raise ValueError("rewards (and log densities) must be finite")
    if spread == 0.0:
        return None
    log_spread = np.log(max(spread, 1e-250))
    return log_spread + LOG_ETA_SPAN[0], log_spread + LOG_ETA_SPAN[1]


def dual_slope_and_curvature(x, moments, log_n, epsilon, gamma, out=None):
    """``dg/deta`` (eq. A.26) and ``d^2 g / deta^2`` at ``eta = exp(x)``, in one pass over the samples.

    ``moments``, the rows ``[1, fs, fs^2]`` (3, n) of ``fs = f - max(f)`` (all <= 0), are computed once by
    the caller (:func:`dual_moments`); ``out`` (n,) is an optional work buffer.  See :func:`dual_terms`.

    Returns
    -------
    slope, curvature : float
    """
    try:
        eta = math.exp(x)
    except OverflowError:  # huge spreads: the weights are uniform
        eta = math.inf
    return dual_terms(gamma + eta, eta, moments, log_n, epsilon, out)[1:]


def dual_terms(tau, eta, moments, log_n, epsilon, out=None):
    """The REPS dual less ``max(f)`` (eq. A.24), its slope in ``eta`` (eq. A.26) and its curvature, one pass.

    With ``tau = gamma + eta``, ``fs = moments[1] = f - max(f)`` and ``p = softmax(f / tau)``: ``g - max(f) =
    eta epsilon + tau lse``, ``lse = log(1/n sum exp(fs / tau))``; ``dg/deta = epsilon + lse - E_p[fs] / tau``
    and ``d^2 g / deta^2 = Var_p(f) / tau^3`` (the dual is convex in eta).  The three sums ``sum e,
    sum e fs, sum e fs^2`` (``e = exp(fs / tau)``) are one matrix-vector product.

    Parameters
    ----------
    tau, eta : float
        ``gamma + eta`` and ``eta`` (the caller keeps ``tau`` exact where ``eta << gamma``).
    moments : array, shape (3, n)
        :func:`dual_moments` of ``fs``.
    log_n, epsilon : float
    out : array, shape (n,), optional
        Work buffer.

    Returns
    -------
    value, slope, curvature : float
    """
    e = np.multiply(moments[1], 1.0 / tau, out=out)
    np.exp(e, out=e)
    total, s1, s2 = (moments @ e).tolist()
    m1 = s1 / total
    log_total = math.log(total)
    value = eta * epsilon + tau * (log_total - log_n)
    slope = epsilon + log_total - log_n - m1 / tau  # eq. A.26
    return value, slope, max(s2 / total - m1 * m1, 0.0) / tau / tau / tau  # stepwise: no overflow of tau^3


def dual_moments(fs):
    """The rows ``[1, fs, fs^2]`` (3, n) of :func:`dual_slope_and_curvature`."""
    moments = np.empty((3, fs.shape[0]))
    moments[0] = 1.0
    moments[1] = fs
    np.multiply(fs, fs, out=moments[2])
    return moments


def newton_log_eta(fs, epsilon, gamma, lo, hi, x0=None, max_iter=60):
    """Root of eq. A.26 in ``x = log eta`` by safeguarded Newton steps; (x, active) or None if it fails.

    The slope ``s(x) = dg/deta(exp x)`` is increasing (the dual is convex), with ``ds/dx = eta g''``
    from :func:`dual_slope_and_curvature`.  The start is ``x0`` if given (the last iteration's root: eta
    changes little from one iteration to the next) and inside ``[lo, hi]``, else the small-step estimate
    ``eta = std(f) / sqrt(2 epsilon)`` (``KL ~ Var(f) / (2 eta^2)``).  The search brackets the root
    in ``[lo, hi]``; the upper end needs no check, since the slope tends to ``epsilon > 0`` as ``eta``
    grows and ``hi`` is ``e^25`` times the spread of ``f``, and the lower end is checked for an inactive
    constraint only if the bracket shrinks onto it.  A Newton step that leaves the bracket is replaced
    by bisection.  Converged when a Newton step is below ``1e-8 (1 + |x|)`` (the error after it is of
    the order of its square), when the bracket is below ``1e-12 (1 + |x|)``, or when the slope is zero
    to rounding.
    """
    n = fs.shape[0]
    if not float(fs.min()) > -1e150:  # fs^2 would overflow: leave it to Brent's method
        return None
    log_n = math.log(n)
    moments = dual_moments(fs)
    buf = np.empty(n)
    if x0 is not None and lo < x0 < hi:
        x = float(x0)
    else:
        std = float(np.std(fs))
        x = min(max(math.log(max(std, 1e-300) / math.sqrt(2.0 * epsilon)), lo), hi)
    s, c = dual_slope_and_curvature(x, moments, log_n, epsilon, gamma, buf)
    if s == 0.0:
        return x, True
    # the root lies above x (s < 0) or below; the lower end's sign is checked only if the search ends there
    a, b = (x, hi) if s < 0.0 else (lo, x)
    for _ in range(max_iter):
        d = math.exp(x) * c  # ds/dx
        step = -s / d if d > 0.0 else math.inf
        x_new = x + step
        if not (a < x_new < b):
            x_new = 0.5 * (a + b)  # bisection keeps the bracket shrinking
        elif abs(step) <= 1e-8 * (1.0 + abs(x)):
            return x_new, True  # a Newton step this small leaves an error of order step^2 (quadratic)
        x = x_new
        s, c = dual_slope_and_curvature(x, moments, log_n, epsilon, gamma, buf)
        if s == 0.0:
            return x, True
        if s < 0.0:
            a = x
        else:
            b = x
        if b - a <= 1e-12 * (1.0 + abs(x)):
            if a == lo and dual_slope_and_curvature(lo, moments, log_n, epsilon, gamma, buf)[0] >= 0.0:
                return lo, False  # positive down to the lower end: the KL constraint is inactive
            return x, True
    return None


def solve_dual(f, epsilon, gamma=0.0, eta0=None):
    """Minimise the dual of eq. A.24 over ``eta > 0`` (eq. A.25).

    The dual is convex in ``eta`` (a perspective of log-sum-exp), so its
    derivative is monotone and the minimiser is the root of eq. A.26, found by
    safeguarded Newton steps on ``log eta`` with the analytic second derivative
    (:func:`newton_log_eta`, about 4 evaluations from the last iteration's eta, 5-10 without), or, should
    those not converge, by Brent's method on the same bracket.  If the derivative is positive already at
    the smallest ``eta`` (possible for ``gamma > 0``, or when ``epsilon`` is at
    least ``log n``), the KL constraint is inactive and the smallest ``eta`` is
    returned.

    Parameters
    ----------
    f : array, shape (n,)
    epsilon : float, > 0
    gamma : float, >= 0
    eta0 : float, optional
        Where to start the search (e.g. the previous iteration's eta); the root does not depend on it
        beyond the solver's tolerance (``1e-12 (1 + |log eta|)`` in ``log eta``, as :func:`newton_log_eta`).

    Returns
    -------
    eta : float
    active : bool
        Whether the KL constraint is active (an interior root was found).
    """
    f = np.asarray(f, dtype=float)
    bounds = log_eta_bounds(f)
    if bounds is None:
        return UNIFORM_ETA, False  # all samples equal: uniform weights
    lo, hi = bounds
    x0 = math.log(eta0) if eta0 is not None and eta0 > 0.0 and math.isfinite(eta0) else None
    found = newton_log_eta(f - f.max(), float(epsilon), float(gamma), lo, hi, x0)
    if found is not None:
        x, active = found
        return math.exp(x), active

    def slope(x):
        return dual(np.exp(x), f, epsilon, gamma)[1]

    if slope(lo) >= 0.0:
        return float(np.exp(lo)), False
    if slope(hi) <= 0.0:
        return float(np.exp(hi)), False
    x = brentq(slope, lo, hi, xtol=1e-10, rtol=1e-12, maxiter=500)
    return float(np.exp(x)), True
