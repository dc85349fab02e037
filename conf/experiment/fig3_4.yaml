# @package _global_
# Thesis Figure 3.4 and table3_4: the effect of gamma on pi* for the 1-D trajectory that must avoid the grey
# rectangle.  lambda(a) is neglected (thesis: "independent of the reward function and neglected here"): REPS
# optimises pi(w) alone (gamma = 0 is plain REPS, gamma > 0 the KL-regularised REPS of Appendix A.4); the
# task's activations are not used by REPS.  30 iterations x 100 samples, 3 repeats per gamma.
# mpadapt run -m +experiment=fig3_4
defaults:
  - override /task: toy_traj1d
  - override /algorithm: reps
experiment: fig3_4
n_iterations: 30
n_samples: 100
epsilon: 0.5
repeats: 3
eval_samples: 500
hydra:
  sweeper:
    params:
      gamma: 0,0.01,0.1,0.2,1
