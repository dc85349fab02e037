"""mpadapt run through real processes: single runs, repeats, multiruns, resume, determinism, bad input."""

import os
import re
import signal
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from mpadapt.runner import TIMING_COLUMNS
from mpadapt.store import Store

from .conftest import REPO, run_cli

FAST = ["task=toy_gamma", "n_iterations=3", "n_samples=20", "eval_samples=50", "verbose=0"]


@pytest.mark.slow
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


@pytest.mark.slow
def test_repeats_are_separate_runs_and_identical_across_n_jobs(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert run_cli(["run", *FAST, "repeats=3", "n_jobs=1", "seed=4"], a).returncode == 0
    assert run_cli(["run", *FAST, "repeats=3", "n_jobs=2", "seed=4"], b).returncode == 0
    sa, sb = Store(a), Store(b)
    assert sa.run_ids() == sb.run_ids() and len(sa.run_ids()) == 3
    assert sorted(sa.runs_frame()["repeat"]) == [0, 1, 2]
    ma = sa.read_table("metrics").drop(columns=list(TIMING_COLUMNS)).sort_values(["run_id", "iteration"])
    mb = sb.read_table("metrics").drop(columns=list(TIMING_COLUMNS)).sort_values(["run_id", "iteration"])
    pd.testing.assert_frame_equal(ma.reset_index(drop=True), mb.reset_index(drop=True))
    # different repeats really differ
    assert ma.groupby("run_id")["reward_mean"].last().nunique() == 3


@pytest.mark.slow
def test_multirun_with_two_joblib_workers(results):
    proc = run_cli(["run", "-m", *FAST, "gamma=0,0.1,1", "seed=0,1"], results)
    assert proc.returncode == 0, proc.stderr
    runs = Store(results).runs_frame()
    assert len(runs) == 6
    assert sorted(runs["gamma"].unique()) == [0.0, 0.1, 1.0] and sorted(runs["seed"].unique()) == [0, 1]
    ls = run_cli(["ls", "gamma=0.1"], results)
    assert ls.returncode == 0 and "2 runs" in ls.stdout


@pytest.mark.slow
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
    # the Quickstart ends in what it drew and where, and one line for the rest
    drew, rest = rep.stdout.splitlines()
    assert re.fullmatch(rf"report: drew fig3_3, table3_3 in {results}/report/ \(\d+ s\); open "
                        rf"{results}/report/index.html", drew), drew
    assert re.fullmatch(r"\d+ more entries need runs: `mpadapt report --run-missing` \(about [\d.]+ minutes\), or "
                        r"`mpadapt run -m \+experiment=NAME` for one", rest), rest


def _sweep_ids(results, overrides):
    """run_ids of the sweep ``overrides`` (one swept key, given as key=a,b,...) in the sweep's order."""
    from mpadapt.cli.run import CONF_DIR
    from mpadapt.cli.sweep import jobs
    from mpadapt.cli.validate import validate
    from mpadapt.experiment import run_id

    swept = [o for o in overrides if "," in o]
    (key_values,) = swept
    key, values = key_values.split("=")
    fixed = [o for o in overrides if o not in swept]
    out = []
    for v in values.split(","):
        (raw,) = jobs([*fixed, f"{key}={v}", f"results_dir={results}"], CONF_DIR)
        out.append(run_id(validate(raw), 0))
    return out


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


@pytest.mark.slow
def test_killed_sweep_resumes_where_it_stopped(results):
    """Deterministic kill: the test holds the lock of the sweep's third run, so the sweep makes runs 1 and 2,
    says that run 3 is in flight elsewhere and waits for it; it is killed there.  A temporary folder of a
    dead writer (run 4) stands for a kill during a write.  The new start skips 1 and 2 and makes 3 and 4."""
    import queue
    import threading

    over = ["task=toy_gamma", "n_iterations=5", "n_samples=50", "eval_samples=50", "gamma=0,1,10,100"]
    ids = _sweep_ids(results, over)
    store = Store(results)
    lock = store.lock_run(ids[2])
    stale = results / "runs" / f".tmp-{ids[3]}-{_dead_pid()}-abc"
    stale.mkdir()
    (stale / "metrics.parquet").write_bytes(b"half a file")
    args = ["run", "-m", *over, "hydra.launcher.n_jobs=1", "verbose=1"]
    env = dict(os.environ, MPADAPT_RESULTS=str(results), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "mpadapt.cli.main", *args], cwd=REPO, env=env, text=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stderr], daemon=True).start()
    seen = []
    try:
        while not any(f"run {ids[2]} is in flight in another process" in line for line in seen):
            seen.append(lines.get(timeout=120))
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        lock.release()
    assert store.run_ids() == sorted(ids[:2])  # exactly the runs before the locked one, complete
    for rid in ids[:2]:
        assert store.manifest(rid)["status"] == "complete" and len(store.read_table("metrics", [rid])) == 5
    mtimes = {rid: (results / "runs" / rid / "manifest.json").stat().st_mtime_ns for rid in ids[:2]}
    again = run_cli(args, results)
    assert again.returncode == 0, again.stderr
    assert store.run_ids() == sorted(ids)
    assert "(2 made, 2 already in the store); all 4 in the store" in again.stderr  # finished runs are not redone
    assert again.stderr.count("done in") == 2
    assert all((results / "runs" / rid / "manifest.json").stat().st_mtime_ns == t for rid, t in mtimes.items())
    assert not [p for p in (results / "runs").iterdir() if p.name.startswith(".")]  # stale temp folders, locks


@pytest.mark.slow
def test_two_identical_sweeps_into_one_store_make_each_run_once(results):
    """Started together, the second skips what the first has in flight, waits for it and makes nothing twice."""
    args = ["run", "-m", "task=toy_gamma", "n_iterations=10", "n_samples=200", "eval_samples=50",
            "gamma=0,1,10,100", "verbose=1"]
    env = dict(os.environ, MPADAPT_RESULTS=str(results), PYTHONUNBUFFERED="1")
    procs = [subprocess.Popen([sys.executable, "-m", "mpadapt.cli.main", *args], cwd=REPO, env=env, text=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for _ in range(2)]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    made = sum(e.count(" done in ") for e in errs)
    summaries = [re.search(r"sweep: 4 runs in \d+ s \((\d) made(?:, (\d) already in the store)?"
                           r"(?:, (\d) made by another process)?\); all 4 in the store", e) for e in errs]
    assert all(summaries), errs
    assert made == 4 and sum(int(m[1]) for m in summaries) == 4, errs  # each of the 4 runs made once ...
    assert sum(int(m[2] or 0) + int(m[3] or 0) for m in summaries) == 4, errs  # ... and skipped once by the other
    assert len(Store(results).run_ids()) == 4
    assert not [p for p in (results / "runs").iterdir() if p.name.startswith(".")]


@pytest.mark.slow
def test_sweep_prints_overall_progress(results):
    """Without a terminal: one line per finished run, counted in order with the time left, then the summary."""
    proc = run_cli(["run", "-m", *FAST[:-1], "gamma=0,1,10", "repeats=2"], results)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 7, proc.stderr
    assert [int(re.match(r"\[(\d)/6", line)[1]) for line in lines[:6]] == [1, 2, 3, 4, 5, 6]
    assert all(re.match(r"\[\d/6, ~\d+ s left\] gamma=(0|1|10) repeat [01]: done in ", line) for line in lines[:5])
    assert re.fullmatch(r"sweep: 6 runs in \d+ s \(6 made\); all 6 in the store", lines[6]), lines[6]


@pytest.mark.slow
def test_unreachable_dask_scheduler_is_one_line_exit_1_naming_the_timeout(results):
    """The connection gives up after DASK_TIMEOUT_S (the message says so); how long that takes in wall time is the
    scheduler client's business and is not timed here."""
    pytest.importorskip("distributed", reason="pip install -e '.[cluster]'")
    from mpadapt.cli.run import DASK_TIMEOUT_S

    proc = run_cli(["run", *FAST, "dask_address=tcp://nowhere:1"], results)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 1 and len(lines) == 1, proc.stderr
    assert re.match(rf"mpadapt: error: dask_address='tcp://nowhere:1': cannot reach the Dask scheduler within "
                    rf"{DASK_TIMEOUT_S} s \(", lines[0]), lines[0]
    assert "Traceback" not in proc.stderr
    assert not (results / "runs").exists() or not any((results / "runs").iterdir())  # nothing half-written


@pytest.mark.slow
def test_run_folders_get_the_users_umask(results):
    proc = run_cli(["run", *FAST], results, preexec_fn=lambda: os.umask(0o002))
    assert proc.returncode == 0, proc.stderr
    (rid,) = Store(results).run_ids()
    assert (results / "runs" / rid).stat().st_mode & 0o777 == 0o775
    assert (results / "runs" / rid / "metrics.parquet").stat().st_mode & 0o777 == 0o664


#: a few bad inputs through a real process: exit code 2, one line, no traceback (the rest: test_inprocess.py)
BAD = [
    (["gama=1"], r"gama is not a config key; did you mean gamma\?"),
    (["task=nope"], r"task='nope' is unknown; known: .*toy_gamma"),
    (["+experiment=fig3_3"], r"defines a sweep of 6 jobs; add -m"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[b[0][-1] for b in BAD])
@pytest.mark.slow
def test_bad_input_is_one_line_nonzero_and_writes_nothing(results, args, message):
    proc = run_cli(["run", *args, "n_iterations=1"], results)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("mpadapt: error: "), proc.stderr
    assert re.search(message, lines[0]), lines[0]
    assert "Traceback" not in proc.stderr
    assert not (results / "runs").exists() or not any((results / "runs").iterdir())


@pytest.mark.slow
def test_corrupt_parquet_is_one_warning_line_and_verify_names_it(results):
    assert run_cli(["run", *FAST], results).returncode == 0
    (rid,) = Store(results).run_ids()
    (results / "runs" / rid / "metrics.parquet").write_bytes(b"not parquet at all")
    proc = run_cli(["ls"], results)
    assert proc.returncode == 0 and "no runs in" in proc.stdout  # the damaged run is skipped, not read
    (line,) = proc.stderr.splitlines()
    assert line.startswith(f"mpadapt: warning: run {rid}") and "metrics.parquet" in line and "mpadapt verify" in line
    proc = run_cli(["verify"], results)
    assert proc.returncode == 1 and proc.stdout.startswith(rid) and "metrics.parquet" in proc.stdout
    assert "Traceback" not in proc.stderr


@pytest.mark.slow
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
