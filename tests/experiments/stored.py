"""What the store holds, read directly for the figure tests (no figure module's selection code)."""

import numpy as np


def toy_runs(store, algorithm):
    """The runs of task toy_traj1d with ``algorithm``, in seed and repeat order."""
    runs = store.runs_frame()
    runs = runs[(runs["task.name"] == "toy_traj1d") & (runs["algorithm.name"] == algorithm)]
    return runs.sort_values(["seed", "repeat"])


def basis(store, run_id):
    """The basis matrix a run stored, shape (n_steps, n_basis)."""
    frame = store.read_table("basis", [run_id]).sort_values("step")
    return np.stack(frame["phi"].to_numpy())
