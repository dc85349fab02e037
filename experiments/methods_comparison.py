"""Every method on every thesis task (``+experiment=methods``): ``table_methods``, ``fig_methods``, and a paragraph per
task for the report's index saying which method wins what.

The sweep (``conf/experiment/methods.yaml``) crosses three scenes (``conf/comparison/scene/``: the obstacle of 4.1.1,
the broken joint of 4.1.2, table wiping of 4.2) with five methods (``conf/comparison/method/``): ProMP conditioning,
Constrained ProMPs, REPS at gamma = 0, CMA-ES and ours.  Every method is scored on the policy it executes, by the
same sampling (``eval.parquet``, the ``combined`` row: pi+ for ours, the adapted Gaussian for the others).

Conditioning's via-points and Constrained ProMPs' constraints are chosen by hand per task (the tasks'
``conditioning_spec`` and ``chance_constraints``): that makes them oracles of their own kind, told where the
obstacle is and what to avoid, where the sampling methods only see a reward.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from . import MissingRuns, figure, table
from .plot_style import plain_log_ticks
from .stats import counted, mean_std, paired_difference
from .stored_trajectories import stored_basis
from .sweeps import load_sweep, select_sweep

NAME = "methods"
COMMAND = load_sweep(NAME).command
SCENES = ("obstacle", "broken_joint", "table_wipe")
METHODS = ("conditioning", "cpromp", "reps", "cmaes", "ours")
LABELS = {"conditioning": "ProMP conditioning", "cpromp": "Constrained ProMPs", "reps": "REPS at gamma = 0",
          "cmaes": "CMA-ES", "ours": "ours"}
SCENE_LABELS = {"obstacle": "hole reaching past the obstacle (4.1.1)", "broken_joint": "the broken joint (4.1.2)",
                "table_wipe": "table wiping (4.2)"}
MARKERS = {"conditioning": "D", "cpromp": "s", "reps": "v", "cmaes": "*", "ours": "o"}
COLORS = {"conditioning": "C2", "cpromp": "C4", "reps": "C0", "cmaes": "k", "ours": "C3"}

#: per-run quantities compared with ours: (column, label, better)
QUANTITIES = (("success", "success_%", "high"), ("collision_free", "collision_free_%", "high"),
              ("kl_w", "kl_w", "low"), ("kl_traj", "kl_traj", "low"))


def case_runs(store):
    """One row per run of the sweep: its scene and method (from the sweep's cases), config and run id.

    Raises
    ------
    MissingRuns
        If the store holds no run of any case (runs of a case's config with a repeat beyond the case's repeats
        are not its runs).
    """
    sweep = load_sweep(NAME)
    frames = []
    for case in sweep.cases:
        try:
            runs = select_sweep(store, case)
        except MissingRuns:
            continue
        runs = runs[runs["repeat"] < case.repeats]  # the case's repeats (a thesis sweep may have made more)
        if runs.empty:  # only repeats beyond the case's: none of its runs
            continue
        frames.append(runs.assign(scene=case.report["scene"], method=case.report["method"]))
    if not frames:
        raise MissingRuns(COMMAND)
    return pd.concat(frames, ignore_index=True)


def _deviations(store, run_id):
    """Largest joint deviation [rad] of the evaluated policy's mean from pi_d's mean at the first and last step."""
    phi = stored_basis(store, run_id)
    pols = store.policies(run_id)
    demo, own = pols["demo"], pols["combined"]
    n_dofs = demo.dim // phi.shape[1]
    ends = phi[[0, -1]]  # (2, n_basis)
    dq = ends @ (own.mean - demo.mean).reshape(n_dofs, phi.shape[1]).T  # (2, n_dofs)
    return float(np.abs(dq[0]).max()), float(np.abs(dq[1]).max())


def per_run(store, runs):
    """One row per run: scene, method, seed, repeat, rates of the executed policy (500 samples), its KLs and those of
    the optimised pi*, start and end deviation from pi_d's mean, rollouts and wall time."""
    ids = list(runs["run_id"])
    ev = store.read_table("eval", ids)
    comb = ev[ev["policy"] == "combined"].set_index("run_id")
    opt = ev[ev["policy"] == "optimized"].set_index("run_id")
    out = runs[["run_id", "scene", "method", "seed", "repeat", "wall_s"]].copy().set_index("run_id")
    out["success"] = 100 * comb["success_rate"]
    out["collision_free"] = 100 * comb["collision_free_rate"]
    out["kl_w"], out["kl_traj"] = comb["kl_target"], comb["kl_traj"]
    out["kl_w_opt"], out["kl_traj_opt"] = opt["kl_target"], opt["kl_traj"]
    cols = runs.set_index("run_id")
    samples = cols["n_samples"] if "n_samples" in cols else pd.Series(np.nan, index=cols.index)
    iters = cols["n_iterations"] if "n_iterations" in cols else pd.Series(np.nan, index=cols.index)
    out["rollouts"] = (samples.astype(float) * iters.astype(float)).fillna(0.0)  # rollout-free runs hold neither
    dev = [_deviations_kept(store, rid) for rid in out.index]
    out["start_dev"], out["end_dev"] = [d[0] for d in dev], [d[1] for d in dev]
    return out.reset_index()


#: (store root, run id, manifest stamp) -> deviations: table_methods and fig_methods read the same 96 runs' policies
_DEVIATIONS: dict = {}


def _deviations_kept(store, run_id):
    """:func:`_deviations`, computed once per run and version of its manifest (a remade run has a new one)."""
    from mpadapt.configs import file_stamp

    key = (str(store.root), run_id, file_stamp(store.runs / run_id / "manifest.json"))
    if key not in _DEVIATIONS:
        _DEVIATIONS[key] = _deviations(store, run_id)
    return _DEVIATIONS[key]


def _compare(frame, base):
    """Differences ``method - ours`` per quantity with 95 % t intervals: paired by seed and repeat for a method
    with repeats; a method without randomness (one run) against each of ours' repeats."""
    row = {}
    one = len(frame) == 1
    for col, label, _ in QUANTITIES:
        if one:
            treated, control = np.repeat(frame[col].to_numpy(float), len(base)), base[col].to_numpy(float)
        else:
            pairs = frame.merge(base, on=["seed", "repeat"], suffixes=("", "_ours"))
            treated, control = pairs[col].to_numpy(float), pairs[f"{col}_ours"].to_numpy(float)
        d = paired_difference(treated, control)
        row[f"d_{label}"], row[f"d_{label}_lo"], row[f"d_{label}_hi"] = d["mean"], d["lo"], d["hi"]
    return row


def summary(frame):
    """One row per scene and method: means (and stds) over its runs and the differences against ours."""
    rows = []
    for scene in SCENES:
        here = frame[frame["scene"] == scene]
        base = here[here["method"] == "ours"]
        for method in METHODS:
            grp = here[here["method"] == method]
            if grp.empty:
                continue
            row = {"scene": scene, "method": LABELS[method], "runs": len(grp)}
            for col, label, _ in QUANTITIES:
                row[f"{label}_mean"], row[f"{label}_std"] = mean_std(grp[col])
            for col in ("kl_w_opt", "kl_traj_opt", "start_dev", "end_dev", "rollouts", "wall_s"):
                row[col] = mean_std(grp[col])[0]
            if method != "ours" and not base.empty:
                row.update(_compare(grp, base))
            rows.append(row)
    return pd.DataFrame(rows)


def _summary(tab):
    return paragraphs(tab)


@table("table_methods", COMMAND, summary=_summary, caption=(
    "Every method on every thesis task (conf/experiment/methods.yaml): per scene and method, the success and "
    "collision-free rates of 500 samples of the executed policy (pi+ for ours, the adapted Gaussian otherwise; mean "
    "and std over the runs), its KL to pi_d in weights (kl_w) and trajectories (kl_traj, nats per step), the KLs "
    "of the optimised pi* (kl_w_opt, kl_traj_opt: ours' pi* before the combination), the largest joint deviation "
    "[rad] of its mean from pi_d's at the start and the end, rollouts and wall time per run; d_*: the difference to "
    "ours with a 95 % t interval, paired by seed (a method without randomness, one run, against each of ours' "
    "repeats).  Conditioning's via-points and Constrained ProMPs' constraints are hand-chosen per task (oracles of "
    "their own kind); the sampling methods see only the reward."))
def table_methods(store):
    return summary(per_run(store, case_runs(store))).round(4)


@figure("fig_methods", COMMAND, caption=(
    "Success against the distance to the demonstrations: per task, every run of every method (small markers), "
    "its mean (large, outlined), success rate of 500 samples of the executed policy against its kl_traj "
    "(KL to pi_d of the per-step joint marginals, nats per step, log scale)."))
def fig_methods(store):
    frame = per_run(store, case_runs(store))
    fig = Figure(figsize=(15, 5.6), layout="constrained")
    axes = fig.subplots(1, len(SCENES), sharey=True)
    handles = {}
    for ax, scene in zip(axes, SCENES, strict=True):
        here = frame[frame["scene"] == scene]
        for method in METHODS:
            grp = here[here["method"] == method]
            if grp.empty:
                continue
            x = np.maximum(grp["kl_traj"].to_numpy(float), 1e-3)
            ax.scatter(x, grp["success"], marker=MARKERS[method], color=COLORS[method], s=22, alpha=0.55)
            handles[method] = ax.scatter([x.mean()], [grp["success"].mean()], marker=MARKERS[method],
                                         color=COLORS[method], s=140, edgecolors="k", linewidths=1.2)
            ax.annotate(counted(len(grp), "run"), (x.mean(), grp["success"].mean()), textcoords="offset points",
                        xytext=(9, -3), fontsize=7.5)
        ax.set_xscale("log")
        ax.margins(x=0.12)
        plain_log_ticks(ax.xaxis)
        ax.set_ylim(-4, 104)
        ax.set_title(SCENE_LABELS[scene], fontsize=10)
        ax.set_xlabel("kl_traj of the executed policy to pi_d (nats per step)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate of 500 samples (%)")
    fig.legend([handles[m] for m in METHODS if m in handles], [LABELS[m] for m in METHODS if m in handles],
               loc="outside lower center", ncols=5, fontsize=8.5)
    fig.suptitle("Which method wins where: success against the distance to the demonstrations (large markers: the "
                 "mean over the runs, small: each run)\nconditioning and Constrained ProMPs are told hand-chosen "
                 "via-points and constraints; REPS, CMA-ES and ours see only the reward", fontsize=11)
    return fig


def _fmt(value, unit=""):
    return f"{value:.3g}{unit}"


def _pareto(here):
    """Methods that no other method beats in both success (higher) and kl_traj (lower)."""
    pts = here[["method", "success_%_mean", "kl_traj_mean"]].to_numpy()
    keep = []
    for m, s, k in pts:
        if not any((s2 >= s and k2 <= k) and (s2 > s or k2 < k) for _, s2, k2 in pts):
            keep.append(str(m))
    return keep


def paragraphs(tab):
    """One paragraph per scene from ``table_methods``: who succeeds most, who stays closest to pi_d, which methods
    no other beats in both, and where the differences to ours are significant (the 95 % interval excludes 0).

    Parameters
    ----------
    tab : pandas.DataFrame
        The table (as written to CSV).

    Returns
    -------
    list of (str, str)
        (scene label, paragraph).
    """
    out = []
    units = {"success_%": " points", "kl_traj": " nats per step"}
    for scene in SCENES:
        here = tab[tab["scene"] == scene]
        if here.empty:
            continue
        best = here.loc[here["success_%_mean"].idxmax()]
        near = here.loc[here["kl_traj_mean"].idxmin()]
        parts = [f"Highest success: {best['method']} ({_fmt(best['success_%_mean'], ' %')}); "
                 f"closest to the demonstrations (kl_traj): {near['method']} ({_fmt(near['kl_traj_mean'])} nats per "
                 f"step, success {_fmt(near['success_%_mean'], ' %')}). Not beaten in both by another method: "
                 f"{', '.join(_pareto(here))}."]
        ours = here[here["method"] == "ours"]
        if not ours.empty:
            o = ours.iloc[0]
            parts.append(f"Ours: success {_fmt(o['success_%_mean'], ' %')}, kl_traj {_fmt(o['kl_traj_mean'])}, "
                         f"{o['rollouts']:.0f} rollouts, {o['wall_s']:.2g} s per run.")
            for _, r in here[here["method"] != "ours"].iterrows():
                said = []
                for label, word_hi, word_lo in (("success_%", "more", "less"), ("kl_traj", "further from",
                                                                                  "closer to")):
                    lo, hi = r.get(f"d_{label}_lo"), r.get(f"d_{label}_hi")
                    if lo is None or hi is None or not (np.isfinite(lo) and np.isfinite(hi)):
                        continue
                    if lo > 0 or hi < 0:
                        word = word_hi if lo > 0 else word_lo
                        what = "successful" if label == "success_%" else "pi_d"
                        said.append(f"{word} {what} than ours ({r[f'd_{label}']:+.3g} [{lo:.3g}, {hi:.3g}]"
                                    f"{units[label]})")
                cost = (f"{r['rollouts']:.0f} rollouts" if r["rollouts"] > 0 else "no rollouts") + \
                    f", {r['wall_s']:.2g} s"
                if said:
                    parts.append(f"{r['method']} ({cost}): " + ", ".join(said) + ".")
                else:
                    parts.append(f"{r['method']} ({cost}): not distinguishable from ours in success or kl_traj.")
        out.append((SCENE_LABELS[scene], " ".join(parts)))
    return out
