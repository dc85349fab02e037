# @package _global_
# Constrained ProMPs on the task's chance constraints: no rollouts, no randomness, one run.
defaults:
  - override /algorithm: cpromp
repeats: 1
report:
  method: cpromp
