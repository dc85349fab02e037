"""Figure 3.2 and table3_2 on the tiny store: the table's numbers recomputed from the stored policies, the
figure's markers at the stored final means of each cell's runs."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.colors import to_rgb  # noqa: E402

import mpadapt.experiments.fig3_2  # noqa: E402, F401  (registers its entries even where _MODULES lacks them)
from mpadapt.experiments import MissingRuns, registry  # noqa: E402
from mpadapt.experiments.sweeps import load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402

from .artists import points, same_rows  # noqa: E402
from .pixels import pixels as _image  # noqa: E402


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
    assert _image(fig).std() > 10  # not blank


def test_missing_fig3_runs_name_their_command(tmp_path):
    for name in ("fig3_2", "table3_2"):
        with pytest.raises(MissingRuns, match=r"mpadapt run -m \+experiment=fig3_2"):
            registry()[name].func(Store(tmp_path))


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
