# Thesis 4.1.2: the last joint is stuck at 0; no obstacle; the arm must still reach the hole bottom.
# Keys map one-to-one to mpadapt.tasks.hole_reach.HoleReachBrokenJoint (and HoleReach).
name: hole_reach_broken_joint
broken_joint: 4
n_steps: 200
n_basis: 10
n_demos: 10
demo_seed: 0
link_lengths: [1.0, 1.0, 1.0, 1.0, 1.0]
hole_x: 2.0
hole_width: 0.6
hole_depth: 1.0
obstacle: null
demo_clearance: 0.03
ridge: 1.0e-06
cov_reg: 1.0e-06          # numerical ridge on both demonstration Gaussians
prior: shrinkage          # pi_d, the KL target: shrinkage | floor | ridge (mpadapt.primitives.demo_covariance)
prior_strength: auto      # shrinkage intensity rho (auto = Schaefer-Strimmer estimate) or the floor fraction
goal_tolerance: 0.05      # m: success = collision free and the tip ends this close to the hole bottom
collision_penalty: 1.0
collision_step_cost: 4.0
acc_weight: 1.0e-04
goal_weight: 50.0
init_scale: 4.0
init_scale_basis: [2, 3, 4, 5, 6, 7]
use_activation: true
activation_kind: per_basis
binarize: false
pin_ends: start   # keep the demonstrated start; the end must move (the broken joint cannot reach it)
activation_init_mean: 0.5
activation_init_std: 0.25
activation_cost: 0.0       # reward charged per unit share of basis functions switched to pi* (0: none)
switch_cost: 0.0          # reward charged per switch between pi* and pi_d along the basis index (0: none)
