# CMA-ES (pycma) as a baseline: maximises the reward, ignores pi_d (gamma must be 0; epsilon and delta are not part of its runs).
# The KLs to pi_d are still recorded.  Population size = n_samples, so the rollouts equal ours.
name: cmaes
sigma0: 1.0      # initial step size in units of the initial policy's standard deviations
search: joint    # with activations: search (w, a) jointly (joint) or w only (weights)
