"""``task=gym``: adapt a parameter vector on an episodic black-box gymnasium environment.

The environment's action *is* the parameter vector ``w`` (as in fancy_gym's ``ProMP``
/ ``DMP`` environments, where one step executes a whole movement primitive): one
episode per sample, the action ``w`` at every step until the episode ends (one step
for a black-box environment), and the return as the reward.

``mpadapt run task=gym task.env_id=fancy_ProMP/HoleReacher-v0 algorithm=reps``

The KL target ``pi_d`` comes from the config: a Gaussian (``task.demo_mean`` with
``task.demo_std`` or ``task.demo_cov``), or a file of demonstrated parameter vectors
(``task.demo_file``: ``.npy`` or whitespace/comma separated text, one vector a row),
fitted with a shrinkage prior (:func:`mpadapt.primitives.demo_covariance`).  Without
either, ``pi_d`` is the initial policy (``task.init_mean``, ``task.init_std``), so
``gamma > 0`` keeps the search near where it started.

Episodes are seeded from ``task.episode_seed`` and a counter of episodes, drawn in
the calling process, so the returns do not depend on ``task.n_jobs``.  With
``task.n_jobs`` other than 1 a batch is spread over processes with joblib, but only
when it pays: once a serial batch has taken longer than ``task.parallel_above_s``.
``task.n_jobs`` is left out of the run identity (it does not change results).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..gaussian import Gaussian
from .base import Task

__all__ = ["GymTask", "run_episodes"]

_ENVS = {}  # (env_id, kwargs) -> env, one per process


def _env(env_id, env_kwargs):
    key = (env_id, json.dumps(env_kwargs, sort_keys=True))
    if key not in _ENVS:
        import gymnasium as gym

        from . import import_module

        if ":" in env_id:  # "module:Id": the module registers Id; found in the current folder too
            import_module(env_id.split(":")[0])
        elif env_id.startswith("fancy"):  # fancy_gym registers its environments on import
            try:
                import fancy_gym  # noqa: F401
            except ImportError:
                pass
        _ENVS[key] = gym.make(env_id, **env_kwargs)
    return _ENVS[key]


def run_episodes(env_id, env_kwargs, w, seeds, max_steps):
    """Returns, lengths and successes (NaN where the env reports none) of one episode per row of ``w``."""
    env = _env(env_id, env_kwargs)
    shape = env.action_space.shape
    out = np.empty((w.shape[0], 3))
    for i, (action, seed) in enumerate(zip(w, seeds, strict=True)):
        env.reset(seed=int(seed))
        action = np.asarray(action, dtype=env.action_space.dtype).reshape(shape)
        total, steps, info, done = 0.0, 0, {}, False
        while not done and steps < max_steps:
            _, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            steps += 1
            done = terminated or truncated
        success = info.get("is_success", info.get("success")) if isinstance(info, dict) else None
        if success is not None:  # black-box wrappers report it per step of the primitive: the last counts
            success = np.asarray(success, dtype=float).reshape(-1)
            success = success[-1] if success.size else None
        out[i] = total, steps, np.nan if success is None else success
    return out


def _prior_from_file(path, dim, cov_reg):
    from ..primitives import demo_covariance

    path = Path(path).expanduser()
    if not path.is_file():
        raise ValueError(f"task.demo_file={str(path)!r} does not exist")
    w = np.load(path) if path.suffix == ".npy" else np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None)
    w = np.atleast_2d(np.asarray(w, dtype=float))
    if w.shape[1] != dim:
        raise ValueError(f"task.demo_file={str(path)!r} has vectors of dimension {w.shape[1]}; the action has {dim}")
    if w.shape[0] < 2:
        raise ValueError(f"task.demo_file={str(path)!r} has {w.shape[0]} vector; allowed: 2 or more")
    cov, _ = demo_covariance(w, 1, cov_reg=cov_reg)  # shrinkage towards the diagonal (auto intensity)
    return Gaussian(w.mean(axis=0), cov)


def _vector(value, dim, key, default=None):
    if value is None:
        return default
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape[0] == 1:
        v = np.full(dim, v[0])
    if v.shape[0] != dim or not np.all(np.isfinite(v)):
        raise ValueError(f"task.{key}={value!r} is not allowed; allowed: a number or a list of {dim} numbers")
    return v


class GymTask(Task):
    """One gymnasium episode per sample; reward = the episode's return.

    Parameters
    ----------
    env_id : str
        A registered gymnasium id (``"module:Id-v0"`` imports ``module`` first, which may register it).
    env_kwargs : dict, optional
        Keyword arguments of ``gymnasium.make``.
    init_mean, init_std : number or list, optional
        The initial policy ``N(init_mean, diag(init_std^2))``; default: the centre of a bounded
        action space and a quarter of its range, else 0 and 1.  Default with a demo prior: the prior.
    demo_mean, demo_std, demo_cov : optional
        A Gaussian KL target: mean with per-dimension std (number or list) or a full covariance.
    demo_file : str, optional
        A file of demonstrated parameter vectors; the KL target is their mean with a shrinkage covariance.
    episode_seed : int
        Base seed of the episodes' ``reset(seed=...)``.
    max_steps : int
        Steps per episode at most (the action is repeated until the episode ends).
    n_jobs : int
        Processes for a batch (joblib; -1 = all cores); 1 = in this process.
    parallel_above_s : float
        Go parallel only once a serial batch has taken longer than this.
    cov_reg : float
        Ridge on the covariance fitted from ``demo_file``.
    """

    name = "gym"
    operational_keys = ("n_jobs",)  # processes per batch: results are the same either way

    def __init__(self, env_id=None, env_kwargs=None, init_mean=None, init_std=None, demo_mean=None, demo_std=None,
                 demo_cov=None, demo_file=None, episode_seed=0, max_steps=1000, n_jobs=1, parallel_above_s=1.0,
                 cov_reg=1e-6):
        if not env_id or not isinstance(env_id, str):
            raise ValueError("task.env_id is missing; allowed: a gymnasium id, e.g. task.env_id=Pendulum-v1")
        self.env_id, self.env_kwargs = env_id, dict(env_kwargs or {})
        try:
            env = _env(env_id, self.env_kwargs)
        except ImportError as exc:
            raise ValueError(f"task.env_id={env_id!r}: {exc} (pip install 'mpadapt[dev]' for gymnasium, "
                             "'mpadapt[fancy]' for fancy_gym)") from None
        except Exception as exc:  # gymnasium's errors for unknown ids, bad kwargs
            raise ValueError(f"task.env_id={env_id!r}: {type(exc).__name__}: {exc}") from None
        space = env.action_space
        if getattr(space, "shape", None) is None or not np.issubdtype(space.dtype, np.floating):
            raise ValueError(f"task.env_id={env_id!r} has action space {space}; allowed: a continuous Box")
        self.dim_w = int(np.prod(space.shape))
        self.name = f"gym:{env_id}"
        low, high = np.asarray(space.low, float).reshape(-1), np.asarray(space.high, float).reshape(-1)
        bounded = np.all(np.isfinite(low)) and np.all(np.isfinite(high))
        for key, value, kind in (("episode_seed", episode_seed, int), ("max_steps", max_steps, int),
                                 ("n_jobs", n_jobs, int), ("parallel_above_s", parallel_above_s, float)):
            try:
                kind(value)
            except (TypeError, ValueError):
                allowed = "an integer" if kind is int else "a number"
                raise ValueError(f"task.{key}={value!r} is not allowed; allowed: {allowed}") from None
        self.episode_seed, self.max_steps = int(episode_seed), int(max_steps)
        self.n_jobs, self.parallel_above_s = int(n_jobs), float(parallel_above_s)
        if self.max_steps < 1 or self.n_jobs == 0:
            raise ValueError("task.max_steps must be >= 1 and task.n_jobs an integer >= 1 or -1")
        demo = None
        if demo_file is not None:
            demo = _prior_from_file(demo_file, self.dim_w, float(cov_reg))
        elif demo_mean is not None:
            mean = _vector(demo_mean, self.dim_w, "demo_mean")
            if demo_cov is not None:
                cov = np.asarray(demo_cov, dtype=float)
                if cov.shape != (self.dim_w, self.dim_w):
                    raise ValueError(f"task.demo_cov must be {self.dim_w} x {self.dim_w}, got shape {cov.shape}")
            else:
                cov = np.diag(_vector(demo_std if demo_std is not None else 1.0, self.dim_w, "demo_std") ** 2)
            demo = Gaussian(mean, cov)
        elif demo_std is not None or demo_cov is not None:
            raise ValueError("task.demo_std / task.demo_cov need task.demo_mean")
        centre = 0.5 * (low + high) if bounded else np.zeros(self.dim_w)
        spread = 0.25 * (high - low) if bounded else np.ones(self.dim_w)
        if demo is not None and init_mean is None and init_std is None:
            self._init = demo
        else:
            base_mean = demo.mean if demo is not None else centre
            base_std = np.sqrt(np.diag(demo.cov)) if demo is not None else spread
            std = _vector(init_std, self.dim_w, "init_std", base_std)
            if np.any(std <= 0):
                raise ValueError(f"task.init_std={init_std!r} is not allowed; allowed: numbers > 0")
            self._init = Gaussian(_vector(init_mean, self.dim_w, "init_mean", base_mean), np.diag(std ** 2))
        self.demo_policy = demo if demo is not None else self._init
        self.kl_target_source = "demo_file" if demo_file is not None else "config" if demo is not None else "init"
        self._episodes = 0
        self._serial_s = 0.0

    def init_policy_w(self):
        """The initial policy (``init_mean``/``init_std``; the demo prior when only that is given)."""
        return self._init

    def _seeds(self, n):
        seq = np.random.SeedSequence(self.episode_seed, spawn_key=(self._episodes,))
        self._episodes += 1
        return seq.generate_state(n, dtype=np.uint32)

    def evaluate_weights(self, w):
        w = np.atleast_2d(np.asarray(w, dtype=float))
        seeds = self._seeds(w.shape[0])
        n_jobs = self.n_jobs
        if n_jobs != 1 and self._serial_s > self.parallel_above_s and w.shape[0] > 1:
            from joblib import Parallel, cpu_count, delayed

            k = min(w.shape[0], cpu_count() if n_jobs < 0 else n_jobs)
            chunks = np.array_split(np.arange(w.shape[0]), k)
            parts = Parallel(n_jobs=k)(delayed(run_episodes)(self.env_id, self.env_kwargs, w[c], seeds[c],
                                                             self.max_steps) for c in chunks)
            out = np.concatenate(parts)
        else:
            start = time.perf_counter()
            out = run_episodes(self.env_id, self.env_kwargs, w, seeds, self.max_steps)
            self._serial_s = max(self._serial_s, time.perf_counter() - start)
        result = {"reward": out[:, 0], "episode_length": out[:, 1]}
        if not np.all(np.isnan(out[:, 2])):
            result["success"] = np.nan_to_num(out[:, 2]) > 0.5
        return result

    def describe(self):
        return dict(super().describe(), env_id=self.env_id, kl_target=self.kl_target_source)
