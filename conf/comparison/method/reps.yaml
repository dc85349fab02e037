# @package _global_
# REPS without the KL penalty (gamma = 0) and without activations: pi* alone.
defaults:
  - override /algorithm: reps
gamma: 0.0
report:
  method: reps
