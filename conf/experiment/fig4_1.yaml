# @package _global_
# Thesis 4.1.1 / Figure 4.1 and the collision-free table: gamma = 0 against ours (gamma = 1e-6: the best
# collision-free rate of the fig4_1_gamma sweep, 5 repeats each, tied with 1e-7 at 83.0 %; 1e-6 has the
# lower KL), 5 repeats x 40
# iterations x 250 samples, delta = 0.9, epsilon = 0.25 (the thesis gives none; 0.1/0.25/0.5/1.0 were
# compared, see README "Reproduction"), then 500 samples of pi_d, pi* and pi+ per run.
# mpadapt run -m +experiment=fig4_1
defaults:
  - override /task: hole_reach
  - override /algorithm: adapter
experiment: fig4_1
n_iterations: 40
n_samples: 250
delta: 0.9
epsilon: 0.25
repeats: 5
eval_samples: 500
hydra:
  sweeper:
    params:
      gamma: 0,1e-6
