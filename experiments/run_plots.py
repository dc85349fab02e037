"""Curves of any runs against iteration: reward, KL(pi || pi_d), kl_traj, success and collision rates.

What ``mpadapt plot`` draws for the runs a filter selects (:func:`mpadapt.filters.select_runs`): one panel per
metrics column, one line per group of runs (the runs that share the values of the ``group`` keys; by default
the keys whose values differ between the selected runs, other than seed and repeat), the mean over the
group's runs at each iteration and a band of one standard deviation around it.  Reads only the store.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

__all__ = ["DEFAULT_Y", "LABELS", "PlotError", "curves", "draw_curves", "group_keys"]

#: the metrics columns drawn by default, in this order
DEFAULT_Y = ("reward_mean", "kl_target", "kl_traj", "success_rate", "collision_rate")
#: axis labels of the usual columns
LABELS = {"reward_mean": "reward (mean of the samples)", "kl_target": "KL(pi || pi_d), weights",
          "kl_traj": "kl_traj (nats per step)", "success_rate": "success rate", "collision_rate": "collision rate",
          "kl_combined": "KL(pi+ || pi_d), weights", "reward_max": "reward (best sample)"}
#: config columns that never make a group: they tell repeats apart, or say nothing of the setting
_NOT_GROUPS = {"run_id", "status", "wall_s", "seed", "repeat", "repeats", "experiment", "iterations", "final_reward",
               "final_kl", "free_rate", "success_rate", "results_dir", "n_jobs", "verbose", "dask_address"}


class PlotError(ValueError):
    """A column or group key that the selected runs do not have (one line, with the nearest known one)."""


def _varying(runs):
    """The config columns whose values differ between ``runs`` (lists compared as text)."""
    patterns = {}
    for col in runs.columns:
        if col in _NOT_GROUPS or col.startswith("report."):
            continue
        values = runs[col].map(repr)
        if values.nunique() > 1:  # a key whose values follow another's (epsilon_w with epsilon): the shorter
            patterns.setdefault(tuple(pd.factorize(values)[0]), []).append(col)
    keep = {min(cols, key=len) for cols in patterns.values()}
    return [c for c in runs.columns if c in keep]


def group_keys(runs, group=None):
    """list of str: the keys that form the groups (``group``, checked; default the keys that vary).

    Raises
    ------
    PlotError
        For a key the runs do not have, with the nearest one.
    """
    from mpadapt.filters import SHORT, suggest_key

    if group is None:
        return _varying(runs)
    keys = []
    for key in group:
        col = SHORT.get(key, key)
        if col not in runs.columns:
            known = sorted(c for c in runs.columns if c not in _NOT_GROUPS) + sorted(SHORT)
            raise PlotError(f"--group {key}: the selected runs have no key {key!r}{suggest_key(key, known)}; "
                            f"known: {', '.join(sorted(set(known)))}")
        keys.append(col)
    return keys


def _label(keys, values):
    from mpadapt.filters import SHORT

    short = {v: k for k, v in SHORT.items()}
    parts = []
    for key, value in zip(keys, values, strict=True):
        shown = f"{value:g}" if isinstance(value, float) else str(value)
        parts.append(f"{short.get(key, key)}={shown}")
    return " ".join(parts) or "all runs"


def curves(store, runs, group=None, y=None):
    """The numbers behind the figure: per group and column, the mean and standard deviation per iteration.

    Parameters
    ----------
    store : mpadapt.store.Store
    runs : pandas.DataFrame
        Selected runs (:func:`mpadapt.filters.select_runs`), non-empty.
    group : list of str, optional
        Keys that form the groups (default: those whose values differ between the runs).
    y : list of str, optional
        Metrics columns (default :data:`DEFAULT_Y`, less those without a value in these runs).

    Returns
    -------
    keys : list of str
    columns : list of str
    table : pandas.DataFrame
        One row per (group label, column, iteration): ``group``, ``column``, ``iteration``, ``mean``, ``std``
        (NaN for a group of one run) and ``n`` (runs with a value there).

    Raises
    ------
    PlotError
        For an unknown column or group key, or a chosen column without any value in the selected runs.
    """
    keys = group_keys(runs, group)
    metrics = store.read_table("metrics", list(runs["run_id"]))
    if y is None:
        columns = [c for c in DEFAULT_Y if c in metrics.columns and metrics[c].notna().any()]
    else:
        columns = list(y)
        numeric = sorted(c for c in metrics.columns if c not in ("run_id", "iteration")
                         and pd.api.types.is_numeric_dtype(metrics[c]))
        for col in columns:
            if col not in metrics.columns or col not in numeric:
                from mpadapt.filters import suggest_key

                raise PlotError(f"--y {col}: the runs' metrics have no numeric column {col!r}"
                                f"{suggest_key(col, numeric)}; known: {', '.join(numeric)}")
            if not metrics[col].notna().any():
                raise PlotError(f"--y {col}: no selected run has a value of {col} (its task does not define it)")
    config = runs.set_index("run_id")[keys] if keys else pd.DataFrame(index=runs["run_id"])
    labels = {rid: _label(keys, tuple(row)) for rid, row in config.iterrows()}
    frame = metrics.assign(group=metrics["run_id"].map(labels))
    order = list(dict.fromkeys(labels[rid] for rid in _sorted_ids(runs, keys)))
    rows = []
    for label in order:
        sub = frame[frame["group"] == label]
        for col in columns:
            stats = sub.groupby("iteration")[col].agg(["mean", "std", "count"]).reset_index()
            for it, mean, std, n in stats.itertuples(index=False):
                rows.append({"group": label, "column": col, "iteration": int(it), "mean": float(mean),
                             "std": float(std) if n > 1 else float("nan"), "n": int(n)})
    return keys, columns, pd.DataFrame(rows, columns=["group", "column", "iteration", "mean", "std", "n"])


def _sorted_ids(runs, keys):
    if not keys:
        return list(runs["run_id"])
    shown = runs.assign(**{k: runs[k].map(lambda v: (0, v) if isinstance(v, (int, float)) else (1, str(v)))
                           for k in keys})
    return list(shown.sort_values(keys)["run_id"])


def draw_curves(store, runs, group=None, y=None, title=""):
    """Figure: one panel per column, one line (mean) and band (+- one standard deviation) per group.

    See :func:`curves` for the parameters; ``title`` goes above the panels (with the run count).
    """
    keys, columns, table = curves(store, runs, group, y)
    n = len(columns)
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    fig = Figure(figsize=(4.6 * ncols, 3.4 * nrows + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    groups = list(dict.fromkeys(table["group"]))
    sizes = runs.groupby([runs[k].map(repr) for k in keys]).size() if keys else pd.Series([len(runs)])
    for ax, col in zip(axes, columns, strict=False):
        for i, label in enumerate(groups):
            part = table[(table["group"] == label) & (table["column"] == col)]
            color = f"C{i % 10}"
            runs_in = int(part["n"].max()) if len(part) else 0
            ax.plot(part["iteration"], part["mean"], color=color, lw=1.6,
                    label=f"{label} ({runs_in} run{'s' if runs_in != 1 else ''})")
            if part["std"].notna().any():
                ax.fill_between(part["iteration"], part["mean"] - part["std"], part["mean"] + part["std"],
                                color=color, alpha=0.2, lw=0)
        ax.set_xlabel("iteration")
        ax.set_ylabel(LABELS.get(col, col))
        ax.grid(alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(groups), 4), fontsize=9, frameon=False)
    many = "s" if int(sizes.max()) != 1 else ""
    fig.suptitle((title + ": " if title else "") + f"{len(runs)} runs, mean and +- 1 std over the repeat{many} "
                 f"of each {'setting' if keys else 'selection'}", fontsize=11)
    fig.mpadapt_curves = table  # the numbers drawn (for tests and callers)
    return fig
