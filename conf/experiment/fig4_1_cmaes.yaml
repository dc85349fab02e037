# @package _global_
# CMA-ES (pycma) on the obstacle study, the fig4_1 settings: 10 repeats x 40 iterations x 250 samples (the same
# seeds and the same 10 000 rollouts per run as gamma = 0 and ours), searching (w, a) jointly, so it scores the
# same combined primitive.  It ignores pi_d; table4_1 and fig4_1_tradeoff show its KL(pi* || pi_d) beside ours.
# mpadapt run -m +experiment=fig4_1_cmaes
defaults:
  - override /task: hole_reach
  - override /algorithm: cmaes
experiment: fig4_1_cmaes
n_iterations: 40
n_samples: 250
gamma: 0
repeats: 10
eval_samples: 500
hydra:
  sweeper:
    params:
      algorithm.search: joint
