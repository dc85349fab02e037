# @package _global_
# Every method on every thesis task: ProMP conditioning, Constrained ProMPs, REPS (gamma = 0), CMA-ES and ours, on
# hole reaching past the obstacle (4.1.1), the broken joint (4.1.2) and table wiping (4.2).  Each scene
# (conf/comparison/scene/) keeps its thesis sweep's settings, so the sampling methods share the rollout budget and, where
# the configs agree, their runs with fig4_1, fig4_1_cmaes, fig4_2 and fig4_5; each method (conf/comparison/method/) sets
# its algorithm (and gamma: 0, or the scene's ours_gamma).  10 repeats for the sampling methods, 1 for the two without
# randomness.  `mpadapt report` draws table_methods and fig_methods from it.
# mpadapt run -m +experiment=methods
experiment: methods
hydra:
  sweeper:
    params:
      +comparison/scene: table_wipe,broken_joint,obstacle  # the longest runs first: the two workers stay busy
      +comparison/method: cmaes,ours,reps,cpromp,conditioning
