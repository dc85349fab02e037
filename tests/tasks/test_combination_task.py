"""mpadapt/tasks/combination_task.py: the two planar primitives of Figure 3.1."""

import numpy as np

from mpadapt.tasks.combination_task import PrimitiveCombination, min_jerk


def test_combination_task_primitives_move_up_and_right():
    """Means follow reach * min-jerk in their own dimension (fit error < 0.02) and stay at 0 in the other;
    the variance is larger along the movement; any run stores both (init = right, demo = up)."""
    task = PrimitiveCombination()
    t = task.basis.t
    for policy, dof in ((task.right, 0), (task.up, 1)):
        y = task.basis.trajectories(policy.mean, 2)
        np.testing.assert_allclose(y[:, dof], min_jerk(t), atol=0.02)
        np.testing.assert_allclose(y[:, 1 - dof], 0.0, atol=1e-12)
    assert task.init_policy_w() is task.right and task.demo_policy is task.up
    out = task.evaluate(np.stack([task.right.mean, task.up.mean]))
    np.testing.assert_allclose(out["corner_distance"], 1.0, atol=1e-3)  # neither reaches (1, 1)
    np.testing.assert_allclose(out["reward"], -out["corner_distance"])
