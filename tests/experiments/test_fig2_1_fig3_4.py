"""Figures 2.1 and 3.4 and their tables on a tiny copy of conf/ (the real experiment files, small sizes).

The copy keeps each file's gamma values and shrinks iterations, samples and repeats, so the selection, the
statistics and the drawing run on a store made in seconds.  The numbers checked are those the tables must
hold whatever the sizes: pi+ starts and ends exactly at pi_d's mean (pinned ends), the rates and KLs are the
stored ones, and every gamma and repeat is there.
"""


import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import mpadapt.experiments.fig2_1  # noqa: E402, F401  (registers fig2_1, table2_1 even where _MODULES lacks them)
import mpadapt.experiments.fig3_4  # noqa: E402, F401
from mpadapt.experiments import MissingRuns, registry  # noqa: E402
from mpadapt.experiments.sweeps import load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402

from .artists import errorbar_xy, lines, ydata  # noqa: E402
from .pixels import pixels as _image  # noqa: E402


def test_sweep_files_state_their_settings():
    """fig2_1: the Adapter at one stated gamma; fig3_4: REPS over several gammas (lambda neglected)."""
    s21, s34 = load_sweep("fig2_1"), load_sweep("fig3_4")
    assert (s21.task, s21.algorithm, s21.criteria["gamma"], s21.repeats) == ("toy_traj1d", "adapter", 0.1, 5)
    assert (s34.task, s34.algorithm) == ("toy_traj1d", "reps")
    assert s34.params["gamma"][0] == 0.0 and len(s34.params["gamma"]) >= 4
    assert sorted(s34.params["gamma"]) == s34.params["gamma"]


def test_figures_draw_every_panel(small, drawn):
    """Two panels for fig2_1, one per gamma plus the KL panel for fig3_4; neither image is blank."""
    f21 = drawn["fig2_1"]
    f34 = drawn["fig3_4"]
    assert len(f21.get_axes()) == 2
    n_gamma = len(load_sweep("fig3_4").params["gamma"])
    visible = [ax for ax in f34.get_axes() if ax.get_visible()]
    assert len(visible) == n_gamma + 2  # one per gamma, the KL panel and its twin axis for the rates
    for fig in (f21, f34):
        img = _image(fig)
        assert img.std() > 10  # not blank
        for ax in fig.get_axes():
            if ax.get_visible() and ax.has_data():
                assert ax.get_xlabel() or ax.get_ylabel()
    assert "2 repeats" in f21.get_axes()[0].get_title()  # the repeats drawn, counted


def test_table2_1_pins_the_ends_and_holds_the_stored_rates(small, drawn):
    """pi+'s mean equals pi_d's at the first and last step (to rounding); pi* does not; rates are the stored ones."""
    table = drawn["table2_1"].set_index("policy")
    assert list(table.index) == ["pi_d", "pi*", "pi+"]
    assert (table["runs"] == 2).all()
    assert table.loc["pi+", "start_deviation_max_m"] < 1e-9 and table.loc["pi+", "end_deviation_max_m"] < 1e-9
    assert table.loc["pi_d", "start_deviation_max_m"] == 0.0
    assert table.loc["pi*", "start_deviation_max_m"] > 1e-6  # pi* is free to move its ends
    runs = small.runs_frame()
    ids = runs[(runs["task.name"] == "toy_traj1d") & (runs["algorithm.name"] == "adapter")]["run_id"]
    ev = small.read_table("eval", list(ids))
    for pol, label in (("demo_replay", "pi_d"), ("optimized", "pi*"), ("combined", "pi+")):
        rates = 100 * ev[ev["policy"] == pol]["collision_free_rate"]
        assert table.loc[label, "collision_free_%_mean"] == pytest.approx(rates.mean())
    m = small.read_table("metrics", list(ids)).sort_values("iteration").groupby("run_id").tail(1)
    assert table.loc["pi*", "kl_w_mean"] == pytest.approx(m["kl_target"].mean())
    assert table.loc["pi+", "kl_traj_mean"] == pytest.approx(m["kl_traj_combined"].mean())


def test_table3_4_has_every_gamma_and_the_stored_kls(small, drawn):
    """One row per gamma with both repeats; KLs are the last iteration's; kl_w_falls compares neighbours."""
    table = drawn["table3_4"]
    np.testing.assert_allclose(table["gamma"], load_sweep("fig3_4").params["gamma"])
    assert (table["runs"] == 2).all()
    runs = small.runs_frame()
    runs = runs[(runs["task.name"] == "toy_traj1d") & (runs["algorithm.name"] == "reps")]
    m = small.read_table("metrics", list(runs["run_id"])).sort_values("iteration").groupby("run_id").tail(1)
    m = m.merge(runs[["run_id", "gamma"]], on="run_id")
    for _, row in table.iterrows():
        sel = m[np.isclose(m["gamma"].astype(float), row["gamma"])]
        assert row["kl_w_mean"] == pytest.approx(sel["kl_target"].mean())
        assert row["kl_traj_mean"] == pytest.approx(sel["kl_traj"].mean())
    falls = table["kl_w_mean"].to_numpy()
    np.testing.assert_array_equal(table["kl_w_falls"].to_numpy()[1:], falls[1:] <= falls[:-1])


def test_missing_runs_name_the_command(tmp_path):
    """On an empty store each entry names the mpadapt run command that makes its runs."""
    empty = Store(tmp_path)
    for name, exp in (("fig2_1", "fig2_1"), ("table2_1", "fig2_1"), ("fig3_4", "fig3_4"), ("table3_4", "fig3_4")):
        with pytest.raises(MissingRuns, match=rf"mpadapt run -m \+experiment={exp}"):
            registry()[name].func(empty)


def _toy_runs(store, algorithm):
    runs = store.runs_frame()
    runs = runs[(runs["task.name"] == "toy_traj1d") & (runs["algorithm.name"] == algorithm)]
    return runs.sort_values(["seed", "repeat"])


def _basis(store, run_id):
    frame = store.read_table("basis", [run_id]).sort_values("step")
    return np.stack(frame["phi"].to_numpy())  # (n_steps, n_basis)


def test_fig2_1_lines_are_the_stored_policy_means(small, drawn):
    """Panel a's lines, read back from the figure, are Phi @ mean of the stored Gaussians (1e-12): pi_d once,
    then pi* of every run, then pi+ of every run, in seed and repeat order, over t = 0..duration.  Fails if a
    line comes from another policy (pi* drawn where pi+ belongs), another run, or the basis of another step."""
    runs = _toy_runs(small, "adapter")
    ids = list(runs["run_id"])
    ax = drawn["fig2_1"].get_axes()[0]
    phi = _basis(small, ids[0])
    expected = [phi @ small.policies(ids[0])["demo_replay"].mean]
    for policy in ("optimized", "combined"):
        expected += [_basis(small, rid) @ small.policies(rid)[policy].mean for rid in ids]
    got = ydata(ax)
    assert len(got) == len(expected) == 1 + 2 * len(ids)
    for k, (y, ref) in enumerate(zip(got, expected, strict=True)):
        np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12, err_msg=f"line {k}")
    np.testing.assert_allclose(lines(ax)[0].get_xdata(), np.linspace(0.0, 1.0, phi.shape[0]))  # t in [0, 1 s]


def test_fig3_4_panels_and_kl_points_are_the_stored_ones(small, drawn):
    """Each gamma panel holds pi_d's mean and then Phi @ mean of pi* of exactly that gamma's runs (1e-12); the
    last panel's KL points are the mean over repeats of each run's last kl_target and kl_traj in metrics.parquet.
    Fails if a panel draws another gamma's runs, or the KL panel plots kl_step (or kl_traj) where kl_target
    belongs."""
    runs = _toy_runs(small, "reps")
    runs = runs.assign(g=runs["gamma"].astype(float))
    gammas = sorted(runs["g"].unique())
    axes = drawn["fig3_4"].get_axes()
    demo = _basis(small, runs["run_id"].iloc[0]) @ small.policies(runs["run_id"].iloc[0])["demo"].mean
    for ax, g in zip(axes, gammas, strict=False):
        assert f"gamma = {g:g}:" in ax.get_title()
        sel = runs[runs["g"] == g]
        expected = [demo] + [_basis(small, rid) @ small.policies(rid)["optimized"].mean for rid in sel["run_id"]]
        got = ydata(ax)
        assert len(got) == len(expected)
        for y, ref in zip(got, expected, strict=True):
            np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12)
    last = small.read_table("metrics", list(runs["run_id"])).sort_values("iteration").groupby("run_id").tail(1)
    last = last.merge(runs[["run_id", "g"]], on="run_id").groupby("g")[["kl_target", "kl_traj"]].mean()
    kl_ax = axes[len(gammas)]
    x = np.arange(len(gammas))
    np.testing.assert_allclose(errorbar_xy(kl_ax, "final KL(pi* || pi_d), weights"),
                               np.c_[x, last["kl_target"].to_numpy()], rtol=1e-12)
    np.testing.assert_allclose(errorbar_xy(kl_ax, "final KL, trajectories"),
                               np.c_[x, last["kl_traj"].to_numpy()], rtol=1e-12)
