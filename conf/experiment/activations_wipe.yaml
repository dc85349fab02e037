# @package _global_
# Which way of making the activations identifiable?  The ablation of table wiping (thesis 4.2, fig4_5's settings:
# 30 iterations x 500 samples, epsilon 0.5, delta 0, ours' gamma = 1e-3): a full factorial of the three
# regularisers of lambda(a) and the two parameterisations, 2 repeats per setting (repeats 0-1 pair with fig4_5's):
#   algorithm.gamma_a        KL(lambda || lambda_0) to a prior centred on "off" (mpadapt.adapter); 0.03 is about
#                            a third of gamma_a_1 = std(R) / std(log lambda_0 - log q_a) = 0.10 at the initial policy
#   task.activation_cost     reward charged per unit share of basis functions on; 1.0: all on costs one collision
#   task.switch_cost         reward charged per switch between pi* and pi_d; 0.02 = 1 / (n_basis - 1): the most
#                            scattered pattern costs one collision
#   task.activation_kind     per_basis (the thesis's 50 binarised activations) or sigmoid_diff (one window, Fig 2.1)
# At 0 (and per_basis) every key is today's default, and those runs are fig4_5's own (same run ids).
# Drawn by `mpadapt report --only ablation_activations table_ablation_activations`; not part of --run-missing's
# default list (about 3 minutes of CPU).
# mpadapt run -m +experiment=activations_wipe
defaults:
  - override /task: table_wipe
  - override /algorithm: adapter
experiment: activations_wipe
n_iterations: 30
n_samples: 500
delta: 0.0
epsilon: 0.5
gamma: 1.0e-03
repeats: 2
eval_samples: 500
hydra:
  sweeper:
    params:
      task.activation_kind: per_basis,sigmoid_diff
      algorithm.gamma_a: 0,0.03
      task.activation_cost: 0,1.0
      task.switch_cost: 0,0.02
