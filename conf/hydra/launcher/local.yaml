# @package hydra.launcher
# The default launcher: Hydra's joblib launcher with 2 worker processes (override: hydra.launcher.n_jobs=N).
defaults:
  - joblib
n_jobs: 2
