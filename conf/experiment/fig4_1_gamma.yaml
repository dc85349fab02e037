# @package _global_
# The small gamma sweep that picks "ours" for Figure 4.1 (thesis 4.1.1; the thesis's best was 1e-7).
# mpadapt run -m +experiment=fig4_1_gamma
defaults:
  - override /task: hole_reach
  - override /algorithm: adapter
experiment: fig4_1_gamma
n_iterations: 40
n_samples: 250
delta: 0.9
epsilon: 0.25
repeats: 5
eval_samples: 500
hydra:
  sweeper:
    params:
      gamma: 0,1e-7,1e-6,1e-5,1e-4,1e-3,1e-2
