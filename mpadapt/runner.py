"""One run: (task, optimiser, seed) -> per-iteration records and final policies.  No file I/O.

The runner is the one place where randomness is created: a run's generator is
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(repeat,)))``, i.e. the
``repeat``-th child of ``SeedSequence(seed).spawn(...)``, so a run's numbers
depend on its seed and repeat index only (not on how many processes run it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from . import methods, tasks
from .methods import BUILTIN, algorithm_options
from .primitives import trajectory_kl

__all__ = ["RunResult", "execute", "make_rng", "build_optimizer", "algorithm_options", "ALGORITHMS"]

#: the names of this package's methods (:func:`mpadapt.methods.names` adds the installed ones)
ALGORITHMS = BUILTIN


@dataclass
class RunResult:
    """What one run produced.

    Attributes
    ----------
    metrics : list of dict
        One record per iteration (see :func:`execute`).
    policies : dict of str -> Gaussian
        ``demo``, ``init``, ``optimized``, ``combined`` and (with activations) ``activation``.
    evaluation : list of dict
        Post-hoc evaluation by sampling, one record per policy.
    basis : tuple (t, phi) or None
        Phase grid (n_steps,) and basis matrix (n_steps, n_basis) of primitive tasks.
    wall_s : float
    """

    metrics: list
    policies: dict
    evaluation: list
    basis: tuple | None = None
    wall_s: float = 0.0


#: metrics columns that measure the machine, not the run (they differ between two runs of one config)
TIMING_COLUMNS = ("wall_s", "evaluate_s", "update_s")

def make_rng(seed, repeat):
    """numpy.random.Generator of repeat ``repeat`` of base seed ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(repeat),)))


def build_optimizer(task, algorithm, gamma, epsilon_w, epsilon_a, delta):
    """Construct the method named in ``algorithm`` (a mapping with ``name``) for ``task``.

    :func:`mpadapt.methods.build` with the top-level keys; ``n_samples`` and ``n_iterations`` are the
    runner's (:func:`execute`).

    Parameters
    ----------
    task : Task
    algorithm : dict
        ``name`` (a name of :func:`mpadapt.methods.names`, or any name with ``target``) plus that method's
        ``algorithm.*`` keys.
    gamma, epsilon_w, epsilon_a, delta : float

    Returns
    -------
    Method
        REPS, Adapter, CMAES or a method of your own.

    Raises
    ------
    ValueError
        Naming the key, the value and what is allowed: for an unknown ``algorithm`` name, a key that is
        not one of :func:`algorithm_options`, ``algorithm=adapter`` on a task without activations, and
        (from the method) values out of range.
    """
    return methods.build(task, algorithm, gamma=gamma, epsilon_w=epsilon_w, epsilon_a=epsilon_a, delta=delta)


def _combined_policy(task, optimizer):
    """``pi+`` from the current policies (eq. 2.10), or ``pi*`` for a method without ``lambda(a)``."""
    if optimizer.policy_a is None:
        return optimizer.policy
    return task.combined_policy(optimizer.policy, optimizer.policy_a.mean)


def trajectory_kl_to_target(task, policy):
    """``kl_traj``: KL(policy || pi_d) of the per-step joint-position marginals, averaged over steps.

    NaN for tasks without a primitive basis (:func:`mpadapt.primitives.trajectory_kl`).
    """
    if task.basis is None:
        return float("nan")
    return trajectory_kl(task.basis.phi, policy, task.demo_policy, task.n_dofs)


def _rate(out, key, task_has):
    """Share of True in ``out[key]``, NaN when the task does not define it."""
    if not task_has or key not in out:
        return float("nan")
    return float(np.mean(out[key]))


class TaskOutputError(ValueError):
    """A task's ``evaluate`` returned rewards that do not fit its samples (wrong count, or not finite)."""


def _check_rewards(task, out, n_rows):
    """``out["reward"]`` as (n_rows,) finite floats, else :class:`TaskOutputError` naming the task."""
    name = getattr(task, "name", None) or type(task).__name__
    if "reward" not in out:
        raise TaskOutputError(f"task {name}: evaluate returned no 'reward' (keys: {', '.join(out) or 'none'})")
    r = np.asarray(out["reward"], dtype=float)
    if r.shape != (n_rows,):
        raise TaskOutputError(f"task {name}: evaluate returned rewards of shape {r.shape} for {n_rows} samples; "
                              f"it must return one reward per sample, shape ({n_rows},)")
    bad = int(np.count_nonzero(~np.isfinite(r)))
    if bad:
        raise TaskOutputError(f"task {name}: evaluate returned {bad} non-finite rewards of {n_rows}")


def _step(task, optimizer, n_samples, rng):
    """One ask-evaluate-tell cycle; returns (info, evaluation of the pairs, seconds in ask + evaluate, seconds in tell).

    ``info`` has the keys :data:`mpadapt.methods.INFO_KEYS` (:mod:`mpadapt.methods.protocol`).
    """
    start = time.perf_counter()
    if optimizer.policy_a is not None:  # the method samples (w, a) pairs
        w, a = optimizer.ask(n_samples, rng)
        out = task.evaluate(w, a, rng)
        _check_rewards(task, out, w.shape[0])
        sampled = time.perf_counter()
        info = optimizer.tell(w, a, out["reward"])
        out = {k: np.asarray(v)[:n_samples] for k, v in out.items()}  # the (w_i, a_i) pairs
    else:
        w = optimizer.ask(n_samples, rng)
        out = task.evaluate(w)
        _check_rewards(task, out, w.shape[0])
        sampled = time.perf_counter()
        info = optimizer.tell(w, out["reward"])
    return info, out, sampled - start, time.perf_counter() - sampled


def _info_value(info, key):
    """``info[key]`` as a float, NaN where the method's ``info`` has no such key."""
    value = info.get(key)
    return float("nan") if value is None else float(value)


def _record(task, optimizer, info, out, iteration, start, evaluate_s, update_s):
    """One metrics row (the columns of :func:`execute`) from a step's ``info`` and its samples' evaluation.

    ``out`` is None for a rollout-free method: the sample columns are then NaN.
    """
    combined = _combined_policy(task, optimizer)
    at_mean = task.evaluate(combined.mean[None, :])
    kl_target = info.get("kl_target")
    return {
        "iteration": iteration,
        "reward_mean": float(np.mean(out["reward"])) if out is not None else float("nan"),
        "reward_max": float(np.max(out["reward"])) if out is not None else float("nan"),
        "reward_policy_mean": float(at_mean["reward"][0]),
        "kl_target": float(optimizer.policy.kl(task.demo_policy) if kl_target is None else kl_target),
        "kl_combined": float(combined.kl(task.demo_policy)),
        "kl_traj": trajectory_kl_to_target(task, optimizer.policy),
        "kl_traj_combined": trajectory_kl_to_target(task, combined),
        "kl_step": _info_value(info, "kl_step"),
        "kl_step_sample": _info_value(info, "kl_step_sample"),
        "eta_w": _info_value(info, "eta_w"),
        "eta_a": _info_value(info, "eta_a"),
        "ess": _info_value(info, "ess"),
        "collision_rate": _rate(out, "collision", task.has_collisions) if out is not None else float("nan"),
        "success_rate": _rate(out, "success", True) if out is not None else float("nan"),
        "update": str(info.get("update", "ok")),
        "wall_s": time.perf_counter() - start,
        "evaluate_s": evaluate_s,
        "update_s": update_s,
    }


def execute(task_cfg, algorithm, gamma, epsilon_w, epsilon_a, delta, n_samples, n_iterations, seed, repeat,
            eval_samples=500, progress=None, run_id=""):
    """Run one optimisation and evaluate its policies.

    Parameters
    ----------
    task_cfg : dict
        ``name`` plus the task's keyword arguments.
    algorithm : dict
        See :func:`build_optimizer`.
    gamma, epsilon_w, epsilon_a, delta : float
    n_samples, n_iterations : int
        Ignored by a rollout-free method (it is solved once).
    seed, repeat : int
    eval_samples : int
        Samples per policy in the post-hoc evaluation.
    progress : callable, optional
        Called as ``progress(run_id, iteration, n_iterations, record)`` after every iteration.

    Returns
    -------
    RunResult
        ``metrics`` records have: iteration, reward_mean, reward_max, reward_policy_mean (reward of
        the mean of ``pi+``), kl_target (KL(pi||pi_d)), kl_combined (KL(pi+||pi_d)), kl_traj and
        kl_traj_combined (the same KLs between per-step joint-position marginals, averaged over time),
        kl_step, kl_step_sample, eta_w, eta_a, ess, collision_rate, success_rate (of the iteration's
        samples; NaN where the task defines none), update, wall_s (since the start of the run), evaluate_s
        (this iteration's seconds in sampling and ``task.evaluate``) and update_s (in the method's ``tell``).
        A rollout-free method has one record (iteration 1, update_s its ``solve``) with NaN in the columns
        of the iteration's samples and evaluate_s 0.
    """
    start = time.perf_counter()
    cfg = dict(task_cfg)
    task = tasks.make(cfg.pop("name"), **cfg)
    rng = make_rng(seed, repeat)
    optimizer = build_optimizer(task, algorithm, gamma, epsilon_w, epsilon_a, delta)
    init_policy = optimizer.policy
    metrics = []
    if optimizer.rollouts:
        for it in range(1, int(n_iterations) + 1):
            info, out, evaluate_s, update_s = _step(task, optimizer, int(n_samples), rng)
            metrics.append(_record(task, optimizer, info, out, it, start, evaluate_s, update_s))
            if progress is not None:
                progress(run_id, it, int(n_iterations), metrics[-1])
    else:  # rollout-free: one solve, one record
        solved = time.perf_counter()
        info = optimizer.solve(rng)
        metrics.append(_record(task, optimizer, info, None, 1, start, 0.0, time.perf_counter() - solved))
        if progress is not None:
            progress(run_id, 1, 1, metrics[-1])
    policies = {"demo": task.demo_policy, "demo_replay": task.demo_replay, "init": init_policy,
                "optimized": optimizer.policy, "combined": _combined_policy(task, optimizer)}
    if optimizer.policy_a is not None:
        policies["activation"] = optimizer.policy_a
    names = ("demo", "demo_replay", "optimized", "combined")
    evaluation = [evaluate_policy(task, name, policies[name], eval_samples, rng) for name in names]
    for row, extra in zip(evaluation, _localisation_columns(task, policies, names), strict=True):
        row.update(extra)  # activation_inside, activation_outside, match, region_share (mpadapt.localisation)
    basis = None if task.basis is None else (task.basis.t, task.basis.phi)
    return RunResult(metrics, policies, evaluation, basis, time.perf_counter() - start)


def _localisation_columns(task, policies, names):
    """One dict of :data:`mpadapt.localisation.LOCALISATION_COLUMNS` per name (empty without the task's geometry)."""
    from .localisation import evaluation_columns

    cols = evaluation_columns(task, policies, names)
    return [cols.get(name, {}) for name in names]


def evaluate_policy(task, name, policy, n_samples, rng):
    """Sample a weight policy and score the samples (no combination: ``policy`` is already combined).

    Returns
    -------
    dict
        policy, n_samples, collision_free_rate (NaN without collisions), success_rate (NaN where the
        task defines no success), kl_target (KL(policy || pi_d) in weights), kl_traj (in trajectories),
        reward_mean, reward_std, and the mean of every other numeric per-sample term of the task
        (``<term>_mean``) and its value at the policy's mean (``<term>_at_mean``).
    """
    w = policy.sample(int(n_samples), rng)
    out = task.evaluate(w)
    row = {"policy": name, "n_samples": int(n_samples),
           "collision_free_rate": 1.0 - _rate(out, "collision", task.has_collisions),
           "success_rate": _rate(out, "success", True),
           "kl_target": float(policy.kl(task.demo_policy)),
           "kl_traj": trajectory_kl_to_target(task, policy),
           "reward_mean": float(np.mean(out["reward"])), "reward_std": float(np.std(out["reward"]))}
    for col, key in getattr(task, "eval_rates", {}).items():  # task-named rates, e.g. table_wipe's contact_rate
        row[col] = float(np.mean(out[key]))
    for key, value in out.items():
        if key in ("reward", "collision", "success"):
            continue
        value = np.asarray(value)
        if value.ndim == 1 and value.shape[0] == w.shape[0] and value.dtype.kind in "biuf":
            row[f"{key}_mean"] = float(np.mean(value))
    mean_out = task.evaluate(policy.mean[None, :])
    for key, value in mean_out.items():
        value = np.asarray(value)
        if value.ndim == 1 and value.dtype.kind in "biuf":
            row[f"{key}_at_mean"] = float(value[0])
    return row
