"""Every figure and table function on a tiny copy of conf/: the sweeps are the real files with small sizes.

The copy keeps each experiment file's swept values and replaces only the sizes (iterations, samples,
evaluation samples) and the broken-joint rule's tolerances, so the figures' selection, statistics and
drawing run on a store made in seconds.  What the full-size runs must show is in test_report.py.
"""

import os
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from mpadapt.experiments import MissingRuns, registry  # noqa: E402
from mpadapt.experiments.stats import paired_difference  # noqa: E402
from mpadapt.experiments.sweeps import CONF, load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402


def test_every_entry_draws_from_the_tiny_store(tiny):
    """Each registered figure returns a Figure with axes, each table a non-empty DataFrame."""
    store, _ = tiny
    for name, entry in registry().items():
        out = entry.func(store)
        if entry.kind == "figure":
            assert out.get_axes(), name
        else:
            assert len(out) > 0, name


def test_sweeps_are_read_from_the_conf_in_force(tiny):
    """The figures select by the tiny files' sizes: with the repository's conf/ they find nothing."""
    store, _ = tiny
    assert load_sweep("fig4_1").criteria["n_samples"] == 30
    saved = os.environ.pop("MPADAPT_CONF")
    try:
        assert load_sweep("fig4_1").criteria["n_samples"] == 250
        with pytest.raises(MissingRuns, match=r"mpadapt run -m \+experiment=fig4_1"):
            registry()["table4_1"].func(store)
    finally:
        os.environ["MPADAPT_CONF"] = saved


def test_table4_1_rates_and_paired_differences_are_the_stored_ones(tiny):
    """Means are of the stored eval rates; the paired difference is the mean of the per-repeat differences."""
    store, _ = tiny
    table = registry()["table4_1"].func(store).set_index("policy")
    gamma = table.loc["ours", "gamma"]
    runs = store.runs_frame()
    runs = runs[(runs["task.name"] == "hole_reach") & (runs["n_samples"] == 30)]
    ev = store.read_table("eval").set_index(["run_id", "policy"])

    def rates(g):
        sel = runs[np.isclose(runs["gamma"], g) & (runs["repeat"] < 3) & (runs["algorithm.reward_estimator"] == "joint")
                   & runs["algorithm.expectation_term"].astype(bool)].sort_values("repeat")
        return np.array([100 * ev.loc[(rid, "combined"), "success_rate"] for rid in sel["run_id"]])

    ours, base = rates(gamma), rates(0.0)
    assert len(ours) == len(base) == 3
    assert table.loc["ours", "success_%_mean"] == pytest.approx(ours.mean(), abs=1e-3)
    d = paired_difference(ours, base)
    assert table.loc["ours", "d_success_%"] == pytest.approx(d["mean"], abs=1e-3)
    assert table.loc["ours", "d_success_%_lo"] == pytest.approx(d["lo"], abs=1e-3)
    assert table.loc["ours", "thesis_collision_free_%_read"] == 68.0
    assert table.loc["pi_d", "collision_free_%_mean"] <= 1.0  # the obstacle blocks the replayed pi_d


def test_gamma_table_marks_the_rule_pick(tiny):
    """table4_1_gamma holds the three tiny gammas; at most one is ours and it obeys the stated rule."""
    store, _ = tiny
    table = registry()["table4_1_gamma"].func(store)
    np.testing.assert_allclose(table["gamma"], [0.0, 0.01, 0.3])
    assert table["ours"].sum() <= 1
    if table["ours"].any():
        pick = table[table["ours"]].iloc[0]
        near = table[(table["gamma"] > 0) & (table["success_%_mean"] >= table["success_%_mean"].max() - 2)]
        assert pick["kl_w_mean"] == near["kl_w_mean"].min()


def test_estimator_table_has_the_four_combinations(tiny):
    store, _ = tiny
    est = registry()["table4_1_estimators"].func(store)
    assert sorted(zip(est["reward_estimator"], est["expectation_term"], strict=True)) == [
        ("joint", False), ("joint", True), ("mean", False), ("mean", True)]
    assert (est["runs"] == 2).all()
    off = est[~est["expectation_term"].astype(bool)]
    np.testing.assert_allclose(off["kl_step_sample_mean"], off["epsilon_w"], rtol=1e-6)  # bounds met exactly


def test_broken_joint_table_has_every_algorithm_and_gamma(tiny):
    store, _ = tiny
    table = registry()["table4_2"].func(store)
    sweep = load_sweep("fig4_2")
    assert len(table) == len(sweep.params["algorithm"]) * len(sweep.params["gamma"])
    assert table["ours"].sum() == 1
    f4 = registry()["fig4_4"].func(store)
    assert len(f4.get_axes()) == 2


def test_report_tables_print_blanks_for_nan(tiny):
    """table4_1.md has no 'nan' (pi_d has no gamma)."""
    from mpadapt.experiments.tables import markdown

    store, _ = tiny
    text = markdown(registry()["table4_1"].func(store), digits=4)
    assert "nan" not in text.lower() and "| pi_d |  |" in text


def test_missing_runs_name_the_command(tmp_path):
    entries = registry()
    assert {"fig3_3", "fig4_1", "table4_1", "table4_1_gamma", "fig4_1_tradeoff", "table4_1_estimators", "fig4_2",
            "fig4_3", "fig4_4", "table4_2", "hole_reach_demos"} <= set(entries)
    for entry in entries.values():
        with pytest.raises(MissingRuns):
            entry.func(Store(tmp_path))
        assert entry.command.startswith("mpadapt run -m +experiment=")


def test_conf_copy_is_complete(tiny):
    _, conf = tiny
    assert sorted(p.name for p in (conf / "experiment").iterdir()) == sorted(
        p.name for p in (Path(CONF) / "experiment").iterdir())


def test_table3_3_holds_the_stored_final_kls(tiny):
    """table3_3: one row per swept gamma, its KL the last iteration's kl_target of that gamma's run."""
    store, _ = tiny
    table = registry()["table3_3"].func(store)
    np.testing.assert_allclose(table["gamma"], sorted(float(g) for g in load_sweep("fig3_3").params["gamma"]))
    runs = store.runs_frame()
    runs = runs[runs["task.name"] == "toy_gamma"]
    m = store.read_table("metrics", list(runs["run_id"])).sort_values("iteration").groupby("run_id").tail(1)
    m = m.merge(runs[["run_id", "gamma"]], on="run_id").groupby("gamma")["kl_target"].mean()
    np.testing.assert_allclose(table["kl_target"], m.sort_index().to_numpy(), rtol=1e-3)
