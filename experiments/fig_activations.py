"""The learned activations lambda(a) of the hole-reaching studies (not a thesis figure; thesis 4.1 describes them).

- ``fig4_1_activations``: obstacle study (sweep fig4_1), gamma = 0 and ours.
- ``fig4_2_activations``: broken joint (sweep fig4_2), ours (the Adapter at the rule's gamma).

Per basis index (one activation shared by all five joints, thesis 4.1: "all dimensions have the same
activation"): a) the mean of the learned lambda(a) of every repeat (thin lines) and their mean +- std across
repeats (band); b) the value pi+ actually uses, ``task.activation.per_basis(mean of lambda(a))`` --
clipped to [0, 1], binarised in the obstacle study (thesis: "only allowed to be either one or zero") and
with the pinned ends at 0 (pi_d) -- as every repeat's steps and the share of repeats at 1.  Everything is read
from policies.parquet (the ``activation`` Gaussian) and the run's manifest (the task's activation settings).
"""

from __future__ import annotations

import copy

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from . import MissingRuns, figure
from .selection import task_of
from .sweeps import load_sweep


def activations(store, run_ids):
    """Learned activation means and the per-basis values pi+ uses, one row per run.

    Returns
    -------
    raw, used : arrays, shape (n_runs, n_basis)
        ``raw``: lambda(a)'s mean per basis function before clipping, binarising and pinning (for
        ``sigmoid_diff`` the window evaluated at the centres); ``used``: what pi+ uses.
    centers : array, shape (n_basis,)
        The basis centres (phase).
    task : Task
        The runs' task (rebuilt from the first run's manifest).
    """
    raw, used = [], []
    task = task_of(store, run_ids[0])
    if task.activation is None or task.activation.kind not in ("per_basis", "sigmoid_diff"):
        raise MissingRuns(f"runs {run_ids[0]} have no per-basis or sigmoid_diff activations")
    plain = copy.copy(task.activation)  # the same map without binarising and pinning: lambda's own values
    plain.binarize, plain.clip, plain.pin_ends, plain.pinned_ends = False, False, False, ()
    for rid in run_ids:
        pol = store.policies(rid).get("activation")
        if pol is None:
            raise MissingRuns(f"run {rid} stored no activation policy")
        raw.append(plain.per_basis(pol.mean[None, :])[0])
        used.append(task.activation.per_basis(pol.mean[None, :])[0])
    return np.array(raw), np.array(used), np.asarray(task.basis.centers), task


def _draw(fig, groups, title):
    """groups: list of (label, colour, run_ids, store)."""
    axes = fig.subplots(1, 2, width_ratios=(1.25, 1.0))
    settings, rows, names, bounds = "", [], [], []
    for label, color, ids, store in groups:
        raw, used, centers, task = activations(store, ids)
        n = len(ids)
        for row in raw:
            axes[0].plot(centers, row, color=color, lw=0.7, alpha=0.45)
        m = raw.mean(0)
        s = raw.std(0, ddof=1) if n > 1 else np.zeros_like(m)
        axes[0].fill_between(centers, m - s, m + s, color=color, alpha=0.2, lw=0)
        axes[0].plot(centers, m, color=color, lw=2.2, marker="o", ms=4, label=f"{label}: mean +- std of {n} repeats")
        bounds.append((len(rows), len(rows) + n, label))
        rows.extend(used)
        names.extend(f"{label.split(':')[0]}, repeat {k}" for k in range(n))
        act = task.activation
        settings = (f"clipped to [0, 1]; binarised at 0.5: {'yes' if act.binarize else 'no'}; ends pinned to pi_d: "
                    f"{' and '.join(act.pinned_ends) or 'none'}")
    axes[0].axhline(0.5, color="0.4", ls="--", lw=1)
    kind = act.kind if groups else "per_basis"
    axes[0].set_title("a) learned mean of lambda(a) per basis function (thin: each repeat)" if kind == "per_basis"
                      else f"a) the learned {kind} window at lambda(a)'s mean, per basis centre (thin: each repeat)",
                      fontsize=10)
    axes[0].set_ylabel("activation parameter a (1 = adapted pi*, 0 = pi_d)")
    axes[0].set_xlabel("phase of the basis function's centre (0 = start, 1 = end)")
    axes[0].grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(Line2D([], [], color="0.4", ls="--"))
    labels.append("0.5: the binarisation threshold")
    axes[0].legend(handles, labels, fontsize=8, loc="best")
    image = axes[1].imshow(np.array(rows), aspect="auto", cmap="Greys", vmin=0.0, vmax=1.0, interpolation="nearest")
    for lo, hi, label in bounds:
        if lo:
            axes[1].axhline(lo - 0.5, color="C3", lw=2)
        axes[1].text(len(centers) - 0.4, 0.5 * (lo + hi) - 0.5, label, rotation=-90, va="center", ha="left",
                     fontsize=8)
    axes[1].set_xticks(range(len(centers)), [f"{c:.2f}" for c in centers], rotation=90, fontsize=8)
    axes[1].set_yticks(range(len(rows)), names, fontsize=7 if len(rows) > 12 else 8)
    axes[1].set_xlabel("phase of the basis function's centre")
    axes[1].set_title(f"b) activation pi+ uses, every repeat (black = pi*, white = pi_d)\n{settings}", fontsize=10)
    fig.colorbar(image, ax=axes[1], label="activation used in pi+", shrink=0.8, pad=0.08)
    fig.suptitle(title)
    return fig


@figure("fig4_1_activations", load_sweep("fig4_1").command, "The learned activations of the obstacle study (4.1.1): "
        "lambda(a)'s mean per basis function for every repeat (mean +- std across repeats) for gamma = 0 and "
        "ours, and the binarised values (ends pinned to pi_d) that pi+ uses.", thesis_figure="")
def fig4_1_activations(store):
    from .fig4_1 import _fig4_1_runs

    runs, gamma = _fig4_1_runs(store)
    runs = runs.sort_values(["seed", "repeat"])
    groups = [("gamma = 0", "C0", list(runs[np.isclose(runs["gamma"], 0.0)]["run_id"]), store),
              (f"ours, gamma = {gamma:g}", "C3", list(runs[np.isclose(runs["gamma"], gamma)]["run_id"]), store)]
    fig = Figure(figsize=(14, 6), layout="constrained")
    return _draw(fig, groups, "Obstacle study: where pi+ switches from pi_d (0) to the adapted pi* (1)")


@figure("fig4_2_activations", load_sweep("fig4_2").command, "The learned activations of the broken-joint study "
        "(4.1.2): lambda(a)'s mean per basis function for every repeat of ours (the rule's gamma), mean +- std "
        "across repeats, and the values (clipped, start pinned to pi_d) that pi+ uses.", thesis_figure="")
def fig4_2_activations(store):
    from .fig4_2 import _pair

    gamma, ours_ids, _ = _pair(store)
    fig = Figure(figsize=(13, 5), layout="constrained")
    return _draw(fig, [(f"ours, gamma = {gamma:g}", "C3", ours_ids, store)],
                 "Broken joint: where pi+ follows the adapted pi* (1) instead of pi_d (0)")
