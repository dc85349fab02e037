"""Thesis Figure 4.1 and the collision-free table of 4.1.1 (hole reaching past an obstacle).

Figure: a) the demonstrations' mean (pi_d), b) the mean trajectory of pi+ for gamma = 0, c) for ours,
obstacle and hole drawn.  Table: collision-free rates of 500 samples of pi_d and of each run's pi+
(mean +- std over the repeats), with the thesis's numbers beside them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from . import MissingRuns, figure, table
from .hole_reach_plots import draw_arm, draw_scene
from .hole_reach_store import joint_mean_and_std, task_of
from .selection import select_runs

COMMAND = "mpadapt run -m +experiment=fig4_1"
THESIS = {"demonstrations (pi_d)": 0.008, "gamma = 0": 0.45, "ours": 68.0}  # percent, thesis 4.1.1
OURS_GAMMA = 1e-6  # picked by the fig4_1_gamma sweep (conf/experiment/fig4_1.yaml)
SWEEP = {"n_iterations": 40, "n_samples": 250, "delta": 0.9, "epsilon_w": 0.25, "epsilon_a": 0.25,
         "eval_samples": 500, "algorithm__name": "adapter", "algorithm__reward_estimator": "joint",
         "algorithm__expectation_term": True, "algorithm__delta_a": 0.0}


def _runs(store):
    """The runs of the fig4_1 sweep (gamma = 0 and ours), or MissingRuns."""
    runs = select_runs(store, COMMAND, "hole_reach", **SWEEP)
    runs = runs[np.isclose(runs["gamma"], 0.0) | np.isclose(runs["gamma"], OURS_GAMMA)]
    if not (np.isclose(runs["gamma"], 0.0).any() and np.isclose(runs["gamma"], OURS_GAMMA).any()):
        raise MissingRuns(COMMAND)
    return runs, OURS_GAMMA


def _best_run(store, ids):
    """The median repeat by the collision-free rate of its combined policy (the one drawn)."""
    ev = store.read_table("eval", list(ids))
    ev = ev[ev["policy"] == "combined"].sort_values("collision_free_rate")
    return ev["run_id"].iloc[len(ev) // 2]  # the median repeat, not the best one


@figure("fig4_1", COMMAND, "Obstacle avoidance in the hole-reaching task: mean trajectories of pi_d and of pi+ "
        "for gamma = 0 and ours (the median repeat by collision-free rate).")
def fig4_1(store):
    runs, gamma = _runs(store)
    fig = Figure(figsize=(15, 6.2), layout="constrained")
    axes = fig.subplots(1, 3)
    first = runs["run_id"].iloc[0]
    task = task_of(store, first)
    panels = [("a) demonstrations: mean of pi_d", first, "demo", "0.2")]
    for g, label, color in ((0.0, "b) gamma = 0: mean of pi+", "C0"), (gamma, f"c) ours, gamma = {gamma:g}: mean of pi+", "C3")):
        ids = runs[np.isclose(runs["gamma"], g)]["run_id"]
        panels.append((label, _best_run(store, ids), "combined", color))
    for ax, (title, rid, policy, color) in zip(axes, panels):
        draw_scene(ax, task)
        mean, _ = joint_mean_and_std(store, rid, policy)
        draw_arm(ax, mean, task.link_lengths, every=12, color=color)
        ev = store.read_table("eval", [rid]).set_index("policy")
        rate = ev.loc[policy, "collision_free_rate"]
        ax.set_title(f"{title}\n{100 * rate:.1f} % of 500 samples collision free")
    fig.suptitle("Figure 4.1: reaching into the hole without touching the obstacle or the ground")
    return fig


@table("table4_1", COMMAND, "Collision-free rates (500 samples per policy) in the obstacle study.")
def table4_1(store):
    runs, gamma = _runs(store)
    ev = store.read_table("eval", list(runs["run_id"]))
    m = store.read_table("metrics", list(runs["run_id"]))
    last = m.sort_values("iteration").groupby("run_id").tail(1).set_index("run_id")
    rows = []

    def add(label, rates, kls, n):
        rows.append({"policy": label, "collision_free_%_mean": round(100 * float(np.mean(rates)), 2),
                     "collision_free_%_std": round(100 * float(np.std(rates, ddof=1)) if len(rates) > 1 else 0.0, 2),
                     "kl_to_pi_d_mean": round(float(np.mean(kls)), 1) if len(kls) else float("nan"),
                     "runs": n, "thesis_%": THESIS[label]})

    demo = ev[ev["policy"] == "demo"]
    add("demonstrations (pi_d)", demo["collision_free_rate"], [0.0], len(demo))
    for g, label in ((0.0, "gamma = 0"), (gamma, "ours")):
        ids = runs[np.isclose(runs["gamma"], g)]["run_id"]
        comb = ev[(ev["policy"] == "combined") & ev["run_id"].isin(ids)]
        add(label, comb["collision_free_rate"], last.loc[list(ids), "kl_target"], len(comb))
    out = pd.DataFrame(rows)
    out.insert(1, "gamma", [float("nan"), 0.0, gamma])
    return out


@figure("hole_reach_demos", COMMAND, "The synthesised demonstrations of the hole-reaching task and the learned "
        "pi_d (mean +- 2 sigma per joint).")
def hole_reach_demos(store):
    from .hole_reach_plots import demo_figure

    runs, _ = _runs(store)
    return demo_figure(task_of(store, runs["run_id"].iloc[0]))
