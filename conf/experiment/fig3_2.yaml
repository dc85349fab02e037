# @package _global_
# Thesis Figure 3.2: REPS (gamma = 0) against ours (the KL-regularised REPS of Appendix A.4, gamma = 0.03) on
# the multimodal toy problem, N_i = 10 and 100 samples per iteration, I = 30 and 60 iterations, 50 repeats each.
# lambda(a) does not influence this reward (thesis 3.2), so "ours" optimises pi(w) alone (algorithm=reps).
# mpadapt run -m +experiment=fig3_2
defaults:
  - override /task: toy_multimodal
  - override /algorithm: reps
experiment: fig3_2
epsilon: 1.0
eval_samples: 200
repeats: 50
hydra:
  sweeper:
    params:
      gamma: 0,0.03
      n_samples: 10,100
      n_iterations: 30,60
