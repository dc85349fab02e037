"""Joint trajectories of stored policies from the store alone (hole-reaching, toy and table-wiping figures)."""

from __future__ import annotations

import numpy as np

from mpadapt.primitives import trajectory_moments

from .selection import task_of  # noqa: F401  (re-exported for the figure modules)


def stored_basis(store, run_id):
    """Basis matrix of a run, array, shape (n_steps, n_basis), from basis.parquet."""
    df = store.read_table("basis", [run_id]).sort_values("step")
    return np.stack(df["phi"].to_numpy())


def joint_mean_and_std(store, run_id, policy):
    """Mean and std of the joint trajectories of a stored policy.

    Returns
    -------
    mean, std : array, shape (n_steps, n_dofs)
        From ``policies.parquet`` and ``basis.parquet`` only (eq. A.3 with M = Phi).
    """
    phi = stored_basis(store, run_id)
    pol = store.policies(run_id)[policy]
    return trajectory_moments(phi, pol, pol.dim // phi.shape[1])
