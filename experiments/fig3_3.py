"""Thesis Figure 3.3: the effect of gamma on the toy problem.

a-f) 90 % ellipses of ``pi*`` after 20 iterations for six gamma values, the
target ``pi_d`` in black, the reward as background; g) KL(pi || pi_d) over the
iterations per gamma.
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from scipy.stats import chi2

from . import figure, table
from .selection import task_of
from .stats import counted
from .sweeps import load_sweep, select_sweep

NAME = "fig3_3"
COMMAND = load_sweep(NAME).command


def ellipse_xy(mean, cov, mass=0.9, n=200):
    """Points of the ellipse holding ``mass`` of a 2-D Gaussian: array, shape (n, 2)."""
    r = np.sqrt(chi2.ppf(mass, df=2))
    vals, vecs = np.linalg.eigh(np.asarray(cov)[:2, :2])
    t = np.linspace(0, 2 * np.pi, n)
    circle = np.stack([np.cos(t), np.sin(t)], 1)
    return np.asarray(mean)[:2] + r * (circle * np.sqrt(np.maximum(vals, 0))) @ vecs.T


@figure("fig3_3", COMMAND, "Effect of gamma on the toy problem: a-f) 90 % ellipses of pi* after the sweep's "
        "iterations (red, every run of that gamma), pi_d (black), the reward as background (colour bar); g) "
        "KL(pi || pi_d) per iteration, mean over the runs of each gamma (band: min-max when there are several).")
def fig3_3(store):
    runs = select_sweep(store, load_sweep(NAME))
    gammas = sorted(runs["gamma"].astype(float).unique())
    metrics = store.read_table("metrics", list(runs["run_id"]))
    task = task_of(store, runs["run_id"].iloc[0])
    fig = Figure(figsize=(13, 7.5), layout="constrained")
    grid = fig.add_gridspec(2, 4)
    panels = [fig.add_subplot(grid[i // 3, i % 3]) for i in range(min(len(gammas), 6))]
    g = np.linspace(-4, 4, 161)
    xx, yy = np.meshgrid(g, g)
    reward = task.evaluate(np.stack([xx.ravel(), yy.ravel()], 1))["reward"].reshape(xx.shape)
    mesh = None
    counts = runs.groupby(runs["gamma"].astype(float)).size()
    for ax, gamma, letter in zip(panels, gammas, "abcdef", strict=False):
        mesh = ax.contourf(xx, yy, reward, levels=30, cmap="viridis")
        demo = task.demo_policy
        e = ellipse_xy(demo.mean, demo.cov)
        ax.plot(e[:, 0], e[:, 1], "k", lw=2)
        for rid in runs[np.isclose(runs["gamma"].astype(float), gamma)]["run_id"]:
            pol = store.policies(rid)["optimized"]
            e = ellipse_xy(pol.mean, pol.cov)
            ax.plot(e[:, 0], e[:, 1], "r", lw=1.5)
            ax.plot(*pol.mean[:2], "r+", ms=8)  # visible even when the ellipse has collapsed
        ax.set_title(f"{letter}) gamma = {gamma:g} ({counted(counts[gamma], 'run')})")
        ax.set_xlabel("w1")
        ax.set_ylabel("w2")
        ax.set_aspect("equal")
        ax.set_xlim(-4, 4)
        ax.set_ylim(-4, 4)
    ax = fig.add_subplot(grid[:, 3])
    colors = matplotlib.colormaps["plasma"](np.linspace(0, 0.9, len(gammas)))
    for gamma, color in zip(gammas, colors, strict=False):
        ids = runs[np.isclose(runs["gamma"].astype(float), gamma)]["run_id"]
        per_it = metrics[metrics["run_id"].isin(ids)].groupby("iteration")["kl_target"]
        m = per_it.mean()
        if len(ids) > 1:
            ax.fill_between(m.index, per_it.min(), per_it.max(), color=color, alpha=0.2, lw=0)
        runs_label = counted(len(ids), "run")
        ax.semilogy(m.index, m.values, color=color, label=f"gamma = {gamma:g} ({runs_label})")
    ax.set_xlabel("iteration")
    ax.set_ylabel("KL(pi || pi_d) (nats)")
    ax.set_title("g) KL to the target")
    ax.legend(fontsize=8)
    if mesh is not None:
        fig.colorbar(mesh, ax=panels, label="reward R(w)", shrink=0.8, location="bottom", aspect=40)
    fig.suptitle("Figure 3.3: solutions of pi(w) for six gamma values (red: pi* 90 %, black: pi_d 90 %)")
    return fig


@table("table3_3", COMMAND, "Figure 3.3 measured: per gamma the final KL(pi || pi_d) and the final mean reward "
       "(mean over the runs of that gamma); the thesis's claim is that the KL falls as gamma rises.")
def table3_3(store):
    runs = select_sweep(store, load_sweep(NAME))
    last = store.read_table("metrics", list(runs["run_id"])).sort_values("iteration").groupby("run_id").tail(1)
    last = last.merge(runs[["run_id", "gamma"]], on="run_id")
    out = last.groupby("gamma", sort=True).agg(runs=("run_id", "size"), kl_target=("kl_target", "mean"),
                                               reward_mean=("reward_mean", "mean")).reset_index()
    out["kl_falls"] = out["kl_target"].diff().fillna(-1.0) < 0
    return out.round(4)
