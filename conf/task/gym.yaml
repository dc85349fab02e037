# An episodic black-box gymnasium environment whose action is the parameter vector (docs/extending.md, "Gymnasium
# environments"): one episode per sample, the return as the reward.  Keys map to mpadapt.tasks.gym_task.GymTask.
#   mpadapt run task=gym task.env_id=fancy_ProMP/HoleReacher-v0 algorithm=reps gamma=1
name: gym
env_id: null            # gymnasium id; module:Id-v0 imports module first (which may register the id)
env_kwargs: {}          # keyword arguments of gymnasium.make
init_mean: null         # initial policy mean (number or list); default: centre of the action space, or the prior
init_std: null          # initial policy std; default: a quarter of the action range, or 1, or the prior's
demo_mean: null         # KL target pi_d: a Gaussian with this mean ...
demo_std: null          # ... and this std (number or list) ...
demo_cov: null          # ... or this covariance matrix
demo_file: null         # ... or fitted to the parameter vectors in this file (.npy, .csv, .txt); none: pi_d = init
episode_seed: 0         # base seed of the episodes (reset(seed=...)), drawn in order
max_steps: 1000         # steps per episode at most (the action is repeated until the episode ends)
n_jobs: 1               # processes per batch of episodes (joblib, -1 = all cores); not part of the run identity
parallel_above_s: 1.0   # go parallel only once a serial batch took longer than this (s)
cov_reg: 1.0e-06        # ridge on the covariance fitted from demo_file
