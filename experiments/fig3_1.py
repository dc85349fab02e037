"""Thesis Figure 3.1 and its table: combining two planar primitives (eq. 2.10) against blending them (A.10-A.11).

The two primitives ("right", stored as the run's ``init`` policy, and "up", its ``demo`` policy) come from
the store (``conf/experiment/fig3_1.yaml``); the combinations are drawn from them with
:func:`mpadapt.combination.combine` and :func:`mpadapt.combination.blend`.

Activations are shares: ``a_x`` is the share of x taken from "right" (the primitive moving in x) and
``a_y`` the share of y taken from "up"; in eq. 2.10's form (activation 1 = "right" = ``pi*``) the per-weight
activation is ``a_x`` on the x weights and ``1 - a_y`` on the y weights.

- ``fig3_1``: a) the primitives and the constant ``a = 0.5``; b) constant activations of several
  magnitudes (the experiment file's ``report.constant_activations``); c-e) activations that vary over
  time (per basis index, at the basis centres; drawn under each panel); f) ProMP blending with
  weight ``a`` on "right" and ``1 - a`` on "up" (``report.blend_activations``).
- ``table3_1``: the final point of each mean path, its distance to the corner ``(reach, reach)``, the
  path's closest approach to the corner and the largest marginal std at the end.
"""

from __future__ import annotations

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from mpadapt.combination import blend, combine

from . import figure, table
from .fig3_3 import ellipse_xy
from .selection import task_of
from .sweeps import load_sweep, select_sweep

NAME = "fig3_1"
COMMAND = load_sweep(NAME).command


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


#: 3.1c-e: (panel title, a_x(c), a_y(c)) as functions of the phase c of each basis centre
TIME_VARYING = (
    ("c) up, then right: a_x rises at t = 0.5", lambda c: _sigmoid(20 * (c - 0.5)), lambda c: np.ones_like(c)),
    ("d) right, then up: a_y rises at t = 0.5", lambda c: np.ones_like(c), lambda c: _sigmoid(20 * (c - 0.5))),
    ("e) up with a detour: a_x on in t = 0.2-0.7", lambda c: _sigmoid(20 * (c - 0.2)) - _sigmoid(20 * (c - 0.7)),
     lambda c: np.ones_like(c)),
)


def primitives(store):
    """(task, right, up): the stored primitives of the fig3_1 run (Gaussians over joint-major weights)."""
    runs = select_sweep(store, load_sweep(NAME))
    rid = runs.sort_values("repeat")["run_id"].iloc[0]
    pol = store.policies(rid)
    return task_of(store, rid), pol["init"], pol["demo"]


def combined(task, right, up, a_x, a_y):
    """eq. 2.10 with shares ``a_x`` (x from "right") and ``a_y`` (y from "up"), each scalar or (n_basis,)."""
    n = task.basis.n_basis
    act = np.concatenate([np.broadcast_to(a_x, n), 1.0 - np.broadcast_to(a_y, n)])
    return combine(right, up, act)


def step_gaussians(phi, policy):
    """Per-step 2-D Gaussians of the path: mean (n_steps, 2), cov (n_steps, 2, 2)."""
    n_basis = phi.shape[1]
    mean = phi @ policy.mean.reshape(2, n_basis).T
    cov = np.einsum("ts,isjr,tr->tij", phi, policy.cov.reshape(2, n_basis, 2, n_basis), phi)
    return mean, cov


def blended(phi, right, up, a):
    """ProMP blending (A.10-A.11) of the two paths with weight ``a`` on "right", ``1 - a`` on "up"."""
    (m1, c1), (m2, c2) = step_gaussians(phi, right), step_gaussians(phi, up)
    n_steps = phi.shape[0]
    act = np.stack([np.full(n_steps, a), np.full(n_steps, 1.0 - a)])
    return blend(np.stack([m1, m2]), np.stack([c1, c2]), act)


def paths(store):
    """(task, list of dict): every drawn path: name, method, activation, mean (n_steps, 2), cov (n_steps, 2, 2)."""
    task, right, up = primitives(store)
    phi, centers = task.basis.phi, task.basis.centers
    report = load_sweep(NAME).report
    out = []

    def add(name, method, activation, mean, cov):
        out.append({"name": name, "method": method, "activation": activation, "mean": mean, "cov": cov})

    add("right", "primitive", "", *step_gaussians(phi, right))
    add("up", "primitive", "", *step_gaussians(phi, up))
    for a in report.get("constant_activations", [0.5]):
        add(f"combine a={a:g}", "combine", f"constant a_x = a_y = {a:g}",
            *step_gaussians(phi, combined(task, right, up, a, a)))
    for title, fx, fy in TIME_VARYING:
        add(title.split(")")[0] + ")", "combine", title.split(": ", 1)[1],
            *step_gaussians(phi, combined(task, right, up, fx(centers), fy(centers))))
    for a in report.get("blend_activations", [0.5]):
        add(f"blend a={a:g}", "blend", f"constant {a:g} on right, {1 - a:g} on up", *blended(phi, right, up, a))
    return task, out


def _draw(ax, path, color, label, ellipses=True):
    mean, cov = path["mean"], path["cov"]
    ax.plot(mean[:, 0], mean[:, 1], color=color, lw=2, label=label)
    if ellipses:
        for t in np.linspace(0, len(mean) - 1, 6).astype(int)[1:]:
            e = ellipse_xy(mean[t], cov[t], mass=0.95)
            ax.plot(e[:, 0], e[:, 1], color=color, lw=0.8, alpha=0.7)
    ax.plot(*mean[-1], "o", color=color, ms=5)


def _frame(ax, task, title):
    ax.plot(*task.corner, "k*", ms=14, label="upper right corner")
    ax.plot(0, 0, "ks", ms=6)
    ax.set_xlim(-0.25, 1.35)
    ax.set_ylim(-0.25, 1.35)
    ax.set_aspect("equal")
    ax.set_xlabel("x (reach units)")
    ax.set_ylabel("y (reach units)")
    ax.set_title(title, fontsize=9)


@figure("fig3_1", COMMAND, "Thesis Figure 3.1: linear combination (eq. 2.10) of two planar primitives that move "
        "up and right; mean paths with 95 % ellipses of the 2-D marginals at five times, final points as dots. "
        "a-b) constant activations: a diagonal path that reaches further into the upper right as a grows (only "
        "a = 1 reaches the corner, a = 0.5 is the average); c-e) activations varying over time (shown below); "
        "f) ProMP blending (A.10-A.11), which follows the smaller variance and misses the corner.")
def fig3_1(store):
    task, drawn = paths(store)
    by = {p["name"]: p for p in drawn}
    fig = Figure(figsize=(13, 10.5), layout="constrained")
    grid = fig.add_gridspec(3, 3, height_ratios=[3, 3, 1.2])
    # a) primitives and the average
    ax = fig.add_subplot(grid[0, 0])
    _draw(ax, by["right"], "tab:blue", "right (pi*)")
    _draw(ax, by["up"], "tab:green", "up (pi_d)")
    _draw(ax, by["combine a=0.5"], "tab:red", "combination a = 0.5")
    _frame(ax, task, "a) the two primitives and a = 0.5")
    ax.legend(fontsize=8, loc="center right")
    # b) constant magnitudes
    ax = fig.add_subplot(grid[0, 1])
    consts = [p for p in drawn if p["name"].startswith("combine a=")]
    colors = matplotlib.colormaps["plasma"](np.linspace(0.1, 0.85, len(consts)))
    for p, color in zip(consts, colors, strict=True):
        _draw(ax, p, color, p["name"].replace("combine ", "a = ").replace("a=", ""))
    _frame(ax, task, "b) constant activations a_x = a_y = a")
    ax.legend(fontsize=8, loc="upper left")
    # f) blending
    ax = fig.add_subplot(grid[0, 2])
    blends = [p for p in drawn if p["method"] == "blend"]
    colors = matplotlib.colormaps["viridis"](np.linspace(0.1, 0.8, len(blends)))
    for p, color in zip(blends, colors, strict=True):
        _draw(ax, p, color, p["name"].replace("blend a=", "blend, a = "))
    _draw(ax, by["combine a=0.5"], "tab:red", "combination a = 0.5", ellipses=False)
    _frame(ax, task, "f) ProMP blending (A.10-A.11), weight a on right")
    ax.legend(fontsize=8, loc="upper left")
    # c-e) time-varying activations
    centers = task.basis.centers
    fine = np.linspace(0, 1, 101)
    for j, (title, fx, fy) in enumerate(TIME_VARYING):
        ax = fig.add_subplot(grid[1, j])
        _draw(ax, by["right"], "tab:blue", "right", ellipses=False)
        _draw(ax, by["up"], "tab:green", "up", ellipses=False)
        _draw(ax, by[title.split(")")[0] + ")"], "tab:red", "combination")
        _frame(ax, task, title)
        ax.legend(fontsize=8, loc="center right")
        act = fig.add_subplot(grid[2, j])
        act.plot(fine, fx(fine), color="tab:blue", label="a_x (x from right)")
        act.plot(fine, fy(fine), color="tab:green", ls="--", label="a_y (y from up)")
        act.plot(centers, fx(centers), "o", color="tab:blue", ms=4)
        act.plot(centers, fy(centers), "s", color="tab:green", ms=4, mfc="none")
        act.set_xlim(-0.1, 1.1)
        act.set_ylim(-0.1, 1.15)
        act.set_xlabel("phase t (markers: basis centres)")
        act.set_ylabel("activation")
        act.set_title(f"{title.split(')')[0]}) the activations over time", fontsize=8)
        act.legend(fontsize=7, loc="center right")
    fig.suptitle("Figure 3.1: combination of a primitive moving up and one moving right (star: the upper right "
                 "corner)")
    return fig


@table("table3_1", COMMAND, "Thesis Figure 3.1 in numbers: final point of each mean path, its distance to the "
       "upper right corner (reach, reach), the path's closest approach to the corner and the largest marginal "
       "std at the end, for the primitives, combinations (eq. 2.10) and blends (A.10-A.11).")
def table3_1(store):
    task, drawn = paths(store)
    rows = []
    for p in drawn:
        mean, cov = p["mean"], p["cov"]
        d = np.linalg.norm(mean - task.corner, axis=1)
        rows.append({"name": p["name"], "method": p["method"], "activation": p["activation"],
                     "end_x": float(mean[-1, 0]), "end_y": float(mean[-1, 1]),
                     "corner_distance_end": float(d[-1]), "corner_distance_min": float(d.min()),
                     "end_std_max": float(np.sqrt(np.max(np.diag(cov[-1]))))})
    return pd.DataFrame(rows)

