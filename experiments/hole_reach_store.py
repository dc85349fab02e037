"""Rebuild what hole-reaching figures need from the store alone: the task geometry and trajectories."""

from __future__ import annotations

import numpy as np

from mpadapt import tasks


def task_of(store, run_id):
    """The task object a run was made with (from its manifest's config)."""
    cfg = dict(store.manifest(run_id)["config"]["task"])
    return tasks.make(cfg.pop("name"), **cfg)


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
    n_basis = phi.shape[1]
    n_dofs = pol.dim // n_basis
    mean = phi @ pol.mean.reshape(n_dofs, n_basis).T
    cov = pol.cov.reshape(n_dofs, n_basis, n_dofs, n_basis)
    var = np.einsum("ts,jsjr,tr->tj", phi, cov, phi)
    return mean, np.sqrt(np.maximum(var, 0.0))
