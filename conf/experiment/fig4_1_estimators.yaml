# @package _global_
# How R(w_i) and R(a_i) of eq. 2.5 are estimated (algorithm.reward_estimator: joint | mean) and whether -E[R]
# stays in the joint dual (algorithm.expectation_term), at ours' gamma with the fig4_1 settings, 5 repeats.
# `mpadapt report` writes table4_1_estimators.
# mpadapt run -m +experiment=fig4_1_estimators
defaults:
  - override /task: hole_reach
  - override /algorithm: adapter
experiment: fig4_1_estimators
n_iterations: 40
n_samples: 250
delta: 0.9
epsilon: 0.25
repeats: 5
eval_samples: 500
gamma: 0.01
hydra:
  sweeper:
    params:
      algorithm.reward_estimator: joint,mean
      algorithm.expectation_term: true,false
