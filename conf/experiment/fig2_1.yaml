# @package _global_
# Thesis Figure 2.1 and table2_1: pi_d, pi* and pi+ of the 1-D trajectory past the rectangle, with the activation
# (a difference of two sigmoids over time) learned as lambda(a).  One setting: the Adapter at gamma = 0.1
# (KL-regularised, so pi* keeps the demonstrated shape; at this reward scale gamma = 0.2 mostly leaves pi*
# in the rectangle, see fig3_4), 30 iterations x 100 samples, 5 repeats, 500 samples per policy afterwards.
# mpadapt run -m +experiment=fig2_1
defaults:
  - override /task: toy_traj1d
  - override /algorithm: adapter
experiment: fig2_1
n_iterations: 30
n_samples: 100
epsilon: 0.5
repeats: 5
eval_samples: 500
gamma: 0.1
