"""Which demonstration prior?  The ablation behind ``task.prior`` / ``task.prior_strength``.

For each prior of :func:`mpadapt.primitives.demo_covariance` it reports, on the
hole-reaching task:

- the KL scale: ``KL(init || pi_d)`` in weights and in trajectories (``kl_traj``),
  where ``init`` is pi_d with the middle variances widened (``init_scale``);
- how pi_d's own samples fare: collision free with the obstacle, and collision
  free and successful (tip within ``goal_tolerance`` of the hole bottom)
  without it, with the median start deviation;
- where gamma starts to matter: ``gamma_1 = std(R) / std(log pi_d(w) - log q(w))``
  over samples of the initial policy ``q``, the gamma at which the KL term of
  the exponent ``f = R + gamma (log pi_d - log q)`` (eq. 2.4, Algorithm 1) spreads
  as much as the reward does.  gamma << gamma_1 is REPS; gamma >> gamma_1 ignores
  the reward.

Run: ``python -m mpadapt.experiments.ablations.prior [--samples 4000] [--seed 0]``.
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from mpadapt import tasks
from mpadapt.primitives import fit_weights, shrinkage_intensity, trajectory_kl

from ..tables import markdown

#: (label, task keys) of the priors compared; the first entry is the default.
PRIORS = (
    ("shrinkage auto", {"prior": "shrinkage", "prior_strength": "auto"}),
    ("shrinkage 0.05", {"prior": "shrinkage", "prior_strength": 0.05}),
    ("shrinkage 0.2", {"prior": "shrinkage", "prior_strength": 0.2}),
    ("shrinkage 0.9", {"prior": "shrinkage", "prior_strength": 0.9}),
    ("floor 0.01", {"prior": "floor", "prior_strength": 0.01}),
    ("floor 0.1", {"prior": "floor", "prior_strength": 0.1}),
    ("ridge 1e-6 (before)", {"prior": "ridge", "cov_reg": 1e-6}),
    ("ridge 1e-3", {"prior": "ridge", "cov_reg": 1e-3}),
)


def prior_row(label, keys, n_samples, rng):
    """One row of the ablation table (see the module docstring)."""
    task = tasks.make("hole_reach", **keys)
    free = tasks.make("hole_reach", obstacle=None, **keys)
    pd_, init = task.demo_policy, task.init_policy_w()
    w = pd_.sample(n_samples, rng)
    out, out_free = task.evaluate_weights(w), free.evaluate_weights(w)
    wi = init.sample(n_samples, rng)
    r_init = task.evaluate_weights(wi)["reward"]
    log_ratio = pd_.logpdf(wi) - init.logpdf(wi)
    return {
        "prior": label,
        "KL(init||pi_d)": init.kl(pd_),
        "kl_traj(init||pi_d)": trajectory_kl(task.basis.phi, init, pd_, task.n_dofs),
        "KL(replay||pi_d)": task.demo_replay.kl(pd_),
        "pi_d collision free (obstacle) %": 100 * (1 - out["collision"].mean()),
        "pi_d collision free (no obstacle) %": 100 * (1 - out_free["collision"].mean()),
        "pi_d success (no obstacle) %": 100 * out_free["success"].mean(),
        "pi_d start deviation median rad": float(np.median(out_free["start_deviation"])),
        "gamma_1": float(np.std(r_init) / np.std(log_ratio)),
    }


def ablation(n_samples=4000, seed=0):
    """pandas.DataFrame: one row per prior, plus the replay Gaussian (the demonstrations' own) as the last row."""
    rng = np.random.default_rng(seed)
    rows = [prior_row(label, keys, n_samples, rng) for label, keys in PRIORS]
    task = tasks.make("hole_reach")
    free = tasks.make("hole_reach", obstacle=None)
    w = task.demo_replay.sample(n_samples, rng)
    out, out_free = task.evaluate_weights(w), free.evaluate_weights(w)
    rows.append({"prior": "replay (samples of the demonstrations' own Gaussian)",
                 "pi_d collision free (obstacle) %": 100 * (1 - out["collision"].mean()),
                 "pi_d collision free (no obstacle) %": 100 * (1 - out_free["collision"].mean()),
                 "pi_d success (no obstacle) %": 100 * out_free["success"].mean(),
                 "pi_d start deviation median rad": float(np.median(out_free["start_deviation"]))})
    return pd.DataFrame(rows)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=4000, help="samples per Gaussian (default 4000)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    task = tasks.make("hole_reach")
    rho = shrinkage_intensity(fit_weights(task.basis, task.demos, task.ridge))
    print(f"hole_reach: {task.n_demos} demonstrations, {task.dim_w} weights; estimated shrinkage rho = {rho:.3f}\n")
    print(markdown(ablation(args.samples, args.seed), digits=3))


if __name__ == "__main__":
    main()
