# @package _global_
# The broken joint of thesis 4.1.2 (+experiment=methods): the fig4_2 settings (30 x 2500 rollouts), so ours and REPS
# share their first 3 repeats with fig4_2.  Ours' gamma is the one fig4_2's rule (lowest_kl_reaching_goal) picks.
defaults:
  - override /task: hole_reach_broken_joint
n_iterations: 30
n_samples: 2500
delta: 0.9
epsilon: 0.25
repeats: 10
report:
  scene: broken_joint
  ours_gamma: 0.03
