"""Which way of making the activations identifiable?  The activation ablation (not a thesis figure).

Three studies, each a full factorial over the regularisers of ``lambda(a)`` and the parameterisation
(``conf/experiment/activations_wipe.yaml``, ``activations_obstacle.yaml``, ``activations_broken.yaml``):
``algorithm.gamma_a`` (a KL prior centred on "off"), ``task.activation_cost``, ``task.switch_cost`` and
``task.activation_kind`` (per-basis binarised against the difference of sigmoids).

- ``table_activations_ablation``: per study and setting, success (and collision-free, contact or goal distance)
  of pi+ (500 samples), KL(pi* || pi_d), and the localisation (:mod:`mpadapt.localisation`): activation_inside,
  activation_outside, match (mean, std over repeats), with the paired difference of the success rate to the
  thesis's setting (per-basis, no regulariser) over the same seeds and its 95 % t interval.
- ``fig_activations_ablation``: success against activation_outside and against match, one point per setting.

Both are drawn whenever their runs exist; ``mpadapt report --run-missing`` makes them only when they are named
with ``--only`` (about 4 minutes of CPU on top of the reproduction).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from . import MissingRuns, figure, table
from .localised import localisation_percent
from .stats import mean_std, paired_difference
from .sweeps import load_sweep, select_sweep

#: (experiment file, study label, the column of its main task-specific measure)
STUDIES = (("activations_wipe", "table wiping (4.2)", "contact"),
           ("activations_obstacle", "hole reaching, obstacle (4.1.1)", None),
           ("activations_broken", "hole reaching, broken joint (4.1.2)", "goal_distance"))
COMMAND = f"mpadapt run -m +experiment={STUDIES[0][0]}"
ALSO = tuple(s[0] for s in STUDIES[1:])
#: the factors of the factorial (flattened config keys) and their values at the thesis's setting
FACTORS = {"task.activation_kind": "per_basis", "algorithm.gamma_a": 0.0, "task.activation_cost": 0.0,
           "task.switch_cost": 0.0}


def _factor(runs, key):
    """The runs' values of a factor; a run without the key has its neutral default (``FACTORS``)."""
    if key not in runs.columns:
        return pd.Series(FACTORS[key], index=runs.index)
    return runs[key].where(runs[key].notna(), FACTORS[key])


def setting_label(kind, gamma_a, cost, switch):
    """``"per_basis"``, ``"sigmoid_diff + prior + switch"``, ...: the regularisers that are on."""
    parts = [str(kind)] + [name for name, v in (("prior", gamma_a), ("cost", cost), ("switch", switch)) if v]
    return " + ".join(parts)


def per_run(store, experiment):
    """One row per run of an ablation study: its factors, pi+'s rates, the KLs of pi* (``kl_star``) and of pi+
    (``kl_plus``) to pi_d, and pi+'s localisation (per cent).

    Only the study's own repeats (``repeats`` of its experiment file) are kept, so that every setting has the
    same seeds (the thesis's setting is also the main study's, which has more repeats).
    """
    sweep = load_sweep(experiment)
    runs = select_sweep(store, sweep)
    runs = runs[runs["repeat"] < sweep.repeats]
    if runs.empty:
        raise MissingRuns(sweep.command)
    ids = list(runs["run_id"])
    ev = store.read_table("eval", ids)
    last = store.read_table("metrics", ids).sort_values("iteration").groupby("run_id").tail(1).set_index("run_id")
    factors = {k: _factor(runs, k) for k in FACTORS}
    rows = []
    for i, run in runs.iterrows():
        rid = run["run_id"]
        e = ev[ev["run_id"] == rid].set_index("policy")
        c = e.loc["combined"]
        row = {"run_id": rid, "seed": run["seed"], "repeat": run["repeat"],
               **{k.split(".")[1]: factors[k][i] for k in FACTORS},
               "success": 100 * c["success_rate"], "collision_free": 100 * c["collision_free_rate"],
               "contact": 100 * c["contact_rate"] if "contact_rate" in e.columns else np.nan,
               "goal_distance": c.get("goal_distance_at_mean", np.nan), "kl_star": last.loc[rid, "kl_target"],
               "kl_plus": c["kl_target"]}
        row.update(localisation_percent(store, rid, "combined", e))
        row["setting"] = setting_label(row["activation_kind"], row["gamma_a"], row["activation_cost"],
                                       row["switch_cost"])
        rows.append(row)
    return pd.DataFrame(rows)


_MEASURES = ("success", "collision_free", "contact", "goal_distance", "kl_star", "kl_plus", "activation_inside",
             "activation_outside", "match")


def summary(frame):
    """One row per setting: means and stds of :data:`_MEASURES`, and the success rate's paired difference to the
    thesis's setting (per_basis, no regulariser; same seed and repeat) with its 95 % t interval."""
    base = frame[frame["setting"] == "per_basis"]
    rows = []
    for setting, grp in frame.groupby("setting", sort=False):
        first = grp.iloc[0]
        row = {"setting": setting, "activation_kind": first["activation_kind"], "gamma_a": first["gamma_a"],
               "activation_cost": first["activation_cost"], "switch_cost": first["switch_cost"], "runs": len(grp)}
        for col in _MEASURES:
            row[f"{col}_mean"], row[f"{col}_std"] = mean_std(grp[col])
        pairs = grp.merge(base, on=["seed", "repeat"], suffixes=("", "_base"))
        for col in ("success", "activation_outside", "match"):
            d = paired_difference(pairs[col], pairs[f"{col}_base"])
            row[f"d_{col}"], row[f"d_{col}_lo"], row[f"d_{col}_hi"] = d["mean"], d["lo"], d["hi"]
        rows.append(row)
    out = pd.DataFrame(rows)
    order = out[["activation_kind", "gamma_a", "activation_cost", "switch_cost"]].astype(str).agg(" ".join, axis=1)
    return out.iloc[np.argsort(order.to_numpy(), kind="stable")].reset_index(drop=True)


def _studies(store):
    """[(label, experiment, extra measure, per-run frame)] of the studies whose runs exist; MissingRuns if none."""
    out = []
    for experiment, label, extra in STUDIES:
        try:
            out.append((label, experiment, extra, per_run(store, experiment)))
        except MissingRuns:
            continue
    if not out:
        raise MissingRuns(COMMAND)
    return out


@table("table_activations_ablation", COMMAND, also=ALSO, on_demand=True,
       caption="The activation ablation: per study and setting (a full factorial of algorithm.gamma_a, "
       "task.activation_cost, task.switch_cost and task.activation_kind), pi+'s success and collision-free rates "
       "(%, 500 samples), contact (%, table wiping) or goal distance (m, broken joint), final KL(pi* || pi_d) "
       "(kl_star) and KL(pi+ || pi_d) (kl_plus), "
       "and the localisation (%: activation_inside, activation_outside, match), mean and std over the repeats; "
       "d_* are paired differences to the thesis's setting (per_basis, no regulariser) over the same seeds with "
       "95 % t intervals.")
def table_activations_ablation(store):
    parts = []
    for label, experiment, _, frame in _studies(store):
        s = summary(frame)
        s.insert(0, "study", label)
        s.insert(1, "experiment", experiment)
        parts.append(s)
    return pd.concat(parts, ignore_index=True).round(4)


@figure("fig_activations_ablation", COMMAND, also=ALSO, on_demand=True,
        caption="The activation ablation: pi+'s success rate against the share of basis functions switched on "
        "outside the region that needs adapting (left) and against match, the share of the steps outside it "
        "where pi+'s mean is within the match tolerance of pi_d's (5 mm at the sponge, 0.01 rad per joint of "
        "the planar arm; right); one point per setting (mean +- std over the "
        "repeats), blue per-basis binarised activations, red the difference of sigmoids; labels: the "
        "regularisers that are on (P prior gamma_a, C activation cost, S switch cost; - none). A localised "
        "activation sits at the left (few on outside) and the right (pi+ matches pi_d elsewhere).",
        thesis_figure="")
def fig_activations_ablation(store):
    studies = _studies(store)
    fig = Figure(figsize=(13, 4.2 * len(studies)), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(studies), 2, squeeze=False))
    for row, (label, experiment, _, frame) in zip(axes, studies, strict=True):
        s = summary(frame)
        reps = int(s["runs"].max())
        for ax, col, xlabel in ((row[0], "activation_outside", "basis functions on outside the region (%)"),
                                (row[1], "match", "match: steps outside the region where pi+ = pi_d (%)")):
            for _, r in s.iterrows():
                color = "C3" if r["activation_kind"] == "sigmoid_diff" else "C0"
                ax.errorbar(r[f"{col}_mean"], r["success_mean"], xerr=_within(r[f"{col}_mean"], r[f"{col}_std"]),
                            yerr=_within(r["success_mean"], r["success_std"]), fmt="o", color=color, ms=6, capsize=2,
                            lw=0.8, alpha=0.85)
                tag = "".join(k for k, v in (("P", r["gamma_a"]), ("C", r["activation_cost"]),
                                             ("S", r["switch_cost"])) if v) or "-"
                ax.annotate(tag, (r[f"{col}_mean"], r["success_mean"]), textcoords="offset points", xytext=(4, 4),
                            fontsize=7, color=color)
            ax.set_xlabel(xlabel)
            ax.set_xlim(-5, 105)
            ax.grid(alpha=0.3)
        row[0].set_ylabel(f"{label}\nsuccess of pi+ (%)")
        sweep = load_sweep(experiment)
        n_settings = int(np.prod([len(v) for v in sweep.params.values()]))
        missing = (f"; {len(s)} of {n_settings} settings in the store ({sweep.command} makes the rest)"
                   if len(s) < n_settings else "")
        row[0].set_title(f"{label}: conf/experiment/{experiment}.yaml, {reps} repeats per setting{missing}",
                         fontsize=10, loc="left", wrap=True)  # wrapped at the figure's edge when drawn
        handles = [row[0].errorbar([], [], fmt="o", color=c)[0] for c in ("C0", "C3")]
        row[1].legend(handles, ["per_basis (binarised)", "sigmoid_diff (one window)"], fontsize=8, loc="lower right")
    fig.suptitle("Activation ablation: does pi+ switch to pi* only where the context needs it, and at what cost in "
                 "success?")
    return fig


def _within(mean, std):
    """Error bar (2, 1) of +- ``std`` around a share ``mean`` (%), cut at 0 and 100 (two repeats' std can reach past
    them)."""
    std = 0.0 if not np.isfinite(std) else float(std)
    return np.array([[min(std, max(mean, 0.0))], [min(std, max(100.0 - mean, 0.0))]])
