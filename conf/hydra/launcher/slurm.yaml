# @package hydra.launcher
# SLURM through Hydra's submitit plugin: mpadapt run -m hydra/launcher=slurm hydra.launcher.partition=NAME ...
defaults:
  - submitit_slurm
partition: null
timeout_min: 60
cpus_per_task: 2
mem_gb: 8
nodes: 1
tasks_per_node: 1
submitit_folder: ${results_dir}/.submitit/%j
