# @package _global_
# Ours: the Adapter (two sub-policies, KL penalty to pi_d, learned activations) at the scene's gamma.
defaults:
  - override /algorithm: adapter
gamma: ${report.ours_gamma}
report:
  method: ours
