"""Figure 2.1 and table2_1 on the tiny store (the real experiment file, small sizes): pi+ starts and ends
exactly at pi_d's mean, the rates and KLs are the stored ones, the lines are the stored policies' means."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import mpadapt.experiments.fig2_1  # noqa: E402, F401  (registers its entries even where _MODULES lacks them)
from mpadapt.experiments import MissingRuns, registry  # noqa: E402
from mpadapt.experiments.sweeps import load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402

from .artists import lines, ydata  # noqa: E402
from .pixels import pixels as _image  # noqa: E402
from .stored import basis as _basis  # noqa: E402
from .stored import toy_runs as _toy_runs  # noqa: E402


def test_sweep_file_states_its_settings():
    """fig2_1: the Adapter at one stated gamma, five repeats."""
    s21 = load_sweep("fig2_1")
    assert (s21.task, s21.algorithm, s21.criteria["gamma"], s21.repeats) == ("toy_traj1d", "adapter", 0.1, 5)


def test_fig2_1_draws_both_panels(small, drawn):
    """Two labelled panels, not blank; the repeats drawn are counted in the title."""
    f21 = drawn["fig2_1"]
    assert len(f21.get_axes()) == 2
    assert _image(f21).std() > 10  # not blank
    for ax in f21.get_axes():
        if ax.get_visible() and ax.has_data():
            assert ax.get_xlabel() or ax.get_ylabel()
    assert "2 repeats" in f21.get_axes()[0].get_title()  # the repeats drawn, counted


def test_missing_runs_name_the_command(tmp_path):
    """On an empty store each entry names the mpadapt run command that makes its runs."""
    for name in ("fig2_1", "table2_1"):
        with pytest.raises(MissingRuns, match=r"mpadapt run -m \+experiment=fig2_1"):
            registry()[name].func(Store(tmp_path))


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
