"""The two-dimensional toy problem of thesis Figure 3.3.

A quadratic reward with an additional circular discontinuity:

    R(w) = -||w - optimum||^2 - disc_penalty * [ ||w - disc_center|| < disc_radius ],

a target ``pi_d`` away from the optimum, and activations that do not affect
the reward (the figure studies gamma alone).
"""

from __future__ import annotations

import numpy as np

from ..combination import ActivationMap
from ..gaussian import Gaussian
from .base import Task
from .checks import check_float, check_vector

__all__ = ["PointToy", "ToyGamma"]


class PointToy(Task):
    """A 2-D toy whose activations do not act: ``pi(w)`` alone is studied (Figures 3.2 and 3.3).

    Subclasses call :meth:`_set_policies` and implement ``evaluate_weights``; the combined policy is
    ``pi*`` itself (all activations 1).
    """

    has_collisions = False

    def _set_policies(self, target_mean, target_std, init_mean, init_std):
        """``pi_d = N(target_mean, target_std^2 I)``, the initial ``N(init_mean, init_std^2 I)``, inert activations."""
        self.dim_w = 2
        self.demo_policy = Gaussian(target_mean, target_std ** 2 * np.eye(2))
        self._init = Gaussian(init_mean, init_std ** 2 * np.eye(2))
        self.activation = ActivationMap("constant", n_dofs=2, n_basis=1)

    def init_policy_w(self):
        """Gaussian: the wide initial policy."""
        return self._init

    def activation_matrix(self, a):
        """All ones: the activations do not act here, so the combined policy is ``pi*`` itself."""
        return np.ones((np.atleast_2d(a).shape[0], self.dim_w))

    def evaluate(self, w, a=None, rng=None):
        """Score ``w`` (activations have no effect on this reward)."""
        w = np.atleast_2d(np.asarray(w, float))
        if w.shape[1] != self.dim_w:
            raise ValueError(f"{self.name}: w must have {self.dim_w} columns, got {w.shape[1]}")
        return self.evaluate_weights(w)


class ToyGamma(PointToy):
    """Figure 3.3's toy problem.

    Parameters
    ----------
    optimum : sequence of 2 floats
        Maximiser of the quadratic part.
    target_mean : sequence of 2 floats
        Mean of ``pi_d``.
    target_std : float
        Standard deviation of ``pi_d`` (isotropic).
    disc_center : sequence of 2 floats
    disc_radius : float, > 0
    disc_penalty : float
        Reward drop inside the disc (the discontinuity).
    init_std : float, > 0
        Standard deviation of the initial ``pi(w)`` (centred on ``target_mean``),
        much wider than ``pi_d`` as in the figure.
    """

    name = "toy_gamma"
    has_collisions = False

    def __init__(self, optimum=(2.0, 2.0), target_mean=(-1.0, -1.0), target_std=0.3, disc_center=(0.5, 0.5),
                 disc_radius=0.8, disc_penalty=4.0, init_std=2.0):
        target_std = check_float("target_std", target_std, 0.0, lo_open=True)
        self.disc_radius = check_float("disc_radius", disc_radius, 0.0, lo_open=True)
        init_std = check_float("init_std", init_std, 0.0, lo_open=True)
        self.disc_penalty = check_float("disc_penalty", disc_penalty)
        self.optimum = check_vector("optimum", optimum, 2)
        target_mean = check_vector("target_mean", target_mean, 2)
        self.disc_center = check_vector("disc_center", disc_center, 2)
        self._set_policies(target_mean, target_std, target_mean, init_std)

    def evaluate_weights(self, w):
        """Reward of the module docstring; also ``in_disc`` (n,) bool.

        Parameters
        ----------
        w : array, shape (n, 2)

        Returns
        -------
        dict with ``reward`` (n,), ``collision`` (n,) all False, ``in_disc`` (n,)
        """
        quad = -np.sum((w - self.optimum) ** 2, axis=1)
        in_disc = np.sum((w - self.disc_center) ** 2, axis=1) < self.disc_radius ** 2
        return {"reward": quad - self.disc_penalty * in_disc, "collision": np.zeros(w.shape[0], bool),
                "in_disc": in_disc}
