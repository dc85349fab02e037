# @package _global_
# Thesis 4.2 / Figure 4.5 and table4_5: table wiping with a 7-DOF arm (simulated KUKA LBR iiwa 14), an item on
# the wiping path; 350 weights, 30 iterations x 500 samples, no covariance limiter (delta = 0), as in the thesis;
# 5 repeats.  The activations are the thesis's difference of sigmoids (Fig 2.1: one window (t_on, t_off), 352
# parameters) instead of its 50 binarised per-basis activations (400 parameters): paired over these 5 repeats
# they switch pi* on for 4 % of the basis functions outside the region that needs adapting instead of 35 %, match
# pi_d on 94 % of the steps outside it instead of 50 %, with contact +1.4 points and KL(pi+ || pi_d) -290 (both
# significant) and collision free 88 +- 2 % instead of 84 +- 10 % (docs: reproducing.md, the activation
# ablation; task.activation_kind=per_basis gives the thesis's).  Ours: the Adapter (learned activations);
# REPS: algorithm=reps (pi* alone, no activations).  gamma = 1e-3 puts gamma * KL(pi* || pi_d) (about 1e3 nats
# in 350 weights) on the scale of the reward (about 1); gamma = 0 beside it.
# mpadapt run -m +experiment=fig4_5
defaults:
  - override /task: table_wipe
  - override /algorithm: adapter
experiment: fig4_5
n_iterations: 30
n_samples: 500
delta: 0.0
epsilon: 0.5
repeats: 5
eval_samples: 500
task:
  activation_kind: sigmoid_diff
report:                    # read by the report only (not part of a run's identity)
  ours_gamma: 1.0e-03
  claims:                  # thresholds of the claim checks of Figure 4.5 (report: "The thesis's claims, measured")
    collision_free_min: 90       # % of pi+'s samples collision free (a)
    contact_min: 90              # % of the contact steps in contact (a)
    demo_collision_free_max: 10  # % of pi_d's replayed samples collision free (a: the item is in the way)
    match_min: 85                # % of the steps outside the region that needs adapting where pi+'s mean sponge
                                 # path is within 5 mm of pi_d's (a: "exactly matches pi_d when possible")
    activation_outside_max: 10   # % of the basis functions outside that region that are on (b)
    activation_inside_min: 50    # % of pi+'s on-activations inside that region (b)
hydra:
  sweeper:
    params:
      algorithm: adapter,reps
      gamma: 0,1e-3
