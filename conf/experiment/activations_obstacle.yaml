# @package _global_
# The activation ablation of the hole-reaching obstacle study (thesis 4.1.1, fig4_1's settings: 40 iterations x
# 250 samples, delta 0.9, epsilon 0.25, ours' gamma = 0.01): the full factorial of activations_wipe.yaml, 2
# repeats per setting (repeats 0-1 pair with fig4_1's).  gamma_a_1 = 0.11 here; switch_cost 0.1 is about
# 1 / (n_basis - 1) for 10 basis functions.
# mpadapt run -m +experiment=activations_obstacle
defaults:
  - override /task: hole_reach
  - override /algorithm: adapter
experiment: activations_obstacle
n_iterations: 40
n_samples: 250
delta: 0.9
epsilon: 0.25
gamma: 0.01
repeats: 2
eval_samples: 500
hydra:
  sweeper:
    params:
      task.activation_kind: per_basis,sigmoid_diff
      algorithm.gamma_a: 0,0.03
      task.activation_cost: 0,1.0
      task.switch_cost: 0,0.1
