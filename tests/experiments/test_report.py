"""Figure and table functions read the store and show what it holds (small stores made by the runner)."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from omegaconf import OmegaConf  # noqa: E402

from cli.run import run_one  # noqa: E402
from cli.validate import validate  # noqa: E402
from experiments import MissingRuns, registry  # noqa: E402
from experiments.selection import TASK_CONF  # noqa: E402
from experiments.sweeps import load_sweep  # noqa: E402
from mpadapt.store import Store  # noqa: E402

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
    """Full-size runs, few repeats: fig4_1 (gamma 0 and ours, 2 repeats; they are fig4_1_gamma and
    fig4_1_estimators runs too) and the broken joint (ours' gamma and REPS)."""
    root = tmp_path_factory.mktemp("hole")
    ours = [float(g) for g in load_sweep("fig4_1").params["gamma"] if float(g) > 0][0]
    for gamma in (0.0, ours):
        for rep in range(2):
            _run(root, {"name": "hole_reach"}, gamma=gamma, n_samples=250, n_iterations=40, repeat=rep)
    # a run of another gamma (in the gamma sweep) and of another epsilon must not leak into Figure 4.1
    _run(root, {"name": "hole_reach"}, gamma=0.3, n_samples=250, n_iterations=40)
    _run(root, {"name": "hole_reach"}, gamma=ours, n_samples=250, n_iterations=40, epsilon_w=0.5, epsilon_a=0.5)
    bj = {"name": "hole_reach_broken_joint"}
    _run(root, bj, gamma=0.03, n_samples=2500, n_iterations=30)
    _run(root, bj, algorithm="reps", gamma=0.0, n_samples=2500, n_iterations=30)
    return Store(root)


def test_missing_runs_name_the_command(tmp_path):
    entries = registry()
    assert {"fig3_3", "fig4_1", "table4_1", "table4_1_gamma", "fig4_1_tradeoff", "table4_1_estimators", "fig4_2",
            "fig4_3", "fig4_4", "table4_2", "hole_reach_demos"} <= set(entries)
    for entry in entries.values():
        with pytest.raises(MissingRuns):
            entry.func(Store(tmp_path))
        assert entry.command.startswith("mpadapt run -m +experiment=")


@pytest.mark.slow
def test_table4_1_numbers_are_the_stored_rates(hole_store):
    """Rates are the stored eval rates; the paired difference is the mean of the per-seed differences."""
    table = registry()["table4_1"].func(hole_store).set_index("policy")
    ev = hole_store.read_table("eval")
    runs = hole_store.runs_frame().set_index("run_id")
    ev = ev[ev["run_id"].map(runs["task.name"]) == "hole_reach"]
    ours_gamma = table.loc["ours", "gamma"]
    base = (runs["gamma"] == 0.0) & (runs["epsilon_w"] == 0.25)
    chosen = (runs["gamma"] == ours_gamma) & (runs["epsilon_w"] == 0.25)
    comb = ev[ev["policy"] == "combined"].set_index("run_id")
    ours = comb[comb.index.map(chosen)]
    zero = comb[comb.index.map(base)]
    row = table.loc["ours"]
    assert row["collision_free_%_mean"] == pytest.approx(100 * ours["collision_free_rate"].mean(), abs=1e-3)
    assert row["success_%_mean"] == pytest.approx(100 * ours["success_rate"].mean(), abs=1e-3)
    rep = runs["repeat"]
    d = [100 * (ours.loc[ours.index[rep[ours.index] == r], "success_rate"].iloc[0]
                - zero.loc[zero.index[rep[zero.index] == r], "success_rate"].iloc[0]) for r in (0, 1)]
    assert row["d_success_%"] == pytest.approx(np.mean(d), abs=1e-3)
    assert row["d_success_%_lo"] <= row["d_success_%"] <= row["d_success_%_hi"]
    assert row["runs"] == 2 and row["pairs"] == 2 and row["thesis_collision_free_%_read"] == 68.0
    assert table.loc["pi_d", "collision_free_%_mean"] <= 1.0  # the obstacle blocks the replayed pi_d (issue 7)


@pytest.mark.slow
def test_gamma_table_and_tradeoff_figure(hole_store):
    """The two stored gammas of the sweep appear with their KLs; the rule marks one of them; two panels."""
    entries = registry()
    table = entries["table4_1_gamma"].func(hole_store)
    ours = [float(g) for g in load_sweep("fig4_1").params["gamma"] if float(g) > 0][0]
    np.testing.assert_allclose(table["gamma"], [0.0, ours, 0.3])  # the sweep's gammas that the store holds
    assert list(table["runs"]) == [2, 2, 1]
    assert table["ours"].sum() <= 1
    fig = entries["fig4_1_tradeoff"].func(hole_store)
    assert len(fig.get_axes()) == 2
    est = entries["table4_1_estimators"].func(hole_store)
    assert list(est["reward_estimator"]) == ["joint"] and bool(est["expectation_term"].iloc[0])


@pytest.mark.slow
def test_fig4_1_draws_three_scenes_with_the_stored_rates(hole_store):
    fig = registry()["fig4_1"].func(hole_store)
    axes = fig.get_axes()
    assert len(axes) == 3
    ev = hole_store.read_table("eval")
    demo_rate = ev[ev["policy"] == "demo_replay"]["collision_free_rate"].iloc[0]
    assert f"{100 * demo_rate:.1f} % of 500 samples collision free" in axes[0].get_title()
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
    from experiments.hole_reach_store import stored_basis, task_of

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
