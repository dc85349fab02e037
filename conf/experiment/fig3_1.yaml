# @package _global_
# Thesis Figure 3.1: the two planar primitives of task=combination, stored by one run (their init and demo
# policies and the basis; one REPS iteration of 10 samples only so that the run exists).  The figure combines
# them (eq. 2.10) with the activations below and blends them (A.10-A.11) from the store.
# mpadapt run -m +experiment=fig3_1
defaults:
  - override /task: combination
  - override /algorithm: reps
experiment: fig3_1
gamma: 0.0
n_iterations: 1
n_samples: 10
eval_samples: 50
repeats: 1
report:
  constant_activations: [0.25, 0.5, 0.75, 1.0]   # 3.1a-b: x from "right" and y from "up" with weight a
  blend_activations: [0.25, 0.5, 0.75]           # A.10-A.11: weight a on "right", 1 - a on "up"
