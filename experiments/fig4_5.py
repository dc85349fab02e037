"""Thesis Figure 4.5 and table4_5: table wiping with the 7-DOF arm around an item (4.2).

- ``fig4_5``: (a) the sponge's path over the table seen from above, with the item, for pi_d (replayed
  demonstrations) and the adapted pi+ of every repeat, and the seven joint trajectories (mean +- 2 sigma);
  (b) the learned activations over the basis centres (mean over repeats of the binarised activations) and
  over time.
- ``table4_5``: collision-free, contact and success rates of 500 samples, joint-limit violations, KLs to
  pi_d and the share of activations that are on, per policy; the thesis's claims beside them.

Every setting is read from ``conf/experiment/fig4_5.yaml``; the paths are drawn from the stored policies
(samples of the stored Gaussians through the task's kinematics), nothing is optimised again.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle

from . import CannotDraw, MissingRuns, figure, table
from .fig_activations import activations
from .localised import localisation_percent
from .stats import mean_std
from .stored_trajectories import joint_mean_and_std, task_of
from .sweeps import load_sweep, select_sweep

NAME = "fig4_5"
COMMAND = load_sweep(NAME).command
#: Samples per stored policy drawn for the path plots (fixed seed; drawing, not results).
N_DRAW = 40

#: What the thesis claims (4.2, Figure 4.5); it prints no rates.  The targets are those of the issue.
THESIS = {
    "pi_d": "collides with the items (demonstrated on an empty table)",
    "ours": "avoids the item locally, exactly matches pi_d elsewhere; found after 30 x 500 samples",
    "REPS": "(not shown in the thesis)",
}
TARGETS = {"pi_d": "collision free <= 10 %", "ours": "collision free >= 90 %, contact >= 90 %, activations on "
           "for <= 10 % of the basis functions outside the region, match >= 85 % (report.claims)"}


def _runs(store):
    sweep = load_sweep(NAME)
    runs = select_sweep(store, sweep)
    return sweep, runs


def _ids(runs, algorithm, gamma):
    sel = runs[(runs["algorithm.name"] == algorithm) & np.isclose(runs["gamma"].astype(float), gamma)]
    return list(sel.sort_values(["seed", "repeat"])["run_id"])


def _ours_gamma(sweep):
    """The Adapter gamma the experiment file names as ours (``report.ours_gamma``)."""
    return float(sweep.report.get("ours_gamma", 1e-3))


def _ours(store):
    """(ours' gamma, ours' run ids by seed and repeat); MissingRuns without them."""
    sweep, runs = _runs(store)
    gamma = _ours_gamma(sweep)
    ids = _ids(runs, "adapter", gamma)
    if not ids:
        raise MissingRuns(COMMAND)
    return gamma, ids


def per_run(store):
    """One row per run and policy: the executed policy (pi+ for the Adapter, pi* for REPS) and pi_d (replayed).

    Columns: collision_free, contact, success, joint_limit_violation (% of 500 samples, eval.parquet),
    kl_traj, kl_w (KL(policy || pi_d)), activation_on (% of the inner basis functions on, binarised mean of
    lambda(a)), and the localisation measures (:mod:`mpadapt.localisation`, in %): activation_inside (share of
    the on-activations inside the region that needs adapting), activation_outside (share of the basis
    functions outside it that are on), match (share of the steps outside it at which the policy's mean sponge
    path is within 5 mm of pi_d's mean path) and region_share (share of the steps in the region).
    """
    sweep, runs = _runs(store)
    ids = list(runs["run_id"])
    ev = store.read_table("eval", ids)
    rows = []
    for _, run in runs.iterrows():
        rid = run["run_id"]
        e = ev[ev["run_id"] == rid].set_index("policy")
        algo = run["algorithm.name"]
        pol = "combined" if algo == "adapter" else "optimized"
        on = np.nan
        if algo == "adapter":
            task, pols = task_of(store, rid), store.policies(rid)
            on = 100 * float(task.activation.per_basis(pols["activation"].mean[None, :])[0, 1:-1].mean())
        loc = localisation_percent(store, rid, pol, e)
        for label, p in ((f"{algo} pi{'+' if algo == 'adapter' else '*'}", pol), ("pi_d (replayed)", "demo_replay")):
            mine = p != "demo_replay"
            rows.append({"run_id": rid, "algorithm": algo, "gamma": float(run["gamma"]), "policy": label,
                         "seed": run["seed"], "repeat": run["repeat"],
                         "collision_free": 100 * e.loc[p, "collision_free_rate"],
                         "contact": 100 * e.loc[p, "contact_rate"], "success": 100 * e.loc[p, "success_rate"],
                         "joint_limit_violation": 100 * e.loc[p, "joint_limit_violation_rate"],
                         "kl_traj": e.loc[p, "kl_traj"], "kl_w": e.loc[p, "kl_target"],
                         "activation_on": on if mine else np.nan,
                         **{c: loc[c] if mine else np.nan for c in LOCALISED}})
    return sweep, pd.DataFrame(rows)


#: the localisation columns of the tables (per cent)
LOCALISED = ("activation_inside", "activation_outside", "match", "region_share")


@table("table4_5", COMMAND, "Table wiping (thesis 4.2): per policy, rates of 500 samples (collision free with "
       "the item, contact = share of the contact steps with the sponge within contact_tolerance = 1 cm of the "
       "table, success = collision free and in contact at >= 90 % of them, joint-limit violations), KL(. || pi_d) "
       "in trajectories and weights, the share of inner activations on, and the localisation: the region that "
       "needs adapting is where pi_d's replayed samples hit the item, widened by one basis width (region_share of "
       "the steps); activation_inside = share of pi+'s on-activations inside it, activation_outside = share of the "
       "basis functions outside it that are on, match = share of the steps outside it where the policy's mean "
       "sponge path is within 5 mm of pi_d's (mean, std over repeats); ours is the Adapter at "
       "report.ours_gamma; pi_d is the same in every run.")
def table4_5(store):
    sweep, frame = per_run(store)
    ours_gamma = _ours_gamma(sweep)
    demo = frame[frame["policy"] == "pi_d (replayed)"].drop_duplicates("run_id")
    groups = [("pi_d", "pi_d (replayed)", np.nan, demo)]
    for (algo, g), grp in frame[frame["policy"] != "pi_d (replayed)"].groupby(["algorithm", "gamma"], sort=True):
        who = "ours" if algo == "adapter" and np.isclose(g, ours_gamma) else ("REPS" if algo == "reps" else "")
        groups.append((who, grp["policy"].iloc[0], g, grp))
    rows = []
    for who, label, g, grp in groups:
        row = {"policy": label, "gamma": g, "ours": who == "ours", "runs": int(grp["run_id"].nunique())}
        for col in ("collision_free", "contact", "success", "joint_limit_violation", "kl_traj", "kl_w",
                    "activation_on", *LOCALISED):
            row[f"{col}_mean"], row[f"{col}_std"] = mean_std(grp[col])
        row["thesis"] = THESIS.get(who, "")
        row["target"] = TARGETS.get(who, "")
        rows.append(row)
    return pd.DataFrame(rows).round(4)


# ------------------------------------------------------------------ drawing
def draw_table(ax, task):
    """Wiping area, sponge pick-up place and the items (solid) with the sponge radius around them (dashed)."""
    from mpadapt.tasks.table_wipe_demos import AREA_CENTER, AREA_SIZE, SPONGE_PICK

    (cx, cy), (sx, sy) = AREA_CENTER, AREA_SIZE
    ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, fc="0.95", ec="0.6", lw=1, zorder=0))
    ax.add_patch(Circle(SPONGE_PICK, task.sponge_radius, fc="gold", ec="0.4", zorder=1))
    ax.annotate("sponge", SPONGE_PICK, xytext=(6, -12), textcoords="offset points", fontsize=8)
    r = task.sponge_radius
    for bx, by, yaw, lx, ly, _h in task.boxes:
        c, s = np.cos(np.deg2rad(yaw)), np.sin(np.deg2rad(yaw))
        rot = np.array([[c, -s], [s, c]])
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [lx / 2, ly / 2]
        ax.add_patch(Polygon(corners @ rot.T + [bx, by], fc="C1", ec="k", alpha=0.8, zorder=3))
        t = np.linspace(0, 2 * np.pi, 200)  # the region the sponge centre must stay out of (rounded box)
        u = np.clip(np.cos(t) * (lx / 2 + r), -lx / 2, lx / 2) + r * np.cos(t)
        v = np.clip(np.sin(t) * (ly / 2 + r), -ly / 2, ly / 2) + r * np.sin(t)
        ax.plot(*(np.stack([u, v], 1) @ rot.T + [bx, by]).T, color="C1", ls="--", lw=1, zorder=3)
    for x, y, rc, _h in task.cylinders:
        ax.add_patch(Circle((x, y), rc, fc="C1", ec="k", alpha=0.8, zorder=3))
        ax.add_patch(Circle((x, y), rc + r, fc="none", ec="C1", ls="--", zorder=3))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (away from the robot)")
    ax.set_ylabel("y [m]")


def _paths(task, policy, rng):
    """Sponge paths (N_DRAW, n_steps, 3) of samples of a stored policy, and the path of its mean."""
    return task.sponge_positions(policy.sample(N_DRAW, rng)), task.sponge_positions(policy.mean)


@figure("fig4_5", COMMAND, "Table wiping around an item (thesis Figure 4.5). a) the sponge seen from above: pi_d "
        "(replayed demonstrations, grey: 40 samples and the mean) runs through the item, the adapted pi+ (red: 40 "
        "samples of the first repeat, the mean of every repeat) goes around it and follows pi_d elsewhere; the "
        "dashed line is where the sponge centre touches the item; below it, a zoom of the item (pi_d's mean "
        "through it, pi+'s means around it); the seven joints (mean +- 2 sigma, first repeat). b) the learned "
        "activations against phase: binarised per basis function (every repeat as a raster, their mean) and over "
        "time (sigmoid_diff: one window, evaluated at the basis centres); shaded: the region that needs adapting "
        "(light: where pi_d's replayed samples hit the item, widened "
        "by one basis width; dark: where they hit it), with the localisation measures of table4_5.")
def fig4_5(store):
    from mpadapt.localisation import adaptation_region

    ours_gamma, ids = _ours(store)
    task = task_of(store, ids[0])
    rng = np.random.default_rng(0)
    pols = [store.policies(rid) for rid in ids]
    d_samples, d_mean = _paths(task, pols[0]["demo_replay"], rng)
    c_samples, _ = _paths(task, pols[0]["combined"], rng)
    c_means = [task.sponge_positions(p["combined"].mean) for p in pols]
    ev = store.read_table("eval", ids)
    comb = ev[ev["policy"] == "combined"]
    demo = ev[ev["policy"] == "demo_replay"]
    region = adaptation_region(task)
    loc = pd.DataFrame([localisation_percent(store, rid, "combined", ev[ev["run_id"] == rid].set_index("policy"))
                        for rid in ids])
    t = task.basis.t

    fig = Figure(figsize=(16, 12), layout="constrained")
    grid = fig.add_gridspec(10, 3, width_ratios=[1.25, 1, 1])
    ax = fig.add_subplot(grid[:5, 0])
    zoom = fig.add_subplot(grid[5:8, 0])
    for axis in (ax, zoom):
        draw_table(axis, task)
        for p in d_samples:
            axis.plot(p[:, 0], p[:, 1], color="0.5", lw=0.4, alpha=0.5)
        axis.plot(d_mean[:, 0], d_mean[:, 1], color="k", lw=1.8, label="pi_d (replayed), mean")
        for p in c_samples:
            axis.plot(p[:, 0], p[:, 1], color="C3", lw=0.4, alpha=0.4)
        for i, p in enumerate(c_means):
            axis.plot(p[:, 0], p[:, 1], color="C3", lw=1.4, alpha=0.9,
                      label="pi+ (ours), mean of each repeat" if i == 0 else None)
    ax.set_xlim(0.33, 0.76)
    ax.set_ylim(-0.48, 0.34)
    ax.legend(loc="upper left", fontsize=8)
    (x0, x1), (y0, y1) = _item_window(task)
    zoom.set_xlim(x0, x1)
    zoom.set_ylim(y0, y1)
    zoom.set_aspect("equal", adjustable="box")
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc="none", ec="C0", lw=1.2, ls=":", zorder=4))
    zoom.set_title("a) zoom on the item (dotted box above): pi_d's mean runs through it, pi+'s means go around",
                   fontsize=9)
    cf_m, cf_s = mean_std(100 * comb["collision_free_rate"])
    ct_m, _ = mean_std(100 * comb["contact_rate"])
    ax.set_title(f"a) sponge from above; {len(ids)} repeats, gamma = {ours_gamma:g}\n"
                 f"collision free: pi_d {100 * demo['collision_free_rate'].mean():.1f} %, pi+ {cf_m:.1f} +- "
                 f"{cf_s:.1f} %; contact pi+ {ct_m:.1f} %", fontsize=10)

    # joint trajectories (first repeat): pi_d and pi+
    md, sd = joint_mean_and_std(store, ids[0], "demo_replay")
    mc, sc = joint_mean_and_std(store, ids[0], "combined")
    joint_axes = []
    joint_grid = grid[:8, 1].subgridspec(7, 1)
    for j in range(7):
        axj = fig.add_subplot(joint_grid[j])
        joint_axes.append(axj)
        for m, sd_, color, label in ((md, sd, "0.3", "pi_d"), (mc, sc, "C3", "pi+")):
            axj.fill_between(t, m[:, j] - 2 * sd_[:, j], m[:, j] + 2 * sd_[:, j], color=color, alpha=0.2, lw=0)
            axj.plot(t, m[:, j], color=color, lw=1.4, label=label)
        _shade_region(axj, t, region)
        axj.set_ylabel(f"q{j + 1}", fontsize=8)
        axj.tick_params(labelsize=7)
        if j < 6:
            axj.set_xticklabels([])
    axj.set_xlabel("phase")
    joint_axes[0].legend(fontsize=7, ncols=2, loc="upper right")
    joint_axes[0].set_title("a) joint trajectories [rad], mean +- 2 sigma (first repeat)", fontsize=10)

    # b) activations against phase, with the region that needs adapting
    act = activations(store, ids)[1]  # per basis function as pi+ uses it, ends pinned, one row per repeat
    axb = fig.add_subplot(grid[:4, 2])
    c = task.basis.centers
    half = 0.5 * float(np.diff(c).mean())
    axb.imshow(act, aspect="auto", cmap="Reds", vmin=0, vmax=1, interpolation="nearest",
               extent=(c[0] - half, c[-1] + half, len(ids) - 0.5, -0.5))
    _shade_region(axb, t, region, alpha=0.25)
    axb.set_ylabel("repeat")
    axb.set_title(f"b) activation per basis function (red = pi*), {len(ids)} repeats", fontsize=10)
    axb.tick_params(labelbottom=False)
    axt = fig.add_subplot(grid[4:8, 2], sharex=axb)
    axt.step(c, act.mean(0), where="mid", color="C3", lw=1.5, label="per basis function, mean over repeats")
    phi = task.basis.phi
    time_act = (phi @ act.T) / phi.sum(1, keepdims=True)  # share of each step's weights taken from pi*
    axt.plot(t, time_act.mean(1), color="C0", lw=1.2, label="over time (basis-weighted)")
    _shade_region(axt, t, region)
    axt.set_ylim(-0.05, 1.05)
    axt.set_xlim(0, 1)
    axt.set_xlabel("phase")
    axt.set_ylabel("activation (1 = pi*)")
    out_m, out_s = mean_std(loc["activation_outside"])
    in_m, _ = mean_std(loc["activation_inside"])
    match_m, _ = mean_std(loc["match"])
    axt.set_title(f"outside the shaded region: {out_m:.0f} +- {out_s:.0f} % of the basis functions on,\n"
                  f"pi+'s mean within 5 mm of pi_d's on {match_m:.0f} % of the steps;\n"
                  f"{in_m:.0f} % of the activation inside the region", fontsize=9)
    axt.legend(fontsize=7, loc="upper right")

    # sponge height (contact) under the plots
    axz = fig.add_subplot(grid[8:, :])
    axz.plot(t, 100 * (d_mean[:, 2] - task.contact_z), color="k", lw=1.2, label="pi_d mean")
    for i, p in enumerate(c_means):
        axz.plot(t, 100 * (p[:, 2] - task.contact_z), color="C3", lw=0.9, label="pi+ means" if i == 0 else None)
    tol = 100 * task.contact_tolerance
    axz.axhspan(-tol, tol, color="C2", alpha=0.15, lw=0, label=f"contact tolerance +- {tol:g} cm")
    axz.plot(t[task.contact_steps], np.full(task.contact_steps.size, -1.5 * tol), "|", color="C2", ms=6,
             label="contact steps")
    _shade_region(axz, t, region)
    axz.set_ylim(-2.5 * tol, 12 * tol)
    axz.set_xlim(0, 1)
    axz.set_xlabel("phase")
    axz.set_ylabel("sponge above table [cm]")
    axz.legend(fontsize=7, ncols=4, loc="upper center")
    fig.suptitle(f"Figure 4.5: obstacle avoidance in the table-wiping task (simulated KUKA LBR iiwa 14, "
                 f"{task.dim_w + task.dim_a} parameters, activations: {task.activation.kind})")
    return fig


def _item_window(task, margin=0.03):
    """((x0, x1), (y0, y1)): the items with the sponge radius and ``margin`` [m] around them (fig4_5's zoom)."""
    r = task.sponge_radius + margin
    xs, ys = [], []
    for bx, by, _yaw, lx, ly, _h in task.boxes:
        half = 0.5 * float(np.hypot(lx, ly))
        xs += [bx - half, bx + half]
        ys += [by - half, by + half]
    for x, y, rc, _h in task.cylinders:
        xs += [x - rc, x + rc]
        ys += [y - rc, y + rc]
    if not xs:
        return (0.33, 0.76), (-0.48, 0.34)
    return (min(xs) - r, max(xs) + r), (min(ys) - r, max(ys) + r)


def _shade_region(ax, t, region, alpha=0.15):
    """Shade the region that needs adapting (:class:`mpadapt.localisation.Region`): light where it was widened,
    darker where pi_d's replayed samples fail."""
    _shade(ax, t, region.steps, alpha=alpha)
    _shade(ax, t, region.failing, alpha=alpha)


def _shade(ax, t, mask, alpha=0.15):
    """Shade the phases where ``mask`` (n_steps,) is true."""
    idx = np.flatnonzero(mask)
    if idx.size:
        for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
            ax.axvspan(t[run[0]], t[run[-1]], color="C1", alpha=alpha, lw=0)


@figure("fig4_5_render", COMMAND, "MuJoCo render (headless, MUJOCO_GL=egl) of the iiwa 14 passing the item: top, "
        "pi_d's mean at the step where it hits the item; bottom, ours (pi+'s mean, first repeat) before, at and "
        "after that step. Where MuJoCo cannot render offscreen the report lists it as skipped, with what enables it.")
def fig4_5_render(store):
    from .table_wipe_render import RenderUnavailable, render_frames

    _, ids = _ours(store)
    task = task_of(store, ids[0])
    pols = store.policies(ids[0])
    q_d = task.joint_trajectories(pols["demo_replay"].mean)
    q_c = task.joint_trajectories(pols["combined"].mean)
    hit = np.flatnonzero(task.step_collisions(task.sponge_positions(pols["demo_replay"].mean)))
    mid = int(hit[len(hit) // 2]) if hit.size else task.n_steps // 2
    steps = [max(mid - 8, 0), mid, min(mid + 8, task.n_steps - 1)]
    fig = Figure(figsize=(13, 7), layout="constrained")
    try:
        frames = render_frames(task, np.vstack([q_d[mid], q_c[steps]]))
    except RenderUnavailable as exc:  # the report lists it as skipped, with what enables it
        raise CannotDraw(str(exc), exc.install) from None
    axes = fig.subplots(2, 3)
    for ax in axes.ravel():
        ax.set_axis_off()
    t = task.basis.t
    axes[0, 1].imshow(frames[0])
    axes[0, 1].set_title(f"pi_d mean at phase {t[mid]:.2f}: the sponge runs into the item", fontsize=10)
    for ax, img, s in zip(axes[1], frames[1:], steps, strict=True):
        ax.imshow(img)
        ax.set_title(f"ours (pi+ mean) at phase {t[s]:.2f}", fontsize=10)
    fig.suptitle("Figure 4.5 (render): the simulated KUKA LBR iiwa 14 wiping around the item")
    return fig
