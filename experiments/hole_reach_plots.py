"""Drawing helpers for the hole-reaching task (thesis 4.1, Figures 4.1-4.3).

Pure functions on :class:`matplotlib.axes.Axes` and
:class:`matplotlib.figure.Figure` objects; no pyplot state, so they work
headless with any backend (``fig.savefig(...)`` renders through Agg).
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

from mpadapt.tasks.planar import forward_kinematics

__all__ = ["draw_scene", "draw_arm", "draw_tip_paths", "arm_legend_handles", "demo_figure"]

GROUND_COLOR = "0.75"
OBSTACLE_COLOR = "#c0392b"


def draw_scene(ax, task, x_range=(-1.5, 5.0), floor=None):
    """Draw the ground with its hole and, if any, the obstacle.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    task : HoleReach
        Uses ``hole_x``, ``hole_width``, ``hole_depth`` and ``obstacle``.
    x_range : (float, float)
        Horizontal extent of the drawn ground.
    floor : float, optional
        Lower edge of the drawn solid; default 0.3 m below the hole bottom.

    Returns
    -------
    list of matplotlib artists
    """
    hx, hw, hd = task.hole_x, 0.5 * task.hole_width, task.hole_depth
    lo = -hd - 0.3 if floor is None else floor
    x0, x1 = x_range
    outline = [(x0, 0.0), (hx - hw, 0.0), (hx - hw, -hd), (hx + hw, -hd), (hx + hw, 0.0), (x1, 0.0), (x1, lo), (x0, lo)]
    artists = [ax.add_patch(Polygon(outline, closed=True, facecolor=GROUND_COLOR, edgecolor="0.3", lw=1.0,
                                    zorder=1))]
    artists.append(ax.plot([hx], [-hd], marker="x", color="k", ms=6, zorder=5)[0])
    if getattr(task, "obstacle", None) is not None:
        bx0, by0, bx1, by1 = task.obstacle
        artists.append(ax.add_patch(Rectangle((bx0, by0), bx1 - bx0, by1 - by0, facecolor=OBSTACLE_COLOR,
                                              edgecolor="k", alpha=0.8, zorder=2)))
    ax.set_aspect("equal")
    ax.set_xlim(x0, x1)
    ax.set_ylim(lo, max(5.2, float(np.sum(task.link_lengths)) + 0.2))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return artists


def draw_arm(ax, joint_angles, link_lengths, every=10, color="C0", alpha_range=(0.15, 0.9), lw=1.5,
             show_tip_path=True):
    """Draw arm poses along a trajectory, fading from faint (start) to strong (end).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    joint_angles : array, shape (n_steps, n_dofs)
        Relative joint angles of one trajectory.
    link_lengths : array, shape (n_dofs,)
    every : int
        Draw every ``every``-th pose (the last one is always drawn).
    color : matplotlib colour
    alpha_range : (float, float)
        Opacity of the first and the last drawn pose.
    lw : float
    show_tip_path : bool
        Also draw the end-effector path.

    Returns
    -------
    list of matplotlib artists
    """
    q = np.asarray(joint_angles, dtype=float)
    if q.ndim != 2:
        raise ValueError(f"joint_angles must have shape (n_steps, n_dofs), got {q.shape}")
    pts = forward_kinematics(q, link_lengths)  # (n_steps, n_dofs + 1, 2)
    idx = np.unique(np.r_[np.arange(0, len(q), max(int(every), 1)), len(q) - 1])
    alphas = np.linspace(alpha_range[0], alpha_range[1], len(idx))
    artists = []
    for k, a in zip(idx, alphas, strict=True):
        artists.append(ax.plot(pts[k, :, 0], pts[k, :, 1], "-o", color=to_rgba(color, a), lw=lw, ms=2.5,
                               zorder=3)[0])
    if show_tip_path:
        artists.append(ax.plot(pts[:, -1, 0], pts[:, -1, 1], ":", color=color, lw=1.0, zorder=4)[0])
    return artists


def draw_tip_paths(ax, trajectories, link_lengths, color="C0", lw=0.8, alpha=0.5):
    """Draw the end-effector path of each joint trajectory (e.g. every repeat's mean) as a thin line.

    Parameters
    ----------
    trajectories : list of array, shape (n_steps, n_dofs)

    Returns
    -------
    list of matplotlib artists
    """
    out = []
    for q in trajectories:
        tip = forward_kinematics(np.asarray(q, float), link_lengths)[:, -1]
        out.append(ax.plot(tip[:, 0], tip[:, 1], "-", color=color, lw=lw, alpha=alpha, zorder=2)[0])
    return out


def arm_legend_handles(color, n_other=0, what="mean"):
    """Legend handles explaining :func:`draw_arm`'s fading and tip path (and :func:`draw_tip_paths`).

    Returns
    -------
    (handles, labels)
    """
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=to_rgba(color, 0.15), marker="o", ms=2.5, lw=1.5),
               Line2D([], [], color=to_rgba(color, 0.9), marker="o", ms=2.5, lw=1.5),
               Line2D([], [], color=color, ls=":", lw=1.0)]
    labels = ["arm at the start (faint)", "arm at the end (strong; fading = time)", f"tip path of the drawn {what}"]
    if n_other:
        handles.append(Line2D([], [], color=color, lw=0.8, alpha=0.5))
        labels.append(f"tip paths of all {n_other} repeats' means")
    return handles, labels


def demo_figure(task, n_arm=2, every=12):
    """The demonstrations in task space and joint space with the learned ``pi_d``.

    Left: the scene, the end-effector paths of all demonstrations and the
    poses of ``n_arm`` of them.  Right: one panel per joint with the
    demonstrations and the mean of ``pi_d`` with its ``+-2 sigma`` band
    (``task.basis.trajectory_distribution(task.demo_policy, task.n_dofs)``).

    Parameters
    ----------
    task : HoleReach
    n_arm : int
        How many demonstrations to draw as arm poses.
    every : int
        Pose spacing (time steps) of the drawn arms.

    Returns
    -------
    matplotlib.figure.Figure
    """
    demos = np.asarray(task.demos)
    n_demos, n_steps, n_dofs = demos.shape
    fig = Figure(figsize=(13, 6.5), layout="constrained")
    grid = fig.add_gridspec(n_dofs, 2, width_ratios=(1.25, 1.0))
    ax = fig.add_subplot(grid[:, 0])
    draw_scene(ax, task)
    tips = forward_kinematics(demos, task.link_lengths)[:, :, -1]
    for i in range(n_demos):
        ax.plot(tips[i, :, 0], tips[i, :, 1], color="0.35", lw=0.8, alpha=0.7, zorder=2)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="0.35", lw=0.8)]
    labels = [f"tip paths of all {n_demos} demonstrations"]
    for i in range(min(int(n_arm), n_demos)):
        draw_arm(ax, demos[i], task.link_lengths, every=every, color=f"C{i}", show_tip_path=False)
        handles.append(Line2D([], [], color=f"C{i}", marker="o", ms=2.5, lw=1.5))
        labels.append(f"demonstration {i + 1}: arm every {every} steps (faint = start, strong = end)")
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8)
    ax.set_title(f"a) {n_demos} synthesised demonstrations in task space")

    mean, std = task.basis.trajectory_distribution(task.demo_policy, n_dofs)
    t = task.basis.t
    for j in range(n_dofs):
        a = fig.add_subplot(grid[j, 1])
        a.fill_between(t, mean[:, j] - 2 * std[:, j], mean[:, j] + 2 * std[:, j], color="C0", alpha=0.25,
                       lw=0, label=r"$\pi_d$ $\pm 2\sigma$")
        a.plot(t, demos[:, :, j].T, color="0.3", lw=0.6, alpha=0.6)
        a.plot([], [], color="0.3", lw=0.6, label="demonstrations")
        a.plot(t, mean[:, j], color="C0", lw=2.0, label=r"$\pi_d$ mean")
        a.set_ylabel(f"$q_{j + 1}$ [rad]")
        if j == 0:
            a.legend(loc="upper right", fontsize=8, ncols=3)
            a.set_title(r"b) joint angles: demonstrations and the learned $\pi_d$")
        if j < n_dofs - 1:
            a.tick_params(labelbottom=False)
        else:
            a.set_xlabel("phase")
    return fig
