"""experiments/fig4_1.py on the tiny store: the trade-off figure's points are the stored rates and KLs."""

import matplotlib
import numpy as np

matplotlib.use("Agg")

from mpadapt.experiments.sweeps import load_sweep, select_sweep  # noqa: E402

from .artists import errorbar_xy  # noqa: E402


def test_tradeoff_points_are_the_stored_rates_against_the_stored_kls(small, drawn):
    """Each point of fig4_1_tradeoff, read back from the figure, is (mean over the gamma's runs of the last
    kl_target (panel a) or kl_traj (b) in metrics.parquet, mean of 100 x pi+'s success_rate (dots) or
    collision_free_rate (squares) in eval.parquet), one point per gamma of the sweep (1e-12).  Fails if a
    panel plots pi*'s rates instead of pi+'s or the KL of pi+ (kl_combined) instead of pi*'s.  (On this store
    the success and collision-free rates are equal, so swapping those two goes unnoticed here.)"""
    runs = select_sweep(small, load_sweep("fig4_1_gamma"))
    ids = list(runs["run_id"])
    gamma = runs.set_index("run_id")["gamma"].astype(float)
    last = small.read_table("metrics", ids).sort_values("iteration").groupby("run_id").tail(1).set_index("run_id")
    ev = small.read_table("eval", ids)
    comb = ev[ev["policy"] == "combined"].set_index("run_id")
    per_run = last[["kl_target", "kl_traj"]].join(100 * comb[["success_rate", "collision_free_rate"]])
    means = per_run.groupby(gamma.reindex(per_run.index)).mean().sort_index()
    assert len(means) == len(load_sweep("fig4_1_gamma").params["gamma"])
    axes = drawn["fig4_1_tradeoff"].get_axes()
    for ax, kl in zip(axes, ("kl_target", "kl_traj"), strict=True):
        for label, rate in (("success (collision free, tip within tolerance)", "success_rate"),
                            ("collision free", "collision_free_rate")):
            np.testing.assert_allclose(errorbar_xy(ax, label), means[[kl, rate]].to_numpy(), rtol=1e-12)
