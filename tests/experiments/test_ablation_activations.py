"""The activation ablation (table_activations_ablation, fig_activations_ablation) on the tiny store, which holds
half of each study's factorial (task.activation_cost fixed at 0)."""

import shutil

import numpy as np

from mpadapt.store import Store

from .artists import points


def test_the_table_has_one_row_per_setting_in_the_store_and_pairs_with_the_thesis_setting(drawn):
    table = drawn["table_activations_ablation"]
    wipe = table[table["experiment"] == "activations_wipe"]
    assert len(wipe) == 8 and (wipe["activation_cost"] == 0).all()  # 2 kinds x 2 priors x 2 switch costs
    base = wipe[wipe["setting"] == "per_basis"].iloc[0]
    assert base["d_success"] == 0 and base["d_success_lo"] == 0  # the thesis's setting against itself


def test_the_figure_draws_the_tables_means(drawn):
    fig = drawn["fig_activations_ablation"]
    table = drawn["table_activations_ablation"]
    axes = fig.get_axes()
    assert axes[0].get_title(loc="left") == ("table wiping (4.2): conf/experiment/activations_wipe.yaml, "
                                             "2 repeats per setting")  # the tiny sweep is complete
    wipe = table[table["experiment"] == "activations_wipe"]
    # each errorbar's centre: (activation_outside mean, success mean) on the left, (match mean, success) right
    for ax, col in ((axes[0], "activation_outside_mean"), (axes[1], "match_mean")):
        drawn_points = sorted(map(tuple, points(ax, "o")))
        expected = sorted(zip(wipe[col], wipe["success_mean"], strict=True))
        np.testing.assert_allclose(drawn_points, expected, rtol=1e-3, atol=1e-3)  # the table has 4 digits


def test_a_study_with_settings_missing_says_how_many_and_the_command(tiny, tmp_path):
    """Two runs (one setting) of the table-wiping study removed by hand: its panel says 7 of 8 and how to make
    the rest, instead of passing for the whole factorial."""
    from mpadapt.experiments.ablation_activations import fig_activations_ablation, per_run

    store, _ = tiny
    root = tmp_path / "store"
    frame = per_run(store, "activations_wipe")
    gone = set(frame[frame["setting"] == "sigmoid_diff + prior + switch"]["run_id"])
    assert len(gone) == 2
    studies = ("activations_wipe", "activations_obstacle", "activations_broken")
    kept = {rid for study in studies for rid in per_run(store, study)["run_id"]} - gone
    for rid in kept:  # the three studies' runs only (a copy of the whole tiny store is 122 MB)
        shutil.copytree(store.root / "runs" / rid, root / "runs" / rid)
    try:
        fig = fig_activations_ablation(Store(root))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    assert fig.get_axes()[0].get_title(loc="left").endswith(
        "2 repeats per setting; 7 of 8 settings in the store (mpadapt run -m +experiment=activations_wipe makes "
        "the rest)")
    assert len(points(fig.get_axes()[0], "o")) == 7
