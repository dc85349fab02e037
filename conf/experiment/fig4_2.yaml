# @package _global_
# Thesis 4.1.2 / Figures 4.2-4.4: the last joint broken (weights forced to zero), no obstacle, target pi_d
# learned with all joints working; 30 iterations x 2500 samples.  Ours: the Adapter with learned
# activations and gamma = 50; REPS: algorithm=reps, gamma = 0, no activations.  The sweep is the full
# 2 x 2 product (adapter/reps x gamma 0/50), so both ablations come for free.
# mpadapt run -m +experiment=fig4_2
defaults:
  - override /task: hole_reach_broken_joint
  - override /algorithm: adapter
experiment: fig4_2
n_iterations: 30
n_samples: 2500
delta: 0.9
epsilon: 0.25
repeats: 1
eval_samples: 500
hydra:
  sweeper:
    params:
      algorithm: adapter,reps
      gamma: 0,50
