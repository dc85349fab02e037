"""mpadapt plot: the drawn lines and bands read back from the figure's artists equal the store's numbers."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from mpadapt.cli.errors import CliError  # noqa: E402
from mpadapt.cli.plot import main as plot_main  # noqa: E402
from mpadapt.experiments.run_plots import PlotError, draw_curves  # noqa: E402
from mpadapt.filters import select_runs  # noqa: E402


def _band(collection):
    """(x, lower, upper) of a fill_between PolyCollection: its outline runs along the lower edge, then back."""
    xy = collection.get_paths()[0].vertices
    x = np.unique(xy[:, 0])
    lower = np.array([xy[xy[:, 0] == v, 1].min() for v in x])
    upper = np.array([xy[xy[:, 0] == v, 1].max() for v in x])
    return x, lower, upper


def test_lines_and_bands_are_the_mean_and_std_over_each_groups_repeats(small):
    """fig4_1's tiny runs (gamma 0 and 0.01, 3 repeats each): per gamma and column, the line's y-data is the mean
    over the 3 repeats at each iteration and the band spans mean +- the sample std (ddof 1), read from the store."""
    runs = select_runs(small, ["experiment=fig4_1"])
    fig = draw_curves(small, runs, group=["gamma"])
    metrics = small.read_table("metrics", list(runs["run_id"]))
    gamma = runs.set_index("run_id")["gamma"]
    metrics["gamma"] = metrics["run_id"].map(gamma)
    axes = [ax for ax in fig.get_axes() if ax.get_visible()]
    assert [ax.get_ylabel() for ax in axes] == ["reward (mean of the samples)", "KL(pi || pi_d), weights",
                                                "kl_traj (nats per step)", "success rate", "collision rate"]
    columns = ["reward_mean", "kl_target", "kl_traj", "success_rate", "collision_rate"]
    for ax, col in zip(axes, columns, strict=True):
        assert [line.get_label() for line in ax.get_lines()] == ["gamma=0 (3 runs)", "gamma=0.01 (3 runs)"]
        for line, band, g in zip(ax.get_lines(), ax.collections, (0.0, 0.01), strict=True):
            want = metrics[metrics["gamma"] == g].groupby("iteration")[col]
            np.testing.assert_allclose(line.get_xdata(), want.mean().index)
            np.testing.assert_allclose(line.get_ydata(), want.mean().values, rtol=1e-12)
            x, lower, upper = _band(band)
            np.testing.assert_allclose(x, want.mean().index)
            np.testing.assert_allclose(lower, (want.mean() - want.std(ddof=1)).values, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(upper, (want.mean() + want.std(ddof=1)).values, rtol=1e-9, atol=1e-12)
    assert "6 runs" in fig.get_suptitle()


def test_the_default_groups_are_the_keys_that_differ_and_y_picks_columns(small):
    """Without --group the groups are the varying keys (fig3_3: gamma; seed and repeat tell repeats apart)."""
    runs = select_runs(small, ["experiment=fig3_3"])
    fig = draw_curves(small, runs, y=["kl_target"])
    (ax,) = [a for a in fig.get_axes() if a.get_visible()]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == [f"gamma={g:g} (1 run)" for g in sorted(runs["gamma"])]
    assert not ax.collections  # one run per gamma: no band


@pytest.mark.parametrize("kwargs, message", [
    ({"y": ["kl_targt"]}, r"^--y kl_targt: the runs' metrics have no numeric column 'kl_targt'; did you mean "
                          r"kl_target\?"),
    ({"y": ["update"]}, r"^--y update: the runs' metrics have no numeric column 'update'"),
    ({"group": ["gama"]}, r"^--group gama: the selected runs have no key 'gama'; did you mean gamma\?"),
    ({"y": ["collision_rate"]}, r"^--y collision_rate: no selected run has a value of collision_rate"),
])
def test_unknown_columns_and_keys_are_one_line(small, kwargs, message):
    runs = select_runs(small, ["experiment=fig3_3"])  # the toy task has no collisions
    with pytest.raises(PlotError, match=message):
        draw_curves(small, runs, **kwargs)


def test_the_command_writes_png_and_pdf_and_explains_bad_input(small, tmp_path, capsys):
    plot_main([f"results_dir={small.root}", "experiment=fig4_1", "--group", "gamma", "--out", str(tmp_path),
               "--y", "kl_target,success_rate"])
    out = capsys.readouterr().out
    png, pdf = tmp_path / "plot_experiment=fig4_1_by_gamma.png", tmp_path / "plot_experiment=fig4_1_by_gamma.pdf"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and pdf.read_bytes()[:5] == b"%PDF-"
    assert out == (f"plot: 6 runs in 2 groups (gamma=0; gamma=0.01), kl_target, success_rate -> {png}, {pdf}\n")
    with pytest.raises(CliError, match=r"^no runs in .* match gamma=7: gamma=7 matches none of the \d+ runs"):
        plot_main([f"results_dir={small.root}", "gamma=7", "--out", str(tmp_path)])
    with pytest.raises(CliError, match=r"^filter .*gamma=abc"):
        plot_main([f"results_dir={small.root}", "gamma=abc", "--out", str(tmp_path)])
