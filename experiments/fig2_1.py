"""Thesis Figure 2.1 and table2_1: the combination of pi* and pi_d on the 1-D trajectory past a rectangle.

- ``fig2_1``: a) the demonstrated pi_d (blue band, mean +- 2 sigma), pi* (green) and pi+ (red) of every
  repeat, with the rectangle; b) the activation over time, the difference of two sigmoids of lambda(a)'s
  mean, for every repeat, and the values at the basis centres that pi+ uses (first and last pinned to 0).
- ``table2_1``: per policy (pi_d replayed, pi*, pi+) the collision-free rate of the stored evaluation samples
  (mean, std over repeats), the largest |mean(policy) - mean(pi_d)| at the first and the last step over the
  repeats (m), and the final KL(pi* || pi_d) / KL(pi+ || pi_d) in weights and trajectories.

Everything is read from the store: policies.parquet (the Gaussians), basis.parquet (the basis matrix),
eval.parquet (rates), metrics.parquet (KLs); the task is rebuilt from a run's manifest only for the
rectangle and the activation's steepness.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from mpadapt.primitives import trajectory_moments

from . import figure, table
from .stats import mean_std
from .stored_trajectories import stored_basis, task_of
from .sweeps import load_sweep, select_sweep

NAME = "fig2_1"
COMMAND = load_sweep(NAME).command

#: stored policy name -> label and colour
POLICIES = (("demo_replay", "pi_d", "C0"), ("optimized", "pi*", "C2"), ("combined", "pi+", "C3"))


def _runs(store):
    runs = select_sweep(store, load_sweep(NAME)).sort_values(["seed", "repeat"])
    return runs


def policy_moments(store, run_id, policy):
    """Mean and std of ``y`` (m) per step of a stored policy: two arrays, shape (n_steps,)."""
    phi = stored_basis(store, run_id)
    mean, std = trajectory_moments(phi, store.policies(run_id)[policy], 1)
    return mean[:, 0], std[:, 0]


def draw_rectangle(ax, task, label="restricted area"):
    """The task's rectangle (t_min, y_min, t_max, y_max) in grey."""
    t0, y0, t1, y1 = task.obstacle
    ax.add_patch(Rectangle((t0, y0), t1 - t0, y1 - y0, facecolor="0.6", edgecolor="0.3", zorder=3, label=label))


def end_deviations(store, runs):
    """One row per run and policy: |mean(policy) - mean(pi_d)| at the first and the last step (m).

    Returns
    -------
    pandas.DataFrame
        run_id, repeat, policy, start_deviation, end_deviation.
    """
    rows = []
    for _, run in runs.iterrows():
        rid = run["run_id"]
        ref, _ = policy_moments(store, rid, "demo_replay")
        for pol, _, _ in POLICIES:
            mean, _ = policy_moments(store, rid, pol)
            rows.append({"run_id": rid, "repeat": run["repeat"], "policy": pol,
                         "start_deviation": abs(mean[0] - ref[0]), "end_deviation": abs(mean[-1] - ref[-1])})
    return pd.DataFrame(rows)


@figure(NAME, COMMAND, "Thesis Figure 2.1: a) the demonstrated pi_d (blue, mean +- 2 sigma), the optimised pi* "
        "(green) avoiding the restricted area while keeping the band's shape, and the combination pi+ (red) "
        "avoiding it and matching pi_d at the beginning and the end; b) the activation over time, a difference "
        "of two sigmoids learned as lambda(a).  Every repeat is drawn.")
def fig2_1(store):
    runs = _runs(store)
    ids = list(runs["run_id"])
    first = ids[0]
    task = task_of(store, first)
    phi = stored_basis(store, first)
    t = np.linspace(0.0, task.basis.duration, phi.shape[0])
    gamma = float(runs["gamma"].iloc[0])
    ev = store.read_table("eval", ids)
    fig = Figure(figsize=(11, 8), layout="constrained")
    ax, ax_a = fig.subplots(2, 1, sharex=True, height_ratios=(2.2, 1))
    handles = []
    for pol, label, color in POLICIES:
        for k, rid in enumerate(ids if pol != "demo_replay" else ids[:1]):  # pi_d is the same in every run
            mean, std = policy_moments(store, rid, pol)
            alpha = 0.25 if pol == "demo_replay" else 0.12
            ax.fill_between(t, mean - 2 * std, mean + 2 * std, color=color, alpha=alpha, lw=0)
            ax.plot(t, mean, color=color, lw=2 if pol == "demo_replay" else 1.2,
                    ls="--" if pol == "combined" else "-", zorder=4 if pol == "combined" else 2)
            if k == 0:
                rate = 100 * ev[ev["policy"] == pol]["collision_free_rate"].mean()
                handles.append(Patch(facecolor=color, alpha=0.4, edgecolor=color,
                                     label=f"{label}: mean +- 2 sigma ({rate:.0f} % collision free)"))
    draw_rectangle(ax, task)
    handles.append(Patch(facecolor="0.6", edgecolor="0.3", label="restricted area (obstacle)"))
    ax.legend(handles=handles, loc="lower center", fontsize=9)
    ax.set_ylabel("position y (m)")
    ax.set_ylim(-0.5, 1.45)  # the rectangle reaches higher; nothing else is up there
    n = len(ids)
    ax.set_title(f"a) trajectory distributions, gamma = {gamma:g}: {n} repeats, each drawn (dashed: means of pi+)")
    ax.grid(alpha=0.3)
    # b) the activation over time per repeat, and the values at the basis centres that pi+ uses
    curves = []
    for rid in ids:
        lam = store.policies(rid)["activation"]
        curve = task.activation_curve(lam.mean, t / task.basis.duration)
        curves.append(curve)
        ax_a.plot(t, curve, color="C1", lw=1, alpha=0.6)
        used = task.activation.per_basis(lam.mean[None, :])[0]  # first and last centre lie just outside [0, 1]
        ax_a.plot(task.basis.centers * task.basis.duration, used, "o", color="k", ms=3, alpha=0.6)
    curves = np.array(curves)
    ax_a.plot(t, curves.mean(0), color="C1", lw=2.5, label=f"sigmoid(s(t - t_on)) - sigmoid(s(t - t_off)) of "
              f"lambda's mean (thin: each of {n} repeats, thick: their average)")
    ax_a.plot([], [], "o", color="k", ms=3,
              label="values at the basis centres used by pi+ (first and last pinned to 0)")
    t0, _, t1, _ = task.obstacle
    ax_a.axvspan(t0, t1, color="0.6", alpha=0.4, lw=0, label="time span of the restricted area")
    ax_a.set_ylim(-0.05, 1.1)
    ax_a.set_xlim(task.basis.centers[0] - 0.02, task.basis.centers[-1] + 0.02)
    ax_a.set_xlabel("time t (s)")
    ax_a.set_ylabel("activation (1 = pi*, 0 = pi_d)")
    ax_a.set_title("b) learned activation lambda(a), a = (t_on, t_off)")
    ax_a.legend(loc="lower center", fontsize=8)
    ax_a.grid(alpha=0.3)
    fig.suptitle("Figure 2.1: combining the adapted pi* with the demonstrated pi_d (1-D trajectory past an obstacle)")
    return fig


@table("table2_1", COMMAND, "Figure 2.1's claims measured: collision-free rate of the evaluation samples of "
       "pi_d (replayed), pi* and pi+ (mean, std over repeats), the largest |mean(policy) - mean(pi_d)| at the first "
       "and the last step over the repeats (m; pi+ should be 0), and the final KL to pi_d in weights (kl_w) and "
       "trajectories (kl_traj).")
def table2_1(store):
    runs = _runs(store)
    ids = list(runs["run_id"])
    ev = store.read_table("eval", ids)
    last = store.read_table("metrics", ids).sort_values("iteration").groupby("run_id").tail(1)
    dev = end_deviations(store, runs)
    kl_cols = {"demo_replay": None, "optimized": ("kl_target", "kl_traj"),
               "combined": ("kl_combined", "kl_traj_combined")}
    rows = []
    for pol, label, _ in POLICIES:
        e = ev[ev["policy"] == pol]
        d = dev[dev["policy"] == pol]
        row = {"policy": label, "gamma": float(runs["gamma"].iloc[0]), "runs": len(e)}
        row["collision_free_%_mean"], row["collision_free_%_std"] = mean_std(100 * e["collision_free_rate"])
        row["start_deviation_max_m"] = float(d["start_deviation"].max())
        row["end_deviation_max_m"] = float(d["end_deviation"].max())
        if kl_cols[pol] is None:
            row["kl_w_mean"], row["kl_w_std"] = mean_std(e["kl_target"])
            row["kl_traj_mean"], row["kl_traj_std"] = mean_std(e["kl_traj"])
        else:
            kw, kt = kl_cols[pol]
            row["kl_w_mean"], row["kl_w_std"] = mean_std(last[kw])
            row["kl_traj_mean"], row["kl_traj_std"] = mean_std(last[kt])
        rows.append(row)
    return pd.DataFrame(rows)
