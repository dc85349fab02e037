# @package _global_
# Thesis Figure 3.3: six gamma values on the toy problem, 20 iterations from a wide initial variance.
# mpadapt run -m +experiment=fig3_3
defaults:
  - override /task: toy_gamma
  - override /algorithm: adapter
experiment: fig3_3
n_iterations: 20
n_samples: 200
epsilon: 0.5
hydra:
  sweeper:
    params:
      gamma: 0,0.01,0.1,1,10,100
