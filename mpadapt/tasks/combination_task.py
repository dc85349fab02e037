"""Two planar primitives for thesis Figure 3.1 (section 3.1): one moves up, one moves right.

Both are Gaussians over the joint-major weights of a 2-D trajectory (x, y) on an
RBF basis (eq. 2.1).  The mean of "right" follows ``x(t) = reach s(t)``, ``y = 0``
and that of "up" ``x = 0``, ``y(t) = reach s(t)``, with the minimum-jerk profile
``s(t) = 10 t^3 - 15 t^4 + 6 t^5``.  Each varies in the direction it moves
(amplitude std ``std_move``, relative to ``reach``) and little in the other
(per-weight std ``std_still``), as demonstrations of such movements would.
Neither reaches the upper right corner ``(reach, reach)``; their
combination (eq. 2.10) can.

The task is a container for the two primitives: the initial ``pi(w)`` is
"right" (the ``pi*`` side of eq. 2.10) and ``pi_d`` is "up", so any run stores
both (its ``init`` and ``demo`` policies) with the basis; Figure 3.1 combines
and blends them from the store.  The reward is minus the distance of the
final point to the corner, so a run also has something to optimise.
"""

from __future__ import annotations

import numpy as np

from ..gaussian import Gaussian
from ..primitives import RBFBasis, fit_weights
from .base import Task
from .checks import check_float, check_int

__all__ = ["PrimitiveCombination", "min_jerk"]


def min_jerk(t):
    """The minimum-jerk profile ``10 t^3 - 15 t^4 + 6 t^5`` on [0, 1]: array like ``t``."""
    t = np.asarray(t, float)
    return 10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5


class PrimitiveCombination(Task):
    """Figure 3.1's two planar primitives ("right" is ``init_policy_w``, "up" is ``demo_policy``).

    Parameters
    ----------
    n_basis : int, >= 2
        Basis functions per dimension.
    n_steps : int, >= 2
        Time steps of the phase grid.
    reach : float, > 0
        Length of each movement; the corner is ``(reach, reach)``.
    std_move : float, > 0
        Standard deviation of the movement's amplitude, relative to ``reach``.
    std_still : float, > 0
        Standard deviation of each weight (in units of ``reach``), in both dimensions.
    """

    name = "combination"
    has_collisions = False
    n_dofs = 2

    def __init__(self, n_basis=8, n_steps=60, reach=1.0, std_move=0.1, std_still=0.02):
        n_basis = check_int("n_basis", n_basis, 2)
        n_steps = check_int("n_steps", n_steps, 2)
        self.reach = check_float("reach", reach, 0.0, lo_open=True)
        std_move = check_float("std_move", std_move, 0.0, lo_open=True)
        std_still = check_float("std_still", std_still, 0.0, lo_open=True)
        self.basis = RBFBasis(n_basis, n_steps)
        self.dim_w = 2 * n_basis
        profile = fit_weights(self.basis, self.reach * min_jerk(self.basis.t)[:, None])  # (n_basis,)
        self.corner = np.array([self.reach, self.reach])
        self.right = self._primitive(0, profile, std_move, std_still * self.reach)
        self.up = self._primitive(1, profile, std_move, std_still * self.reach)
        self.demo_policy = self.up

    def _primitive(self, dof, profile, std_move, std_still):
        """Gaussian moving along ``dof`` (0 = x, 1 = y): amplitude variation there, small noise everywhere."""
        n = self.basis.n_basis
        mean = np.zeros(self.dim_w)
        mean[dof * n:(dof + 1) * n] = profile
        cov = std_still ** 2 * np.eye(self.dim_w)
        cov[dof * n:(dof + 1) * n, dof * n:(dof + 1) * n] += std_move ** 2 * np.outer(profile, profile)
        return Gaussian(mean, cov)

    def init_policy_w(self):
        """Gaussian: the "right" primitive."""
        return self.right

    def evaluate_weights(self, w):
        """Reward ``-||y(1) - corner||`` and the final point.

        Parameters
        ----------
        w : array, shape (n, 2 n_basis)

        Returns
        -------
        dict with ``reward`` (n,), ``collision`` (n,) all False, ``corner_distance`` (n,),
        ``end_x`` (n,), ``end_y`` (n,).
        """
        end = self.basis.trajectories(np.asarray(w, float), 2)[:, -1, :]  # (n, 2)
        dist = np.linalg.norm(end - self.corner, axis=1)
        return {"reward": -dist, "collision": np.zeros(end.shape[0], bool), "corner_distance": dist,
                "end_x": end[:, 0], "end_y": end[:, 1]}
