# @package _global_
# The gamma sweep of the obstacle study (thesis 4.1.1; the thesis's best was 1e-7 at its reward scale):
# 10 gammas on a log grid from 0 to where success collapses, 5 repeats each, the fig4_1 settings.
# `mpadapt report` draws fig4_1_tradeoff and table4_1_gamma from it and applies the rule below.
# mpadapt run -m +experiment=fig4_1_gamma
defaults:
  - override /task: hole_reach
  - override /algorithm: adapter
experiment: fig4_1_gamma
n_iterations: 40
n_samples: 250
delta: 0.9
epsilon: 0.25
repeats: 5
eval_samples: 500
report:                    # read by the report only (not part of a run's identity)
  # "ours" = among gamma > 0, the lowest mean final KL(pi* || pi_d) (weights) whose mean success rate is
  # within success_margin of the best mean success rate of the sweep (gamma = 0 included)
  ours_rule: lowest_kl_near_best_success
  success_margin: 0.02
hydra:
  sweeper:
    params:
      gamma: 0,1e-4,3e-4,1e-3,3e-3,1e-2,3e-2,0.1,0.3,1
