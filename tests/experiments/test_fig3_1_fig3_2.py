"""Figures 3.1 and 3.2 and their tables on a small copy of their sweeps (the real files, fewer repeats).

The copy of conf/ keeps each experiment file and shrinks only repeats (and evaluation samples); the
tables are checked against numbers recomputed from the stored policies, the figures by what they draw.
"""


import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.colors import to_rgb  # noqa: E402

from mpadapt.experiments import MissingRuns, registry  # noqa: E402
from mpadapt.experiments.sweeps import load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402
from mpadapt.tasks.combination_task import PrimitiveCombination, min_jerk  # noqa: E402

from .artists import points, same_rows  # noqa: E402
from .pixels import pixels as _pixels  # noqa: E402


def _final_means(store, gamma, n_samples, n_iterations):
    runs = store.runs_frame()
    runs = runs[(runs["task.name"] == "toy_multimodal") & np.isclose(runs["gamma"], gamma)
                & (runs["n_samples"] == n_samples) & (runs["n_iterations"] == n_iterations)].sort_values("repeat")
    return np.stack([store.policies(r)["optimized"].mean for r in runs["run_id"]]), list(runs["repeat"])


def test_fig3_2_sweep_has_what_the_thesis_compares():
    sweep = load_sweep("fig3_2")
    assert sweep.repeats == 50 and sweep.task == "toy_multimodal" and sweep.algorithm == "reps"
    assert sweep.params["gamma"][0] == 0 and all(g > 0 for g in sweep.params["gamma"][1:])
    assert 10 in sweep.params["n_samples"] and max(sweep.params["n_samples"]) >= 100
    assert len(sweep.params["n_iterations"]) == 2


def test_table3_2_numbers_are_those_of_the_stored_policies(small, drawn):
    """Shares and distances recomputed from the stored pi* means: target (-2, 2), std 0.6."""
    table = drawn["table3_2"]
    assert list(zip(table["method"], table["n_iterations"], table["n_samples"], strict=True)) == [
        ("REPS", 10, 10), ("REPS", 10, 100), ("REPS", 20, 10), ("REPS", 20, 100),
        ("ours", 10, 10), ("ours", 10, 100), ("ours", 20, 10), ("ours", 20, 100)]
    assert (table["runs"] == 3).all()
    for row in table.itertuples():
        means, _ = _final_means(small, row.gamma, row.n_samples, row.n_iterations)
        maha = np.linalg.norm(means - [-2.0, 2.0], axis=1) / 0.6
        assert row.within_1sigma == pytest.approx(np.mean(maha <= 1))
        assert row.within_2sigma == pytest.approx(np.mean(maha <= 2))
        assert row.distance_mean == pytest.approx(np.mean(maha * 0.6), rel=1e-9)
        assert row.mahalanobis_mean == pytest.approx(np.mean(maha), rel=1e-9)
    ours = table[table["method"] == "ours"]
    for row in ours.itertuples():
        mine = _final_means(small, row.gamma, row.n_samples, row.n_iterations)[0]
        reps_ = _final_means(small, 0.0, row.n_samples, row.n_iterations)[0]
        nearer = np.linalg.norm(mine - [-2, 2], axis=1) < np.linalg.norm(reps_ - [-2, 2], axis=1)
        assert row.nearer_than_reps == pytest.approx(nearer.mean())


def test_ours_ends_nearer_the_target_than_reps(small, drawn):
    """The thesis's claim at I = 20 iterations and 3 repeats: ours' mean distance to pi_d's mean is less than
    half of REPS's for both sample counts (seeded; at full size it is 1.4 vs 3.5 and 1.0 vs 3.2)."""
    table = drawn["table3_2"].set_index(["method", "n_samples", "n_iterations"])
    for n in (10, 100):
        assert table.loc[("ours", n, 20), "distance_mean"] < 0.5 * table.loc[("REPS", n, 20), "distance_mean"]


def test_fig3_2_draws_one_ellipse_per_run_in_each_panel(small, drawn):
    fig = drawn["fig3_2"]
    panels = [ax for ax in fig.get_axes() if ax.get_xlabel() == "w1"]
    # 2 methods x (N_i = 10, 100 at I = 10 and N_i = 100 at I = 20) + colour bar
    assert len(panels) == 6 and len(fig.get_axes()) == 7
    cells = [ax.get_title().split("), ")[1].split("\n")[0] for ax in panels]
    assert cells[:3] == ["N_i = 10, I = 10", "N_i = 100, I = 10", "N_i = 100, I = 20"] == cells[3:]
    for ax in panels:
        red = [ln for ln in ax.get_lines() if to_rgb(ln.get_color()) == (1, 0, 0) and ln.get_linestyle() == "-"]
        black = [ln for ln in ax.get_lines() if to_rgb(ln.get_color()) == (0, 0, 0)]
        assert len(red) == 3 and len(black) == 2
        assert ax.get_ylabel() == "w2"
    assert _pixels(fig).std() > 10  # not blank


def test_missing_fig3_runs_name_their_command(tmp_path):
    for name in ("fig3_2", "table3_2"):
        with pytest.raises(MissingRuns, match=r"mpadapt run -m \+experiment=fig3_2"):
            registry()[name].func(Store(tmp_path))


# ------------------------------------------------------------------ Figure 3.1


def test_combination_task_primitives_move_up_and_right():
    """Means follow reach * min-jerk in their own dimension (fit error < 0.02) and stay at 0 in the other;
    the variance is larger along the movement; any run stores both (init = right, demo = up)."""
    task = PrimitiveCombination()
    t = task.basis.t
    for policy, dof in ((task.right, 0), (task.up, 1)):
        y = task.basis.trajectories(policy.mean, 2)
        np.testing.assert_allclose(y[:, dof], min_jerk(t), atol=0.02)
        np.testing.assert_allclose(y[:, 1 - dof], 0.0, atol=1e-12)
    assert task.init_policy_w() is task.right and task.demo_policy is task.up
    out = task.evaluate(np.stack([task.right.mean, task.up.mean]))
    np.testing.assert_allclose(out["corner_distance"], 1.0, atol=1e-3)  # neither reaches (1, 1)
    np.testing.assert_allclose(out["reward"], -out["corner_distance"])


def test_table3_1_combination_reaches_the_corner_and_blending_misses_it(small, drawn):
    table = drawn["table3_1"].set_index("name")
    assert table.loc["combine a=1", "corner_distance_end"] < 0.02
    # a = 0.5 is the average: (0.5 * 0.991, 0.5 * 0.991), sqrt(2) * (1 - 0.4956) from the corner
    np.testing.assert_allclose(table.loc["combine a=0.5", ["end_x", "end_y"]].astype(float), 0.4956, atol=1e-3)
    assert table.loc["combine a=0.5", "corner_distance_end"] == pytest.approx(0.7133, abs=1e-3)
    d = table[table["method"] == "combine"].loc[[f"combine a={a:g}" for a in (0.25, 0.5, 0.75, 1.0)],
                                                 "corner_distance_end"]
    assert np.all(np.diff(d.to_numpy()) < 0)  # reaches further with a larger magnitude
    blends = table[table["method"] == "blend"]
    assert len(blends) == 3 and (blends["corner_distance_min"] > 1.2).all()  # never gets near the corner
    assert table.loc["e)", "end_x"] < 0.1 and table.loc["e)", "end_y"] > 0.95  # the detour ends on "up"


def test_blend_equals_the_precision_weighted_mean_per_dimension(small, drawn):
    """A.10-A.11 at the last step, recomputed by hand: the blocks of x and y are independent, so each
    coordinate is the precision-weighted mean of the two primitives' coordinates."""
    table = drawn["table3_1"].set_index("name")
    task = PrimitiveCombination()
    phi = task.basis.phi[-1]
    n = task.basis.n_basis

    def moments(policy, dof):
        sl = slice(dof * n, (dof + 1) * n)
        return phi @ policy.mean[sl], phi @ policy.cov[sl, sl] @ phi

    for a in (0.25, 0.5):
        end = []
        for dof in (0, 1):
            (m1, v1), (m2, v2) = moments(task.right, dof), moments(task.up, dof)
            end.append((a * m1 / v1 + (1 - a) * m2 / v2) / (a / v1 + (1 - a) / v2))
        np.testing.assert_allclose(table.loc[f"blend a={a:g}", ["end_x", "end_y"]].astype(float), end, rtol=1e-9)


def test_fig3_1_draws_its_panels(small, drawn):
    fig = drawn["fig3_1"]
    axes = fig.get_axes()
    assert len(axes) == 9  # a, b, f, c-e and the three activation plots
    assert sum(ax.get_xlabel() == "x (reach units)" for ax in axes) == 6
    assert _pixels(fig).std() > 10


def test_fig3_2_marks_the_stored_final_means_of_each_cells_runs(small, drawn):
    """The "+" of every panel, read back from the figure, are the stored final means of pi* of exactly the runs of
    that panel's method, N_i and I (1e-12, any order).  Fails if a panel draws another cell's or another method's
    runs, or the initial policy instead of the final one."""
    panels = [ax for ax in drawn["fig3_2"].get_axes() if ax.get_xlabel() == "w1"]
    for ax in panels:
        head = ax.get_title().split("\n")[0]  # "a) REPS (gamma = 0), N_i = 10, I = 10"
        gamma = float(head.split("gamma = ")[1].split(")")[0])
        n = int(head.split("N_i = ")[1].split(",")[0])
        iters = int(head.split("I = ")[1])
        means, _ = _final_means(small, gamma, n, iters)
        same_rows(points(ax, "+"), means, rtol=0, atol=1e-12)


def _fig3_3_runs(store):
    runs = store.runs_frame()
    runs = runs[(runs["task.name"] == "toy_gamma") & (runs["algorithm.name"] == "adapter")]
    return runs.assign(g=runs["gamma"].astype(float))


def test_fig3_3_marks_the_stored_final_means_and_plots_the_stored_kls(small, drawn):
    """a-f) the "+" of each gamma panel are the final means of pi* of that gamma's runs (1e-12); g) the line of
    each gamma is the per-iteration mean of kl_target of its runs in metrics.parquet (1e-12).  Fails if a panel
    shows another gamma's runs or the KL panel plots kl_step or a single run."""
    runs = _fig3_3_runs(small)
    fig = drawn["fig3_3"]
    panels = [ax for ax in fig.get_axes() if ax.get_xlabel() == "w1"]
    kl_ax = next(ax for ax in fig.get_axes() if ax.get_title() == "g) KL to the target")
    assert panels
    metrics = small.read_table("metrics", list(runs["run_id"]))
    for ax in panels:
        g = float(ax.get_title().split("gamma = ")[1].split(" ")[0])
        sel = runs[np.isclose(runs["g"], g)]
        assert len(sel)
        same_rows(points(ax, "+"), np.stack([small.policies(r)["optimized"].mean[:2] for r in sel["run_id"]]),
                  rtol=0, atol=1e-12)
        line = next(ln for ln in kl_ax.get_lines() if ln.get_label().startswith(f"gamma = {g:g} ("))
        per_it = metrics[metrics["run_id"].isin(sel["run_id"])].groupby("iteration")["kl_target"].mean()
        np.testing.assert_allclose(line.get_xydata(), np.c_[per_it.index, per_it.to_numpy()], rtol=1e-12)


def test_fig3_1_paths_are_eq_2_10_of_the_stored_primitives(small, drawn):
    """Panel b's mean paths, read back from the figure, are Phi @ the eq. 2.10 mean of the stored primitives with
    constant activation a (x weights a right + (1 - a) up, y weights (1 - a) right + a up), for every a of the
    experiment file (1e-12).  Fails if the combination swaps its two policies (the thesis's printed mean) or a
    path is drawn from another a."""
    runs = small.runs_frame()
    rid = runs[runs["task.name"] == "combination"].sort_values("repeat")["run_id"].iloc[0]
    right, up = small.policies(rid)["init"], small.policies(rid)["demo"]
    task = PrimitiveCombination()
    phi, n = task.basis.phi, task.basis.n_basis
    panel = next(ax for ax in drawn["fig3_1"].get_axes() if ax.get_title().startswith("b) "))
    by_label = {ln.get_label(): ln for ln in panel.get_lines()}
    for a in load_sweep("fig3_1").report["constant_activations"]:
        w_x = a * right.mean[:n] + (1 - a) * up.mean[:n]
        w_y = (1 - a) * right.mean[n:] + a * up.mean[n:]
        np.testing.assert_allclose(by_label[f"a = {a:g}"].get_xydata(), np.c_[phi @ w_x, phi @ w_y],
                                   rtol=0, atol=1e-12)
