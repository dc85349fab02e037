"""Thesis Figure 3.2 and its table: staying close to the demonstrations on a multimodal reward.

- ``fig3_2``: per method (REPS with gamma = 0, ours with gamma > 0) and per sample count N_i, the
  1-sigma ellipses of every stored ``pi*`` (red, one per repeat) over the reward, with ``pi_d``
  (black, 1 and 2 sigma) in the upper left where the bump is missing.
- ``table3_2``: per method and N_i, the share of runs whose final mean lies within 1 (and 2)
  sigma of ``pi_d`` (Mahalanobis distance under ``pi_d``), the share that ends on a bump next to
  the removed one, the mean distance of the final mean to ``pi_d``'s mean, and, for ours, the
  share of repeats in which ours ends nearer to the target than REPS with the same seed.

Both read only the store (the final policies of the runs of ``conf/experiment/fig3_2.yaml``).

With the task of ``conf/task/toy_multimodal.yaml`` the bumps next to the removed one lie
``spacing / target_std = 1.67`` sigma from ``pi_d``'s mean: no optimum lies within 1 sigma, so a run
ends within 1 sigma only if it stays on ``pi_d`` itself (and gains no reward); "within 2 sigma" and
"adjacent_option" measure the thesis's "stays near the target".
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy.stats import chi2

from . import figure, table
from .fig3_3 import ellipse_xy
from .selection import task_of
from .stats import mean_std
from .sweeps import load_sweep, select_sweep

NAME = "fig3_2"
COMMAND = load_sweep(NAME).command
#: probability mass inside the 1-sigma ellipse of a 2-D Gaussian
ONE_SIGMA = float(chi2.cdf(1.0, df=2))
#: the plotted square
LIMITS = (-4.0, 4.0)


def method_of(gamma):
    """str: "REPS" for gamma = 0 (the baseline), "ours" for gamma > 0."""
    return "REPS" if float(gamma) == 0.0 else "ours"


def final_policies(store):
    """(runs, task): the sweep's runs with their final ``pi*`` as columns ``mean`` (2,) and ``cov`` (2, 2).

    Also adds ``method``, ``maha`` (Mahalanobis distance of the final mean to ``pi_d``'s mean under
    ``pi_d``), ``distance`` (Euclidean), ``max_std`` (largest standard deviation of ``pi*``) and
    ``adjacent`` (the final mean lies within one bump width of a bump next to the removed one).
    """
    runs = select_sweep(store, load_sweep(NAME)).copy()
    ids = list(runs["run_id"])
    pol = store.read_table("policies", ids)
    pol = pol[pol["name"] == "optimized"].set_index("run_id")
    task = task_of(store, ids[0])
    demo = task.demo_policy
    means = np.stack([np.asarray(pol.loc[r, "mean"], float) for r in ids])
    covs = np.stack([np.asarray(pol.loc[r, "cov"], float).reshape(2, 2) for r in ids])
    diff = means - demo.mean
    runs["mean"] = list(means)
    runs["cov"] = list(covs)
    runs["method"] = [method_of(g) for g in runs["gamma"]]
    runs["maha"] = np.sqrt(np.einsum("ni,ij,nj->n", diff, np.linalg.inv(demo.cov), diff))
    runs["distance"] = np.linalg.norm(diff, axis=1)
    runs["max_std"] = np.sqrt(np.linalg.eigvalsh(covs)[:, -1])
    near = np.linalg.norm(task.centers - task.removed, axis=1) <= task.spacing * (1 + 1e-9)
    d_adj = np.linalg.norm(means[:, None, :] - task.centers[near][None], axis=2).min(axis=1)
    runs["adjacent"] = d_adj <= task.width
    return runs, task


def reward_grid(task, n=201):
    """(xx, yy, reward) on the plotted square: arrays of shape (n, n)."""
    g = np.linspace(*LIMITS, n)
    xx, yy = np.meshgrid(g, g)
    reward = task.evaluate(np.stack([xx.ravel(), yy.ravel()], 1))["reward"].reshape(xx.shape)
    return xx, yy, reward


def drawn_cells(runs):
    """list of (n_iterations, n_samples) panels per row, as in the thesis: every N_i at the fewest
    iterations, then the largest N_i at the other iteration counts (the smaller N_i have collapsed
    onto one option by the fewest iterations; table3_2 has every cell)."""
    sizes = sorted(runs["n_samples"].astype(int).unique())
    iters = sorted(runs["n_iterations"].astype(int).unique())
    return [(iters[0], n) for n in sizes] + [(i, sizes[-1]) for i in iters[1:]]


@figure("fig3_2", COMMAND, "Thesis Figure 3.2: REPS (gamma = 0, top) against ours (gamma > 0, bottom) on a "
        "multimodal reward whose bump under pi_d is removed; each panel has one red 1-sigma ellipse of the "
        "final pi* per repeat (+ its mean), pi_d in black (1 and 2 sigma); N_i samples per iteration, "
        "I iterations (N_i = 10 at the larger I is in table3_2: it equals N_i = 10 at the smaller I).")
def fig3_2(store):
    runs, task = final_policies(store)
    xx, yy, reward = reward_grid(task)
    methods = [m for m in ("REPS", "ours") if m in set(runs["method"])]
    cells = drawn_cells(runs)
    fig = Figure(figsize=(3.9 * len(cells) + 1.2, 4.3 * len(methods)), layout="constrained")
    axes = fig.subplots(len(methods), len(cells), squeeze=False)
    demo = task.demo_policy
    letters = iter("abcdefghijklmnop")
    mesh = None
    for i, method in enumerate(methods):
        for j, (iters, n) in enumerate(cells):
            ax = axes[i, j]
            sel = runs[(runs["method"] == method) & (runs["n_samples"].astype(int) == n)
                       & (runs["n_iterations"].astype(int) == iters)]
            mesh = ax.contourf(xx, yy, reward, levels=30, cmap="viridis")
            for mean, cov in zip(sel["mean"], sel["cov"], strict=True):
                e = ellipse_xy(mean, cov, mass=ONE_SIGMA)
                ax.plot(e[:, 0], e[:, 1], "r", lw=1.0, alpha=0.8)
                ax.plot(*mean, "r+", ms=6)  # visible even when the ellipse has collapsed
            for k, style in ((1.0, "-"), (2.0, "--")):
                e = ellipse_xy(demo.mean, demo.cov, mass=float(chi2.cdf(k * k, df=2)))
                ax.plot(e[:, 0], e[:, 1], "k", ls=style, lw=2)
            gamma = float(sel["gamma"].iloc[0]) if len(sel) else float("nan")
            w1, w2 = ((float(np.mean(sel["maha"] <= k)) if len(sel) else float("nan")) for k in (1.0, 2.0))
            ax.set_title(f"{next(letters)}) {method} (gamma = {gamma:g}), N_i = {n}, I = {iters}\n"
                         f"{len(sel)} runs; dist. to target {sel['distance'].mean():.2f}; "
                         f"within 1 / 2 sigma {100 * w1:.0f} / {100 * w2:.0f} %", fontsize=8.5)
            ax.set_xlim(*LIMITS)
            ax.set_ylim(*LIMITS)
            ax.set_aspect("equal")
            ax.set_xlabel("w1")
            ax.set_ylabel("w2")
    fig.colorbar(mesh, ax=axes, label="reward R(w)", shrink=0.8)
    fig.suptitle("Figure 3.2: final pi* of every repeat (red, 1 sigma) and the target pi_d (black, 1 and 2 sigma)")
    return fig


@table("table3_2", COMMAND, "Thesis Figure 3.2 in numbers: per method and N_i, the share of runs whose final mean "
       "is within 1 / 2 sigma of pi_d (Mahalanobis distance under pi_d), that end on a bump next to the removed "
       "one, the distance of the final mean to pi_d's mean (mean and std over repeats), the share of collapsed "
       "runs (largest std of pi* below the bump width: a single option), and for ours the share of repeats "
       "ending nearer to the target than REPS with the same seed.")
def table3_2(store):
    runs, task = final_policies(store)
    rows = []
    base = runs[runs["method"] == "REPS"]
    keys = ["method", runs["n_samples"].astype(int), runs["n_iterations"].astype(int)]
    for (method, n, iters), sel in runs.groupby(keys, sort=False):
        d_mean, d_std = mean_std(sel["distance"])
        row = {"method": method, "gamma": float(sel["gamma"].iloc[0]), "n_samples": int(n),
               "n_iterations": int(iters), "runs": len(sel),
               "within_1sigma": float(np.mean(sel["maha"] <= 1.0)),
               "within_2sigma": float(np.mean(sel["maha"] <= 2.0)),
               "adjacent_option": float(np.mean(sel["adjacent"])),
               "distance_mean": d_mean, "distance_std": d_std,
               "mahalanobis_mean": float(sel["maha"].mean()),
               "single_option": float(np.mean(sel["max_std"] < task.width)),
               "nearer_than_reps": float("nan")}
        same = (base["n_samples"].astype(int) == n) & (base["n_iterations"].astype(int) == iters)
        ref = base[same].set_index("repeat")["distance"]
        if method != "REPS" and len(ref):
            mine = sel.set_index("repeat")["distance"]
            common = mine.index.intersection(ref.index)
            if len(common):
                row["nearer_than_reps"] = float(np.mean(mine[common] < ref[common]))
        rows.append(row)
    order = {"REPS": 0, "ours": 1}
    out = pd.DataFrame(rows)
    out = out.sort_values(["method", "n_iterations", "n_samples"],
                          key=lambda c: c.map(order) if c.name == "method" else c)
    return out.reset_index(drop=True)
