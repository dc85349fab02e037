# @package _global_
# Table wiping of thesis 4.2 (+experiment=methods): the fig4_5 settings (30 x 500 rollouts, no covariance limiter), so
# ours and REPS share their first 5 repeats with fig4_5.  Ours' gamma is fig4_5's report.ours_gamma.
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
