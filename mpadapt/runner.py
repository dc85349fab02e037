"""One run: (task, optimiser, seed) -> per-iteration records and final policies.  No file I/O.

The runner is the one place where randomness is created: a run's generator is
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(repeat,)))``, i.e. the
``repeat``-th child of ``SeedSequence(seed).spawn(...)``, so a run's numbers
depend on its seed and repeat index only (not on how many processes run it).
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass

import numpy as np

from . import tasks
from .adapter import Adapter
from .cmaes import CMAES
from .primitives import trajectory_kl
from .reps import REPS

__all__ = ["RunResult", "execute", "make_rng", "build_optimizer", "algorithm_options", "ALGORITHMS"]

ALGORITHMS = ("adapter", "reps", "cmaes")

#: Arguments of the optimisers that :func:`build_optimizer` sets itself (from the task and the top-level keys).
_SET_BY_RUNNER = ("init", "init_w", "init_a", "target", "target_w", "epsilon", "gamma", "epsilon_w", "epsilon_a",
                  "delta", "forced_zero")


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


def algorithm_options(name):
    """The ``algorithm.*`` keys of optimiser ``name`` and their defaults, read from its signature.

    Parameters
    ----------
    name : {"adapter", "reps", "cmaes"}

    Returns
    -------
    dict of str -> default
        The keyword arguments beyond those :func:`build_optimizer` sets, with their defaults
        (empty for REPS).

    Raises
    ------
    ValueError
        For an unknown ``name``.
    """
    if name not in ALGORITHMS:
        raise ValueError(f"algorithm={name!r} is unknown; known: {', '.join(ALGORITHMS)}")
    cls = {"adapter": Adapter, "reps": REPS, "cmaes": CMAES}[name]
    params = inspect.signature(cls).parameters
    return {p: v.default for p, v in params.items() if p not in _SET_BY_RUNNER}


def build_optimizer(task, algorithm, gamma, epsilon_w, epsilon_a, delta):
    """Construct the optimiser named in ``algorithm`` (a mapping with ``name``) for ``task``.

    Parameters
    ----------
    task : Task
    algorithm : dict
        ``name`` in {"adapter", "reps", "cmaes"} plus that optimiser's extra keyword arguments.
    gamma, epsilon_w, epsilon_a, delta : float

    Returns
    -------
    REPS, Adapter or CMAES

    Raises
    ------
    ValueError
        Naming the key, the value and what is allowed: for an unknown ``algorithm`` name, a key that is
        not one of :func:`algorithm_options`, ``algorithm=adapter`` on a task without activations, and
        (from the optimiser) values out of range.
    """
    opts = dict(algorithm)
    name = opts.pop("name")
    known = algorithm_options(name)
    for key in opts:
        if key not in known:
            raise ValueError(f"algorithm.{key} is not a key of algorithm={name}; "
                             f"known: {', '.join(known) if known else '(none)'}")
    if name == "reps":
        return REPS(task.init_policy_w(), epsilon_w, target=task.demo_policy, gamma=gamma, delta=delta,
                    forced_zero=task.forced_zero)
    if name == "adapter":
        if task.activation is None:
            raise ValueError(f"algorithm=adapter needs activations and task={task.name!r} has none; "
                             "allowed: algorithm=reps, or enable the task's activations")
        return Adapter(task.init_policy_w(), task.init_policy_a(), task.demo_policy, gamma, epsilon_w, epsilon_a,
                       delta=delta, forced_zero=task.forced_zero, **opts)
    if name == "cmaes":  # ignores pi_d, epsilon and delta while optimising; the runner still records the KLs
        if gamma != 0:
            raise ValueError(f"gamma={gamma:g} is not allowed with algorithm=cmaes (CMA-ES has no KL penalty); "
                             "allowed: gamma=0")
        return CMAES(task.init_policy_w(), task.init_policy_a(), task.demo_policy, forced_zero=task.forced_zero,
                     **opts)
    raise AssertionError(name)  # unreachable: algorithm_options checked the name


def _has_activations(optimizer):
    """Whether the optimiser asks for ``(w, a)`` pairs (the Adapter; CMA-ES on a task with activations)."""
    return getattr(optimizer, "policy_a", None) is not None


def _combined_policy(task, optimizer):
    """``pi+`` from the current policies (eq. 2.10), or ``pi*`` without activations."""
    if not _has_activations(optimizer):
        return optimizer.policy
    return task.combined_policy(optimizer.policy_w, optimizer.policy_a.mean)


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

    ``info`` has the keys :data:`mpadapt.reps.INFO_KEYS` for either optimiser.
    """
    start = time.perf_counter()
    if _has_activations(optimizer):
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
        (this iteration's seconds in sampling and ``task.evaluate``) and update_s (in the optimiser's ``tell``).
    """
    start = time.perf_counter()
    cfg = dict(task_cfg)
    task = tasks.make(cfg.pop("name"), **cfg)
    rng = make_rng(seed, repeat)
    optimizer = build_optimizer(task, algorithm, gamma, epsilon_w, epsilon_a, delta)
    init_policy = optimizer.policy
    metrics = []
    for it in range(1, int(n_iterations) + 1):
        info, out, evaluate_s, update_s = _step(task, optimizer, int(n_samples), rng)
        combined = _combined_policy(task, optimizer)
        at_mean = task.evaluate(combined.mean[None, :])
        record = {
            "iteration": it,
            "reward_mean": float(np.mean(out["reward"])),
            "reward_max": float(np.max(out["reward"])),
            "reward_policy_mean": float(at_mean["reward"][0]),
            "kl_target": float(info["kl_target"]),
            "kl_combined": float(combined.kl(task.demo_policy)),
            "kl_traj": trajectory_kl_to_target(task, optimizer.policy),
            "kl_traj_combined": trajectory_kl_to_target(task, combined),
            "kl_step": float(info["kl_step"]),
            "kl_step_sample": float(info["kl_step_sample"]),
            "eta_w": float(info["eta_w"]),
            "eta_a": float(info["eta_a"]),
            "ess": float(info["ess"]),
            "collision_rate": _rate(out, "collision", task.has_collisions),
            "success_rate": _rate(out, "success", True),
            "update": str(info["update"]),
            "wall_s": time.perf_counter() - start,
            "evaluate_s": evaluate_s,
            "update_s": update_s,
        }
        metrics.append(record)
        if progress is not None:
            progress(run_id, it, int(n_iterations), record)
    policies = {"demo": task.demo_policy, "demo_replay": task.demo_replay, "init": init_policy,
                "optimized": optimizer.policy, "combined": _combined_policy(task, optimizer)}
    if _has_activations(optimizer):
        policies["activation"] = optimizer.policy_a
    evaluation = [evaluate_policy(task, name, policies[name], eval_samples, rng)
                  for name in ("demo", "demo_replay", "optimized", "combined")]
    basis = None if task.basis is None else (task.basis.t, task.basis.phi)
    return RunResult(metrics, policies, evaluation, basis, time.perf_counter() - start)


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
