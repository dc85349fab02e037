"""Thesis Figures 4.2-4.4: the broken-joint scenario of the hole-reaching task (4.1.2).

4.2: the arm along the mean trajectory -- a) pi_d on the working arm, b) ours (pi+ with learned
activations, gamma = 50), c) REPS (pi*, gamma = 0, no activations).  4.3: the five joint trajectories,
mean +- 2 sigma, of pi_d, ours and REPS.  4.4: KL(pi* || pi_d) per iteration for both.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from . import figure
from .hole_reach_plots import draw_arm, draw_scene
from .hole_reach_store import joint_mean_and_std, task_of
from .selection import select_runs

COMMAND = "mpadapt run -m +experiment=fig4_2"
OURS_GAMMA = 50.0


SWEEP = {"n_iterations": 30, "n_samples": 2500, "delta": 0.9, "epsilon_w": 0.25, "eval_samples": 500}


def _pair(store):
    """(ours run_id, REPS run_id) of the broken-joint study (the lowest seed of each)."""
    ours = select_runs(store, COMMAND, "hole_reach_broken_joint", **SWEEP, gamma=OURS_GAMMA, epsilon_a=0.25,
                       algorithm__name="adapter", algorithm__reward_estimator="joint",
                       algorithm__expectation_term=True, algorithm__delta_a=0.0)
    reps = select_runs(store, COMMAND, "hole_reach_broken_joint", **SWEEP, gamma=0.0, algorithm__name="reps")
    return ours.sort_values("seed")["run_id"].iloc[0], reps.sort_values("seed")["run_id"].iloc[0]


def _eval(store, rid, policy):
    return store.read_table("eval", [rid]).set_index("policy").loc[policy]


@figure("fig4_2", COMMAND, "Broken last joint: the arm along the mean trajectory of a) pi_d (working arm), "
        "b) ours pi+ (gamma = 50, learned activations), c) REPS pi* (gamma = 0).")
def fig4_2(store):
    ours, reps = _pair(store)
    task = task_of(store, ours)
    fig = Figure(figsize=(15, 6.4), layout="constrained")
    axes = fig.subplots(1, 3)
    panels = (("a) demonstrations (all joints working): pi_d", ours, "demo", "0.25"),
              (f"b) ours: pi+ (gamma = {OURS_GAMMA:g}, activations)", ours, "combined", "C3"),
              ("c) REPS: pi* (gamma = 0, no activations)", reps, "optimized", "C0"))
    for ax, (title, rid, policy, color) in zip(axes, panels):
        draw_scene(ax, task)
        mean, _ = joint_mean_and_std(store, rid, policy)
        draw_arm(ax, mean, task.link_lengths, every=12, color=color)
        if policy != "demo":
            ev = _eval(store, rid, policy)
            title += (f"\ngoal distance {ev['goal_distance_at_mean']:.3f} m, start deviation "
                      f"{ev['start_deviation_at_mean']:.3f} rad")
        ax.set_title(title, fontsize=10)
    fig.suptitle("Figure 4.2: broken joint scenario (joint 5 stuck at 0)")
    return fig


@figure("fig4_3", COMMAND, "The five joint trajectories (mean +- 2 sigma) of pi_d, ours (pi+) and REPS (pi*) "
        "with the 5th joint broken.")
def fig4_3(store):
    ours, reps = _pair(store)
    curves = (("pi_d (demonstrations)", ours, "demo", "0.3"), ("ours: pi+, gamma = 50", ours, "combined", "C3"),
              ("REPS: pi*, gamma = 0", reps, "optimized", "C0"))
    stats = [(label, *joint_mean_and_std(store, rid, pol), color) for label, rid, pol, color in curves]
    n_steps, n_dofs = stats[0][1].shape
    t = np.linspace(0, 1, n_steps)
    fig = Figure(figsize=(13, 8), layout="constrained")
    axes = fig.subplots(n_dofs, 1, sharex=True)
    for j, ax in enumerate(axes):
        for label, mean, std, color in stats:
            ax.fill_between(t, mean[:, j] - 2 * std[:, j], mean[:, j] + 2 * std[:, j], color=color, alpha=0.2, lw=0)
            ax.plot(t, mean[:, j], color=color, lw=2, label=label)
        ax.set_ylabel(f"q{j + 1} [rad]" + (" (broken)" if j == n_dofs - 1 else ""))
    axes[0].legend(loc="upper right", fontsize=8, ncols=3)
    axes[-1].set_xlabel("phase")
    fig.suptitle("Figure 4.3: joint trajectories, mean +- 2 sigma; the working joints compensate for the broken one")
    return fig


@figure("fig4_4", COMMAND, "KL(pi* || pi_d) per iteration in the broken-joint scenario: gamma = 50 (ours) "
        "against REPS (gamma = 0).")
def fig4_4(store):
    ours, reps = _pair(store)
    m = store.read_table("metrics", [ours, reps])
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    for rid, label, color in ((ours, f"ours (gamma = {OURS_GAMMA:g}, activations)", "C3"),
                              (reps, "REPS (gamma = 0)", "C0")):
        mm = m[m["run_id"] == rid].sort_values("iteration")
        ax.semilogy(mm["iteration"], mm["kl_target"], color=color, lw=2, label=label)
    ax.set_xlabel("iteration")
    ax.set_ylabel("KL(pi* || pi_d)")
    ax.legend()
    ax.set_title("Figure 4.4: KL to the demonstrations during optimisation (broken joint)")
    return fig
