"""Relative Entropy Policy Search with a KL penalty to a target distribution (Appendix A.4).

The problem (eq. A.12) is ``max_pi E_pi[R] - gamma KL(pi || pi_d)`` subject to
``KL(pi || q) <= epsilon``.  Its solution re-weights the samples of the old
policy ``q`` with (eq. A.17, Algorithm 1)

    phi_i = [exp(R_i) pi_d(w_i)^gamma q(w_i)^-gamma]^(1 / (gamma + eta)),

where ``eta`` minimises the sample-based dual (eq. A.24)

    g(eta) = eta epsilon + (gamma + eta) log( 1/N sum_i exp(f_i / (gamma + eta)) ),
    f_i = R_i + gamma (log pi_d(w_i) - log q(w_i)).

``gamma = 0`` is plain REPS.  Everything here works on ``f`` in log space
(log-sum-exp and exp-normalise, the thesis's footnotes), so rewards of any scale
are fine and the weights do not change when a constant is added to the rewards.

The ``info`` schema
-------------------
:meth:`REPS.tell` and :meth:`mpadapt.adapter.Adapter.tell` return the keys of the
method protocol (:data:`INFO_KEYS`, documented in :mod:`mpadapt.methods.protocol`; ``eta_a``
is NaN for REPS).  REPS adds ``active`` (bool, the KL constraint is active).  The Adapter
adds ``kl_step_a``, ``kl_step_a_sample``, ``ess_a`` and ``update_a`` (the same for
lambda(a)), ``dual`` and ``dual_status`` (the joint dual at ``(eta_w, eta_a)`` and how it
was solved, :meth:`mpadapt.adapter.Adapter._solve`) and ``reward_joint_mean`` (mean of the
rewards ``R(w_i, a_i)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import blas

from .dual import (  # noqa: F401 -- the dual solver's names, also importable from here as they always were
    LOG_ETA_SPAN,
    UNIFORM_ETA,
    dual,
    effective_sample_size,
    log_eta_bounds,
    normalised_weights,
    sample_kl,
    solve_dual,
)
from .gaussian import (
    Gaussian,
    factor_or_repair,
    pin_dimensions,
    repair_covariance,
    squared_norms,
    unbiased_normaliser,
    weighted_moments,
)
from .methods.protocol import INFO_KEYS, Method

__all__ = [
    "REPS", "INFO_KEYS", "REPS_INFO_KEYS", "ADAPTER_INFO_KEYS",
    "dual", "solve_dual", "normalised_weights", "sample_kl", "effective_sample_size",
    "weighted_update", "check_hyperparameters", "check_rewards", "forced_support", "log_eta_bounds", "pinned_start",
]

#: Keys only :meth:`REPS.tell` returns.
REPS_INFO_KEYS = ("active",)
#: Keys only :meth:`mpadapt.adapter.Adapter.tell` returns.
ADAPTER_INFO_KEYS = ("kl_step_a", "kl_step_a_sample", "ess_a", "update_a", "dual", "dual_status",
                     "reward_joint_mean")

def weighted_update(old, samples, p, delta=0.0, support=None):
    """Reward-weighted maximum-likelihood update with covariance limiter and repair.

    (:func:`_weighted_update` also returns the jitter that was added.)

    Parameters
    ----------
    old : Gaussian
        The sampling policy ``q``.
    samples : array, shape (n, d)
    p : array, shape (n,)
        Normalised weights.
    delta : float in [0, 1)
        ``Sigma_new = delta Sigma_old + (1 - delta) Sigma_fit`` (chapter 4.1).
    support : array of bool, shape (d,), optional
        Dimensions that are not pinned.

    Returns
    -------
    new : Gaussian
        The updated policy, or ``old`` if the step had to be refused.
    status : str
        ``"ok"``, ``"symmetrised"``, ``"jitter"`` (the covariance was repaired) or
        ``"refused"`` (non-finite or irreparable; the old policy is kept).
    """
    return _weighted_update(old, samples, p, delta, support)[:2]


def _weighted_update(old, samples, p, delta=0.0, support=None):
    """:func:`weighted_update`, returning ``(new, status, jitter)``."""
    mean, cov = weighted_moments(samples, p, support=support)  # eq. 2.9
    if delta:
        cov = delta * old.cov + (1.0 - delta) * cov  # covariance limiter, chapter 4.1
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
        return old, "refused", 0.0
    if support is None:  # weighted_moments is exactly symmetric (syrk), and so is the limiter's mix
        # fast path: one Cholesky and its condition estimate show that no repair is needed, else a
        # bounded jitter without eigendecomposition (factor_or_repair); the factor is kept in the new Gaussian
        try:  # after a repair the next covariance is likely to need one: try it first (same result)
            cov, chol, repair = factor_or_repair(cov, suspect=old.jitter > 0.0)
        except (np.linalg.LinAlgError, ValueError):
            return old, "refused", 0.0
        new = Gaussian.from_factor(mean, cov, chol, repair.jitter)
        return new, ("ok" if repair.action == "none" else repair.action), repair.jitter
    try:
        cov, repair = repair_covariance(cov, support=support)
        new = Gaussian(mean, cov)
    except (np.linalg.LinAlgError, ValueError):
        return old, "refused", 0.0
    return new, ("ok" if repair.action == "none" else repair.action), repair.jitter


def _kl_step_from_normals(new, old, z, zz, p, delta, jitter, min_ess=1.0 + 1e-9):
    """``KL(new || old)`` (eq. A.5) of a weighted update from the normals ``z`` that drew its samples, O(n d).

    With ``x_i = mu_old + L_old z_i`` and ``c = L_old^-1 (mu_new - mu_old)``, ``L_old^-1 (x_i - mu_new) =
    z_i - c``, so for ``Sigma_new = delta Sigma_old + (1 - delta) Sigma_fit + jitter I`` (eq. 2.9 and the
    limiter) ``tr(Sigma_old^-1 Sigma_new) = delta d + (1 - delta) sum_i p_i ||z_i - c||^2 / Z + jitter
    tr(Sigma_old^-1)`` and the mean term is ``||c||^2``: no d x d solve (only ``tr(Sigma_old^-1)`` after a
    jitter, :meth:`Gaussian.inverse_trace`).  ``sum_i p_i ||z_i - c||^2 = p . zz - 2 c . (p z) + ||c||^2``
    with the squared norms ``zz_i = ||z_i||^2``: one pass over ``z``.  Full-support Gaussians only.
    """
    d = old.dim
    c = blas.dtrsv(old.chol, new.mean - old.mean, lower=1)  # L_old^-1 (mu_new - mu_old)
    q = p / np.sum(p)
    zn = unbiased_normaliser(q, min_ess)  # Z of eq. 2.9, as weighted_moments
    cc = float(c @ c)
    spread = float(q @ zz) - 2.0 * float(c @ (q @ z)) + cc  # sum_i q_i ||z_i - c||^2
    tr = (1.0 - delta) * spread / zn + delta * d
    if jitter:
        tr += jitter * old.inverse_trace()  # tr(Sigma_old^-1) = ||L_old^-1||_F^2
    return 0.5 * (old.logdet - new.logdet + tr + cc - d)


class AskedNormals:
    """The standard normals behind the samples of an optimiser's last ``ask``, for ``tell``'s O(n d) shortcuts.

    For ``x = mu + L z`` (:meth:`Gaussian.sample_normals`), ``log q(x)`` and the Gaussian KL of the
    weighted update (:func:`_kl_step_from_normals`) follow from ``z`` without triangular solves.  They are
    used only if the samples come back unchanged, checked exactly against a copy taken at ``ask``
    (O(n d); the caller may edit the returned array in place), and drawn from the current policy.
    """

    __slots__ = ("_z", "_policy", "_pristine")

    def __init__(self) -> None:
        self.forget()

    def remember(self, z, policy, samples):
        """Keep the normals ``z`` (n, k) of ``samples`` (n, d), drawn from ``policy``; never for a pinned policy
        (:func:`_kl_step_from_normals` is for full-support Gaussians)."""
        if np.all(policy.support):
            self._z, self._policy, self._pristine = z, policy, samples.copy()
        else:
            self.forget()

    def forget(self):
        self._z = self._policy = self._pristine = None

    def of(self, samples, policy):
        """The normals of ``samples`` if they are the unchanged samples of ``policy`` remembered last, else None."""
        if self._z is None or self._policy is not policy:
            return None
        return self._z if np.array_equal(samples, self._pristine) else None

    def take(self, samples, policy):
        """``(z, ||z_i||^2)`` of :meth:`of` (or ``(None, None)``), and forget them: what ``tell`` uses."""
        z = self.of(samples, policy)
        self.forget()
        return (None, None) if z is None else (z, squared_norms(z))


def log_density_ratio(target, policy, samples, zz=None):
    """``log target(x) - log policy(x)`` per sample; ``zz``: squared norms of the normals that drew ``samples``
    from ``policy`` (then ``log policy(x) = -(||z||^2 + log det Sigma + d log 2 pi) / 2``, no solve)."""
    if zz is None:
        log_q = policy.logpdf(samples)
    else:
        log_q = -0.5 * (zz + (policy.logdet + samples.shape[1] * np.log(2.0 * np.pi)))
    return target.logpdf(samples) - log_q


def update_with_kl(old, samples, p, delta=0.0, support=None, z=None, zz=None):
    """:func:`weighted_update` and its Gaussian ``KL(new || old)`` (eq. A.5): ``(new, status, kl_step)``.

    With the normals ``z`` of the samples and their squared norms ``zz`` (:meth:`AskedNormals.take`) the
    KL is O(n d) (:func:`_kl_step_from_normals`); otherwise :meth:`Gaussian.kl`.
    """
    new, status, jitter = _weighted_update(old, samples, p, delta, support)
    if z is not None and status in ("ok", "jitter"):
        return new, status, _kl_step_from_normals(new, old, z, zz, p, delta, jitter)  # eq. A.5, O(n d)
    return new, status, new.kl(old)  # eq. A.5


#: the largest gamma: ``gamma * log(pi_d(w) / q(w))`` (log ratios of up to about 1e200) stays finite in float64,
#: and so do the squares and cubes of the temperature ``gamma + eta`` in the duals' derivatives
GAMMA_MAX = 1e100


def check_hyperparameters(**values):
    """Validate optimiser hyper-parameters by name; raise ValueError naming key, value and range.

    Known keys: ``epsilon*`` (> 0), ``gamma*`` (in [0, :data:`GAMMA_MAX`]), ``delta*`` (in [0, 1)); a key may carry the
    prefix of its config group (``algorithm.delta_a``), which is kept in the message.
    """
    for key, value in values.items():
        if value is None:
            continue
        name = key.rsplit(".", 1)[-1]
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{key}={value!r} is not a number") from None
        if not np.isfinite(v):
            raise ValueError(f"{key}={value!r} must be finite")
        if name.startswith("epsilon") and not v > 0:
            raise ValueError(f"{key}={value!r} must be > 0")
        if name.startswith("gamma") and not 0 <= v <= GAMMA_MAX:
            raise ValueError(f"{key}={value!r} must lie in [0, {GAMMA_MAX:g}]")
        if name.startswith("delta") and not 0 <= v < 1:
            raise ValueError(f"{key}={value!r} must lie in [0, 1)")


def pinned_start(init, forced_zero):
    """The initial policy with forced-zero dimensions pinned, and the support mask (None: all free)."""
    support = forced_support(init.dim, forced_zero)
    return (init if support is None else pin_dimensions(init, ~support)), support


def forced_support(dim, forced_zero):
    """Support mask (True = free) from a forced-zero mask of shape (dim,); None stays None."""
    if forced_zero is None:
        return None
    mask = np.asarray(forced_zero, dtype=bool)
    if mask.shape != (dim,):
        raise ValueError(f"forced_zero must have shape ({dim},), got {mask.shape}")
    return ~mask


# -------------------------------------------------------------------- REPS
class REPS(Method):
    """Episodic REPS with an optional KL penalty to a target (Appendix A.4), ask/tell (``algorithm=reps``).

    Parameters
    ----------
    init : Gaussian
        Initial policy ``pi(w)``.
    epsilon : float, > 0
        Bound on ``KL(pi_new || q)`` per step.
    target : Gaussian, optional
        ``pi_d``; required when ``gamma > 0``; used for ``kl_target`` in ``info``.
    gamma : float in [0, 1e100] (:data:`GAMMA_MAX`)
        Weight of ``KL(pi || pi_d)`` in the objective; 0 is plain REPS.
    delta : float in [0, 1)
        Covariance limiter ``Sigma_new = delta Sigma_old + (1 - delta) Sigma_fit``.
    forced_zero : array of bool, shape (d,), optional
        Dimensions that are always zero, in samples and in the policy (a broken joint).

    Examples
    --------
    >>> import numpy as np
    >>> from mpadapt import Gaussian, REPS
    >>> opt = REPS(Gaussian(np.zeros(2), np.eye(2)), epsilon=0.5)
    >>> rng = np.random.default_rng(0)
    >>> for _ in range(30):
    ...     x = opt.ask(100, rng)
    ...     info = opt.tell(x, -np.sum((x - 1.0) ** 2, axis=1))
    >>> bool(np.allclose(opt.policy.mean, 1.0, atol=0.2))
    True
    """

    def __init__(self, init: Gaussian, epsilon: float, target: Gaussian | None = None, gamma: float = 0.0,
                 delta: float = 0.0, forced_zero: ArrayLike | None = None) -> None:
        check_hyperparameters(epsilon=epsilon, gamma=gamma, delta=delta)
        if gamma > 0 and target is None:
            raise ValueError(f"gamma={gamma!r} > 0 needs a target distribution")
        if target is not None and target.dim != init.dim:
            raise ValueError(f"target has dimension {target.dim}, init has {init.dim}")
        self.epsilon, self.gamma, self.delta = float(epsilon), float(gamma), float(delta)
        self.target = target
        self.policy, self._support = pinned_start(init, forced_zero)
        self._asked = AskedNormals()
        self._eta = None  # the last eta: where the next dual search starts
        self.iteration = 0

    @classmethod
    def from_task(cls, task, gamma: float, epsilon_w: float, delta: float) -> REPS:
        """``algorithm=reps`` on ``task``: from its initial policy, KL-penalised towards its ``pi_d``.

        Reads the top-level keys ``gamma``, ``epsilon_w`` and ``delta`` (not ``epsilon_a``: one policy);
        no ``algorithm.*`` keys.
        """
        return cls(task.init_policy_w(), epsilon_w, target=task.demo_policy, gamma=gamma, delta=delta,
                   forced_zero=task.forced_zero)

    def ask(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` samples of the current policy.

        Parameters
        ----------
        n : int, >= 2
        rng : numpy.random.Generator

        Returns
        -------
        samples : array, shape (n, d)
        """
        if int(n) < 2:
            raise ValueError(f"n_samples={n!r} must be >= 2")
        x, z = self.policy.sample_normals(int(n), rng)
        self._asked.remember(z, self.policy, x)  # tell reuses the normals (O(n d) KL, log q)
        return x

    def log_ratio(self, samples: np.ndarray, z: np.ndarray | None = None) -> np.ndarray:
        """``log pi_d(w) - log q(w)`` per sample (0 without target or gamma); ``z``: the normals of ``samples``."""
        return self._log_ratio(samples, None if z is None else squared_norms(z))

    def _log_ratio(self, samples, zz):
        """:meth:`log_ratio` from the squared norms ``zz`` of the normals of ``samples`` (or None)."""
        if self.gamma == 0.0:
            return np.zeros(samples.shape[0])
        return log_density_ratio(self.target, self.policy, samples, zz)

    def tell(self, samples: ArrayLike, rewards: ArrayLike) -> dict[str, Any]:
        """Update the policy from evaluated samples of the current policy.

        Parameters
        ----------
        samples : array, shape (n, d)
        rewards : array, shape (n,)
            Maximised.

        Returns
        -------
        info : dict
            :data:`INFO_KEYS` (``eta_a`` is NaN) and ``active``; see the module docstring.
        """
        samples = np.asarray(samples, dtype=float)
        rewards = check_rewards(rewards, samples.shape[0])
        z, zz = self._asked.take(samples, self.policy)  # the normals of ask, for log q and the KL step
        f = rewards + self.gamma * self._log_ratio(samples, zz)  # eq. A.24, numerator of s_i
        eta, active = solve_dual(f, self.epsilon, self.gamma, eta0=self._eta)
        self._eta = eta
        p = normalised_weights(f, self.gamma + eta)  # phi_i, Algorithm 1 / eq. A.17
        self.policy, status, kl_step = update_with_kl(self.policy, samples, p, self.delta, self._support, z, zz)
        self.iteration += 1
        return {
            "eta_w": eta,
            "eta_a": float("nan"),
            "kl_step": kl_step,
            "kl_step_sample": sample_kl(p),
            "kl_target": self.policy.kl(self.target) if self.target is not None else float("nan"),
            "ess": effective_sample_size(p),
            "update": status,
            "active": active,
        }


def check_rewards(rewards, n):
    """Rewards as a finite float array of shape (n,); ValueError otherwise."""
    r = np.asarray(rewards, dtype=float).reshape(-1)
    if r.shape[0] != n:
        raise ValueError(f"got {r.shape[0]} rewards for {n} samples")
    if not np.all(np.isfinite(r)):
        raise ValueError("rewards must be finite")
    return r
