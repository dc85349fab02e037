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
(``kl_step_sample``, ``kl_step_a_sample`` in ``info``) can exceed epsilon
(about 0.9 for epsilon = 0.25 in the hole-reaching study).  The term comes from
A.37, where the bilinear reward is counted once per sub-policy;
``expectation_term=False`` gives two independent REPS duals that meet both
bounds exactly.  The default follows the thesis.

The activation prior
--------------------
Where switching a basis function to ``pi*`` does not change the reward, ``R(a_i)``
carries no signal about it and its activation drifts; binarised at 0.5 it becomes
noise.  ``gamma_a > 0`` adds ``- gamma_a KL(lambda || lambda_0)`` to the objective
(eq. 2.3), with a prior ``lambda_0`` centred on "off" (the demonstration,
:meth:`mpadapt.combination.ActivationMap.off_policy`), the way ``gamma`` does for
``pi`` (Appendix A.4).  The derivation of A.5 goes through unchanged: the
stationarity condition of the Lagrangian (A.29) for ``lambda`` becomes

    R(a) - gamma_a log(lambda / lambda_0) - gamma_a - eta_2 log(lambda / q_a) - eta_2 - alpha_2 = 0,

so (as A.15 for ``pi``)

    lambda*(a) propto [lambda_0(a)^gamma_a q_a(a)^eta_2 exp(R(a))]^(1 / (gamma_a + eta_2))
              propto q_a(a) [exp(R(a)) lambda_0(a)^gamma_a q_a(a)^-gamma_a]^(1 / (gamma_a + eta_2)).

Putting it back into the Lagrangian, the ``lambda`` part of A.36 is
``-int lambda* R(a) da + gamma_a + eta_2`` (instead of ``... + eta_2``), and with the
normaliser ``gamma_a + eta_2 + alpha_2 = (gamma_a + eta_2) log int q_a [...]^(1 / (gamma_a + eta_2))``
the dual (A.38) becomes

    g = -E[R]_{pi* lambda*} + eta_1 eps_1 + eta_2 eps_2
        + (gamma + eta_1) log int q_w [exp(R(w)) pi_d^gamma q_w^-gamma]^(1 / (gamma + eta_1)) dw
        + (gamma_a + eta_2) log int q_a [exp(R(a)) lambda_0^gamma_a q_a^-gamma_a]^(1 / (gamma_a + eta_2)) da.

The two sub-policies now enter symmetrically: with ``f_a = R(a_i) + gamma_a (log lambda_0(a_i) -
log q_a(a_i))`` the sample-based dual is :func:`joint_dual` with ``f_a`` in place of ``R(a_i)``, its
REPS term is eq. A.24 with ``gamma_a`` for ``gamma``, the importance weights (A.40, A.41) are
``log psi = f_w / (gamma + eta_1) + f_a / (gamma_a + eta_2)``, and the weights of the update are
``phi_a(a_i) = exp(f_a / (gamma_a + eta_2))``.  ``gamma_a = 0`` is the thesis's update.

The joint dual is minimised in normalised units (rewards shifted by their
maximum and divided by their spread, see :meth:`Adapter._solve`), so the update
does not change when a constant is added to the rewards, or when the rewards
and ``gamma`` are scaled by the same ``c > 0`` (the temperatures then scale by
``c``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize

from .dual import (
    dual_moments,
    dual_terms,
    effective_sample_size,
    log_eta_bounds,
    normalised_weights,
    sample_kl,
    solve_dual,
)
from .gaussian import Gaussian
from .methods.protocol import Method
from .reps import (
    AskedNormals,
    check_hyperparameters,
    check_rewards,
    log_density_ratio,
    pinned_start,
    update_with_kl,
)

__all__ = ["Adapter", "joint_dual", "REWARD_ESTIMATORS"]

REWARD_ESTIMATORS = ("joint", "mean")


def joint_dual(y, f_w, f_a, r_joint, epsilon_w, epsilon_a, gamma_w=0.0, gamma_a=0.0, expectation_term=True):
    """The sample-based joint dual (eq. 2.6 with 2.8), its gradient and its Hessian in ``y = (log tau_1, log tau_2)``.

    ``tau_1 = gamma_w + eta_1`` and ``tau_2 = gamma_a + eta_2`` are the temperatures of the two weightings
    ``phi_w = exp(f_w / tau_1)`` and ``phi_a = exp(f_a / tau_2)`` (Algorithm 1; ``gamma_a`` is the weight of
    the activation prior, :class:`Adapter`, 0 in the thesis).  The dual depends on ``eta_k`` only through
    ``tau_k``, and is flat in ``log eta_k`` for ``eta_k << gamma_k``, so ``log tau`` is the coordinate that
    :meth:`Adapter._solve` searches.

    With ``p`` the softmax of ``f_w / tau_1``, ``q`` that of ``f_a / tau_2`` and ``psi`` that of their sum
    (eq. A.41), the dual is ``A(tau_1) + B(tau_2) - E_psi[R]`` with the REPS terms ``A = (tau_1 - gamma_w)
    eps_1 + tau_1 log 1/N sum exp(f_w / tau_1)`` (``A'' = Var_p(f_w) / tau_1^3``, eq. A.24, A.26) and ``B``
    likewise; without the expectation term it is ``A + B``, two independent REPS duals
    (:func:`mpadapt.reps.dual`).  For ``log psi = s + const``, ``dE_psi[R] / dtheta = Cov_psi(R, s_theta)``
    and ``d^2 E_psi[R] / dtheta dphi = Cov_psi(R, s_theta,phi) + E_psi[(R - E R)(s_theta - E s_theta)(s_phi -
    E s_phi)]``, with ``s_tau1 = -f_w / tau_1^2``, ``s_tau1,tau1 = 2 f_w / tau_1^3``, the same for ``tau_2``
    and ``f_a``, and no mixed second derivative.  In log coordinates ``H_y = D H D + diag(D grad)`` with
    ``D = diag(tau_1, tau_2)``.

    Parameters
    ----------
    y : array, shape (2,)
        ``(log tau_1, log tau_2)``.
    f_w : array, shape (n,)
        ``R(w_i) + gamma_w (log pi_d(w_i) - log q_w(w_i))``.
    f_a : array, shape (n,)
        ``R(a_i) + gamma_a (log lambda_0(a_i) - log q_a(a_i))`` (``R(a_i)`` for ``gamma_a = 0``).
    r_joint : array, shape (n,)
        ``R(w_i, a_i)`` for the expectation term.
    epsilon_w, epsilon_a : float
        ``epsilon_1``, ``epsilon_2`` of eq. 2.3.
    gamma_w, gamma_a : float, >= 0
    expectation_term : bool
        Include ``-E[R]_{pi* lambda*}``.

    Returns
    -------
    g : float
    grad : array, shape (2,)
        ``(tau_1 dg/dtau_1, tau_2 dg/dtau_2)``.
    hess : array, shape (2, 2)
        The Hessian in ``y``, exactly symmetric.
    """
    tau1, tau2 = math.exp(y[0]), math.exp(y[1])
    log_n = math.log(f_w.shape[0])
    fs, fa = f_w - f_w.max(), f_a - f_a.max()
    x = np.array([tau1, tau2])
    grad = np.empty(2)
    hess = np.zeros((2, 2))
    g = float(f_w.max()) + float(f_a.max())  # the shifts: tau log mean exp((f - k) / tau) + k
    for k, (vals, tau, gam, eps) in enumerate(((fs, tau1, gamma_w, epsilon_w), (fa, tau2, gamma_a, epsilon_a))):
        value, grad[k], hess[k, k] = dual_terms(tau, tau - gam, dual_moments(vals), log_n, eps)  # eq. A.24, A.26
        g += value  # eq. 2.6, the two REPS terms
    if expectation_term:
        log_psi = fs / tau1 + fa / tau2  # eq. A.41
        psi = np.exp(log_psi - log_psi.max())
        psi /= psi.sum()
        e_r = float(psi @ r_joint)  # eq. 2.8 / A.39
        rc = r_joint - e_r
        s1, s2 = -fs / tau1 ** 2, -fa / tau2 ** 2  # d log psi / dtau_1, / dtau_2 (up to constants)
        s1 -= float(psi @ s1)
        s2 -= float(psi @ s2)
        prc = psi * rc
        de = np.array([float(prc @ s1), float(prc @ s2)])  # Cov_psi(R, s_theta)
        d2e = np.array([[float(prc @ (2.0 * fs / tau1 ** 3)) + float(prc @ (s1 * s1)), float(prc @ (s1 * s2))],
                        [0.0, float(prc @ (2.0 * fa / tau2 ** 3)) + float(prc @ (s2 * s2))]])
        d2e[1, 0] = d2e[0, 1]
        g -= e_r
        grad -= de
        hess -= d2e
    grad_y = x * grad
    hess_y = x[:, None] * hess * x[None, :] + np.diag(grad_y)
    hess_y[1, 0] = hess_y[0, 1]  # exactly symmetric
    return float(g), grad_y, hess_y


class Adapter(Method):
    """Algorithm 1: optimise ``pi(w)`` (KL-penalised to ``pi_d``) and ``lambda(a)`` jointly (``algorithm=adapter``).

    Parameters
    ----------
    init_w : Gaussian
        Initial ``pi(w)`` (e.g. the demonstration prior with a widened covariance).
    init_a : Gaussian
        Initial ``lambda(a)``.
    target_w : Gaussian
        ``pi_d``.
    gamma : float in [0, 1e100] (:data:`mpadapt.reps.GAMMA_MAX`)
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
    gamma_a : float in [0, 1e100]
        Weight of ``KL(lambda || lambda_0)`` in the objective: a prior on the activations, 0 in the thesis
        (module docstring, "The activation prior").
    prior_a : Gaussian, optional
        ``lambda_0``, of dimension ``dim_a``; needed for ``gamma_a > 0`` (the runner passes the task's
        :meth:`mpadapt.tasks.Task.activation_prior`, centred on "off").

    Raises
    ------
    ValueError
        For a value out of range, naming the config key, the value and what is allowed:
        ``gamma``, ``epsilon_w``, ``epsilon_a``, ``delta`` (top-level keys) and
        ``algorithm.delta_a``, ``algorithm.reward_estimator``, ``algorithm.expectation_term``,
        ``algorithm.gamma_a`` (e.g. ``algorithm.reward_estimator='best' is unknown; known: joint, mean``).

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

    #: keys added after runs were stored, at the value that reproduces the update from before them: left out of
    #: a run's identity at that value (:func:`mpadapt.experiment.neutral_defaults`)
    identity_defaults = {"gamma_a": 0.0}

    def __init__(self, init_w: Gaussian, init_a: Gaussian, target_w: Gaussian, gamma: float, epsilon_w: float,
                 epsilon_a: float, delta: float = 0.0, delta_a: float = 0.0, forced_zero: ArrayLike | None = None,
                 reward_estimator: str = "joint", expectation_term: bool = True, gamma_a: float = 0.0,
                 prior_a: Gaussian | None = None) -> None:
        check_hyperparameters(gamma=gamma, epsilon_w=epsilon_w, epsilon_a=epsilon_a, delta=delta,
                              **{"algorithm.delta_a": delta_a, "algorithm.gamma_a": gamma_a})
        if gamma_a > 0 and prior_a is None:
            raise ValueError(f"algorithm.gamma_a={gamma_a!r} > 0 needs an activation prior lambda_0 (prior_a); "
                             "allowed: gamma_a=0, or a task with activations")
        if prior_a is not None and prior_a.dim != init_a.dim:
            raise ValueError(f"prior_a has dimension {prior_a.dim}, init_a has {init_a.dim}")
        if not isinstance(reward_estimator, str) or reward_estimator not in REWARD_ESTIMATORS:
            raise ValueError(f"algorithm.reward_estimator={reward_estimator!r} is unknown; known: "
                             f"{', '.join(REWARD_ESTIMATORS)}")
        if not isinstance(expectation_term, (bool, np.bool_)):
            raise ValueError(f"algorithm.expectation_term={expectation_term!r} is not allowed; "
                             "allowed: true or false")
        if target_w.dim != init_w.dim:
            raise ValueError(f"target_w has dimension {target_w.dim}, init_w has {init_w.dim}")
        self.gamma, self.epsilon_w, self.epsilon_a = float(gamma), float(epsilon_w), float(epsilon_a)
        self.gamma_a, self.prior_a = float(gamma_a), prior_a
        self.delta, self.delta_a = float(delta), float(delta_a)
        self.target_w = target_w
        self.reward_estimator = reward_estimator
        self.expectation_term = bool(expectation_term)
        self.policy_w, self._support = pinned_start(init_w, forced_zero)
        self.policy_a = init_a
        self.iteration = 0
        self._n = None
        self._asked_w, self._asked_a = AskedNormals(), AskedNormals()

    @classmethod
    def from_task(cls, task, gamma: float, epsilon_w: float, epsilon_a: float, delta: float, delta_a: float = 0.0,
                  reward_estimator: str = "joint", expectation_term: bool = True, gamma_a: float = 0.0) -> Adapter:
        """``algorithm=adapter`` on ``task``: its initial ``pi(w)`` and ``lambda(a)``, ``pi_d`` as the target.

        Reads the top-level keys ``gamma``, ``epsilon_w``, ``epsilon_a`` and ``delta``; ``delta_a``,
        ``reward_estimator``, ``expectation_term`` and ``gamma_a`` are its ``algorithm.*`` keys (defaults as the
        constructor's).  The activation prior ``lambda_0`` is the task's :meth:`~mpadapt.tasks.Task.activation_prior`.

        Raises
        ------
        ValueError
            If the task has no activations.
        """
        if task.activation is None:
            raise ValueError(f"algorithm=adapter needs activations and task={task.name!r} has none; "
                             "allowed: algorithm=reps, or enable the task's activations")
        return cls(task.init_policy_w(), task.init_policy_a(), task.demo_policy, gamma, epsilon_w, epsilon_a,
                   delta=delta, forced_zero=task.forced_zero, delta_a=delta_a, reward_estimator=reward_estimator,
                   expectation_term=expectation_term, gamma_a=gamma_a, prior_a=_activation_prior(task))

    @property
    def policy(self) -> Gaussian:
        """Gaussian: the current ``pi(w)`` (alias of ``policy_w``)."""
        return self.policy_w

    def rows_per_pair(self) -> int:
        """int: evaluations per sample pair (1 for ``"joint"``, 3 for ``"mean"``)."""
        return 1 if self.reward_estimator == "joint" else 3

    def ask(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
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
        w, z_w = self.policy_w.sample_normals(n, rng)
        a, z_a = self.policy_a.sample_normals(n, rng)
        self._n = n
        # tell reuses the normals (log q, O(n d) KL steps) if the samples come back unchanged
        self._asked_w.remember(z_w, self.policy_w, w)
        self._asked_a.remember(z_a, self.policy_a, a)
        if self.reward_estimator == "joint":
            return w, a
        mw = np.broadcast_to(self.policy_w.mean, w.shape)
        ma = np.broadcast_to(self.policy_a.mean, a.shape)
        return np.concatenate([w, w, mw]), np.concatenate([a, ma, a])

    def tell(self, w: ArrayLike, a: ArrayLike, rewards: ArrayLike) -> dict[str, Any]:
        """Update both sub-policies from the rewards of the rows returned by :meth:`ask`.

        Parameters
        ----------
        w : array, shape (m, dim_w)
        a : array, shape (m, dim_a)
        rewards : array, shape (m,)

        Returns
        -------
        info : dict
            :data:`mpadapt.reps.INFO_KEYS` (of pi(w), as :meth:`mpadapt.reps.REPS.tell`) and
            :data:`mpadapt.reps.ADAPTER_INFO_KEYS` (of lambda(a) and the joint dual, see
            :meth:`_solve`); the schema is documented in :mod:`mpadapt.reps`.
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
        (z_w, zz_w), (z_a, zz_a) = self._asked_w.take(w, self.policy_w), self._asked_a.take(a, self.policy_a)
        log_ratio = 0.0
        if self.gamma > 0:
            log_ratio = log_density_ratio(self.target_w, self.policy_w, w, zz_w)
        f_w = r_w + self.gamma * log_ratio  # exponent of phi_w, Algorithm 1
        f_a = r_a
        if self.gamma_a > 0:  # the activation prior: the exponent of phi_a gets its own log ratio (docstring)
            f_a = r_a + self.gamma_a * log_density_ratio(self.prior_a, self.policy_a, a, zz_a)
        eta_w, eta_a, g, dual_status = self._solve(f_w, f_a, r_joint)
        p_w = normalised_weights(f_w, self.gamma + eta_w)  # phi_w, Algorithm 1
        p_a = normalised_weights(f_a, self.gamma_a + eta_a)  # phi_a, Algorithm 1 (and its prior)
        self.policy_w, status_w, kl_step = update_with_kl(self.policy_w, w, p_w, self.delta, self._support, z_w,
                                                          zz_w)  # eq. 2.9, eq. A.5
        self.policy_a, status_a, kl_step_a = update_with_kl(self.policy_a, a, p_a, self.delta_a, None, z_a, zz_a)
        self.iteration += 1
        return {
            "eta_w": eta_w,
            "eta_a": eta_a,
            "kl_step": kl_step,
            "kl_step_sample": sample_kl(p_w),
            "kl_target": self.policy_w.kl(self.target_w),
            "ess": effective_sample_size(p_w),
            "update": status_w,
            "kl_step_a": kl_step_a,
            "kl_step_a_sample": sample_kl(p_a),
            "ess_a": effective_sample_size(p_a),
            "update_a": status_a,
            "dual": g,
            "dual_status": dual_status,
            "reward_joint_mean": float(np.mean(r_joint)),
        }

    def _solve(self, f_w, f_a, r_joint):
        """Minimise the joint dual from the two separate REPS solutions; return (eta_w, eta_a, g, status).

        A sub-policy whose values are all equal (e.g. activations that do not
        change the reward) has uniform weights for every temperature: its eta
        is held at the separate solution and only the other one is optimised.

        The dual is minimised in normalised units, so that no tolerance of the
        solver depends on the units of the rewards: each input is shifted by
        its maximum ``k`` and all of them, and ``gamma`` and ``gamma_a``, are divided by one
        common scale ``s``, the largest spread of ``f_w``, ``f_a`` and
        ``r_joint`` (1 if all are constant).  The dual is shift-equivariant in
        each input separately (the weights are softmaxes; ``E[R]`` moves by
        ``k_joint``) and positively homogeneous of degree one in ``(eta, f_w,
        f_a, r_joint, gamma, gamma_a)``, so with hats for normalised quantities

            g(eta) = s g^(eta / s) + k_w + k_a - k_joint    (``- k_joint`` only with the expectation term)

        and the minimiser is ``eta = s eta^``, the same as without the
        normalisation.  Scaling the rewards and both gammas by ``c > 0`` scales
        ``s`` by ``c`` and leaves ``eta^`` unchanged; adding a constant to the
        rewards changes only the ``k``.

        Both temperatures are searched as ``y_k = log(gamma_k + eta_k)``
        (:func:`joint_dual`), since the dual depends on ``eta_k`` only through
        ``tau_k = gamma_k + eta_k`` and is flat in ``log eta_k`` for ``eta_k <<
        gamma_k``.  The search starts at the separate solutions with Newton
        steps on the analytic Hessian (:func:`_projected_newton`; about 5
        evaluations).  Where the Hessian is not positive definite (the
        expectation term can make the dual non-convex), L-BFGS-B takes over
        and its result is polished by Newton steps with difference Hessians
        (:func:`_newton_polish`), so that it does not depend on where the
        solver stopped; both paths reach the same stationary point to about 1e-9.

        Parameters
        ----------
        f_w : array, shape (n,)
            ``R(w_i) + gamma (log pi_d(w_i) - log q_w(w_i))``.
        f_a : array, shape (n,)
            ``R(a_i) + gamma_a (log lambda_0(a_i) - log q_a(a_i))``.
        r_joint : array, shape (n,)
            ``R(w_i, a_i)``.

        Returns
        -------
        eta_w, eta_a : float
            ``eta_1``, ``eta_2``, in the units of the rewards.
        g : float
            The joint dual (eq. 2.6) at ``(eta_w, eta_a)``, in the units of the rewards.
        status : str
            ``"separate"`` (no expectation term, or both sub-policies' values
            constant), ``"joint"`` or ``"fallback"`` (the optimiser did not
            improve on the separate solution).
        """
        s = _reward_scale(f_w, f_a, r_joint)
        k_w, k_a, k_joint = float(np.max(f_w)), float(np.max(f_a)), float(np.max(r_joint))
        f_n, f_a_n, r_joint_n = (f_w - k_w) / s, (f_a - k_a) / s, (r_joint - k_joint) / s  # all in [-1, 0]
        gam = np.array([self.gamma, self.gamma_a]) / s
        offset = k_w + k_a - (k_joint if self.expectation_term else 0.0)  # g = s g^ + offset

        eta0 = np.array([solve_dual(f_n, self.epsilon_w, gam[0])[0],  # eq. A.25 for pi alone
                         solve_dual(f_a_n, self.epsilon_a, gam[1])[0]])  # eq. A.25 for lambda alone

        def dual_at(y):  # eq. 2.6 with 2.8: value, gradient and Hessian in y = log(gamma + eta)
            return joint_dual(y, f_n, f_a_n, r_joint_n, self.epsilon_w, self.epsilon_a, gam[0], gam[1],
                              self.expectation_term)

        y0 = np.log(gam + eta0)
        g0 = dual_at(y0)[0]
        bounds = [log_eta_bounds(f_n), log_eta_bounds(f_a_n)]
        idx = [i for i, b in enumerate(bounds) if b is not None]
        if not self.expectation_term or not idx:
            return s * eta0[0], s * eta0[1], s * g0 + offset, "separate"
        lo = np.array([np.log(gam[i] + np.exp(bounds[i][0])) for i in idx])  # the eta bounds as tau bounds
        hi = np.array([np.log(gam[i] + np.exp(bounds[i][1])) for i in idx])

        def full(y):
            y_all = y0.copy()
            y_all[idx] = y
            return y_all

        def newton_terms(y):  # the dual, gradient and Hessian in the searched coordinates
            g, grad, hess = dual_at(full(y))
            return g, grad[idx], hess[np.ix_(idx, idx)]

        def objective(y):
            g, grad, _ = dual_at(full(y))
            return g, grad[idx]

        start = np.clip(y0[idx], lo, hi)
        y = _projected_newton(newton_terms, start, lo, hi)
        if y is None:  # not converged: quasi-Newton, then Newton steps with difference Hessians
            res = minimize(objective, start, jac=True, method="L-BFGS-B", bounds=np.stack([lo, hi], 1),
                           options={"ftol": 1e-12, "gtol": 1e-9})  # g^ is O(1): tolerances in normalised units
            y = _newton_polish(objective, res.x, lo, hi) if np.all(np.isfinite(res.x)) else None
        g = np.nan
        eta = eta0.copy()
        if y is not None:
            g = objective(y)[0]
            for j, i in enumerate(idx):  # eta = tau - gamma; on its lower bound exactly exp(lower bound)
                eta[i] = np.exp(bounds[i][0]) if y[j] <= lo[j] else max(np.exp(y[j]) - gam[i], np.exp(bounds[i][0]))
        if not (np.isfinite(g) and g <= g0):
            return s * eta0[0], s * eta0[1], s * g0 + offset, "fallback"
        return s * float(eta[0]), s * float(eta[1]), s * float(g) + offset, "joint"


def _activation_prior(task):
    """The task's ``lambda_0`` for ``gamma_a`` (None without :meth:`~mpadapt.tasks.Task.activation_prior`)."""
    prior = getattr(task, "activation_prior", None)
    return prior() if callable(prior) else None


def _reward_scale(f_w, f_a, r_joint):
    """The common unit ``s > 0`` of the joint dual's inputs: their largest spread, 1 if all are constant.

    Parameters
    ----------
    f_w, f_a, r_joint : array, shape (n,)
        The values of the weights' and the activations' samples and the joint reward, as ``_solve`` passes them.

    Returns
    -------
    s : float
        ``max(ptp(f_w), ptp(f_a), ptp(r_joint))``, or 1.0 if that is 0.

    Raises
    ------
    ValueError
        If an input has non-finite entries.
    """
    s = max(float(np.ptp(f_w)), float(np.ptp(f_a)), float(np.ptp(r_joint)))
    if not np.isfinite(s):
        raise ValueError("rewards (and log densities) must be finite")
    return s if s > 0.0 else 1.0


def _projected_newton(terms, y, lo, hi, max_iter=50):
    """Minimise a smooth function on a box by Newton steps with a backtracking line search; None if it fails.

    Coordinates at a bound whose gradient points out of the box are held; on the others the step solves
    with the Hessian, the step is halved until the objective falls by a tenth of a per cent of what the
    gradient predicts (or stays within rounding), and the result is clipped to the box.  Converged when a
    full Newton step is below ``1e-10 (1 + max|y|)``: the error after it is of the order of its square.
    Where the Hessian is not positive definite (the joint dual need not be convex, and may have several
    local minima) it gives up, and the caller's quasi-Newton search (L-BFGS-B) decides.

    Parameters
    ----------
    terms : callable
        ``y -> (g, grad, hess)``, shapes (), (k,), (k, k).
    y : array, shape (k,)
        Start, inside ``[lo, hi]``.
    lo, hi : array, shape (k,)
    max_iter : int

    Returns
    -------
    y : array, shape (k,) or None
    """
    y = np.array(y, dtype=float)
    g, grad, hess = terms(y)
    for _ in range(max_iter):
        if not (np.isfinite(g) and np.all(np.isfinite(grad)) and np.all(np.isfinite(hess))):
            return None
        free = ~(((y <= lo) & (grad > 0.0)) | ((y >= hi) & (grad < 0.0)))
        if not np.any(free):
            return y  # a corner of the box satisfies the optimality conditions
        step = np.zeros_like(y)
        lam, vec = np.linalg.eigh(hess[np.ix_(free, free)])  # at most 2 x 2
        if not lam[0] > 0.0:
            return None  # not convex here: several local minima are possible; the caller's search decides
        step[free] = -vec @ ((vec.T @ grad[free]) / lam)
        if float(np.max(np.abs(step))) <= 1e-10 * (1.0 + float(np.max(np.abs(y)))):
            return np.clip(y + step, lo, hi)
        t = 1.0
        while True:
            y_new = np.clip(y + t * step, lo, hi)
            g_new, grad_new, hess_new = terms(y_new)
            drop = float(grad @ (y_new - y))  # predicted change (negative)
            rounding = 8 * np.finfo(float).eps * max(1.0, abs(g))
            if g_new <= g + 1e-3 * drop or (np.isfinite(g_new) and g_new - g <= rounding):
                break
            t *= 0.5
            if t < 1e-12:
                return None
        if np.array_equal(y_new, y):
            return y
        y, g, grad, hess = y_new, g_new, grad_new, hess_new
    return None


def _newton_polish(objective, y, lo, hi, max_steps=10):
    """Newton steps to the stationary point of a smooth objective from a minimiser found to a tolerance.

    L-BFGS-B stops on tolerances, so the point where it stops depends on its
    path.  Newton steps on the coordinates that are not within a difference
    step of a bound (Hessian from central differences of the gradient) move
    them to the stationary point to rounding precision, so that the result
    does not depend on the path.  A step is taken only while the Hessian is
    positive definite, the gradient shrinks and the objective does not rise
    beyond rounding.

    Parameters
    ----------
    objective : callable
        ``y -> (g, grad)`` with ``grad`` of shape (k,).
    y : array, shape (k,)
    lo, hi : array, shape (k,)
        Bounds of ``y``.
    max_steps : int

    Returns
    -------
    y : array, shape (k,)
    """
    y = np.array(y, dtype=float)
    g, grad = objective(y)
    for _ in range(max_steps):
        h = 1e-5 * np.maximum(1.0, np.abs(y))
        inner = np.flatnonzero((y - h > lo) & (y + h < hi))
        if inner.size == 0 or not np.all(np.isfinite(grad)):
            break
        hess = np.empty((y.size, y.size))
        for j in range(y.size):
            e = np.zeros(y.size)
            e[j] = h[j]
            hess[:, j] = (objective(y + e)[1] - objective(y - e)[1]) / (2.0 * h[j])
        hess = 0.5 * (hess + hess.T)[np.ix_(inner, inner)]
        if not (np.all(np.isfinite(hess)) and np.all(np.linalg.eigvalsh(hess) > 0.0)):
            break
        y_new = y.copy()
        y_new[inner] = np.clip(y[inner] - np.linalg.solve(hess, grad[inner]), lo[inner], hi[inner])
        g_new, grad_new = objective(y_new)
        if not (np.linalg.norm(grad_new[inner]) < np.linalg.norm(grad[inner])
                and g_new <= g + 4 * np.finfo(float).eps * max(1.0, abs(g))):
            break
        converged = np.all(np.abs(y_new - y) <= 4 * np.finfo(float).eps * np.maximum(1.0, np.abs(y)))
        y, g, grad = y_new, g_new, grad_new
        if converged:
            break
    return y
