"""Figure 3.3 on the tiny store: the markers and KL lines are the stored final means and per-iteration KLs."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import mpadapt.experiments.fig3_3  # noqa: E402, F401  (registers its entries even where _MODULES lacks them)
from mpadapt.experiments import MissingRuns, registry  # noqa: E402
from mpadapt.store import Store  # noqa: E402

from .artists import points, same_rows  # noqa: E402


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


def test_missing_runs_name_the_command(tmp_path):
    """On an empty store fig3_3 and table3_3 name the command that makes their runs."""
    for name in ("fig3_3", "table3_3"):
        with pytest.raises(MissingRuns, match=r"mpadapt run -m \+experiment=fig3_3"):
            registry()[name].func(Store(tmp_path))
