# @package _global_
# Thesis 4.2 / Figure 4.5 and table4_5: table wiping with a 7-DOF arm (simulated KUKA LBR iiwa 14), an item on
# the wiping path; 350 weights + 50 binarised activations = 400 parameters, 30 iterations x 500 samples, no
# covariance limiter (delta = 0), as in the thesis; 5 repeats.  Ours: the Adapter (learned activations);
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
report:                    # read by the report only (not part of a run's identity)
  ours_gamma: 1.0e-03
hydra:
  sweeper:
    params:
      algorithm: adapter,reps
      gamma: 0,1e-3
