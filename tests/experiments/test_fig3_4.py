"""Figure 3.4 and table3_4 on the tiny store: every gamma and repeat, the stored final KLs, and panels that
draw exactly each gamma's stored policies."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import mpadapt.experiments.fig3_4  # noqa: E402, F401  (registers its entries even where _MODULES lacks them)
from mpadapt.experiments import MissingRuns, registry  # noqa: E402
from mpadapt.experiments.sweeps import load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402

from .artists import errorbar_xy, ydata  # noqa: E402
from .pixels import pixels as _image  # noqa: E402
from .stored import basis as _basis  # noqa: E402
from .stored import toy_runs as _toy_runs  # noqa: E402


def test_sweep_file_states_its_settings():
    """fig3_4: REPS over at least four increasing gammas from 0 (lambda neglected)."""
    s34 = load_sweep("fig3_4")
    assert (s34.task, s34.algorithm) == ("toy_traj1d", "reps")
    assert s34.params["gamma"][0] == 0.0 and len(s34.params["gamma"]) >= 4
    assert sorted(s34.params["gamma"]) == s34.params["gamma"]


def test_fig3_4_draws_every_panel(small, drawn):
    """One panel per gamma plus the KL panel (and its twin axis for the rates), labelled, not blank."""
    f34 = drawn["fig3_4"]
    n_gamma = len(load_sweep("fig3_4").params["gamma"])
    visible = [ax for ax in f34.get_axes() if ax.get_visible()]
    assert len(visible) == n_gamma + 2  # one per gamma, the KL panel and its twin axis for the rates
    assert _image(f34).std() > 10  # not blank
    for ax in f34.get_axes():
        if ax.get_visible() and ax.has_data():
            assert ax.get_xlabel() or ax.get_ylabel()


def test_missing_runs_name_the_command(tmp_path):
    """On an empty store each entry names the mpadapt run command that makes its runs."""
    for name in ("fig3_4", "table3_4"):
        with pytest.raises(MissingRuns, match=r"mpadapt run -m \+experiment=fig3_4"):
            registry()[name].func(Store(tmp_path))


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
