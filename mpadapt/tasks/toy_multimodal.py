"""The multimodal two-dimensional toy problem of thesis Figure 3.2 (section 3.2).

A square grid of equal Gaussian bumps, all optima equally good,

    R(w) = sum_k height * exp(-||w - c_k||^2 / (2 width^2)),   c_k on the grid, c_k != target_mean,

where the bump at the mean of the demonstrated distribution ``pi_d`` (the
"demonstration that is not available anymore") is left out.  The initial
policy is wide and centred on the plot, so plain REPS may settle on any bump;
the KL penalty ``gamma KL(pi || pi_d)`` should keep our solutions near
``pi_d``.  Activations exist (the Adapter needs a ``lambda(a)``) but do not
act on the reward, as the thesis says for this figure.
"""

from __future__ import annotations

import numpy as np

from .checks import check_float, check_int, check_vector
from .toy import PointToy

__all__ = ["ToyMultimodal"]


class ToyMultimodal(PointToy):
    """Figure 3.2's toy problem: equal bumps on a grid, the one under ``pi_d`` removed.

    Parameters
    ----------
    grid_size : int, >= 2
        Bumps per axis (``grid_size**2`` grid points, one of them removed).
    spacing : float, > 0
        Distance between neighbouring bump centres.
    grid_origin : sequence of 2 floats
        Centre of the lower-left bump.
    width : float, > 0
        Standard deviation of each bump.
    height : float, > 0
        Peak reward of each bump.
    target_mean : sequence of 2 floats
        Mean of ``pi_d``; must be a grid point (its bump is removed).
    target_std : float, > 0
        Standard deviation of ``pi_d`` (isotropic).
    init_mean : sequence of 2 floats
        Mean of the initial ``pi(w)``.
    init_std : float, > 0
        Standard deviation of the initial ``pi(w)`` (isotropic, wide).
    """

    name = "toy_multimodal"
    has_collisions = False

    def __init__(self, grid_size=7, spacing=1.0, grid_origin=(-3.0, -3.0), width=0.2, height=1.0,
                 target_mean=(-2.0, 2.0), target_std=0.6, init_mean=(0.0, 0.0), init_std=3.0):
        n = check_int("grid_size", grid_size, 2)
        self.spacing = check_float("spacing", spacing, 0.0, lo_open=True)
        self.width = check_float("width", width, 0.0, lo_open=True)
        self.height = check_float("height", height, 0.0, lo_open=True)
        origin = check_vector("grid_origin", grid_origin, 2)
        target_mean = check_vector("target_mean", target_mean, 2)
        target_std = check_float("target_std", target_std, 0.0, lo_open=True)
        init_mean = check_vector("init_mean", init_mean, 2)
        init_std = check_float("init_std", init_std, 0.0, lo_open=True)
        idx = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2)
        grid = origin + self.spacing * idx
        gap = np.linalg.norm(grid - target_mean, axis=1)
        if gap.min() > 1e-9 * self.spacing:
            raise ValueError(f"task.target_mean={target_mean.tolist()!r} must be a grid point "
                             f"(grid_origin + spacing * (i, j), 0 <= i, j < grid_size = {n})")
        #: array, shape (grid_size**2 - 1, 2): centres of the bumps that are present
        self.centers = grid[gap > 1e-9 * self.spacing]
        self.removed = grid[np.argmin(gap)]
        self._set_policies(target_mean, target_std, init_mean, init_std)

    def nearest_center(self, w):
        """Index of the nearest present bump per sample: array, shape (n,) int."""
        d2 = np.sum((np.asarray(w, float)[:, None, :] - self.centers[None]) ** 2, axis=2)
        return np.argmin(d2, axis=1)

    def evaluate_weights(self, w):
        """Reward of the module docstring, and the distance to the nearest bump.

        Parameters
        ----------
        w : array, shape (n, 2)

        Returns
        -------
        dict with ``reward`` (n,), ``collision`` (n,) all False, ``bump_distance`` (n,)
        (distance to the nearest present bump centre) and ``target_mahalanobis`` (n,)
        (Mahalanobis distance to the mean of ``pi_d`` under ``pi_d``).
        """
        w = np.asarray(w, float)
        d2 = np.sum((w[:, None, :] - self.centers[None]) ** 2, axis=2)  # (n, n_bumps)
        reward = self.height * np.exp(-0.5 * d2 / self.width ** 2).sum(axis=1)
        diff = w - self.demo_policy.mean
        maha = np.sqrt(np.einsum("ni,ij,nj->n", diff, np.linalg.inv(self.demo_policy.cov), diff))
        return {"reward": reward, "collision": np.zeros(w.shape[0], bool),
                "bump_distance": np.sqrt(d2.min(axis=1)), "target_mahalanobis": maha}
