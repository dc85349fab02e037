"""A small black-box gymnasium environment for the task=gym tests: the action is the parameter vector.

``gymnasium.make("tests.plugins.envs:ParamTarget-v0")`` imports this module, which registers the id.
"""

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class ParamTarget(gym.Env):
    """One step per episode: return ``-||a - target||^2`` plus seeded noise; success within 0.5 of the target."""

    def __init__(self, dim=3, noise=0.1):
        self.dim, self.noise = int(dim), float(noise)
        self.action_space = spaces.Box(-5.0, 5.0, (self.dim,), np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float64)
        self.target = np.linspace(1.0, 2.0, self.dim)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1), {}

    def step(self, action):
        err = np.asarray(action, float) - self.target
        reward = -float(err @ err) + self.noise * float(self.np_random.standard_normal())
        return np.zeros(1), reward, True, False, {"is_success": bool(np.linalg.norm(err) < 0.5)}


class Walk(gym.Env):
    """Several steps per episode (the action is repeated): each step pays ``-|a - 1|``, 5 steps."""

    def __init__(self):
        self.action_space = spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float64)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1), {}

    def step(self, action):
        self.t += 1
        return np.zeros(1), -float(np.abs(np.asarray(action) - 1.0).sum()), False, self.t >= 5, {}


for _id, _cls in (("ParamTarget-v0", ParamTarget), ("Walk-v0", Walk)):
    if _id not in gym.registry:
        gym.register(_id, entry_point=_cls)
