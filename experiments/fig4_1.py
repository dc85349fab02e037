"""Thesis Figure 4.1 and the table of 4.1.1 (hole reaching past an obstacle), with the gamma sweep behind them.

- ``fig4_1``: mean trajectories of pi_d, of pi+ for gamma = 0 and of pi+ for ours.
- ``table4_1``: for pi_d (replayed), gamma = 0 and ours: collision-free and success rates of 500
  samples (mean +- std over the repeats), KL(pi* || pi_d) in weights and in trajectories, and the paired
  differences against gamma = 0 (same seeds) with 95 % t intervals; the thesis's numbers beside them.
- ``table4_1_gamma`` and ``fig4_1_tradeoff``: the same over the gamma sweep, success and collision-free
  rate against the KL -- the trade-off the method exists for -- and the gamma that the rule in
  ``conf/experiment/fig4_1_gamma.yaml`` (``report.ours_rule``) picks as "ours".
- ``table4_1_estimators``: ``reward_estimator`` joint/mean x ``expectation_term`` on/off at ours' gamma.
- CMA-ES (``fig4_1_cmaes``, pycma at the same 40 x 250 rollouts): a row of ``table4_1`` and a point of
  ``fig4_1_tradeoff`` once its runs exist.

Every setting is read from the experiment files (:mod:`experiments.sweeps`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from . import MissingRuns, figure, table
from .hole_reach_plots import arm_legend_handles, draw_arm, draw_scene, draw_tip_paths
from .localised import localisation_percent
from .plot_style import plain_log_ticks
from .stats import mean_std, paired_difference, repeats_label
from .stored_trajectories import joint_mean_and_std, task_of
from .sweeps import load_sweep, select_sweep

FIG, GAMMA_SWEEP, ESTIMATORS, CMAES = "fig4_1", "fig4_1_gamma", "fig4_1_estimators", "fig4_1_cmaes"

#: The thesis's rates (4.1.1) as printed, and as we read them: with 500 samples a rate moves in steps of
#: 0.2 %, so "0.008 %" and "0.45 %" cannot be percentages of 500 samples; read as fractions they are
#: 0.8 % and 45 % ("68 %" is a percentage either way).
THESIS_PRINTED = {"pi_d": "0.008 %", "gamma = 0": "0.45 %", "ours": "68 %"}
THESIS_READ = {"pi_d": 0.8, "gamma = 0": 45.0, "ours": 68.0}

#: per-run quantities of the tables: (column in the per-run frame, label)
QUANTITIES = (("collision_free", "collision_free_%"), ("success", "success_%"), ("kl", "kl_w"),
              ("kl_traj", "kl_traj"), ("activation_inside", "activation_inside_%"),
              ("activation_outside", "activation_outside_%"), ("match", "match_%"))


def _gamma_of(sweep):
    """The non-zero gamma of a two-gamma sweep (ours)."""
    nonzero = [float(g) for g in sweep.params["gamma"] if float(g) > 0]
    if len(nonzero) != 1:
        raise ValueError(f"{sweep.name}: expected gamma: 0,<ours>, got {sweep.params['gamma']}")
    return nonzero[0]


def per_run(store, runs):
    """One row per run: config, pi+ rates, final KLs of pi* and pi+, mean step KLs.

    Returns
    -------
    pandas.DataFrame
        run_id, gamma, seed, repeat, collision_free, success (of 500 samples of pi+), kl, kl_traj (final
        KL(pi* || pi_d) in weights and trajectories), kl_combined, kl_traj_combined, demo_collision_free,
        demo_success (samples of the replayed pi_d), kl_step_sample, kl_step (means over iterations), and pi+'s
        localisation in % (:mod:`mpadapt.localisation`): activation_inside, activation_outside, match,
        region_share.
    """
    ids = list(runs["run_id"])
    ev = store.read_table("eval", ids)
    m = store.read_table("metrics", ids).sort_values("iteration")
    last = m.groupby("run_id").tail(1).set_index("run_id")
    steps = m.groupby("run_id")[["kl_step_sample", "kl_step"]].mean()
    comb = ev[ev["policy"] == "combined"].set_index("run_id")
    demo = ev[ev["policy"] == "demo_replay"].set_index("run_id")
    out = runs[["run_id", "gamma", "seed", "repeat"]].copy().set_index("run_id")
    for col in ("algorithm.reward_estimator", "algorithm.expectation_term", "epsilon_w"):
        if col in runs.columns:
            out[col] = runs.set_index("run_id")[col]
    out["collision_free"] = 100 * comb["collision_free_rate"]
    out["success"] = 100 * comb["success_rate"]
    out["kl"], out["kl_traj"] = last["kl_target"], last["kl_traj"]
    out["kl_combined"], out["kl_traj_combined"] = last["kl_combined"], last["kl_traj_combined"]
    out["demo_collision_free"] = 100 * demo["collision_free_rate"]
    out["demo_success"] = 100 * demo["success_rate"]
    out["demo_kl"], out["demo_kl_traj"] = demo["kl_target"], demo["kl_traj"]
    out[["kl_step_sample", "kl_step"]] = steps
    loc = {rid: localisation_percent(store, rid, "combined", ev[ev["run_id"] == rid].set_index("policy"))
           for rid in out.index}  # pi+ against the region where pi_d hits the obstacle (mpadapt.localisation)
    for col in ("activation_inside", "activation_outside", "match", "region_share"):
        out[col] = [loc[rid][col] for rid in out.index]
    out["demo_activation_inside"] = out["demo_activation_outside"] = np.nan
    out["demo_match"] = 100.0  # pi_d is its own mean
    return out.reset_index()


def _summary_row(frame, base=None):
    """mean, std and (with ``base``, paired by seed and repeat) the difference to ``base`` with its interval."""
    row = {"runs": len(frame)}
    for col, label in QUANTITIES:
        row[f"{label}_mean"], row[f"{label}_std"] = mean_std(frame[col])
    if base is not None:
        pairs = frame.merge(base, on=["seed", "repeat"], suffixes=("", "_base"))
        for col, label in QUANTITIES:
            d = paired_difference(pairs[col], pairs[f"{col}_base"])
            row[f"d_{label}"], row[f"d_{label}_lo"], row[f"d_{label}_hi"] = d["mean"], d["lo"], d["hi"]
        row["pairs"] = len(pairs)
    return row


def gamma_summary(frame):
    """One row per gamma: means, stds and paired differences against gamma = 0 (see :func:`_summary_row`)."""
    base = frame[np.isclose(frame["gamma"], 0.0)]
    rows = []
    for g, grp in frame.groupby("gamma", sort=True):
        row = {"gamma": float(g)}
        row.update(_summary_row(grp, None if np.isclose(g, 0.0) else base))
        rows.append(row)
    return pd.DataFrame(rows)


def pick_ours(summary, rule):
    """The gamma that the sweep's rule picks as "ours".

    ``lowest_kl_near_best_success`` (the one rule so far): among gamma > 0, the lowest mean final
    KL(pi* || pi_d) whose mean success rate is within ``success_margin`` (a fraction; 0.02 = 2 points)
    of the best mean success rate of the sweep (gamma = 0 included).

    Parameters
    ----------
    summary : pandas.DataFrame
        From :func:`gamma_summary`.
    rule : dict
        The ``report`` block of the sweep's experiment file.
    """
    name = rule.get("ours_rule", "lowest_kl_near_best_success")
    if name != "lowest_kl_near_best_success":
        raise ValueError(f"report.ours_rule={name!r} is unknown; known: lowest_kl_near_best_success")
    margin = 100 * float(rule.get("success_margin", 0.02))
    best = summary["success_%_mean"].max()
    near = summary[(summary["gamma"] > 0) & (summary["success_%_mean"] >= best - margin)]
    if near.empty:
        return None
    return float(near.sort_values("kl_w_mean")["gamma"].iloc[0])


def _cmaes_frame(store):
    """:func:`per_run` of the CMA-ES baseline (``fig4_1_cmaes``), or None while its runs are missing."""
    try:
        return per_run(store, select_sweep(store, load_sweep(CMAES)))
    except MissingRuns:
        return None


def _fig4_1_runs(store):
    sweep = load_sweep(FIG)
    runs = select_sweep(store, sweep)
    gamma = _gamma_of(sweep)
    if not (np.isclose(runs["gamma"], 0.0).any() and np.isclose(runs["gamma"], gamma).any()):
        raise MissingRuns(sweep.command)
    return runs, gamma


@figure(FIG, load_sweep(FIG).command, "Obstacle avoidance in the hole-reaching task: a) pi_d's mean replayed, "
        "b) pi+ for gamma = 0, c) pi+ for ours. The arm is drawn along the mean trajectory of one representative "
        "repeat (the median by success rate, named in the title), the thin lines are the tip paths of every repeat's "
        "mean; the rates in the titles are table4_1's (mean +- std over all repeats).")
def fig4_1(store):
    runs, gamma = _fig4_1_runs(store)
    frame = per_run(store, runs)
    fig = Figure(figsize=(15, 7.4), layout="constrained")
    axes = fig.subplots(1, 3)
    first = runs.sort_values(["seed", "repeat"])["run_id"].iloc[0]
    task = task_of(store, first)
    demo = frame.assign(collision_free=frame["demo_collision_free"], success=frame["demo_success"])
    panels = [("a) demonstrations: mean of pi_d (the same in every run)", first, "demo_replay", "0.2", demo, [])]
    for g, label, color in ((0.0, "b) gamma = 0: mean of pi+", "C0"),
                            (gamma, f"c) ours, gamma = {gamma:g}: mean of pi+", "C3")):
        sel = frame[np.isclose(frame["gamma"], g)]
        # the median repeat by pi+'s success rate (the one drawn, not the best one)
        rep = sel.sort_values(["success", "run_id"])["run_id"].iloc[len(sel) // 2]
        row = sel.set_index("run_id").loc[rep]
        panels.append((f"{label}\narm: repeat {int(row['repeat'])} (seed {int(row['seed'])}), the median of "
                       f"{len(sel)} by success", rep, "combined", color, sel, list(sel["run_id"])))
    n = int(store.read_table("eval", [first]).set_index("policy").loc["combined", "n_samples"])
    for ax, (title, rid, policy, color, sel, ids) in zip(axes, panels, strict=True):
        draw_scene(ax, task)
        if ids:
            draw_tip_paths(ax, [joint_mean_and_std(store, r, policy)[0] for r in ids], task.link_lengths, color=color)
        mean, _ = joint_mean_and_std(store, rid, policy)
        draw_arm(ax, mean, task.link_lengths, every=12, color=color)
        cf, cf_s = mean_std(sel["collision_free"])
        su, su_s = mean_std(sel["success"])
        ax.set_title(f"{title}\ncollision free {cf:.1f} +- {cf_s:.1f} %, successful {su:.1f} +- {su_s:.1f} %\n"
                     f"(mean +- std over {len(sel)} runs of {n} samples each)", fontsize=9.5)
        handles, labels = arm_legend_handles(color, len(ids), "mean" if policy == "combined" else "pi_d mean")
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncols=2, fontsize=7.5)
    fig.suptitle("Figure 4.1: reaching into the hole without touching the obstacle (red) or the ground (grey)")
    return fig


@table("table4_1", load_sweep(FIG).command, also=("fig4_1_cmaes",),
       caption="Obstacle study: pi_d replayed, gamma = 0 and ours -- collision-free "
       "and success rates of 500 samples of pi+ (mean, std over repeats), final KL(pi* || pi_d) in weights (kl_w) "
       "and trajectories (kl_traj), the localisation of pi+ (the region that needs adapting is where pi_d's "
       "replayed samples hit the obstacle, widened by one basis width: activation_inside = share of the "
       "on-activations inside it, activation_outside = share of the basis functions outside it that are on, "
       "match = share of the steps outside it where every joint of pi+'s mean is within 0.01 rad of pi_d's), "
       "and paired differences to gamma = 0 (same seeds) with 95 % t intervals.")
def table4_1(store):
    runs, gamma = _fig4_1_runs(store)
    frame = per_run(store, runs)
    base = frame[np.isclose(frame["gamma"], 0.0)]
    ours = frame[np.isclose(frame["gamma"], gamma)]
    demo = frame.assign(collision_free=frame["demo_collision_free"], success=frame["demo_success"],
                        kl=frame["demo_kl"], kl_traj=frame["demo_kl_traj"], activation_inside=np.nan,
                        activation_outside=np.nan, match=frame["demo_match"])
    rows = [dict(policy="pi_d", gamma=float("nan"), **_summary_row(demo)),
            dict(policy="gamma = 0", gamma=0.0, **_summary_row(base)),
            dict(policy="ours", gamma=gamma, **_summary_row(ours, base))]
    cmaes = _cmaes_frame(store)
    if cmaes is not None:  # same seeds and rollouts; its differences are to gamma = 0 as well
        rows.append(dict(policy="CMA-ES", gamma=float("nan"), **_summary_row(cmaes, base)))
    out = pd.DataFrame(rows)
    out["thesis_printed"] = out["policy"].map(THESIS_PRINTED)
    out["thesis_collision_free_%_read"] = out["policy"].map(THESIS_READ)
    return out.round(4)


def _gamma_study(store):
    """(sweep, per-run frame, per-gamma summary, ours' gamma or None) of the gamma sweep."""
    sweep = load_sweep(GAMMA_SWEEP)
    frame = per_run(store, select_sweep(store, sweep))
    if not np.isclose(frame["gamma"], 0.0).any():
        raise MissingRuns(sweep.command)
    summary = gamma_summary(frame)
    return sweep, frame, summary, pick_ours(summary, sweep.report)


@table("table4_1_gamma", load_sweep(GAMMA_SWEEP).command, "The gamma sweep of the obstacle study: rates and final "
       "KLs per gamma (mean, std over repeats), paired differences to gamma = 0 with 95 % t intervals, and the "
       "gamma the rule of conf/experiment/fig4_1_gamma.yaml picks as ours.")
def table4_1_gamma(store):
    _, _, summary, ours = _gamma_study(store)
    summary.insert(1, "ours", np.isclose(summary["gamma"], ours) if ours is not None else False)
    return summary.round(4)


@figure("fig4_1_tradeoff", load_sweep(GAMMA_SWEEP).command, also=("fig4_1_cmaes",),
        caption="The trade-off of the obstacle study: success and "
        "collision-free rate of pi+ against the final KL(pi* || pi_d), in weights (a) and in trajectories (b), one "
        "point per gamma (mean +- std over repeats); the ring marks the gamma the sweep's rule picks as ours, the "
        "star CMA-ES (fig4_1_cmaes, same rollouts).")
def fig4_1_tradeoff(store):
    sweep, frame, summary, ours = _gamma_study(store)
    cmaes = _cmaes_frame(store)
    if cmaes is not None:
        cmaes = cmaes.rename(columns={"kl": "kl_w"})
    fig = Figure(figsize=(13, 5.2), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, kl, xlabel in ((axes[0], "kl_w", "final KL(pi* || pi_d), weights (nats)"),
                           (axes[1], "kl_traj", "final KL(pi* || pi_d), trajectories (nats, per-step mean)")):
        x, xerr = summary[f"{kl}_mean"], summary[f"{kl}_std"]
        for rate, marker, label, face in (("success_%", "o", "success (collision free, tip within tolerance)", None),
                                          ("collision_free_%", "s", "collision free", "none")):
            ax.errorbar(x, summary[f"{rate}_mean"], xerr=xerr, yerr=summary[f"{rate}_std"], fmt=marker,
                        mfc=face, ms=7, capsize=3, label=label, color="C3" if rate == "success_%" else "C0", lw=1)
        for i, (_, row) in enumerate(summary.sort_values("gamma").iterrows()):  # above and below in turn:
            ax.annotate(f"{row['gamma']:g}", (row[f"{kl}_mean"], row["success_%_mean"]),  # neighbours cluster
                        textcoords="offset points", xytext=(6, 6) if i % 2 == 0 else (6, -13), fontsize=8)
        if ours is not None:
            r = summary[np.isclose(summary["gamma"], ours)].iloc[0]
            ax.plot(r[f"{kl}_mean"], r["success_%_mean"], "o", ms=18, mfc="none", mec="k", mew=1.5,
                    label=f"ours: gamma = {ours:g} ({sweep.report.get('ours_rule', 'rule')})")
        if cmaes is not None:
            ax.errorbar(cmaes[kl].mean(), cmaes["success"].mean(), xerr=cmaes[kl].std(), yerr=cmaes["success"].std(),
                        fmt="*", ms=13, color="k", capsize=3, lw=1,
                        label=f"CMA-ES (pycma), success; same rollouts, {len(cmaes)} repeats")
        ax.set_xscale("log")
        plain_log_ticks(ax.xaxis)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("rate of 500 samples of pi+ (%)")
    axes[0].legend(loc="lower right", fontsize=8)
    n = repeats_label(frame.groupby("gamma").size())
    same = bool(np.allclose(summary["success_%_mean"], summary["collision_free_%_mean"]))
    fig.suptitle(f"Obstacle study: the higher gamma, the closer pi* stays to pi_d -- and the fewer samples succeed "
                 f"(labels: gamma; {n} each)"
                 + ("\nsuccess and collision-free rates are equal at every gamma here (the squares hide behind the "
                    "dots): every collision-free sample reaches the hole" if same else ""))
    return fig


@table("table4_1_estimators", load_sweep(ESTIMATORS).command, "How R(w_i) and R(a_i) are estimated "
       "(algorithm.reward_estimator) and whether -E[R] stays in the joint dual (algorithm.expectation_term), at "
       "ours' gamma: rates, final KL(pi* || pi_d), and the step KLs actually taken against epsilon.")
def table4_1_estimators(store):
    sweep = load_sweep(ESTIMATORS)
    frame = per_run(store, select_sweep(store, sweep))
    frame = frame[frame["repeat"] < sweep.repeats]  # the sweep's repeats (fig4_1 adds more of the default)
    rows = []
    for (est, term), grp in frame.groupby(["algorithm.reward_estimator", "algorithm.expectation_term"]):
        row = {"reward_estimator": est, "expectation_term": bool(term)}
        row.update(_summary_row(grp))
        row["epsilon_w"] = float(grp["epsilon_w"].iloc[0])
        row["kl_step_sample_mean"], _ = mean_std(grp["kl_step_sample"])
        row["kl_step_gaussian_mean"], _ = mean_std(grp["kl_step"])
        rows.append(row)
    if not rows:
        raise MissingRuns(sweep.command)
    return pd.DataFrame(rows).round(4)


@figure("hole_reach_demos", load_sweep(FIG).command, "The synthesised demonstrations of the hole-reaching task and "
        "the learned pi_d (mean +- 2 sigma per joint).")
def hole_reach_demos(store):
    from .hole_reach_plots import demo_figure

    runs, _ = _fig4_1_runs(store)
    return demo_figure(task_of(store, runs["run_id"].iloc[0]))
