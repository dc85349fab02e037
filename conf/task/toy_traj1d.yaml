# Thesis Figures 2.1 and 3.4: a 1-D trajectory (m, over 1 s) past a restricted area, a rectangle in (time, y).
# Keys map one-to-one to mpadapt.tasks.toy_traj1d.ToyTraj1D.
name: toy_traj1d
n_steps: 100
n_basis: 15
n_demos: 8
demo_seed: 0
demo_height: 1.0          # m: mean height of the demonstrated arc offset + height sin(pi t) + wiggle sin(2 pi t)
demo_height_std: 0.08
demo_offset_std: 0.08
demo_wiggle_std: 0.04
obstacle: [0.35, 0.7, 0.65, 2.0]  # [t_min, y_min, t_max, y_max] in (s, m); null = no obstacle
ridge: 1.0e-06
cov_reg: 1.0e-06          # numerical ridge on both demonstration Gaussians
prior: shrinkage          # pi_d, the KL target: shrinkage | floor | ridge (mpadapt.primitives.demo_covariance)
prior_strength: auto
collision_penalty: 1.0    # reward - penalty for any step inside the rectangle
collision_step_cost: 4.0  # ... - cost * fraction of the steps inside it
acc_weight: 1.0e-04       # ... - weight * mean squared acceleration (m^2/s^4; about 90 for pi_d's mean)
init_scale: 4.0           # initial pi(w): pi_d's covariance times 4 (standard deviations doubled)
use_activation: true      # false: no lambda(a) (Figure 3.4; run with algorithm=reps)
pin_ends: true            # pi+ has pi_d's positions and velocities at the first and last step
activation_steepness: 30.0
activation_init_mean: [0.25, 0.75]  # (t_on, t_off) of the difference of sigmoids, phase units
activation_init_std: [0.1, 0.1]
