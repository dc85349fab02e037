# ProMP conditioning (Paraschos et al. 2013, eq. (5)-(6)): pi_d conditioned on the task's hand-chosen via-points
# (task.conditioning_spec), in one Gaussian update; no rollouts.  docs/methods.md says what each task conditions on.
name: conditioning
joint_std: 1.0e-03   # rad: standard deviation of a joint-space via-point
point_std: 1.0e-03   # m: standard deviation of a task-space via-point, per coordinate
clearance: null      # m: how far the via-point clears the obstacle (null: the task's default, 0.1 hole, 0.02 table)
tolerance: 5.0e-03   # m: iterate the linearisation until the mean's point is this close to a task-space via-point
