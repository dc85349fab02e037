# Thesis 4.2: a KUKA LBR iiwa 14 picks up a sponge and wipes the table around items (Figure 4.5).
# Keys map one-to-one to mpadapt.tasks.table_wipe.TableWipe.
name: table_wipe
n_steps: 200
n_basis: 50               # per joint: 350 weights, 50 activations
n_demos: 3                # the thesis's three kinesthetic demonstrations (synthesised, IK)
demo_seed: 0
n_strokes: 4
table_height: 0.0         # m, table top in the robot's base frame
sponge_offset: 0.045      # m, sponge centre below the flange
sponge_radius: 0.03       # m, the sponge is a sphere for collisions and contact
boxes:                    # [x, y, yaw_deg, size_x, size_y, height] (m, deg), standing on the table
  - [0.515, -0.02, 0.0, 0.04, 0.06, 0.10]
cylinders: []             # [x, y, radius, height], e.g. a cup [0.60, 0.12, 0.035, 0.10]
contact_tolerance: 0.01   # m: the sponge is on the table when its centre is this close to table + radius
contact_success: 0.9      # a sample is "in contact" when this share of the contact steps is
ridge: 1.0e-06
cov_reg: 1.0e-06
prior: shrinkage          # pi_d, the KL target: shrinkage | floor | ridge (mpadapt.primitives.demo_covariance)
prior_strength: auto
collision_penalty: 1.0
collision_step_cost: 40.0 # graded: mean over steps of the penetration depth / sponge radius
contact_weight: 1.0       # mean over contact steps of ((z - z_contact) / contact_tolerance)^2
acc_weight: 1.0e-06       # acc_cost of pi_d's mean is about 1.4e5 rad^2/s^4
joint_limit_weight: 10.0
use_activation: true
activation_kind: per_basis
binarize: true
pin_ends: true
activation_init_mean: 0.5
activation_init_std: 0.25
activation_cost: 0.0       # reward charged per unit share of basis functions switched to pi* (0: none)
switch_cost: 0.0          # reward charged per switch between pi* and pi_d along the basis index (0: none)
