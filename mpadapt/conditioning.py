"""ProMP conditioning: the Gaussian update of a weight distribution on via-points (Paraschos et al. 2013).

A ProMP's trajectory at phase ``t`` is linear in the weights, ``y_t = Psi_t^T w``
(joint-major weights, :class:`~mpadapt.primitives.RBFBasis`), so an observation
``y* = H w + noise``, ``noise ~ N(0, Sigma_y)``, of a Gaussian ``w ~ N(mu, Sigma)``
gives the Gaussian posterior of eq. (5)-(6) of Paraschos et al. (NIPS 2013)::

    K      = Sigma H^T (Sigma_y + H Sigma H^T)^-1
    mu'    = mu + K (y* - H mu)                        # eq. (5)
    Sigma' = Sigma - K H Sigma                         # eq. (6)

Several via-points are one observation: their rows of ``H`` are stacked and
``Sigma_y`` is block diagonal, so the update is one solve, not a chain.  With
``Sigma_y = 0`` the via-points are exact: the posterior's trajectory passes
through ``y*`` with zero variance there.

- :func:`condition_linear`: eq. (5)-(6) for any linear observation ``H``;
- :func:`joint_via_points`: rows of ``H`` for joint positions (and velocities) at phases;
- :func:`condition_equality`: an exact linear equality ``A w = b`` on the weights
  (a broken joint: its weights equal to zero), the ``Sigma_y -> 0`` limit, with
  the dimensions that ``A`` selects pinned exactly;
- :func:`condition_task_points`: task-space via-points ``f(q_t) = x*`` through
  forward kinematics, by iterated linearisation (the Jacobian at the current
  mean, repeated until the mean's point is within tolerance), as ProMP users do
  for Cartesian via-points.

References
----------
A. Paraschos, C. Daniel, J. Peters, G. Neumann (2013). Probabilistic Movement
Primitives. NIPS 26, section 2.2, eq. (5)-(6).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import cho_factor, cho_solve

from .gaussian import Gaussian
from .methods import Method

__all__ = ["Conditioning", "ViaPoint", "TaskViaPoint", "ConditioningSpec", "condition", "posterior_moments",
           "condition_linear", "joint_via_points", "condition_equality", "selection_rows", "condition_task_points",
           "ConditioningResult"]


@dataclass(frozen=True)
class ViaPoint:
    """A joint-space via-point: positions (and optionally velocities) of all joints at one phase.

    Attributes
    ----------
    phase : float in [0, 1]
    position : array, shape (n_dofs,)
    cov : float or array, shape (n_dofs, n_dofs)
        Covariance of the position observation (0: exact).
    velocity : array, shape (n_dofs,), optional
    velocity_cov : float or array, shape (n_dofs, n_dofs)
    """

    phase: float
    position: ArrayLike
    cov: ArrayLike = 0.0
    velocity: ArrayLike | None = None
    velocity_cov: ArrayLike = 0.0


@dataclass(frozen=True)
class TaskViaPoint:
    """A task-space via-point: a point of the robot, ``f(q_t)``, at ``target`` at one phase.

    Attributes
    ----------
    phase : float in [0, 1]
    target : array, shape (n_out,)
    cov : float or array, shape (n_out, n_out)
        Covariance of the task-space observation (0: exact).
    tolerance : float
        The iteration stops when the posterior mean's point is this close (Euclidean) to ``target``.
    point : str
        Which robot point (the task's kinematics knows the names; e.g. ``"tip"``).
    """

    phase: float
    target: ArrayLike
    cov: ArrayLike = 0.0
    tolerance: float = 1e-3
    point: str = "tip"


@dataclass(frozen=True)
class ConditioningResult:
    """The posterior of :func:`condition_task_points` and how the iteration went.

    Attributes
    ----------
    mean : array, shape (n_params,)
    cov : array, shape (n_params, n_params)
        The posterior moments (eq. (5)-(6) of the last linearisation).
    pinned : array of bool, shape (n_params,)
        Dimensions that are point masses (the prior's, and those an exact unit-row equality fixes).
    iterations : int
        Linearisations made.
    residual : float
        Largest distance of a via-point's point from its target, at the posterior mean.
    converged : bool
        Every via-point within its tolerance.
    """

    mean: np.ndarray
    cov: np.ndarray
    pinned: np.ndarray
    iterations: int
    residual: float
    converged: bool

    @property
    def policy(self) -> Gaussian:
        """The posterior as a :class:`Gaussian` (ValueError if exact via-points left it singular)."""
        return _as_gaussian(self.mean, self.cov, self.pinned)


def _block_cov(cov, n):
    """``cov`` (scalar, (n,) variances or (n, n)) as an (n, n) matrix."""
    c = np.asarray(cov, dtype=float)
    if c.ndim == 0:
        return float(c) * np.eye(n)
    if c.ndim == 1:
        if c.shape != (n,):
            raise ValueError(f"a via-point's variances must have shape ({n},), got {c.shape}")
        return np.diag(c)
    if c.shape != (n, n):
        raise ValueError(f"a via-point's covariance must have shape ({n}, {n}), got {c.shape}")
    return c


def posterior_moments(mean: ArrayLike, cov: ArrayLike, h: ArrayLike, y: ArrayLike,
                      noise: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """eq. (5)-(6) on plain arrays: the posterior mean and covariance for observations ``y = H w + N(0, noise)``.

    Exact observations (``noise = 0``) leave a singular covariance, which a :class:`Gaussian` cannot hold unless
    the observations pin single weights (:func:`condition_equality`); this function returns it as it is.

    Parameters
    ----------
    mean : array, shape (n_params,)
    cov : array, shape (n_params, n_params)
    h : array, shape (n_obs, n_params)
    y : array, shape (n_obs,)
    noise : array, shape (n_obs, n_obs)

    Returns
    -------
    mean, cov : arrays, shapes (n_params,) and (n_params, n_params)
    """
    mean, cov, h = np.asarray(mean, dtype=float), np.asarray(cov, dtype=float), np.atleast_2d(np.asarray(h, float))
    y, noise = np.atleast_1d(np.asarray(y, dtype=float)), np.asarray(noise, dtype=float)
    s = noise + h @ cov @ h.T  # Sigma_y + H Sigma H^T
    s = 0.5 * (s + s.T)
    try:
        factor = cho_factor(s, lower=True)
    except np.linalg.LinAlgError:
        raise ValueError("the via-points are degenerate: Sigma_y + H Sigma H^T is not positive definite "
                         "(two exact via-points on the same quantity, or one the prior cannot vary)") from None
    ch = cov @ h.T  # Sigma H^T
    gain = cho_solve(factor, ch.T).T  # K = Sigma H^T (Sigma_y + H Sigma H^T)^-1
    new_mean = mean + gain @ (y - h @ mean)  # eq. (5)
    new_cov = cov - gain @ ch.T  # eq. (6): Sigma - K H Sigma
    return new_mean, 0.5 * (new_cov + new_cov.T)


def _as_gaussian(mean, cov, pinned=None):
    """A Gaussian of ``(mean, cov)`` with the ``pinned`` dimensions exactly pinned (zero rows and columns), as
    :class:`Gaussian` needs for a point mass; ValueError naming the cause if the rest is singular."""
    cov = np.array(cov)
    if pinned is not None and np.any(pinned):
        cov[pinned, :] = 0.0
        cov[:, pinned] = 0.0
    try:
        return Gaussian(mean, cov)
    except ValueError:
        raise ValueError("the conditioned covariance is singular: exact via-points (covariance 0) leave no "
                         "variance along what they fix; give them a covariance > 0, or use posterior_moments "
                         "for the moments") from None


def condition_linear(policy: Gaussian, h: ArrayLike, y: ArrayLike, noise: ArrayLike = 0.0) -> Gaussian:
    """Condition a weight Gaussian on linear observations ``y = H w + N(0, noise)``, eq. (5)-(6).

    Parameters
    ----------
    policy : Gaussian, dimension n_params
        The prior, e.g. ``pi_d``.  Its pinned dimensions stay pinned.
    h : array, shape (n_obs, n_params)
    y : array, shape (n_obs,)
    noise : float or array, shape (n_obs, n_obs)
        ``Sigma_y``; 0 for exact observations.

    Returns
    -------
    Gaussian
        The posterior ``N(mu', Sigma')``.

    Raises
    ------
    ValueError
        For mismatched shapes, or observations that the prior cannot satisfy jointly (``Sigma_y + H Sigma H^T``
        singular).
    """
    h = np.atleast_2d(np.asarray(h, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    if h.shape[1] != policy.dim or y.shape != (h.shape[0],):
        raise ValueError(f"observations must be H (n_obs, {policy.dim}) and y (n_obs,); got {h.shape} and {y.shape}")
    noise = _block_cov(noise, h.shape[0])
    mean, cov = posterior_moments(policy.mean, policy.cov, h, y, noise)
    return _as_gaussian(mean, cov, ~policy.support)


def joint_via_points(basis, n_dofs: int, via_points: Sequence[ViaPoint]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The observation ``(H, y*, Sigma_y)`` of joint-space via-points, stacked (one update for all of them).

    Row ``j`` of a position via-point at phase ``t`` is ``psi(t)`` in joint ``j``'s block of the weights
    (``y_tj = psi(t)^T w_j``, eq. 2.1); a velocity uses the basis's time derivative.

    Parameters
    ----------
    basis : RBFBasis
    n_dofs : int
    via_points : sequence of ViaPoint

    Returns
    -------
    h : array, shape (n_obs, n_dofs * n_basis)
    y : array, shape (n_obs,)
    noise : array, shape (n_obs, n_obs)
        Block diagonal.
    """
    n_dofs = int(n_dofs)
    rows, values, covs = [], [], []
    for vp in via_points:
        phase = float(vp.phase)
        if not 0.0 <= phase <= 1.0:
            raise ValueError(f"via-point phase={phase!r} must be in [0, 1]")
        psi, dpsi, _ = basis._evaluate(np.array([phase]))
        for vec, value, cov in ((psi[0], vp.position, vp.cov), (dpsi[0], vp.velocity, vp.velocity_cov)):
            if value is None:
                continue
            value = np.asarray(value, dtype=float).reshape(-1)
            if value.shape != (n_dofs,):
                raise ValueError(f"a via-point at phase {phase:g} must give {n_dofs} values, got {value.shape[0]}")
            rows.append(np.kron(np.eye(n_dofs), vec[None, :]))  # (n_dofs, n_dofs * n_basis)
            values.append(value)
            covs.append(_block_cov(cov, n_dofs))
    if not rows:
        raise ValueError("no via-points given")
    from scipy.linalg import block_diag

    return np.vstack(rows), np.concatenate(values), block_diag(*covs)


def selection_rows(mask: ArrayLike) -> np.ndarray:
    """``A`` with one unit row per True entry of ``mask``: ``A w`` are the selected weights.

    Parameters
    ----------
    mask : array of bool, shape (n_params,)

    Returns
    -------
    array, shape (mask.sum(), n_params)
    """
    mask = np.asarray(mask, dtype=bool)
    return np.eye(mask.size)[mask]


def condition_equality(policy: Gaussian, a: ArrayLike, b: ArrayLike | None = None) -> Gaussian:
    """Condition on the exact linear equality ``A w = b`` (eq. (5)-(6) with ``Sigma_y = 0``).

    The posterior is the limit of conditioning on a noisy observation ``b = A w + N(0, s^2 I)`` as ``s -> 0``.
    Dimensions that ``A`` fixes by itself (a unit row, e.g. a broken joint's weight) are pinned exactly: mean
    ``b``, zero variance and covariance, so that :meth:`Gaussian.kl` takes the KL conditioned on them.

    Parameters
    ----------
    policy : Gaussian, dimension n_params
    a : array, shape (n_eq, n_params)
        Linearly independent rows.
    b : array, shape (n_eq,), optional
        Default zeros.

    Returns
    -------
    Gaussian
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.zeros(a.shape[0]) if b is None else np.atleast_1d(np.asarray(b, dtype=float))
    mean, cov = posterior_moments(policy.mean, policy.cov, a, b, np.zeros((a.shape[0], a.shape[0])))
    pinned = ~policy.support
    unit = (np.count_nonzero(a, axis=1) == 1)
    for row, value in zip(a[unit], b[unit], strict=True):
        j = int(np.flatnonzero(row)[0])
        mean[j] = value / row[j]
        pinned = pinned.copy()
        pinned[j] = True
    return _as_gaussian(mean, cov, pinned)


def condition_task_points(policy: Gaussian, basis, n_dofs: int, kinematics: Callable,
                          via_points: Sequence[TaskViaPoint], linear: tuple | None = None,
                          max_iter: int = 50) -> ConditioningResult:
    """Condition on task-space via-points by iterated linearisation of the forward kinematics.

    With ``q_k = Psi_{t_k}^T w`` the joints at via-point ``k``'s phase and ``f_k`` its robot point, the
    observations ``x*_k = f_k(q_k) + N(0, Sigma_k)`` are linearised at the current estimate ``w_i``
    (Gauss-Newton, the iterated extended Kalman update) and stacked with the fixed linear ones::

        H_i     = [J_k(q_k,i) Psi_{t_k}^T ; H_lin],   q_k,i = Psi_{t_k}^T w_i
        w_{i+1} = mu + K_i (z_i - H_i mu),   z_i = [x*_k - f_k(q_k,i) + J_k Psi^T w_i ; y_lin]
        K_i     = Sigma H_i^T (Sigma_y + H_i Sigma H_i^T)^-1

    starting at ``w_0 = mu``, until every via-point's point at the posterior mean is within its
    ``tolerance`` (or the iteration stalls: the distances change by less than 1e-9 m, the fixed point of a
    via-point whose noise makes the posterior stop short of it); the covariance is eq. (6) with the last
    ``H_i``.  Each step is one joint update of all the via-points (eq. (5)-(6) of the linearised model), not a chain.

    Parameters
    ----------
    policy : Gaussian
    basis : RBFBasis
    n_dofs : int
    kinematics : callable
        ``kinematics(q, via) -> (x, J)``: the via-point's robot point at joints ``q`` (n_dofs,), shape (n_out,),
        and its Jacobian, shape (n_out, n_dofs).
    via_points : sequence of TaskViaPoint
    linear : tuple (H, y, Sigma_y), optional
        Exact or noisy linear observations conditioned on jointly (e.g. ``A w = 0`` of a broken joint, with
        ``Sigma_y = 0``); see :func:`condition_linear`.
    max_iter : int
        Linearisations at most.

    Returns
    -------
    ConditioningResult
        ``residual`` is the largest distance of a via-point's point from its target, at the posterior mean.
    """
    vias = list(via_points)
    psis = [joint_via_points(basis, n_dofs, [ViaPoint(v.phase, np.zeros(n_dofs))])[0] for v in vias]  # Psi^T
    targets = [np.asarray(v.target, dtype=float).reshape(-1) for v in vias]
    noises = [_block_cov(v.cov, t.shape[0]) for v, t in zip(vias, targets, strict=True)]
    if linear is not None:
        h_lin = np.atleast_2d(np.asarray(linear[0], dtype=float))
        y_lin = np.atleast_1d(np.asarray(linear[1], dtype=float))
        noises.append(_block_cov(linear[2], h_lin.shape[0]))
    from scipy.linalg import block_diag

    noise = block_diag(*noises)
    mu, cov = policy.mean, policy.cov
    pinned = ~policy.support
    if linear is not None:  # unit rows of an exact equality pin their dimension (condition_equality)
        exact = np.allclose(noises[-1], 0.0)
        unit = np.count_nonzero(h_lin, axis=1) == 1
        if exact and np.any(unit):
            pinned = pinned.copy()
            pinned[[int(np.flatnonzero(r)[0]) for r in h_lin[unit]]] = True

    def residuals(w):
        return [float(np.linalg.norm(kinematics(p @ w, v)[0] - t)) for p, v, t in zip(psis, vias, targets,
                                                                                       strict=True)]

    w = mu.copy()
    new_mean, new_cov = mu, cov
    it, last = 0, residuals(w)
    while it < int(max_iter):
        it += 1
        rows, obs = [], []
        for p, v, t in zip(psis, vias, targets, strict=True):
            x, jac = kinematics(p @ w, v)
            h = np.asarray(jac, dtype=float) @ p  # J(q_i) Psi^T
            rows.append(h)
            obs.append(t - np.asarray(x, dtype=float) + h @ w)  # x* - f(q_i) + H_i w_i: the linearised observation
        if linear is not None:
            rows.append(h_lin)
            obs.append(y_lin)
        new_mean, new_cov = posterior_moments(mu, cov, np.vstack(rows), np.concatenate(obs), noise)  # eq. (5)-(6)
        w = new_mean
        now = residuals(w)
        if all(r <= v.tolerance for r, v in zip(now, vias, strict=True)) or (
                it > 1 and max(abs(a - b) for a, b in zip(now, last, strict=True)) < 1e-9):
            break
        last = now
    res = residuals(new_mean)
    ok = all(r <= v.tolerance for r, v in zip(res, vias, strict=True))
    if linear is not None and np.any(pinned & policy.support):
        new_mean = new_mean.copy()
        for r, value in zip(h_lin[unit], y_lin[unit], strict=True):
            j = int(np.flatnonzero(r)[0])
            new_mean[j] = value / r[j]
    new_cov = np.array(new_cov)
    new_cov[pinned, :] = 0.0
    new_cov[:, pinned] = 0.0
    return ConditioningResult(new_mean, new_cov, pinned, it, max(res), ok)


@dataclass(frozen=True)
class ConditioningSpec:
    """What a task conditions on: joint-space and task-space via-points, an equality, and why.

    Attributes
    ----------
    joint : tuple of ViaPoint
    task : tuple of TaskViaPoint
    kinematics : callable or None
        ``kinematics(q, via) -> (x, J)`` for the task-space via-points (see :func:`condition_task_points`).
    equality : tuple (A, b) or None
        Exact linear equalities on the weights (e.g. a broken joint's weights equal to zero).
    description : str
        One sentence per via-point: what it is and how it was chosen (hand-chosen rules make conditioning an
        oracle of its own kind; the report says so).
    """

    joint: tuple = ()
    task: tuple = ()
    kinematics: Callable | None = None
    equality: tuple | None = None
    description: str = ""


def condition(policy: Gaussian, basis, n_dofs: int, spec: ConditioningSpec, max_iter: int = 50) -> ConditioningResult:
    """Condition ``policy`` on everything ``spec`` names, in one joint update per linearisation.

    The joint-space via-points and the equality are linear observations; with task-space via-points they are
    stacked with the linearised kinematics (:func:`condition_task_points`), so that all via-points enter one
    update (eq. (5)-(6)), not a chain.

    Returns
    -------
    ConditioningResult
        Without task-space via-points: one iteration, residual 0.
    """
    rows, values, noises = [], [], []
    if spec.joint:
        h, y, noise = joint_via_points(basis, n_dofs, spec.joint)
        rows.append(h)
        values.append(y)
        noises.append(noise)
    if spec.equality is not None:
        a = np.atleast_2d(np.asarray(spec.equality[0], dtype=float))
        b = np.zeros(a.shape[0]) if spec.equality[1] is None else np.asarray(spec.equality[1], dtype=float)
        rows.append(a)
        values.append(b)
        noises.append(np.zeros((a.shape[0], a.shape[0])))
    from scipy.linalg import block_diag

    linear = (np.vstack(rows), np.concatenate(values), block_diag(*noises)) if rows else None
    if spec.task:
        if spec.kinematics is None:
            raise ValueError("task-space via-points need the task's kinematics")
        return condition_task_points(policy, basis, n_dofs, spec.kinematics, spec.task, linear=linear,
                                     max_iter=max_iter)
    if linear is None:
        raise ValueError("the conditioning spec names no via-point and no equality")
    pinned = ~policy.support
    h, y, noise = linear
    mean, cov = posterior_moments(policy.mean, policy.cov, h, y, noise)
    if spec.equality is not None:
        a, b = rows[-1], values[-1]
        for r, value in zip(a[np.count_nonzero(a, axis=1) == 1], b[np.count_nonzero(a, axis=1) == 1], strict=True):
            j = int(np.flatnonzero(r)[0])
            mean[j] = value / r[j]
            pinned = pinned.copy()
            pinned[j] = True
    cov[pinned, :] = 0.0
    cov[:, pinned] = 0.0
    return ConditioningResult(mean, cov, pinned, 1, 0.0, True)


# ---------------------------------------------------------------------- the method (algorithm=conditioning)
class Conditioning(Method):
    """``algorithm=conditioning``: pi_d conditioned on the task's via-points, once, without rollouts.

    The task names its via-points (``task.conditioning_spec``, hand-chosen rules: see the task's docstring and
    docs/methods.md); :func:`condition` makes the one joint update (iterating the linearisation for task-space
    via-points).  The policy it returns is evaluated like every method's, by sampling it.

    Parameters
    ----------
    task : Task
        With a ``conditioning_spec`` method (hole reaching, the broken joint, table wiping).
    joint_std, point_std : float, > 0
        Standard deviations of joint-space [rad] and task-space [m] via-points.
    clearance : float >= 0 or None
        How far [m] a via-point clears the obstacle (None: the task's default).
    tolerance : float, > 0
        The iterated linearisation stops when the mean's point is this close [m] to a task-space via-point.
    """

    rollouts = False

    def __init__(self, task, joint_std=1e-3, point_std=1e-3, clearance=None, tolerance=5e-3):
        if not hasattr(task, "conditioning_spec"):
            raise ValueError(f"algorithm=conditioning needs the task's via-points and task={task.name!r} names none; "
                             "allowed: task=hole_reach, hole_reach_broken_joint, table_wipe (a task of your own: "
                             "give it a conditioning_spec method)")
        for key, value in (("joint_std", joint_std), ("point_std", point_std), ("tolerance", tolerance)):
            if not (isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0):
                raise ValueError(f"algorithm.{key}={value!r} is not allowed; allowed: a number > 0")
        if clearance is not None and not (isinstance(clearance, (int, float)) and clearance >= 0):
            raise ValueError(f"algorithm.clearance={clearance!r} is not allowed; allowed: a number >= 0 or null")
        self.task = task
        self.keys = {"joint_std": float(joint_std), "point_std": float(point_std), "tolerance": float(tolerance)}
        if clearance is not None:
            self.keys["clearance"] = float(clearance)
        self.policy = task.demo_policy
        self.result = None

    def solve(self, rng):
        """Condition pi_d on the task's via-points; ``info`` has ``kl_target`` and ``update`` (``ok``, or
        ``unconverged`` if the linearisation stopped short of a task-space via-point)."""
        spec = self.task.conditioning_spec(**self.keys)
        self.result = condition(self.task.demo_policy, self.task.basis, self.task.n_dofs, spec)
        self.policy = self.result.policy
        return {"kl_target": self.policy.kl(self.task.demo_policy),
                "update": "ok" if self.result.converged else "unconverged"}
