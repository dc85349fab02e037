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

from mpadapt.experiments import CannotDraw, MissingRuns, registry  # noqa: E402
from mpadapt.experiments.stats import paired_difference  # noqa: E402
from mpadapt.experiments.sweeps import CONF, load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402

from .pixels import pixels as _image  # noqa: E402


@pytest.mark.parametrize("name", sorted(registry()))
def test_every_entry_draws_from_the_tiny_store(drawn, name):
    """Each figure is a non-blank image (pixel std) whose data axes are labelled (a rendered picture, an axes
    holding only an image, needs none), each table a non-empty DataFrame; one test per registered entry (so that
    the xdist workers share the drawing)."""
    out = drawn[name]
    if isinstance(out, CannotDraw):  # MuJoCo cannot render in this process (the report lists it as skipped)
        assert name == "fig4_5_render" and out.install, (name, out)
        return
    if registry()[name].kind == "figure":
        assert out.get_axes(), name
        assert _image(out).std() > 20, name  # not blank: white is 255 everywhere
        for ax in out.get_axes():
            picture = ax.images and not (ax.lines or ax.collections or ax.patches)
            if ax.get_visible() and ax.has_data() and ax.get_label() != "<colorbar>" and not picture:
                assert ax.get_xlabel() or ax.get_ylabel(), (name, ax.get_title())
    else:
        assert len(out) > 0, name


def test_multi_repeat_figures_say_how_many_runs(drawn):
    """A figure drawn from several repeats names their number somewhere in its text (titles, legends)."""
    for name in ("fig2_1", "fig3_3", "fig3_4", "fig4_1", "fig4_1_activations", "fig4_2", "fig4_2_activations",
                 "fig4_3", "fig4_4", "fig4_1_tradeoff"):
        fig = drawn[name]
        texts = [fig.get_suptitle()] + [t.get_text() for ax in fig.get_axes() for t in
                                         [ax.title, *(ax.get_legend().get_texts() if ax.get_legend() else [])]]
        texts += [t.get_text() for leg in fig.legends for t in leg.get_texts()]
        assert any(w in " ".join(texts) for w in ("repeat", "runs", " run")), name


def test_fig4_1_titles_hold_the_table_numbers(drawn):
    """The representative panel says which repeat it draws; its rates are table4_1's (mean over repeats)."""
    fig, table = drawn["fig4_1"], drawn["table4_1"].set_index("policy")
    title = fig.get_axes()[2].get_title()
    assert "median of" in title and "repeat" in title
    assert f"successful {table.loc['ours', 'success_%_mean']:.1f} +-" in title
    legend = [t.get_text() for t in fig.get_axes()[1].get_legend().get_texts()]
    assert any("fading" in t for t in legend) and any("tip path" in t for t in legend)


def test_activation_figures_show_every_repeat_and_the_used_values(tiny, drawn):
    """fig4_1_activations: per gamma one thin line per repeat in a) and b), values in b) in [0, 1] (binarised:
    0 or 1 per repeat, pinned ends 0 = pi_d), one image row per repeat in b)."""
    from mpadapt.experiments.fig_activations import activations

    store, _ = tiny
    runs = store.runs_frame()
    ids = list(runs[(runs["task.name"] == "hole_reach") & (runs["n_samples"] == 30) & (runs["gamma"] == 0)
                    & (runs["repeat"] < 3) & (runs["algorithm.reward_estimator"] == "joint")
                    & runs["algorithm.expectation_term"].astype(bool)].sort_values("repeat")["run_id"])
    raw, used, centers, _ = activations(store, ids)
    assert raw.shape == used.shape == (3, len(centers))
    assert set(np.unique(used)) <= {0.0, 1.0} and (used[:, 0] == 0).all() and (used[:, -1] == 0).all()
    np.testing.assert_array_equal(used[:, 1:-1], (np.clip(raw[:, 1:-1], 0, 1) >= 0.5).astype(float))
    a, b = drawn["fig4_1_activations"].get_axes()[:2]
    assert len(a.get_lines()) >= 2 * 3 + 2  # every repeat, the two means and the threshold
    np.testing.assert_array_equal(b.get_images()[0].get_array()[:3], used)  # gamma = 0's repeats, one row each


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


def test_table4_1_rates_and_paired_differences_are_the_stored_ones(tiny, drawn):
    """Means are of the stored eval rates; the paired difference is the mean of the per-repeat differences."""
    store, _ = tiny
    table = drawn["table4_1"].set_index("policy")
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


def test_gamma_table_marks_the_rule_pick(tiny, drawn):
    """table4_1_gamma holds the three tiny gammas; at most one is ours and it obeys the stated rule."""
    store, _ = tiny
    table = drawn["table4_1_gamma"]
    np.testing.assert_allclose(table["gamma"], [0.0, 0.01, 0.3])
    assert table["ours"].sum() <= 1
    if table["ours"].any():
        pick = table[table["ours"]].iloc[0]
        near = table[(table["gamma"] > 0) & (table["success_%_mean"] >= table["success_%_mean"].max() - 2)]
        assert pick["kl_w_mean"] == near["kl_w_mean"].min()


def test_estimator_table_has_the_four_combinations(tiny, drawn):
    store, _ = tiny
    est = drawn["table4_1_estimators"]
    assert sorted(zip(est["reward_estimator"], est["expectation_term"], strict=True)) == [
        ("joint", False), ("joint", True), ("mean", False), ("mean", True)]
    assert (est["runs"] == 1).all()
    off = est[~est["expectation_term"].astype(bool)]
    np.testing.assert_allclose(off["kl_step_sample_mean"], off["epsilon_w"], rtol=1e-6)  # bounds met exactly


def test_broken_joint_table_has_every_algorithm_and_gamma(tiny, drawn):
    store, _ = tiny
    table = drawn["table4_2"]
    sweep = load_sweep("fig4_2")
    assert len(table) == len(sweep.params["algorithm"]) * len(sweep.params["gamma"])
    assert table["ours"].sum() == 1
    f4 = drawn["fig4_4"]
    assert len(f4.get_axes()) == 2


def test_report_tables_print_blanks_for_nan(tiny, drawn):
    """table4_1.md has no 'nan' (pi_d has no gamma)."""
    from mpadapt.experiments.tables import markdown

    store, _ = tiny
    text = markdown(drawn["table4_1"], digits=4)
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


def test_table3_3_holds_the_stored_final_kls(tiny, drawn):
    """table3_3: one row per swept gamma, its KL the last iteration's kl_target of that gamma's run."""
    store, _ = tiny
    table = drawn["table3_3"]
    np.testing.assert_allclose(table["gamma"], sorted(float(g) for g in load_sweep("fig3_3").params["gamma"]))
    runs = store.runs_frame()
    runs = runs[runs["task.name"] == "toy_gamma"]
    m = store.read_table("metrics", list(runs["run_id"])).sort_values("iteration").groupby("run_id").tail(1)
    m = m.merge(runs[["run_id", "gamma"]], on="run_id").groupby("gamma")["kl_target"].mean()
    np.testing.assert_allclose(table["kl_target"], m.sort_index().to_numpy(), rtol=1e-3)


def test_format_cell_prints_a_rounded_negative_zero_as_zero():
    import pandas as pd

    from mpadapt.experiments.tables import format_cell, markdown

    assert [format_cell(v, 4) for v in (-0.0, round(-1e-11, 4), float("nan"), 1.23456, 7, True)] == [
        "0", "0", "", "1.235", "7", "True"]
    assert "| -0 |" not in markdown(pd.DataFrame({"r": [-0.0]}), digits=4)

