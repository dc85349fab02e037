# @package _global_
# CMA-ES (pycma) on the same rollouts, searching the weights and activations jointly (as fig4_1_cmaes).
defaults:
  - override /algorithm: cmaes
gamma: 0.0
report:
  method: cmaes
