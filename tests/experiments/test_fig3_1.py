"""Figure 3.1 and table3_1 on the tiny store: combination (eq. 2.10) reaches the corner, blending (A.10-A.11)
misses it, and the drawn paths are eq. 2.10 of the stored primitives."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import mpadapt.experiments.fig3_1  # noqa: E402, F401  (registers its entries even where _MODULES lacks them)
from mpadapt.experiments.sweeps import load_sweep  # noqa: E402
from mpadapt.tasks.combination_task import PrimitiveCombination  # noqa: E402

from .pixels import pixels as _image  # noqa: E402


def test_table3_1_combination_reaches_the_corner_and_blending_misses_it(small, drawn):
    table = drawn["table3_1"].set_index("name")
    assert table.loc["combine a=1", "corner_distance_end"] < 0.02
    # a = 0.5 is the average: (0.5 * 0.991, 0.5 * 0.991), sqrt(2) * (1 - 0.4956) from the corner
    np.testing.assert_allclose(table.loc["combine a=0.5", ["end_x", "end_y"]].astype(float), 0.4956, atol=1e-3)
    assert table.loc["combine a=0.5", "corner_distance_end"] == pytest.approx(0.7133, abs=1e-3)
    d = table[table["method"] == "combine"].loc[[f"combine a={a:g}" for a in (0.25, 0.5, 0.75, 1.0)],
                                                 "corner_distance_end"]
    assert np.all(np.diff(d.to_numpy()) < 0)  # reaches further with a larger magnitude
    blends = table[table["method"] == "blend"]
    assert len(blends) == 3 and (blends["corner_distance_min"] > 1.2).all()  # never gets near the corner
    assert table.loc["e)", "end_x"] < 0.1 and table.loc["e)", "end_y"] > 0.95  # the detour ends on "up"


def test_blend_equals_the_precision_weighted_mean_per_dimension(small, drawn):
    """A.10-A.11 at the last step, recomputed by hand: the blocks of x and y are independent, so each
    coordinate is the precision-weighted mean of the two primitives' coordinates."""
    table = drawn["table3_1"].set_index("name")
    task = PrimitiveCombination()
    phi = task.basis.phi[-1]
    n = task.basis.n_basis

    def moments(policy, dof):
        sl = slice(dof * n, (dof + 1) * n)
        return phi @ policy.mean[sl], phi @ policy.cov[sl, sl] @ phi

    for a in (0.25, 0.5):
        end = []
        for dof in (0, 1):
            (m1, v1), (m2, v2) = moments(task.right, dof), moments(task.up, dof)
            end.append((a * m1 / v1 + (1 - a) * m2 / v2) / (a / v1 + (1 - a) / v2))
        np.testing.assert_allclose(table.loc[f"blend a={a:g}", ["end_x", "end_y"]].astype(float), end, rtol=1e-9)


def test_fig3_1_draws_its_panels(small, drawn):
    fig = drawn["fig3_1"]
    axes = fig.get_axes()
    assert len(axes) == 9  # a, b, f, c-e and the three activation plots
    assert sum(ax.get_xlabel() == "x (reach units)" for ax in axes) == 6
    assert _image(fig).std() > 10


def test_fig3_1_paths_are_eq_2_10_of_the_stored_primitives(small, drawn):
    """Panel b's mean paths, read back from the figure, are Phi @ the eq. 2.10 mean of the stored primitives with
    constant activation a (x weights a right + (1 - a) up, y weights (1 - a) right + a up), for every a of the
    experiment file (1e-12).  Fails if the combination swaps its two policies (the thesis's printed mean) or a
    path is drawn from another a."""
    runs = small.runs_frame()
    rid = runs[runs["task.name"] == "combination"].sort_values("repeat")["run_id"].iloc[0]
    right, up = small.policies(rid)["init"], small.policies(rid)["demo"]
    task = PrimitiveCombination()
    phi, n = task.basis.phi, task.basis.n_basis
    panel = next(ax for ax in drawn["fig3_1"].get_axes() if ax.get_title().startswith("b) "))
    by_label = {ln.get_label(): ln for ln in panel.get_lines()}
    for a in load_sweep("fig3_1").report["constant_activations"]:
        w_x = a * right.mean[:n] + (1 - a) * up.mean[:n]
        w_y = (1 - a) * right.mean[n:] + a * up.mean[n:]
        np.testing.assert_allclose(by_label[f"a = {a:g}"].get_xydata(), np.c_[phi @ w_x, phi @ w_y],
                                   rtol=0, atol=1e-12)
