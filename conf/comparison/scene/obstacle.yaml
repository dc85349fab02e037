# @package _global_
# The obstacle study of thesis 4.1.1 (+experiment=methods): the fig4_1 settings, so ours and CMA-ES share their runs
# with fig4_1 and fig4_1_cmaes (same config, same run id).  Ours' gamma is the one fig4_1_gamma's rule picks.
defaults:
  - override /task: hole_reach
n_iterations: 40
n_samples: 250
delta: 0.9
epsilon: 0.25
repeats: 10
report:
  scene: obstacle
  ours_gamma: 0.01
