"""Runs with known numbers written straight to a store, for the catalog tests and their writer processes.

A module of its own so that a writer process imports only numpy and the store, not the test module's imports.
"""

import numpy as np

from mpadapt.gaussian import Gaussian

TOY = {"name": "toy_gamma", "optimum": [2.0, 2.0]}


def write(store, rid, n_iter=3, algorithm="adapter", gamma=0.0, extra_metric=None, basis=False, **config):
    """Write one run with known numbers: reward_mean = -1/iteration, kl_target = 10 x iteration."""
    metrics = [{"iteration": i, "reward_mean": -1.0 / i, "kl_target": 10.0 * i} for i in range(1, n_iter + 1)]
    if extra_metric:
        for m in metrics:
            m[extra_metric] = 0.5
    ev = [{"policy": p, "n_samples": 10, "collision_free_rate": 0.25 * k, "success_rate": float("nan")}
          for k, p in enumerate(("demo", "optimized", "combined"))]
    cfg = {"task": dict(TOY), "algorithm": {"name": algorithm}, "gamma": gamma, "n_iterations": n_iter, "seed": 0,
           "repeat": 0, "experiment": None, **config}
    pol = {"optimized": Gaussian(np.arange(2.0), np.eye(2))}
    store.write_run(rid, {"config": cfg, "wall_s": 0.5}, metrics, pol, ev,
                    (np.linspace(0, 1, 4), np.eye(4)[:, :3]) if basis else None)
