# @package _global_
# ProMP conditioning of pi_d on the task's hand-chosen via-points: no rollouts, no randomness, one run.
defaults:
  - override /algorithm: conditioning
repeats: 1
report:
  method: conditioning
