# @package _global_
# Thesis 4.1.2 / Figures 4.2-4.4 and table 4.2: the last joint broken (weights forced to zero), no obstacle,
# target pi_d learned with all joints working; 30 iterations x 2500 samples, 3 repeats.  Ours: the Adapter with
# learned activations (start pinned); REPS: algorithm=reps, gamma = 0, no activations.  The sweep is the full
# product algorithm x gamma, so KL-regularised REPS without activations comes for free.  The thesis's
# gamma = 50 belongs to its reward scale; ours is picked by the rule below (see docs/reproducing.md).
# mpadapt run -m +experiment=fig4_2
defaults:
  - override /task: hole_reach_broken_joint
  - override /algorithm: adapter
experiment: fig4_2
n_iterations: 30
n_samples: 2500
delta: 0.9
epsilon: 0.25
repeats: 3
eval_samples: 500
report:                    # read by the report only (not part of a run's identity)
  # ours = among the Adapter's gamma > 0, the lowest mean final KL(pi* || pi_d) whose pi+ mean ends within
  # goal_distance (m) of the hole bottom (the task's goal tolerance) and starts within start_deviation (rad)
  ours_rule: lowest_kl_reaching_goal
  goal_distance: 0.05
  start_deviation: 0.03
  claims:                  # thresholds of the localisation claims of ours (table4_2), as for Figure 4.5
    activation_outside_max: 10   # mean activation (%) of the basis functions outside the region that needs adapting
    activation_inside_min: 50    # % of pi+'s activation inside that region
    match_min: 85                # % of the steps outside it where every executed joint is within 0.01 rad of pi_d's
hydra:
  sweeper:
    params:
      algorithm: adapter,reps
      gamma: 0,1e-3,1e-2,3e-2,0.1,0.3
