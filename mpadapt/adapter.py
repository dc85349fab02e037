"""The two-sub-policy optimiser of the thesis: Algorithm 1, eq. 2.3-2.9, Appendix A.5.

A joint policy ``pi(w) lambda(a)`` (eq. 2.2) is improved so that the expected
reward ``R(w, a)`` rises while ``KL(pi || pi_d)`` is penalised by ``gamma``.
Each sub-policy has its own step bound (``epsilon_w``, ``epsilon_a``); the
temperatures ``(eta_1, eta_2)`` minimise the joint dual (eq. 2.6)

    g = -E[R]_{pi* lambda*} + eta_1 eps_1 + eta_2 eps_2
        + (gamma + eta_1) log 1/N sum_i exp(f_i / (gamma + eta_1))
        + eta_2 log 1/N sum_i exp(R(a_i) / eta_2),

with ``f_i = R(w_i) + gamma (log pi_d(w_i) - log q_w(w_i))`` and the
expectation estimated by self-normalised importance sampling (eq. 2.8,
A.39-A.41).  The weights of the two weighted-ML updates are

    phi_w(w_i) = [exp(R(w_i)) pi_d(w_i)^gamma q_w(w_i)^-gamma]^(1 / (gamma + eta_1)),
    phi_a(a_i) = exp(R(a_i) / eta_2).

How ``R(w_i)`` and ``R(a_i)`` (eq. 2.5) are approximated is left open by the
thesis ("locally test against the policies from the previous iteration");
``reward_estimator`` selects one of:

``"joint"``
    ``R(w_i) = R(a_i) = R(w_i, a_i)``.  Because ``a_i ~ q_a`` independently of
    ``w_i``, this is a one-sample unbiased estimate of ``int R(w_i, a) q_a(a) da``
    (and likewise for ``R(a_i)``).  No extra evaluations; noisy.
``"mean"``
    ``R(w_i) = R(w_i, mu_a)`` and ``R(a_i) = R(mu_w, a_i)``, evaluated against the
    other sub-policy's previous mean.  Deterministic in the other factor, and
    credit is assigned to each sub-policy separately, at three evaluations per
    sample pair: :meth:`Adapter.ask` returns ``3 n`` rows.

With the expectation term the step bounds are no longer met exactly: the
``-E[R]`` term pulls both temperatures down, so the sample KL of a step
(``kl_step_w_sample``, ``kl_step_a_sample`` in ``info``) can exceed epsilon
(about 0.9 for epsilon = 0.25 in the hole-reaching study).  The term comes from
A.37, where the bilinear reward is counted once per sub-policy;
``expectation_term=False`` gives two independent REPS duals that meet both
bounds exactly.  The default follows the thesis.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from .reps import (
    check_hyperparameters, check_rewards, dual, effective_sample_size, log_eta_bounds,
    normalised_weights, pinned_start, sample_kl, solve_dual, weighted_update,
)

__all__ = ["Adapter", "joint_dual", "REWARD_ESTIMATORS"]

REWARD_ESTIMATORS = ("joint", "mean")


def joint_dual(log_eta, f_w, r_a, r_joint, epsilon_w, epsilon_a, gamma, expectation_term=True):
    """The sample-based joint dual (eq. 2.6 with 2.8) and its gradient in ``log eta``.

    Without the expectation term it is the sum of two REPS duals (eq. A.24,
    :func:`mpadapt.reps.dual`), one per sub-policy.

    Parameters
    ----------
    log_eta : array, shape (2,)
        ``(log eta_1, log eta_2)``.
    f_w : array, shape (n,)
        ``R(w_i) + gamma (log pi_d(w_i) - log q_w(w_i))``.
    r_a : array, shape (n,)
        ``R(a_i)``.
    r_joint : array, shape (n,)
        ``R(w_i, a_i)`` for the expectation term.
    epsilon_w, epsilon_a, gamma : float
    expectation_term : bool
        Include ``-E[R]_{pi* lambda*}``.

    Returns
    -------
    g : float
    grad : array, shape (2,)
        ``(eta_1 dg/deta_1, eta_2 dg/deta_2)``.
    """
    eta1, eta2 = np.exp(log_eta)
    g1, d1 = dual(eta1, f_w, epsilon_w, gamma)  # (gamma + eta_1) log-term of eq. 2.6
    g2, d2 = dual(eta2, r_a, epsilon_a, 0.0)  # eta_2 log-term of eq. 2.6
    g = g1 + g2
    if expectation_term:
        tau1 = gamma + eta1
        s_w = (f_w - np.max(f_w)) / tau1  # log of phi_w up to a constant
        s_a = (r_a - np.max(r_a)) / eta2  # log of phi_a up to a constant
        log_psi = s_w + s_a  # eq. A.41
        psi = np.exp(log_psi - np.max(log_psi))
        psi /= psi.sum()
        e_r = float(psi @ r_joint)  # eq. 2.8 / A.39, self-normalised
        g -= e_r
        # d E / d eta = Cov_psi(R, d log psi / d eta), d log psi / d eta_1 = -s_w / tau1 (up to a constant)
        u1, u2 = -s_w / tau1, -s_a / eta2
        d1 -= float(psi @ (r_joint * u1)) - e_r * float(psi @ u1)
        d2 -= float(psi @ (r_joint * u2)) - e_r * float(psi @ u2)
    return float(g), np.array([eta1 * d1, eta2 * d2])


class Adapter:
    """Algorithm 1: optimise ``pi(w)`` (KL-penalised to ``pi_d``) and ``lambda(a)`` jointly.

    Parameters
    ----------
    init_w : Gaussian
        Initial ``pi(w)`` (e.g. the demonstration prior with a widened covariance).
    init_a : Gaussian
        Initial ``lambda(a)``.
    target_w : Gaussian
        ``pi_d``.
    gamma : float, >= 0
    epsilon_w, epsilon_a : float, > 0
        ``epsilon_1``, ``epsilon_2`` of eq. 2.3.
    delta : float in [0, 1)
        Covariance limiter for ``Sigma_w`` (chapter 4.1).
    delta_a : float in [0, 1)
        The same for ``Sigma_a`` (the thesis uses none: 0).
    forced_zero : array of bool, shape (dim_w,), optional
        Weights that are always zero (broken joint).
    reward_estimator : {"joint", "mean"}
        How ``R(w_i)`` and ``R(a_i)`` are approximated (module docstring).
    expectation_term : bool
        Keep ``-E[R]`` in the dual (eq. 2.6 as printed).

    Examples
    --------
    >>> import numpy as np
    >>> from mpadapt import Adapter, Gaussian
    >>> pd = Gaussian(np.zeros(2), np.eye(2))
    >>> opt = Adapter(pd, Gaussian([0.5], [[0.1]]), pd, gamma=0.1, epsilon_w=0.5, epsilon_a=0.5)
    >>> rng = np.random.default_rng(0)
    >>> for _ in range(10):
    ...     w, a = opt.ask(200, rng)
    ...     info = opt.tell(w, a, -np.sum((w - 1) ** 2, 1) - (a[:, 0] - 1) ** 2)
    >>> bool(0.0 < opt.policy_w.mean[0] < 1.0)
    True
    """

    def __init__(self, init_w, init_a, target_w, gamma, epsilon_w, epsilon_a, delta=0.0, delta_a=0.0,
                 forced_zero=None, reward_estimator="joint", expectation_term=True):
        check_hyperparameters(gamma=gamma, epsilon_w=epsilon_w, epsilon_a=epsilon_a, delta=delta,
                              delta_a=delta_a)
        if reward_estimator not in REWARD_ESTIMATORS:
            raise ValueError(f"reward_estimator={reward_estimator!r} is unknown; known: "
                             f"{', '.join(REWARD_ESTIMATORS)}")
        if target_w.dim != init_w.dim:
            raise ValueError(f"target_w has dimension {target_w.dim}, init_w has {init_w.dim}")
        self.gamma, self.epsilon_w, self.epsilon_a = float(gamma), float(epsilon_w), float(epsilon_a)
        self.delta, self.delta_a = float(delta), float(delta_a)
        self.target_w = target_w
        self.reward_estimator = reward_estimator
        self.expectation_term = bool(expectation_term)
        self.policy_w, self._support = pinned_start(init_w, forced_zero)
        self.policy_a = init_a
        self.iteration = 0
        self._n = None

    @property
    def policy(self):
        """Gaussian: the current ``pi(w)`` (alias of ``policy_w``)."""
        return self.policy_w

    def rows_per_pair(self):
        """int: evaluations per sample pair (1 for ``"joint"``, 3 for ``"mean"``)."""
        return 1 if self.reward_estimator == "joint" else 3

    def ask(self, n, rng):
        """Sample ``n`` pairs ``w_i ~ pi(w)``, ``a_i ~ lambda(a)`` and the rows to evaluate.

        Parameters
        ----------
        n : int, >= 2
        rng : numpy.random.Generator

        Returns
        -------
        w : array, shape (m, dim_w)
        a : array, shape (m, dim_a)
            ``m = n`` for ``"joint"``; ``m = 3 n`` for ``"mean"``, where rows
            ``n:2n`` pair ``w_i`` with the mean of ``lambda`` and rows ``2n:3n``
            pair the mean of ``pi`` with ``a_i``.
        """
        if int(n) < 2:
            raise ValueError(f"n_samples={n!r} must be >= 2")
        n = int(n)
        w = self.policy_w.sample(n, rng)
        a = self.policy_a.sample(n, rng)
        self._n = n
        if self.reward_estimator == "joint":
            return w, a
        mw = np.broadcast_to(self.policy_w.mean, w.shape)
        ma = np.broadcast_to(self.policy_a.mean, a.shape)
        return np.concatenate([w, w, mw]), np.concatenate([a, ma, a])

    def tell(self, w, a, rewards):
        """Update both sub-policies from the rewards of the rows returned by :meth:`ask`.

        Parameters
        ----------
        w : array, shape (m, dim_w)
        a : array, shape (m, dim_a)
        rewards : array, shape (m,)

        Returns
        -------
        info : dict
            ``eta_w``, ``eta_a``, ``dual``, ``dual_status`` (see :meth:`_solve`), ``kl_step_w_sample``, ``kl_step_a_sample``,
            ``kl_step_w``, ``kl_step_a`` (Gaussian KL(new || old)), ``kl_target``
            (KL(pi || pi_d)), ``ess_w``, ``ess_a``, ``update_w``, ``update_a``,
            ``reward_joint_mean``.
        """
        w, a = np.asarray(w, float), np.asarray(a, float)
        r = check_rewards(rewards, w.shape[0])
        n = self._n if self._n is not None else w.shape[0]
        if w.shape[0] != n * self.rows_per_pair() or a.shape[0] != w.shape[0]:
            raise ValueError(f"tell expects the {n * self.rows_per_pair()} rows returned by ask, "
                             f"got w {w.shape[0]} and a {a.shape[0]}")
        if self.reward_estimator == "joint":
            r_joint = r_w = r_a = r
        else:
            r_joint, r_w, r_a = r[:n], r[n:2 * n], r[2 * n:]
        w, a = w[:n], a[:n]
        log_ratio = 0.0
        if self.gamma > 0:
            log_ratio = self.target_w.logpdf(w) - self.policy_w.logpdf(w)
        f_w = r_w + self.gamma * log_ratio  # exponent of phi_w, Algorithm 1
        eta_w, eta_a, g, dual_status = self._solve(f_w, r_a, r_joint)
        p_w = normalised_weights(f_w, self.gamma + eta_w)  # phi_w, Algorithm 1
        p_a = normalised_weights(r_a, eta_a)  # phi_a, Algorithm 1
        old_w, old_a = self.policy_w, self.policy_a
        self.policy_w, status_w = weighted_update(old_w, w, p_w, self.delta, self._support)  # eq. 2.9
        self.policy_a, status_a = weighted_update(old_a, a, p_a, self.delta_a)  # eq. 2.9
        self.iteration += 1
        return {
            "eta_w": eta_w,
            "eta_a": eta_a,
            "dual": g,
            "dual_status": dual_status,
            "kl_step_w_sample": sample_kl(p_w),
            "kl_step_a_sample": sample_kl(p_a),
            "kl_step_w": self.policy_w.kl(old_w),
            "kl_step_a": self.policy_a.kl(old_a),
            "kl_target": self.policy_w.kl(self.target_w),
            "ess_w": effective_sample_size(p_w),
            "ess_a": effective_sample_size(p_a),
            "update_w": status_w,
            "update_a": status_a,
            "reward_joint_mean": float(np.mean(r_joint)),
        }

    def _solve(self, f_w, r_a, r_joint):
        """Minimise the joint dual from the two separate REPS solutions; return (eta_w, eta_a, g, status).

        A sub-policy whose values are all equal (e.g. activations that do not
        change the reward) has uniform weights for every temperature: its eta
        is held at the separate solution and only the other one is optimised.
        ``status`` is ``"separate"`` (no expectation term), ``"joint"`` or
        ``"fallback"`` (the optimiser did not improve on the separate solution).
        """
        eta_w, _ = solve_dual(f_w, self.epsilon_w, self.gamma)
        eta_a, _ = solve_dual(r_a, self.epsilon_a, 0.0)
        args = (f_w, r_a, r_joint, self.epsilon_w, self.epsilon_a, self.gamma, self.expectation_term)
        x0 = np.log([eta_w, eta_a])
        g0 = joint_dual(x0, *args)[0]
        bounds = [log_eta_bounds(f_w), log_eta_bounds(r_a)]
        free = [b is not None for b in bounds]
        if not self.expectation_term or not any(free):
            return eta_w, eta_a, g0, "separate"
        idx = np.flatnonzero(free)

        def objective(x_free):
            x = x0.copy()
            x[idx] = x_free
            g, grad = joint_dual(x, *args)
            return g, grad[idx]

        res = minimize(objective, np.clip(x0[idx], [bounds[i][0] for i in idx], [bounds[i][1] for i in idx]),
                       jac=True, method="L-BFGS-B", bounds=[bounds[i] for i in idx])
        if not (np.all(np.isfinite(res.x)) and np.isfinite(res.fun) and res.fun <= g0):
            return eta_w, eta_a, g0, "fallback"
        x = x0.copy()
        x[idx] = res.x
        return float(np.exp(x[0])), float(np.exp(x[1])), float(res.fun), "joint"
