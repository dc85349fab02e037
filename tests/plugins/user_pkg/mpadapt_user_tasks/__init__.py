"""A user's own package: a task (a point that should land on a ring of radius ``radius``) and a method."""

import numpy as np

from mpadapt import Gaussian
from mpadapt.methods import Method
from mpadapt.tasks import Task


class RingReach(Task):
    """w = a 2-D point; reward ``-(|w| - radius)^2``; pi_d around (demo_x, 0)."""

    name = "ring_reach"
    dim_w = 2

    def __init__(self, radius=2.0, demo_x=0.5, demo_std=0.5):
        self.radius = float(radius)
        self.demo_policy = Gaussian([float(demo_x), 0.0], float(demo_std) ** 2 * np.eye(2))

    def evaluate_weights(self, w):
        gap = np.abs(np.linalg.norm(w, axis=1) - self.radius)
        return {"reward": -gap ** 2, "success": gap < 0.1, "gap": gap}


class HillClimb(Method):
    """pi(w) moves to the best sample of each iteration, its covariance shrunk by ``shrink`` (algorithm=hill_climb)."""

    def __init__(self, task, shrink=0.8):
        self.policy, self.shrink = task.init_policy_w(), float(shrink)

    def ask(self, n, rng):
        return self.policy.sample(n, rng)

    def tell(self, w, rewards):
        old = self.policy
        self.policy = Gaussian(w[np.argmax(rewards)], self.shrink * old.cov)
        return {"kl_step": self.policy.kl(old)}
