# mpadapt run: top-level keys (override on the command line, e.g. `mpadapt run task=toy_gamma gamma=1.0`).
defaults:
  - task: toy_gamma
  - algorithm: adapter
  - override hydra/launcher: local
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

gamma: 0.0            # weight of KL(pi || pi_d) in the objective (eq. 2.3); 0 = REPS
epsilon: 0.5          # KL step bound of both sub-policies ...
epsilon_w: ${epsilon} # ... or of pi(w) alone
epsilon_a: ${epsilon} # ... or of lambda(a) alone
delta: 0.0            # covariance limiter Sigma = delta Sigma_old + (1 - delta) Sigma_fit (chapter 4.1)
n_samples: 100        # samples per iteration
n_iterations: 20
eval_samples: 500     # samples per policy in the post-hoc evaluation (eval.parquet)
seed: 0               # base seed; repeat i uses SeedSequence(seed).spawn(...)[i]
repeats: 1            # independent repeats of this configuration, each its own run
n_jobs: 2             # processes for the repeats (joblib); ignored inside a multirun job
dask_address: null    # a Dask scheduler address: run the repeats on that cluster instead
results_dir: ${oc.env:MPADAPT_RESULTS,results}
verbose: 1            # 0 quiet, 1 progress every few seconds, 2 every iteration
experiment: null      # set by +experiment=NAME (informational, not part of the run identity)
report: null          # set by some experiment files: settings only the report reads (not part of the run identity)

hydra:
  job:
    chdir: false
  output_subdir: null
  run:
    dir: ${oc.env:TMPDIR,/tmp}/mpadapt-hydra/run
  sweep:
    dir: ${oc.env:TMPDIR,/tmp}/mpadapt-hydra/multirun
    subdir: ${hydra.job.num}
  help:
    app_name: mpadapt run
    header: |
      mpadapt run -- adapt a movement primitive to a context (thesis "Context-driven Movement Primitive Adaptation").

      Examples:
        mpadapt run +experiment=fig4_1 gamma=0.05   # one setting of a thesis study: its settings, one job
        mpadapt run task=toy_gamma gamma=1.0 seed=0 repeats=5
        mpadapt run task=hole_reach gamma=0.01      # conf/config.yaml's defaults, not the study's
        mpadapt run -m task=toy_gamma gamma=0,0.1,1 seed=0,1
        mpadapt run -m +experiment=fig3_3
      Results go to $$MPADAPT_RESULTS (default ./results), or results_dir=PATH (also --results-dir PATH); list
      them with `mpadapt ls`, draw the thesis figures with `mpadapt report`.
      `mpadapt run [overrides] --help` shows the keys of the config those overrides select.
    footer: |
      Override any key as key=value (an unknown key is refused, with the nearest known one); sweep with
      -m key=a,b,c or -m +experiment=NAME.  Cluster: hydra/launcher=slurm (see docs/running.md).  Exit codes: 0 done,
      1 failed while working (e.g. an unreachable Dask scheduler, a read-only store), 2 bad input.
    template: |
      ${hydra.help.header}
      == Config groups ==
      $APP_CONFIG_GROUPS
      == Main keys (current values) ==
      $CONFIG
      ${hydra.help.footer}
