# @package _global_
# Table wiping of thesis 4.2 (+experiment=methods): the fig4_5 sizes (30 x 500 rollouts, no covariance limiter) and
# ours' gamma (fig4_5's report.ours_gamma), with the thesis's per-basis activations for every method, so the runs are
# not fig4_5's (which uses the difference of sigmoids).  Measured with task.activation_kind=sigmoid_diff here, over 10
# repeats: ours 86.8-90.4 % success in 9 and 0 % in one (repeat 7), CMA-ES 0 % in 9 of 10 (its joint search at one
# step size over 350 weights and a 2-parameter window), so the comparison keeps per_basis for all.
defaults:
  - override /task: table_wipe
n_iterations: 30
n_samples: 500
delta: 0.0
epsilon: 0.5
repeats: 10
report:
  scene: table_wipe
  ours_gamma: 1.0e-03
