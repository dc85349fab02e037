# @package _global_
# The activation ablation of the broken joint (thesis 4.1.2, fig4_2's settings: 30 iterations x 2500 samples,
# delta 0.9, epsilon 0.25, ours' gamma = 0.03): the full factorial of activations_wipe.yaml, 2 repeats per
# setting (repeats 0-1 pair with fig4_2's).  gamma_a_1 = 0.23 here; switch_cost as in activations_obstacle.yaml.
# mpadapt run -m +experiment=activations_broken
defaults:
  - override /task: hole_reach_broken_joint
  - override /algorithm: adapter
experiment: activations_broken
n_iterations: 30
n_samples: 2500
delta: 0.9
epsilon: 0.25
gamma: 0.03
repeats: 2
eval_samples: 500
hydra:
  sweeper:
    params:
      task.activation_kind: per_basis,sigmoid_diff
      algorithm.gamma_a: 0,0.03
      task.activation_cost: 0,1.0
      task.switch_cost: 0,0.1
