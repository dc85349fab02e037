"""Thesis Figures 4.2-4.4 and table 4.2: the broken-joint scenario of the hole-reaching task (4.1.2).

4.2: the arm along the mean trajectory -- a) pi_d on the working arm, b) ours (pi+ with learned
activations), c) REPS (pi*, gamma = 0, no activations).  4.3: the five joint trajectories, mean +- 2 sigma,
of pi_d, ours and REPS.  4.4: KL(pi* || pi_d) per iteration for both (mean +- std over repeats).
table4_2: every (algorithm, gamma) of the sweep.  "Ours" is the gamma that the rule in
``conf/experiment/fig4_2.yaml`` (``report``) picks; the thesis's gamma = 50 belongs to its own reward scale.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from . import MissingRuns, figure, table
from .hole_reach_plots import arm_legend_handles, draw_arm, draw_scene, draw_tip_paths
from .localised import localisation_percent
from .plot_style import plain_log_ticks
from .stats import counted, mean_std
from .stored_trajectories import joint_mean_and_std, task_of
from .sweeps import load_sweep, select_sweep

NAME = "fig4_2"
COMMAND = load_sweep(NAME).command
#: the localisation columns of table4_2 (per cent, :mod:`mpadapt.localisation`)
LOCALISED = ("activation_inside", "activation_outside", "match")


def per_run(store):
    """One row per run of the sweep: algorithm, gamma, seed, repeat and the numbers of the policy it executes.

    Ours executes pi+ (``combined``), REPS pi* (``optimized``; the same without activations).  Columns:
    goal_distance, start_deviation (at the policy's mean), success and collision_free (% of 500 samples),
    kl, kl_traj (final KL(pi* || pi_d)), demo_goal_distance (pi_d's mean replayed on the broken arm), and the
    localisation in % (:mod:`mpadapt.localisation`; the region is where pi_d's replayed samples collide or miss
    the hole bottom on the broken arm): activation_inside, activation_outside (NaN for REPS), match.
    """
    sweep = load_sweep(NAME)
    runs = select_sweep(store, sweep)
    ids = list(runs["run_id"])
    ev = store.read_table("eval", ids)
    last = store.read_table("metrics", ids).sort_values("iteration").groupby("run_id").tail(1).set_index("run_id")
    rows = []
    for _, run in runs.iterrows():
        rid = run["run_id"]
        e = ev[ev["run_id"] == rid].set_index("policy")
        pol = "combined" if run["algorithm.name"] == "adapter" else "optimized"
        rows.append({"run_id": rid, "algorithm": run["algorithm.name"], "gamma": float(run["gamma"]),
                     "seed": run["seed"], "repeat": run["repeat"],
                     "goal_distance": e.loc[pol, "goal_distance_at_mean"],
                     "start_deviation": e.loc[pol, "start_deviation_at_mean"],
                     "success": 100 * e.loc[pol, "success_rate"],
                     "collision_free": 100 * e.loc[pol, "collision_free_rate"],
                     "kl": last.loc[rid, "kl_target"], "kl_traj": last.loc[rid, "kl_traj"],
                     "demo_goal_distance": e.loc["demo_replay", "goal_distance_at_mean"],
                     **{c: v for c, v in localisation_percent(store, rid, pol, e).items() if c in LOCALISED}})
    return sweep, pd.DataFrame(rows)


def summary(frame):
    """Mean and std per (algorithm, gamma) of the columns of :func:`per_run`."""
    rows = []
    for (algo, g), grp in frame.groupby(["algorithm", "gamma"], sort=True):
        row = {"algorithm": algo, "gamma": g, "runs": len(grp)}
        for col in ("goal_distance", "start_deviation", "success", "collision_free", "kl", "kl_traj", *LOCALISED):
            row[f"{col}_mean"], row[f"{col}_std"] = mean_std(grp[col])
        rows.append(row)
    return pd.DataFrame(rows)


def pick_ours(table_, rule):
    """The gamma the sweep's rule picks for ours (the Adapter with activations).

    ``lowest_kl_reaching_goal``: among the Adapter's gamma > 0, the lowest mean final KL(pi* || pi_d) whose
    mean goal distance (of pi+'s mean, m) is at most ``goal_distance`` and whose mean start deviation (rad) is
    at most ``start_deviation``.  None if no gamma qualifies.
    """
    name = rule.get("ours_rule", "lowest_kl_reaching_goal")
    if name != "lowest_kl_reaching_goal":
        raise ValueError(f"report.ours_rule={name!r} is unknown; known: lowest_kl_reaching_goal")
    ok = table_[(table_["algorithm"] == "adapter") & (table_["gamma"] > 0)
                & (table_["goal_distance_mean"] <= float(rule.get("goal_distance", 0.05)))
                & (table_["start_deviation_mean"] <= float(rule.get("start_deviation", 0.03)))]
    return None if ok.empty else float(ok.sort_values("kl_mean")["gamma"].iloc[0])


def _pair(store):
    """(ours gamma, ours run_ids, REPS run_ids), sorted by seed and repeat."""
    sweep, frame = per_run(store)
    ours = pick_ours(summary(frame), sweep.report)
    reps = frame[(frame["algorithm"] == "reps") & np.isclose(frame["gamma"], 0.0)]
    if ours is None or reps.empty:
        raise MissingRuns(COMMAND)
    mine = frame[(frame["algorithm"] == "adapter") & np.isclose(frame["gamma"], ours)]
    order = ["seed", "repeat"]
    return ours, list(mine.sort_values(order)["run_id"]), list(reps.sort_values(order)["run_id"])


@table("table4_2", COMMAND, "Broken joint: goal distance and start deviation of the executed policy's mean (pi+ "
       "for the Adapter, pi* for REPS), success and collision-free rates of 500 samples, final KL(pi* || pi_d) in "
       "weights and trajectories, the localisation (region: where pi_d's replayed samples collide or miss the hole "
       "bottom on the broken arm, widened by one basis width; activation_inside/outside, and match = share of the "
       "steps outside it where every joint of the executed mean is within 0.01 rad of pi_d's), per algorithm and "
       "gamma (mean, std over repeats); ours marked.")
def table4_2(store):
    sweep, frame = per_run(store)
    out = summary(frame)
    ours = pick_ours(out, sweep.report)
    out.insert(2, "ours", (out["algorithm"] == "adapter") & np.isclose(out["gamma"], ours if ours is not None else -1))
    out["demo_goal_distance_broken_arm"] = float(frame["demo_goal_distance"].mean())
    return out.round(4)


def _median_by_goal(frame, ids):
    """The run of ``ids`` with the median goal distance (a representative repeat, not the best one)."""
    sel = frame[frame["run_id"].isin(ids)].sort_values(["goal_distance", "run_id"])
    return sel["run_id"].iloc[(len(sel) - 1) // 2]


@figure("fig4_2", COMMAND, "Broken last joint: the arm along the mean trajectory of a) pi_d (working arm), "
        "b) ours pi+ (learned activations, the rule's gamma), c) REPS pi* (gamma = 0). The arm is one representative "
        "repeat (the median by goal distance, named in the title); thin lines are the tip paths of every repeat's "
        "mean; the numbers are table4_2's (mean +- std over the repeats).")
def fig4_2(store):
    gamma, ours_ids, reps_ids = _pair(store)
    _, frame = per_run(store)
    ours, reps = _median_by_goal(frame, ours_ids), _median_by_goal(frame, reps_ids)
    task = task_of(store, ours)
    fig = Figure(figsize=(15, 7.4), layout="constrained")
    axes = fig.subplots(1, 3)
    by = frame.set_index("run_id")
    panels = (("a) demonstrations (all joints working): pi_d", ours, "demo_replay", "0.25", []),
              (f"b) ours: pi+ (gamma = {gamma:g}, activations)", ours, "combined", "C3", ours_ids),
              ("c) REPS: pi* (gamma = 0, no activations)", reps, "optimized", "C0", reps_ids))
    for ax, (title, rid, policy, color, ids) in zip(axes, panels, strict=True):
        draw_scene(ax, task)
        if ids:
            draw_tip_paths(ax, [joint_mean_and_std(store, r, policy)[0] for r in ids], task.link_lengths, color=color)
        mean, _ = joint_mean_and_std(store, rid, policy)
        draw_arm(ax, mean, task.link_lengths, every=12, color=color)
        if ids:
            sel = frame[frame["run_id"].isin(ids)]
            g, g_s = mean_std(sel["goal_distance"])
            d, d_s = mean_std(sel["start_deviation"])
            title += (f"\narm: repeat {int(by.loc[rid, 'repeat'])}, the median of {len(ids)} by goal distance"
                      f"\ngoal distance {g:.3f} +- {g_s:.3f} m, start deviation {d:.3f} +- {d_s:.3f} rad")
        ax.set_title(title, fontsize=9.5)
        handles, labels = arm_legend_handles(color, len(ids), "mean" if ids else "pi_d mean")
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncols=2, fontsize=7.5)
    fig.suptitle("Figure 4.2: broken joint scenario (joint 5 stuck at 0)")
    return fig


@figure("fig4_3", COMMAND, "The five joint trajectories of pi_d, ours (pi+) and REPS (pi*) with the 5th joint broken: "
        "thin lines are every repeat's mean, the thick line their mean, the band the mean over the repeats of "
        "mean +- 2 sigma.")
def fig4_3(store):
    gamma, ours_ids, reps_ids = _pair(store)
    curves = (("pi_d (demonstrations)", ours_ids[:1], "demo_replay", "k", "--", 2.4),
              (f"ours: pi+, gamma = {gamma:g}", ours_ids, "combined", "C3", "-", 2.6),
              ("REPS: pi*, gamma = 0", reps_ids, "optimized", "C0", "-.", 1.8))
    stats = []
    for label, ids, pol, color, ls, lw in curves:
        moments = [joint_mean_and_std(store, rid, pol) for rid in ids]
        means = np.stack([m for m, _ in moments])
        stds = np.stack([s for _, s in moments])
        stats.append((label, means, stds, color, ls, lw, len(ids)))
    n_steps, n_dofs = stats[0][1].shape[1:]
    t = np.linspace(0, 1, n_steps)
    fig = Figure(figsize=(13, 9), layout="constrained")
    axes = fig.subplots(n_dofs, 1, sharex=True)
    for j, ax in enumerate(axes):
        for label, means, stds, color, ls, lw, n in stats:
            m, s = means[:, :, j].mean(0), stds[:, :, j].mean(0)
            ax.fill_between(t, m - 2 * s, m + 2 * s, color=color, alpha=0.12 if color == "k" else 0.2, lw=0)
            if n > 1:
                ax.plot(t, means[:, :, j].T, color=color, lw=0.6, alpha=0.5)
            runs = "" if color == "k" else f" ({counted(n, 'repeat')})"
            ax.plot(t, m, color=color, ls=ls, lw=lw, label=label + runs, zorder=3 if color == "k" else 2)
        ax.set_ylabel(f"q{j + 1} [rad]" + ("\n(broken: ours\nand REPS at 0)" if j == n_dofs - 1 else ""))
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=9)
    axes[-1].set_xlabel("phase (0 = start, 1 = end)")
    fig.suptitle("Figure 4.3: joint trajectories (band: mean +- 2 sigma); the working joints compensate for the "
                 "broken one")
    return fig


@figure("fig4_4", COMMAND, "KL(pi* || pi_d) per iteration in the broken-joint scenario, in weights and in "
        "trajectories: ours (the rule's gamma) against REPS (gamma = 0), mean +- std over repeats.")
def fig4_4(store):
    gamma, ours_ids, reps_ids = _pair(store)
    m = store.read_table("metrics", ours_ids + reps_ids)
    fig = Figure(figsize=(12, 4.6), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, col, ylabel in ((axes[0], "kl_target", "KL(pi* || pi_d), weights (nats)"),
                            (axes[1], "kl_traj", "KL(pi* || pi_d), trajectories (nats, per-step mean)")):
        for ids, label, color in ((ours_ids, f"ours (gamma = {gamma:g}, activations)", "C3"),
                                  (reps_ids, "REPS (gamma = 0)", "C0")):
            per_it = m[m["run_id"].isin(ids)].groupby("iteration")[col]
            mean, std = per_it.mean(), per_it.std().fillna(0.0)
            ax.semilogy(mean.index, mean, color=color, lw=2, label=f"{label}, mean +- std of {len(ids)} runs")
            ax.fill_between(mean.index, np.maximum(mean - std, 1e-3), mean + std, color=color, alpha=0.2, lw=0)
        plain_log_ticks(ax.yaxis)
        ax.set_xlabel("iteration")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(loc="center right", fontsize=9)
    fig.suptitle("Figure 4.4: KL to the demonstrations during optimisation (broken joint)")
    return fig
