"""mpadapt run through real processes: single runs, repeats, multiruns, resume, determinism, bad input."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from mpadapt.store import Store

from .conftest import REPO, run_cli

FAST = ["task=toy_gamma", "n_iterations=3", "n_samples=20", "eval_samples=50", "verbose=0"]


def test_single_run_writes_complete_run_with_schema(results):
    proc = run_cli(["run", *FAST, "gamma=1e-7"], results)
    assert proc.returncode == 0, proc.stderr
    store = Store(results)
    (rid,) = store.run_ids()
    man = store.manifest(rid)
    assert man["status"] == "complete" and man["run_id"] == rid
    cfg = man["config"]
    assert cfg["task"]["name"] == "toy_gamma" and cfg["gamma"] == 1e-7 and cfg["seed"] == 0
    assert cfg["n_samples"] == 20 and cfg["epsilon"] == 0.5 and "numpy" in man["versions"]
    assert man["rng"] == {"bit_generator": "PCG64", "seed_sequence_entropy": 0, "spawn_key": [0]}
    m = pq.read_table(results / "runs" / rid / "metrics.parquet").to_pandas()
    for col in ("run_id", "iteration", "reward_mean", "reward_max", "kl_target", "kl_combined", "kl_step",
                "eta_w", "eta_a", "ess", "collision_rate", "wall_s"):
        assert col in m.columns
    assert list(m["iteration"]) == [1, 2, 3] and m["collision_rate"].isna().all()
    pol = pq.read_table(results / "runs" / rid / "policies.parquet")
    assert set(pol.column("name").to_pylist()) == {"demo", "demo_replay", "init", "optimized", "combined", "activation"}
    assert str(pol.schema.field("mean").type) == "list<element: double>"
    demo = store.policies(rid)["demo"]
    np.testing.assert_allclose(demo.cov, 0.09 * np.eye(2))  # task.target_std = 0.3, row-major d x d
    ev = pq.read_table(results / "runs" / rid / "eval.parquet").to_pandas()
    assert set(ev["policy"]) == {"demo", "demo_replay", "optimized", "combined"} and (ev["n_samples"] == 50).all()
    # 1e-7 and 1e-07 are the same run: asking again skips it and says so
    again = run_cli(["run", *FAST[:-1], "gamma=1e-07"], results)
    assert again.returncode == 0 and "skipped" in again.stderr and store.run_ids() == [rid]


def test_repeats_are_separate_runs_and_identical_across_n_jobs(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert run_cli(["run", *FAST, "repeats=3", "n_jobs=1", "seed=4"], a).returncode == 0
    assert run_cli(["run", *FAST, "repeats=3", "n_jobs=2", "seed=4"], b).returncode == 0
    sa, sb = Store(a), Store(b)
    assert sa.run_ids() == sb.run_ids() and len(sa.run_ids()) == 3
    assert sorted(sa.runs_frame()["repeat"]) == [0, 1, 2]
    ma = sa.read_table("metrics").drop(columns="wall_s").sort_values(["run_id", "iteration"])
    mb = sb.read_table("metrics").drop(columns="wall_s").sort_values(["run_id", "iteration"])
    pd.testing.assert_frame_equal(ma.reset_index(drop=True), mb.reset_index(drop=True))
    # different repeats really differ
    assert ma.groupby("run_id")["reward_mean"].last().nunique() == 3


def test_multirun_with_two_joblib_workers(results):
    proc = run_cli(["run", "-m", *FAST, "gamma=0,0.1,1", "seed=0,1"], results)
    assert proc.returncode == 0, proc.stderr
    runs = Store(results).runs_frame()
    assert len(runs) == 6
    assert sorted(runs["gamma"].unique()) == [0.0, 0.1, 1.0] and sorted(runs["seed"].unique()) == [0, 1]
    ls = run_cli(["ls", "gamma=0.1"], results)
    assert ls.returncode == 0 and "2 runs" in ls.stdout


def test_named_experiment_and_report(results):
    proc = run_cli(["run", "-m", "+experiment=fig3_3", "verbose=0"], results)
    assert proc.returncode == 0, proc.stderr
    runs = Store(results).runs_frame()
    assert sorted(runs["gamma"]) == [0.0, 0.01, 0.1, 1.0, 10.0, 100.0]
    kl = Store(results).read_table("metrics").groupby("run_id")["kl_target"].last()
    by_gamma = runs.set_index("run_id")["gamma"]
    ordered = kl.groupby(by_gamma).mean().sort_index()
    assert ordered.iloc[0] > ordered.iloc[-1] * 100  # gamma pulls towards pi_d (Fig 3.3g)
    rep = run_cli(["report"], results)
    assert rep.returncode == 0, rep.stderr
    png = results / "report" / "fig3_3.png"
    assert png.stat().st_size > 20_000 and (results / "report" / "fig3_3.pdf").is_file()
    assert "fig4_1" not in rep.stdout or "no runs yet" in rep.stderr


def test_killed_sweep_resumes_where_it_stopped(results):
    args = ["run", "-m", "task=toy_gamma", "n_iterations=60", "n_samples=3000", "eval_samples=50",
            "gamma=0,1,10,100", "hydra.launcher.n_jobs=1", "verbose=0"]
    env = dict(os.environ, MPADAPT_RESULTS=str(results))
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", *args], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    store = Store(results)
    deadline = time.time() + 120
    while len(store.run_ids()) < 1 and time.time() < deadline:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = store.run_ids()
    assert 1 <= len(done) < 4
    for rid in done:  # what is visible is complete
        assert store.manifest(rid)["status"] == "complete"
        assert len(store.read_table("metrics", [rid])) == 60
    mtimes = {rid: (results / "runs" / rid / "manifest.json").stat().st_mtime_ns for rid in done}
    again = run_cli([*args[:-1], "verbose=1"], results)
    assert again.returncode == 0, again.stderr
    assert len(store.run_ids()) == 4
    assert again.stderr.count("already in the store, skipped") == len(done)  # finished runs are not redone
    assert all((results / "runs" / rid / "manifest.json").stat().st_mtime_ns == t for rid, t in mtimes.items())
    assert not [p for p in (results / "runs").iterdir() if p.name.startswith(".")]  # stale temp folders cleared


BAD = [
    (["task=nope"], r"task='nope' is unknown; known: .*toy_gamma"),
    (["+experiment=nope"], r"experiment='nope' is unknown; known: .*fig3_3"),
    (["gamma=-1"], r"gamma=-1 is out of range; allowed: a number >= 0"),
    (["gamma=abc"], r"gamma='abc' is not a number"),
    (["epsilon=0"], r"epsilon=0 is out of range; allowed: a number > 0"),
    (["delta=1"], r"delta=1 is out of range; allowed: a number in \[0, 1\)"),
    (["delta=-0.1"], r"delta=-0.1 is out of range"),
    (["n_samples=1"], r"n_samples=1 is out of range; allowed: an integer >= 2"),
    (["n_iterations=0"], r"n_iterations=0 is out of range; allowed: an integer >= 1"),
    (["-m", "gamma=0,-1"], r"gamma=-1 is out of range"),
    (["results_dir=/proc/mpadapt-no"], r"results_dir='/proc/mpadapt-no' is not writable"),
    (["+algorithm.foo=1"], r"algorithm.foo is not a key of algorithm=adapter; known: reward_estimator"),
    (["+task.typo=3"], r"task.typo is not a key of task 'toy_gamma'; known: optimum"),
    (["algorithm.expectation_term=maybe"], r"expectation_term='maybe' is not allowed; allowed: true or false"),
    (["algorithm.reward_estimator=best"], r"reward_estimator='best' is unknown; known: joint, mean"),
    (["gamma=["], r"cannot parse the overrides"),
    (["--config-name", "other"], r"option --config-name is not supported"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[b[0][-1] for b in BAD])
def test_bad_input_is_one_line_nonzero_and_writes_nothing(results, args, message):
    import re

    proc = run_cli(["run", *args, "n_iterations=1" if "n_iterations=0" not in args else "seed=0"], results)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("mpadapt: error: "), proc.stderr
    assert re.search(message, lines[0]), lines[0]
    assert "Traceback" not in proc.stderr
    assert not (results / "runs").exists() or not any((results / "runs").iterdir())


def test_corrupt_parquet_gives_one_line_error(results):
    assert run_cli(["run", *FAST], results).returncode == 0
    (rid,) = Store(results).run_ids()
    (results / "runs" / rid / "metrics.parquet").write_bytes(b"not parquet at all")
    proc = run_cli(["ls"], results)
    assert proc.returncode == 2
    assert proc.stderr.startswith("mpadapt: error: corrupt Parquet file") and "metrics.parquet" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_help_shows_groups_and_keys(results):
    proc = run_cli(["run", "--help"], results)
    assert proc.returncode == 0
    for word in ("task: ", "algorithm: ", "experiment: ", "gamma:", "epsilon:", "n_samples:", "repeats:"):
        assert word in proc.stdout
    top = run_cli(["--help"], results)
    assert "run" in top.stdout and "report" in top.stdout and "ls" in top.stdout


def test_hole_reach_run_stores_basis_and_collision_rates(results):
    proc = run_cli(["run", "task=hole_reach", "gamma=1e-7", "n_iterations=2", "n_samples=50",
                    "eval_samples=100", "verbose=0"], results)
    assert proc.returncode == 0, proc.stderr
    store = Store(results)
    (rid,) = store.run_ids()
    basis = pq.read_table(results / "runs" / rid / "basis.parquet").to_pandas()
    assert len(basis) == 200 and len(basis["phi"].iloc[0]) == 10
    np.testing.assert_allclose(basis["t"].iloc[[0, -1]], [0.0, 1.0])
    m = store.read_table("metrics")
    assert m["collision_rate"].between(0, 1).all()
    ev = store.read_table("eval").set_index("policy")
    assert ev.loc["demo_replay", "collision_free_rate"] <= 0.05  # the obstacle blocks the demonstrations
    assert ev.loc["combined", "success_rate"] <= ev.loc["combined", "collision_free_rate"] + 1e-12
    pols = store.policies(rid)
    assert pols["optimized"].dim == 50 and pols["activation"].dim == 10


def test_task_bad_value_names_the_key(results):
    proc = run_cli(["run", "task=hole_reach", "task.hole_width=0.9"], results)
    assert proc.returncode == 2
    assert "hole_width=0.9" in proc.stderr and "Traceback" not in proc.stderr
