# @package _global_
# Thesis 4.1.1 / Figure 4.1 and table 4.1: gamma = 0 against ours, 10 repeats x 40 iterations x 250 samples,
# delta = 0.9, epsilon = 0.25 (the thesis gives none; see docs/reproducing.md), then 500 samples
# of pi_d, pi* and pi+ per run.  Ours (gamma = 0.01) is what the rule in fig4_1_gamma.yaml picks from that
# sweep; table4_1_gamma says whether the store still agrees.
# mpadapt run -m +experiment=fig4_1
defaults:
  - override /task: hole_reach
  - override /algorithm: adapter
experiment: fig4_1
n_iterations: 40
n_samples: 250
delta: 0.9
epsilon: 0.25
repeats: 10
eval_samples: 500
report:                    # read by the report only (not part of a run's identity)
  claims:                  # thresholds of the localisation claims of ours (table4_1), as for Figure 4.5
    activation_outside_max: 10   # % of the basis functions outside the region that needs adapting that are on
    activation_inside_min: 50    # % of pi+'s on-activations inside that region
    match_min: 85                # % of the steps outside it where every joint of pi+'s mean is within 0.01 rad
hydra:
  sweeper:
    params:
      gamma: 0,0.01
