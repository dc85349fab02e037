"""Where the combined primitive switches to the adapted one, measured against where the context needs it.

The thesis's second sub-policy exists so that ``pi+`` follows the adapted ``pi*`` only where the new
context demands it and is the demonstration everywhere else (Figure 4.5: "pi* is only activated in
regions where obstacle avoidance is necessary").  This module measures that for one run:

Region that needs adapting
    The steps at which at least one of ``n_samples`` samples of the replayed demonstrations (``pi_d``'s
    ``demo_replay``, a fixed generator, so the region is a property of the task) fails: collides, or --
    at the last step -- misses the goal (:meth:`Task.step_failures`), widened on both sides by one basis
    width ``h`` (the spacing of the basis centres, which is also the standard deviation of each radial
    basis function, :class:`mpadapt.primitives.RBFBasis`).  A basis function is *inside* when its centre
    lies in the widened region, i.e. within ``h`` of a failing step.
``activation_inside``
    The share of the activation that ``pi+`` uses (per basis function, at the mean of ``lambda(a)``,
    :meth:`ActivationMap.per_basis`; 0/1 when binarised, in [0, 1] otherwise, averaged over the joints
    for per-weight activations) that falls on basis functions inside the region: ``sum_inside A /
    sum A`` (NaN when nothing is on).
``activation_outside``
    The mean activation of the basis functions outside the region: for binarised activations the share
    of them that are on.  Basis functions pinned to ``pi_d`` (``pin_ends``) cannot be on and are left
    out of both shares.
``match``
    The share of the steps outside the region at which the executed mean of the policy (``pi+`` for the
    Adapter) is within ``task.match_tolerance`` of ``pi_d``'s mean: the largest distance between
    corresponding points of :meth:`Task.match_points`.  Table wiping: the sponge centre, 5 mm in task
    space.  Hole reaching: every joint angle, 0.01 rad (the task-space 5 mm would be 1 mrad at the base of
    the 5 m arm, finer than its 10 basis functions keep apart; see :meth:`HoleReach.match_points`).
``region_share``
    The share of the steps in the (widened) region.

Tasks without ``step_failures`` or ``match_points`` get NaN everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gaussian import Gaussian

__all__ = ["LOCALISATION_COLUMNS", "Region", "adaptation_region", "region_from_failing", "localisation",
           "activation_shares", "match_share", "basis_width", "evaluation_columns"]

#: the eval.parquet columns this module fills (one value per run and policy)
LOCALISATION_COLUMNS = ("activation_inside", "activation_outside", "match", "region_share")

#: samples of the replayed demonstrations that define the region, and their generator's seed
REGION_SAMPLES = 500
REGION_SEED = 0


def _has_geometry(task) -> bool:
    return (getattr(task, "basis", None) is not None and callable(getattr(task, "step_failures", None))
            and callable(getattr(task, "match_points", None)))


@dataclass(frozen=True)
class Region:
    """The part of a motion that needs adapting (module docstring).

    Attributes
    ----------
    failing : array of bool, shape (n_steps,)
        Steps at which a replayed demonstration fails.
    steps : array of bool, shape (n_steps,)
        ``failing`` widened by one basis width on both sides: the region.
    basis : array of bool, shape (n_basis,)
        Basis functions whose centre lies in the region (within one basis width of a failing step).
    """

    failing: np.ndarray
    steps: np.ndarray
    basis: np.ndarray


def adaptation_region(task, n_samples: int = REGION_SAMPLES, seed: int = REGION_SEED) -> Region:
    """The steps that need adapting: where a replayed demonstration fails, widened by one basis width.

    Parameters
    ----------
    task : Task
        With ``basis``, ``demo_replay`` and ``step_failures``.
    n_samples : int
        Samples of ``task.demo_replay`` (a step is failing when at least one of them fails there).
    seed : int
        Seed of their generator.

    Returns
    -------
    Region
    """
    w = task.demo_replay.sample(int(n_samples), np.random.default_rng(seed))
    failing = np.asarray(task.step_failures(w), dtype=bool).any(axis=0)  # (n_steps,)
    return region_from_failing(task.basis, failing)


def region_from_failing(basis, failing: np.ndarray) -> Region:
    """:class:`Region` of a failing-step mask (n_steps,) on ``basis``: widened by one basis width."""
    failing = np.asarray(failing, dtype=bool)
    h = basis_width(basis)
    if not failing.any():
        return Region(failing, np.zeros_like(failing), np.zeros(basis.n_basis, dtype=bool))
    t_fail = basis.t[failing]
    return Region(failing, _distance_to(basis.t, t_fail) <= h + 1e-12,
                  _distance_to(basis.centers, t_fail) <= h + 1e-12)


def activation_shares(task, a_mean: np.ndarray, region: Region) -> tuple[float, float]:
    """``(activation_inside, activation_outside)`` of activation parameters ``a_mean`` (module docstring).

    Parameters
    ----------
    task : Task
        With an ``activation`` map and a ``basis``.
    a_mean : array, shape (dim_a,)
    region : Region

    Returns
    -------
    inside, outside : float
        Shares in [0, 1]; ``inside`` is NaN when no activation is on, ``outside`` NaN when every free
        basis function is inside.
    """
    act = task.activation.per_basis(np.asarray(a_mean, float)[None, :])[0]
    act = act.reshape(-1, task.basis.n_basis).mean(axis=0)  # per-weight activations: mean over the joints
    free = np.ones(act.shape, dtype=bool)
    ends = getattr(task.activation, "pinned_ends", ())
    if "start" in ends:
        free[0] = False
    if "end" in ends:
        free[-1] = False
    total = float(act[free].sum())
    share_in = float(act[free & region.basis].sum()) / total if total > 0 else float("nan")
    out = free & ~region.basis
    share_out = float(act[out].mean()) if out.any() else float("nan")
    return share_in, share_out


def match_share(task, policy_mean: np.ndarray, region: Region) -> float:
    """Share of the steps outside the region where the executed ``policy_mean`` (dim_w,) is within
    ``task.match_tolerance`` of pi_d's mean (largest distance over :meth:`Task.match_points`); NaN if the
    region covers every step."""
    outside = ~region.steps
    if not outside.any():
        return float("nan")
    mine = task.match_points(np.asarray(policy_mean, float)[None, :])[0]  # (n_steps, n_points, dim)
    ref = task.match_points(task.demo_replay.mean[None, :])[0]
    dev = np.linalg.norm(mine - ref, axis=-1).max(axis=-1)  # (n_steps,)
    return float(np.mean(dev[outside] <= task.match_tolerance))


def localisation(task, policy: Gaussian, activation: Gaussian | None = None,
                 region: Region | None = None) -> dict[str, float]:
    """The :data:`LOCALISATION_COLUMNS` of one policy of a run (module docstring).

    Parameters
    ----------
    task : Task
    policy : Gaussian
        The executed weight policy (``pi+``, ``pi*`` or ``pi_d``); its mean is compared with pi_d's.
    activation : Gaussian, optional
        ``lambda(a)`` of the run, for the activation shares of ``pi+`` (NaN without).
    region : Region, optional
        :func:`adaptation_region` of the task (computed if not given).

    Returns
    -------
    dict
        ``activation_inside``, ``activation_outside``, ``match``, ``region_share``: floats in [0, 1] or NaN.
    """
    out = dict.fromkeys(LOCALISATION_COLUMNS, float("nan"))
    if not _has_geometry(task):
        return out
    region = adaptation_region(task) if region is None else region
    out["region_share"] = float(region.steps.mean())
    out["match"] = match_share(task, policy.mean, region)
    if activation is not None and getattr(task, "activation", None) is not None:
        out["activation_inside"], out["activation_outside"] = activation_shares(task, activation.mean, region)
    return out


def evaluation_columns(task, policies: dict, names) -> dict[str, dict[str, float]]:
    """The localisation columns of the evaluated policies of a run, for eval.parquet: ``{name: columns}``.

    One region per run (:func:`adaptation_region`); the activation shares belong to ``combined`` (``pi+``)
    when the run has an ``activation`` policy.  Empty for tasks without the geometry (their rows keep no
    such columns).

    Parameters
    ----------
    task : Task
    policies : dict of str -> Gaussian
        The run's policies (``demo``, ``demo_replay``, ``optimized``, ``combined``, ``activation``).
    names : iterable of str
        The evaluated policies.
    """
    if not _has_geometry(task):
        return {}
    region = adaptation_region(task)
    act = policies.get("activation")
    return {name: localisation(task, policies[name], act if name == "combined" else None, region) for name in names}


def basis_width(basis) -> float:
    """float: the spacing of the basis centres (phase units), the standard deviation of each basis function."""
    return float(np.diff(basis.centers).mean()) if basis.n_basis > 1 else 1.0


def _distance_to(x, points):
    """array, shape x.shape: the distance of each ``x`` to the nearest of ``points`` (1-D)."""
    return np.min(np.abs(np.asarray(x, float)[:, None] - np.asarray(points, float)[None, :]), axis=1)
