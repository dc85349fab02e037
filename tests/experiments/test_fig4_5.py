"""experiments/fig4_5.py on the tiny store: the joint panels of Figure 4.5 plot the stored policies."""

import matplotlib
import numpy as np

matplotlib.use("Agg")

from mpadapt.experiments.sweeps import load_sweep, select_sweep  # noqa: E402


def test_fig4_5_joint_panels_are_phi_times_the_stored_weights(small, drawn):
    """The seven joint panels, read back from the figure, hold Phi @ each joint's block of the stored mean of
    pi_d (replayed) and of pi+ of the first repeat of ours (the Adapter at the file's ours_gamma), to 1e-12.
    Fails if a panel draws another joint's block, another repeat, or pi* where pi+ belongs."""
    sweep = load_sweep("fig4_5")
    runs = select_sweep(small, sweep)
    ours = runs[(runs["algorithm.name"] == "adapter")
                & np.isclose(runs["gamma"].astype(float), float(sweep.report.get("ours_gamma", 1e-3)))]
    first = ours.sort_values(["seed", "repeat"])["run_id"].iloc[0]
    phi = np.stack(small.read_table("basis", [first]).sort_values("step")["phi"].to_numpy())
    pols = small.policies(first)
    expected = {name: phi @ pols[name].mean.reshape(-1, phi.shape[1]).T for name in ("demo_replay", "combined")}
    panels = [ax for ax in drawn["fig4_5"].get_axes() if ax.get_ylabel().startswith("q")]
    assert [ax.get_ylabel() for ax in panels] == [f"q{j}" for j in range(1, 8)]
    for j, ax in enumerate(panels):
        got = {ln.get_label(): np.asarray(ln.get_ydata()) for ln in ax.get_lines()}
        np.testing.assert_allclose(got["pi_d"], expected["demo_replay"][:, j], rtol=0, atol=1e-12)
        np.testing.assert_allclose(got["pi+"], expected["combined"][:, j], rtol=0, atol=1e-12)
