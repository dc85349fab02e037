"""experiments/fig4_2.py on the tiny store: Figures 4.3 and 4.4 plot the stored policies and metrics."""

import matplotlib
import numpy as np

matplotlib.use("Agg")

from mpadapt.experiments.sweeps import load_sweep, select_sweep  # noqa: E402


def _runs(store):
    runs = select_sweep(store, load_sweep("fig4_2"))
    return runs.assign(g=runs["gamma"].astype(float)).sort_values(["seed", "repeat"])


def test_fig4_4_lines_are_the_per_iteration_means_of_the_stored_kls(small, drawn):
    """Both lines of each panel, read back from the figure, are the per-iteration mean over the runs of
    kl_target (a) and kl_traj (b) in metrics.parquet: ours (the Adapter at the gamma in the label) and REPS at
    gamma = 0 (1e-12).  Fails if a panel plots another column (kl_step, kl_combined), or REPS's runs as ours."""
    runs = _runs(small)
    fig = drawn["fig4_4"]
    metrics = small.read_table("metrics", list(runs["run_id"]))
    for ax, col in zip(fig.get_axes(), ("kl_target", "kl_traj"), strict=True):
        ours_line, reps_line = (ln for ln in ax.get_lines() if not ln.get_label().startswith("_"))
        g = float(ours_line.get_label().split("gamma = ")[1].split(",")[0])
        for line, sel in ((ours_line, runs[(runs["algorithm.name"] == "adapter") & np.isclose(runs["g"], g)]),
                          (reps_line, runs[(runs["algorithm.name"] == "reps") & (runs["g"] == 0.0)])):
            assert len(sel) and f"of {len(sel)} runs" in line.get_label()
            per_it = metrics[metrics["run_id"].isin(sel["run_id"])].groupby("iteration")[col].mean()
            np.testing.assert_allclose(line.get_xydata(), np.c_[per_it.index, per_it.to_numpy()], rtol=1e-12)


def _joint_means(store, run_id, policy):
    """Phi @ the stored mean's joint blocks (joint-major weights): (n_steps, n_dofs)."""
    phi = np.stack(store.read_table("basis", [run_id]).sort_values("step")["phi"].to_numpy())
    return phi @ store.policies(run_id)[policy].mean.reshape(-1, phi.shape[1]).T


def test_fig4_3_joint_means_are_phi_times_the_stored_weights(small, drawn):
    """The labelled line of each joint panel, read back from the figure, is Phi @ that joint's block of the
    stored mean (joint-major weights), averaged over the runs: pi_d replayed (first run of ours), ours' pi+ (the
    Adapter at the labelled gamma) and REPS's pi* (gamma = 0), to 1e-12.  Fails if a panel draws another joint's
    block, pi* where pi+ belongs, or another gamma's runs."""
    runs = _runs(small)
    axes = drawn["fig4_3"].get_axes()
    labelled = {ln.get_label(): ln for ln in axes[0].get_lines() if not ln.get_label().startswith("_")}
    ours_label = next(k for k in labelled if k.startswith("ours: pi+"))
    g = float(ours_label.split("gamma = ")[1].split(" ")[0])
    ours = list(runs[(runs["algorithm.name"] == "adapter") & np.isclose(runs["g"], g)]["run_id"])
    reps = list(runs[(runs["algorithm.name"] == "reps") & (runs["g"] == 0.0)]["run_id"])
    expected = {"pi_d (demonstrations)": _joint_means(small, ours[0], "demo_replay"),
                ours_label: np.mean([_joint_means(small, r, "combined") for r in ours], axis=0),
                next(k for k in labelled if k.startswith("REPS: pi*")):
                    np.mean([_joint_means(small, r, "optimized") for r in reps], axis=0)}
    assert len(axes) == expected["pi_d (demonstrations)"].shape[1]
    for j, ax in enumerate(axes):
        got = {ln.get_label(): np.asarray(ln.get_ydata()) for ln in ax.get_lines()
               if not ln.get_label().startswith("_")}
        assert got.keys() == expected.keys()
        for label, m in expected.items():
            np.testing.assert_allclose(got[label], m[:, j], rtol=0, atol=1e-12, err_msg=f"{label}, joint {j + 1}")
