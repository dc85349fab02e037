"""Thesis Figure 3.4 and table3_4: the effect of gamma on pi* for a 1-D trajectory that must avoid a rectangle.

- ``fig3_4``: one panel per gamma of the sweep: the target pi_d (blue band, mean +- 2 sigma), the grey
  rectangle, and pi* (green, mean +- 2 sigma) of every repeat; a last panel with the final
  KL(pi* || pi_d) and the collision-free rate against gamma (mean +- std over repeats).
- ``table3_4``: per gamma, the final KL(pi* || pi_d) in weights (kl_w) and trajectories (kl_traj) from
  metrics.parquet, the collision-free rate of pi*'s evaluation samples and its mean reward (mean, std over
  repeats), and whether the mean KL is no higher than at the next smaller gamma (the thesis's claim).

lambda(a) is neglected (REPS optimises pi(w) alone); everything is read from the store.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from . import figure, table
from .fig2_1 import draw_rectangle, policy_moments
from .plot_style import plain_log_ticks
from .stats import mean_std, repeats_label
from .stored_trajectories import stored_basis, task_of
from .sweeps import load_sweep, select_sweep

NAME = "fig3_4"
COMMAND = load_sweep(NAME).command


def per_run(store):
    """One row per run: run_id, gamma, seed, repeat, kl, kl_traj (final), collision_free (%), reward of pi*."""
    runs = select_sweep(store, load_sweep(NAME))
    ids = list(runs["run_id"])
    last = store.read_table("metrics", ids).sort_values("iteration").groupby("run_id").tail(1).set_index("run_id")
    ev = store.read_table("eval", ids)
    ev = ev[ev["policy"] == "optimized"].set_index("run_id")
    out = runs[["run_id", "gamma", "seed", "repeat"]].copy()
    out["gamma"] = out["gamma"].astype(float)
    out["kl"] = out["run_id"].map(last["kl_target"])
    out["kl_traj"] = out["run_id"].map(last["kl_traj"])
    out["collision_free"] = 100 * out["run_id"].map(ev["collision_free_rate"])
    out["reward"] = out["run_id"].map(ev["reward_mean"])
    return out.sort_values(["gamma", "seed", "repeat"]).reset_index(drop=True)


def summary(frame):
    """Mean and std per gamma of :func:`per_run`'s columns, and ``kl_w_falls`` (mean KL <= the previous gamma's)."""
    rows = []
    for g, grp in frame.groupby("gamma", sort=True):
        row = {"gamma": float(g), "runs": len(grp)}
        for col, label in (("kl", "kl_w"), ("kl_traj", "kl_traj"), ("collision_free", "collision_free_%"),
                           ("reward", "reward")):
            row[f"{label}_mean"], row[f"{label}_std"] = mean_std(grp[col])
        rows.append(row)
    out = pd.DataFrame(rows)
    prev = out["kl_w_mean"].shift(1)
    out["kl_w_falls"] = (out["kl_w_mean"] <= prev) | prev.isna()
    return out


@figure(NAME, COMMAND, "Thesis Figure 3.4: the effect of gamma on the optimised pi* (green, mean +- 2 sigma, every "
        "repeat) of a 1-D trajectory distribution; the target pi_d in blue, the grey rectangle a restricted "
        "area; lambda(a) is neglected.  Last panel: final KL(pi* || pi_d) and collision-free rate against gamma.")
def fig3_4(store):
    frame = per_run(store)
    gammas = sorted(frame["gamma"].unique())
    first = frame["run_id"].iloc[0]
    task = task_of(store, first)
    phi = stored_basis(store, first)
    t = np.linspace(0.0, task.basis.duration, phi.shape[0])
    n_panels = len(gammas) + 1
    cols = 3
    rows = int(np.ceil(n_panels / cols))
    fig = Figure(figsize=(4.6 * cols, 3.9 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    d_mean, d_std = policy_moments(store, first, "demo")
    letters = "abcdefghijklmnop"
    for k, (ax, g) in enumerate(zip(axes, gammas, strict=False)):
        ax.fill_between(t, d_mean - 2 * d_std, d_mean + 2 * d_std, color="C0", alpha=0.25, lw=0)
        ax.plot(t, d_mean, color="C0", lw=2)
        sel = frame[np.isclose(frame["gamma"], g)]
        for rid in sel["run_id"]:
            mean, std = policy_moments(store, rid, "optimized")
            ax.fill_between(t, mean - 2 * std, mean + 2 * std, color="C2", alpha=0.15, lw=0)
            ax.plot(t, mean, color="C2", lw=1.2)
        draw_rectangle(ax, task)
        kl, _ = mean_std(sel["kl"])
        free, _ = mean_std(sel["collision_free"])
        ax.set_title(f"{letters[k]}) gamma = {g:g}: KL = {kl:.3g}, {free:.0f} % free", fontsize=10)
        ax.set_ylim(min(-0.6, float(np.min(d_mean - 3 * d_std))), 1.5)
        ax.set_xlabel("time t (s)")
        ax.set_ylabel("position y (m)")
        ax.grid(alpha=0.3)
    n = repeats_label(frame.groupby("gamma").size())
    axes[0].legend(handles=[Patch(facecolor="C0", alpha=0.4, label="pi_d (target), mean +- 2 sigma"),
                            Patch(facecolor="C2", alpha=0.4, label=f"pi*, mean +- 2 sigma ({n})"),
                            Patch(facecolor="0.6", edgecolor="0.3", label="restricted area")],
                   loc="lower center", fontsize=8)
    ax = axes[len(gammas)]
    summ = summary(frame)
    x = np.arange(len(summ))
    ax.errorbar(x, summ["kl_w_mean"], yerr=summ["kl_w_std"], fmt="o-", color="k", capsize=3,
                label="final KL(pi* || pi_d), weights")
    ax.errorbar(x, summ["kl_traj_mean"], yerr=summ["kl_traj_std"], fmt="s--", color="0.4", capsize=3,
                label="final KL, trajectories")
    ax.set_yscale("log")
    plain_log_ticks(ax.yaxis)
    ax.set_xticks(x, [f"{g:g}" for g in summ["gamma"]])
    ax.set_xlabel("gamma")
    ax.set_ylabel("KL(pi* || pi_d) (nats)")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.errorbar(x + 0.08, summ["collision_free_%_mean"], yerr=summ["collision_free_%_std"], fmt="^:", color="C2",
                 capsize=3, label="collision free (% of pi*'s samples)")
    ax2.set_ylim(-5, 105)
    ax2.set_ylabel("collision free (%)", color="C2")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="lower left", fontsize=8)
    ax.set_title(f"{letters[len(gammas)]}) final KL and collision-free rate ({n}, mean +- std)", fontsize=10)
    for extra in axes[n_panels:]:
        extra.set_visible(False)
    fig.suptitle("Figure 3.4: the effect of gamma on pi* (lambda(a) neglected; REPS with the KL penalty)")
    return fig


@table("table3_4", COMMAND, "Figure 3.4 measured: per gamma the final KL(pi* || pi_d) in weights (kl_w) and "
       "trajectories (kl_traj), the collision-free rate and mean reward of pi*'s evaluation samples (mean, std "
       "over repeats), and whether the mean KL is no higher than at the next smaller gamma (thesis: the KL to "
       "pi_d falls as gamma rises).")
def table3_4(store):
    return summary(per_run(store))
