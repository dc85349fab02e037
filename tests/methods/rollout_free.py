"""The smallest rollout-free method: it returns pi_d unchanged (algorithm.target=tests.methods.rollout_free:DemoPrior).

It asks for no rollouts (``rollouts = False``), so the runner calls ``solve`` once and still evaluates the
policy by sampling it with the task's ``evaluate``.  ``shrink`` scales pi_d's covariance, so that a test can
tell the method's policy from pi_d's.
"""

from mpadapt import Gaussian
from mpadapt.methods import Method


class DemoPrior(Method):
    """pi(w) = pi_d with its covariance scaled by ``shrink``; reads ``gamma`` (to show that it may)."""

    rollouts = False

    def __init__(self, task, gamma, shrink=1.0):
        if not shrink > 0:
            raise ValueError(f"algorithm.shrink={shrink!r} is out of range; allowed: a number > 0")
        self.target, self.shrink, self.gamma = task.demo_policy, float(shrink), float(gamma)
        self.policy = task.init_policy_w()
        self.solved = 0

    def solve(self, rng):
        old = self.policy
        self.policy = Gaussian(self.target.mean, self.shrink * self.target.cov) if self.shrink != 1.0 else self.target
        self.solved += 1
        return {"kl_step": self.policy.kl(old), "update": "ok", "gamma_seen": self.gamma, "rng_draw": rng.random()}


TARGET = "tests.methods.rollout_free:DemoPrior"


def tiny_cfg(root, **kw):
    """A normalisable run config of ``DemoPrior`` on toy_gamma (plain dict, as Hydra would resolve it)."""
    cfg = {"task": {"name": "toy_gamma"}, "algorithm": {"name": "demo_prior", "target": TARGET, "shrink": 1.0},
           "gamma": 0.0, "epsilon": 0.5, "epsilon_w": 0.5, "epsilon_a": 0.5, "delta": 0.0, "n_samples": 20,
           "n_iterations": 2, "eval_samples": 50, "seed": 0, "repeats": 1, "n_jobs": 1, "dask_address": None,
           "results_dir": str(root), "verbose": 0, "experiment": None, "report": None}
    cfg.update(kw)
    return cfg

