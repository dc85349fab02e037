"""What full-size runs must show (issue 7), read through the figure functions; the rest is in test_report_tiny.py."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from omegaconf import OmegaConf  # noqa: E402

from mpadapt.configs import PACKAGED_CONF  # noqa: E402
from mpadapt.experiment import normalise as validate  # noqa: E402
from mpadapt.experiment import run_one  # noqa: E402
from mpadapt.experiments import registry  # noqa: E402
from mpadapt.experiments.sweeps import load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402

BASE = {"epsilon": 0.25, "epsilon_w": 0.25, "epsilon_a": 0.25, "delta": 0.9, "eval_samples": 500, "seed": 0,
        "repeats": 1, "n_jobs": 1, "verbose": 0, "dask_address": None, "experiment": None}


def _run(root, task, algorithm="adapter", repeat=0, **kw):
    task = dict(OmegaConf.to_container(OmegaConf.load(PACKAGED_CONF / "task" / f"{task['name']}.yaml")), **task)
    algo = {"name": algorithm}
    if algorithm == "adapter":
        algo.update(reward_estimator="joint", expectation_term=True, delta_a=0.0)
    cfg = dict(BASE, task=task, algorithm=algo, results_dir=str(root))
    cfg.update(kw)
    return run_one(validate(cfg), repeat, verbose=0)


@pytest.fixture(scope="module")
def hole_store(tmp_path_factory):
    """Full-size runs, one repeat each: fig4_1's gamma = 0 and ours, and the broken joint's ours and REPS."""
    root = tmp_path_factory.mktemp("hole")
    ours = [float(g) for g in load_sweep("fig4_1").params["gamma"] if float(g) > 0][0]
    for gamma in (0.0, ours):
        _run(root, {"name": "hole_reach"}, gamma=gamma, n_samples=250, n_iterations=40)
    bj = {"name": "hole_reach_broken_joint"}
    _run(root, bj, gamma=0.03, n_samples=2500, n_iterations=30)
    _run(root, bj, algorithm="reps", gamma=0.0, n_samples=2500, n_iterations=30)
    return Store(root)


@pytest.mark.slow
def test_fig4_1_draws_three_scenes_with_the_stored_rates(hole_store):
    fig = registry()["fig4_1"].func(hole_store)
    axes = fig.get_axes()
    assert len(axes) == 3
    ev = hole_store.read_table("eval")
    demo_rate = ev[ev["policy"] == "demo_replay"]["collision_free_rate"].iloc[0]
    assert f"collision free {100 * demo_rate:.1f} +- 0.0 %" in axes[0].get_title()  # one repeat: std 0
    assert "runs of 500 samples each" in axes[0].get_title()
    assert all(len(ax.lines) > 10 and len(ax.patches) >= 2 for ax in axes)  # arm poses, ground and obstacle


@pytest.mark.slow
def test_broken_joint_figures(hole_store):
    entries = registry()
    f2, f3, f4 = (entries[n].func(hole_store) for n in ("fig4_2", "fig4_3", "fig4_4"))
    assert len(f2.get_axes()) == 3 and len(f3.get_axes()) == 5
    broken = f3.get_axes()[-1]
    ours_line = broken.lines[1].get_ydata()  # pi+ of the broken joint stays at zero
    np.testing.assert_allclose(ours_line, 0.0, atol=1e-12)
    ax = f4.get_axes()[0]
    ours, reps = ax.lines[0].get_ydata(), ax.lines[1].get_ydata()
    assert len(ours) == 30 and ours[-1] < reps[-1]  # Figure 4.4: the bounded case ends with the lower KL


@pytest.mark.slow
def test_broken_joint_ours_keeps_start_and_reaches_hole(hole_store):
    """Issue 7: ours ends within 0.06 m of the hole bottom, starts within 0.03 rad, and has a lower KL than REPS."""
    table = registry()["table4_2"].func(hole_store)
    ours = table[table["ours"]].iloc[0]
    reps = table[(table["algorithm"] == "reps") & (table["gamma"] == 0.0)].iloc[0]
    assert ours["goal_distance_mean"] <= 0.06 and ours["start_deviation_mean"] <= 0.03
    assert ours["kl_mean"] < reps["kl_mean"]
    assert ours["goal_distance_mean"] < table["demo_goal_distance_broken_arm"].iloc[0] - 0.03


@pytest.mark.slow
def test_rescoring_from_the_store_alone(hole_store):
    """Sample the stored pi+ and map it through the stored basis: the collision-free rate agrees with eval."""
    from mpadapt.experiments.stored_trajectories import stored_basis, task_of

    runs = hole_store.runs_frame()
    rid = runs[(runs["task.name"] == "hole_reach") & (runs["gamma"] > 0) & (runs["gamma"] < 0.3)
               & (runs["epsilon_w"] == 0.25)]["run_id"].iloc[0]
    phi = stored_basis(hole_store, rid)
    assert phi.shape == (200, 10)
    task = task_of(hole_store, rid)
    np.testing.assert_allclose(phi, task.basis.phi)
    pol = hole_store.policies(rid)["combined"]
    w = pol.sample(2000, np.random.default_rng(0))
    rate = 1 - task.evaluate(w)["collision"].mean()
    stored = hole_store.read_table("eval", [rid]).set_index("policy").loc["combined", "collision_free_rate"]
    # stored rate from 500 samples, ours from 2000: binomial sd of the difference <= 0.025; 4 sd
    assert rate == pytest.approx(stored, abs=0.1)
    # the stored trajectory KLs are those of the stored policies (no hidden state)
    from mpadapt.primitives import trajectory_kl
    pols = hole_store.policies(rid)
    last = hole_store.read_table("metrics", [rid]).sort_values("iteration").iloc[-1]
    assert last["kl_traj"] == pytest.approx(trajectory_kl(phi, pols["optimized"], pols["demo"], 5), rel=1e-9)
    assert last["kl_target"] == pytest.approx(pols["optimized"].kl(pols["demo"]), rel=1e-9)
    ev = hole_store.read_table("eval", [rid]).set_index("policy")
    assert ev.loc["combined", "kl_traj"] == pytest.approx(trajectory_kl(phi, pols["combined"], pols["demo"], 5),
                                                          rel=1e-9)
