# Thesis 4.1 / 4.1.1: planar 5-link arm into a 0.6 m hole past a 1 x 1 m block (obstacle study).
# Keys map one-to-one to mpadapt.tasks.hole_reach.HoleReach.
name: hole_reach
n_steps: 200
n_basis: 10
n_demos: 10
demo_seed: 0
link_lengths: [1.0, 1.0, 1.0, 1.0, 1.0]
hole_x: 2.0
hole_width: 0.6
hole_depth: 1.0
obstacle: [2.5, 3.0, 3.5, 4.0]  # [x_min, y_min, x_max, y_max]; null = no obstacle
demo_clearance: 0.03
ridge: 1.0e-06
cov_reg: 1.0e-06          # numerical ridge on both demonstration Gaussians
prior: shrinkage          # pi_d, the KL target: shrinkage | floor | ridge (mpadapt.primitives.demo_covariance)
prior_strength: auto      # shrinkage intensity rho (auto = Schaefer-Strimmer estimate) or the floor fraction
goal_tolerance: 0.05      # m: success = collision free and the tip ends this close to the hole bottom
collision_penalty: 1.0
collision_step_cost: 4.0
acc_weight: 1.0e-04
goal_weight: 0.0  # start and goal are kept by the combination with pi_d (thesis 4.1.1)
init_scale: 4.0
init_scale_basis: [2, 3, 4, 5, 6, 7]
use_activation: true
activation_kind: per_basis
binarize: true
pin_ends: true
activation_init_mean: 0.5
activation_init_std: 0.25
activation_cost: 0.0       # reward charged per unit share of basis functions switched to pi* (0: none)
switch_cost: 0.0          # reward charged per switch between pi* and pi_d along the basis index (0: none)
