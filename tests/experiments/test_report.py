"""Figure and table functions read the store and show what it holds (small stores made by the runner)."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from cli.run import run_one  # noqa: E402
from cli.validate import validate  # noqa: E402
from experiments import MissingRuns, registry  # noqa: E402
from experiments.selection import TASK_CONF  # noqa: E402
from mpadapt.store import Store  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

BASE = {"epsilon": 0.25, "epsilon_w": 0.25, "epsilon_a": 0.25, "delta": 0.9, "eval_samples": 500, "seed": 0,
        "repeats": 1, "n_jobs": 1, "verbose": 0, "dask_address": None, "experiment": None}


def _run(root, task, algorithm="adapter", repeat=0, **kw):
    task = dict(OmegaConf.to_container(OmegaConf.load(TASK_CONF / f"{task['name']}.yaml")), **task)
    algo = {"name": algorithm}
    if algorithm == "adapter":
        algo.update(reward_estimator="joint", expectation_term=True, delta_a=0.0)
    cfg = dict(BASE, task=task, algorithm=algo, results_dir=str(root))
    cfg.update(kw)
    return run_one(validate(cfg), repeat, verbose=0)


@pytest.fixture(scope="module")
def hole_store(tmp_path_factory):
    root = tmp_path_factory.mktemp("hole")
    for gamma in (0.0, 1e-6):
        for rep in range(2):
            _run(root, {"name": "hole_reach"}, gamma=gamma, n_samples=250, n_iterations=40, repeat=rep)
    # runs of the gamma sweep and of another epsilon must not leak into Figure 4.1
    _run(root, {"name": "hole_reach"}, gamma=1e-7, n_samples=250, n_iterations=40)
    _run(root, {"name": "hole_reach"}, gamma=1e-6, n_samples=250, n_iterations=40, epsilon_w=0.5, epsilon_a=0.5)
    bj = {"name": "hole_reach_broken_joint"}
    _run(root, bj, gamma=50.0, n_samples=2500, n_iterations=30)
    _run(root, bj, algorithm="reps", gamma=0.0, n_samples=2500, n_iterations=30)
    return Store(root)


def test_missing_runs_name_the_command(tmp_path):
    entries = registry()
    assert {"fig3_3", "fig4_1", "table4_1", "fig4_2", "fig4_3", "fig4_4", "hole_reach_demos"} <= set(entries)
    for entry in entries.values():
        with pytest.raises(MissingRuns):
            entry.func(Store(tmp_path))
        assert entry.command.startswith("mpadapt run -m +experiment=")


def test_table4_1_numbers_are_the_stored_rates(hole_store):
    table = registry()["table4_1"].func(hole_store)
    ev = hole_store.read_table("eval")
    runs = hole_store.runs_frame().set_index("run_id")
    ev = ev[ev["run_id"].map(runs["task.name"]) == "hole_reach"]
    chosen = (runs["gamma"] == 1e-6) & (runs["epsilon_w"] == 0.25)
    ours = ev[(ev["policy"] == "combined") & ev["run_id"].map(chosen)]["collision_free_rate"]
    row = table.set_index("policy").loc["ours"]
    assert row["collision_free_%_mean"] == pytest.approx(100 * ours.mean(), abs=0.01)
    assert row["runs"] == 2 and row["thesis_%"] == 68.0
    demo = table.set_index("policy").loc["demonstrations (pi_d)"]
    assert demo["collision_free_%_mean"] <= 1.0  # the obstacle blocks pi_d (issue: at most 1 %)


def test_fig4_1_draws_three_scenes_with_the_stored_rates(hole_store):
    fig = registry()["fig4_1"].func(hole_store)
    axes = fig.get_axes()
    assert len(axes) == 3
    ev = hole_store.read_table("eval")
    demo_rate = ev[ev["policy"] == "demo"]["collision_free_rate"].iloc[0]
    assert f"{100 * demo_rate:.1f} % of 500 samples collision free" in axes[0].get_title()
    assert all(len(ax.lines) > 10 and len(ax.patches) >= 2 for ax in axes)  # arm poses, ground and obstacle


def test_broken_joint_figures(hole_store):
    entries = registry()
    f2, f3, f4 = (entries[n].func(hole_store) for n in ("fig4_2", "fig4_3", "fig4_4"))
    assert len(f2.get_axes()) == 3 and len(f3.get_axes()) == 5
    broken = f3.get_axes()[-1]
    ours_line = broken.lines[1].get_ydata()  # pi+ of the broken joint stays at zero
    np.testing.assert_allclose(ours_line, 0.0, atol=1e-12)
    (ax,) = f4.get_axes()
    ours, reps = ax.lines[0].get_ydata(), ax.lines[1].get_ydata()
    assert len(ours) == 30 and ours[-1] < reps[-1]  # Figure 4.4: the bounded case ends with the lower KL


def test_broken_joint_ours_keeps_start_and_reaches_hole(hole_store):
    runs = hole_store.runs_frame()
    ours = runs[(runs["task.name"] == "hole_reach_broken_joint") & (runs["algorithm.name"] == "adapter")]
    ev = hole_store.read_table("eval", list(ours["run_id"])).set_index("policy").loc["combined"]
    assert ev["start_deviation_at_mean"] < 0.05  # rad, working joints (issue 4 goal)
    assert ev["goal_distance_at_mean"] < 0.15  # m


def test_rescoring_from_the_store_alone(hole_store):
    """Sample the stored pi+ and map it through the stored basis: the collision-free rate agrees with eval."""
    from experiments.hole_reach_store import stored_basis, task_of

    runs = hole_store.runs_frame()
    rid = runs[(runs["task.name"] == "hole_reach") & (runs["gamma"] == 1e-6) & (runs["epsilon_w"] == 0.25)]["run_id"].iloc[0]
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
