"""Damage to the store is detected, contained and repaired; a write error leaves nothing partial behind.

Faults: a truncated Parquet file, a garbage manifest, a missing table, a flipped byte in the middle of a Parquet
file, a write error (ENOSPC) at each step of writing a run, and (slow) ``kill -9`` at random moments of a sweep.
"""

import copy
import errno
import functools
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

import mpadapt.store as store_mod
from mpadapt.cli.main import main
from mpadapt.cli.run import CONF_DIR
from mpadapt.cli.sweep import jobs
from mpadapt.cli.validate import validate
from mpadapt.experiment import run_id, run_one
from mpadapt.store import Store, StoreError

TINY = ["task=toy_gamma", "n_iterations=2", "n_samples=10", "eval_samples=10", "verbose=0", "n_jobs=1"]
SWEEP = [*TINY, "gamma=0,0.1,0.2,0.3"]


@functools.cache
def _composed(argv):
    """The jobs of ``argv`` as Hydra composes them (the tests compose the same few sweeps into many folders;
    tests/compose_memo.py memoises Hydra's part, this cache the copies and resolution too)."""
    return jobs(list(argv), CONF_DIR)


def sweep_configs(root, argv=SWEEP):
    """The validated configs of ``argv`` with ``results_dir=root`` (the value the override would give)."""
    return [validate({**copy.deepcopy(raw), "results_dir": str(root)}) for raw in _composed(tuple(argv))]


def run_sweep(root, argv=SWEEP):
    """Run the sweep in this process (library); return the results of run_one."""
    return [run_one(cfg, rep) for cfg in sweep_configs(root, argv) for rep in range(cfg["repeats"])]


def cli(args, capsys):
    """(exit code, stdout, stderr lines) of ``mpadapt ARGS`` in this process."""
    try:
        code = main(list(args))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, [line for line in err.splitlines() if line.strip()]


# ------------------------------------------------------------------ damage
def truncate_metrics(folder):
    path = folder / "metrics.parquet"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def garbage_manifest(folder):
    (folder / "manifest.json").write_bytes(b"\x00{not json at all")


def missing_table(folder):
    (folder / "eval.parquet").unlink()


def flip_byte(folder, name="metrics.parquet"):
    path = folder / name
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))


FAULTS = {
    "truncated": (truncate_metrics, r"metrics\.parquet has \d+ bytes, the manifest says \d+"),
    "garbage_manifest": (garbage_manifest, r"manifest\.json does not parse"),
    "missing_table": (missing_table, r"eval\.parquet is missing"),
    "flipped_byte": (flip_byte, r"metrics\.parquet does not match its SHA-256"),
}


@pytest.fixture(scope="module")
def pristine_sweep(tmp_path_factory):
    """(folder, run ids in sweep order) of the 4-run toy sweep, computed once per module; never damaged."""
    root = tmp_path_factory.mktemp("pristine") / "results"
    return root, [r["run_id"] for r in run_sweep(root)]


@pytest.fixture
def sweep_store(pristine_sweep, tmp_path):
    """(store, run ids in sweep order): a fresh copy of the 4-run toy sweep (the runs are deterministic, so a
    copy is what running the sweep again would write)."""
    root, rids = pristine_sweep
    shutil.copytree(root, tmp_path / "results")
    return Store(tmp_path / "results"), list(rids)


@pytest.mark.parametrize("fault", list(FAULTS))
def test_each_fault_is_detected_contained_and_repaired(sweep_store, fault, capsys):
    store, rids = sweep_store
    damage, reason = FAULTS[fault]
    bad = rids[1]
    damage(store.runs / bad)
    fresh = Store(store.root)
    with pytest.raises(AssertionError):
        assert fresh.check_run(bad) is None
    import re

    assert re.search(reason, fresh.check_run(bad)), fresh.check_run(bad)
    # readers skip it and record why
    assert sorted(fresh.runs_frame()["run_id"]) == sorted(set(rids) - {bad})
    assert set(fresh.read_table("metrics")["run_id"]) == set(rids) - {bad}
    assert list(fresh.damaged) == [bad]
    with pytest.raises(StoreError, match=f"run {bad} .*is damaged"):
        fresh.policies(bad)
    # ls warns in one line and goes on
    code, out, err = cli(["ls", f"results_dir={store.root}"], capsys)
    assert code == 0 and "3 runs in" in out and bad not in out
    assert len(err) == 1 and bad in err[0] and "mpadapt verify" in err[0] and "warning" in err[0]
    # verify names it and exits 1
    code, out, err = cli(["verify", "--results-dir", str(store.root)], capsys)
    assert code == 1 and out.splitlines()[0].startswith(bad) and re.search(reason, out)
    assert "1 of 4 runs" in err[-1]
    # run treats it as missing: quarantines, recomputes and says so
    res = {r["run_id"]: r for r in run_sweep(store.root)}
    assert [r for r in res if not res[r]["skipped"]] == [bad]
    assert re.search(reason, res[bad]["damaged"])
    quarantined = list((store.runs / ".corrupt").iterdir())
    assert [q.name.split("-")[0] for q in quarantined] == [bad] and quarantined[0] == type(quarantined[0])(
        res[bad]["quarantined"])
    assert any(quarantined[0].iterdir())  # nothing deleted
    code, out, _ = cli(["verify", f"results_dir={store.root}"], capsys)
    assert code == 0 and "4 runs" in out


def test_a_flipped_byte_is_never_read_as_data(sweep_store):
    """Wherever the byte is, a read of the run fails or skips it: never other numbers."""
    store, rids = sweep_store
    good = store.read_table("metrics", [rids[0]])
    for offset in range(0, (store.runs / rids[0] / "metrics.parquet").stat().st_size, 97):
        path = store.runs / rids[0] / "metrics.parquet"
        data = bytearray(path.read_bytes())
        data[offset] ^= 0x01
        path.write_bytes(bytes(data))
        fresh = Store(store.root)
        assert fresh.read_table("metrics", [rids[0]]).empty and rids[0] in fresh.damaged
        data[offset] ^= 0x01
        path.write_bytes(bytes(data))
    assert Store(store.root).read_table("metrics", [rids[0]]).equals(good)


def test_the_issue_scenario_ls_verify_and_a_rerun_repair_exactly_the_three(sweep_store, capsys):
    """4 runs: one truncated metrics, one garbage manifest, one flipped byte, one good."""
    store, rids = sweep_store
    good, *bad = rids
    truncate_metrics(store.runs / bad[0])
    garbage_manifest(store.runs / bad[1])
    flip_byte(store.runs / bad[2])
    code, out, err = cli(["ls", f"results_dir={store.root}"], capsys)
    assert code == 0 and good in out and "1 run in" in out
    assert len(err) == 3 and all("mpadapt verify" in line for line in err)
    assert sorted(line.split()[3] for line in err) == sorted(bad)
    code, out, err = cli(["verify", f"results_dir={store.root}"], capsys)
    assert code == 1 and sorted(line.split()[0] for line in out.splitlines()) == sorted(bad)
    assert "task=toy_gamma" in out and "config unreadable" in out  # the garbage manifest has no config to show
    made = [r["run_id"] for r in run_sweep(store.root) if not r["skipped"]]
    assert sorted(made) == sorted(bad)
    code, out, err = cli(["verify", f"results_dir={store.root}"], capsys)
    assert code == 0 and not err


@pytest.mark.slow  # every report entry, 1.8-2.0 s
def test_report_skips_a_damaged_run_with_one_warning(sweep_store, capsys):
    store, rids = sweep_store
    root = store.root
    garbage_manifest(Store(root).runs / rids[0])
    code, out, err = cli(["report", f"results_dir={root}"], capsys)
    assert code == 0
    warnings = [line for line in err if "warning" in line]
    assert len(warnings) == 1 and rids[0] in warnings[0] and "mpadapt verify" in warnings[0]


def test_verify_quarantine_moves_bad_runs_without_deleting(sweep_store, capsys):
    store, rids = sweep_store
    flip_byte(store.runs / rids[3], "policies.parquet")
    before = {p.name: p.read_bytes() for p in (store.runs / rids[3]).iterdir()}
    code, out, _ = cli(["verify", "--quarantine", f"results_dir={store.root}"], capsys)
    assert code == 1 and "moved to" in out and ".corrupt" in out
    assert not (store.runs / rids[3]).exists()
    (moved,) = (store.runs / ".corrupt").iterdir()
    assert moved.name.startswith(f"{rids[3]}-")
    assert {p.name: p.read_bytes() for p in moved.iterdir()} == before
    code, out, _ = cli(["verify", f"results_dir={store.root}"], capsys)
    assert code == 0 and "3 runs" in out
    assert [r["run_id"] for r in run_sweep(store.root) if not r["skipped"]] == [rids[3]]


def test_verify_of_a_missing_store_is_a_one_line_error(tmp_path, capsys):
    code, _, err = cli(["verify", f"results_dir={tmp_path / 'nothing'}"], capsys)
    assert code == 2 and len(err) == 1 and "does not exist" in err[0]


# ----------------------------------------------------------- write errors
#: what writing a run calls, in order; each is made to fail in turn
STEPS = [(tempfile, "mkdtemp"), (store_mod, "_write_bytes"), (os, "fsync"), (os, "chmod"), (store_mod, "_fsync_dir"),
         (os, "rename")]


def _instrument(monkeypatch, fail_at=None):
    """Wrap STEPS; record each call; raise ENOSPC at call number ``fail_at``.  Return the list of calls."""
    calls = []
    for owner, name in STEPS:
        real = getattr(owner, name)

        def wrapper(*args, _real=real, _name=name, **kwargs):
            calls.append(_name)
            if len(calls) == fail_at:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return _real(*args, **kwargs)

        monkeypatch.setattr(owner, name, wrapper)
    return calls


def _write_steps(tmp_path):
    with pytest.MonkeyPatch.context() as mp:
        calls = _instrument(mp)
        run_sweep(tmp_path / "probe", [*TINY, "gamma=0"])
    return calls


def test_a_write_error_at_each_step_leaves_no_partial_run_and_the_others_intact(tmp_path, monkeypatch):
    steps = _write_steps(tmp_path)
    assert steps.count("_write_bytes") == 4 and steps[-3:] == ["rename", "_fsync_dir", "fsync"], steps
    root = tmp_path / "results"
    first = run_sweep(root, [*TINY, "gamma=0"])[0]["run_id"]
    store = Store(root)
    before = {p.name: p.read_bytes() for p in (store.runs / first).iterdir()}
    (cfg,) = sweep_configs(root, [*TINY, "gamma=0.5"])
    rid = run_id(cfg, 0)
    import mpadapt.experiment as experiment_mod

    computed = []  # the run is computed once: the test is about its writing, step by step

    def execute_once(*args, **kwargs):
        if not computed:
            computed.append(execute(*args, **kwargs))
        return computed[0]

    execute = experiment_mod.execute
    monkeypatch.setattr(experiment_mod, "execute", execute_once)
    for k in range(1, len(steps) + 1):
        with pytest.MonkeyPatch.context() as mp:
            _instrument(mp, fail_at=k)
            with pytest.raises(StoreError, match=f"(cannot write|run {rid}).*No space left on device"):
                run_one(cfg, 0)
        after_rename = k > steps.index("rename") + 1
        visible = sorted(p.name for p in store.runs.iterdir() if not p.name.startswith("."))
        if after_rename:  # the last step (fsync of runs/) failed: the run is whole and verifies
            assert visible == sorted([first, rid]) and Store(root).check_run(rid) is None
            os.rename(store.runs / rid, tmp_path / f"set-aside-{k}")
        else:
            assert visible == [first], f"step {k} ({steps[k - 1]})"
        assert not [p for p in store.runs.iterdir() if p.name.startswith(".tmp-")]
        assert {p.name: p.read_bytes() for p in (store.runs / first).iterdir()} == before
        assert Store(root).check_run(first) is None
    assert run_one(cfg, 0)["skipped"] is False and Store(root).check_run(rid) is None


def test_a_write_error_in_mpadapt_run_is_one_line_and_exit_1(tmp_path, monkeypatch, capsys):
    root = tmp_path / "results"

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(store_mod, "_write_bytes", full)
    code, out, err = cli(["run", *TINY, "gamma=0", f"results_dir={root}"], capsys)
    assert code == 1 and len(err) == 1, err
    assert err[0].startswith("mpadapt: error: cannot write run ") and "No space left on device" in err[0]
    assert Store(root).run_folders() == []


# ------------------------------------------------------------------ kill -9
CHILD = """
import json, sys
from mpadapt.experiment import run_one
jobs = json.load(open(sys.argv[1]))
run_one(dict(jobs[0][0], results_dir=sys.argv[2]), 0)  # warm up (first-call imports) outside the timed sweep
print("ready", flush=True)
for cfg, rep in jobs:
    run_one(cfg, rep)
print("done", flush=True)
"""


@pytest.mark.slow
def test_kill_9_at_20_random_moments_leaves_whole_runs_or_none_and_a_restart_completes(tmp_path, capsys):
    """A sweep in a child process is killed (SIGKILL) 20 times; after each kill every run folder verifies."""
    import json

    argv = [*TINY, "n_iterations=4", "gamma=0,0.05,0.1,0.2,0.3,0.5,1,2", "repeats=5"]
    root = tmp_path / "results"
    todo = [(cfg, rep) for cfg in sweep_configs(root, argv) for rep in range(cfg["repeats"])]
    expected = sorted(run_id(cfg, rep) for cfg, rep in todo)
    (tmp_path / "jobs.json").write_text(json.dumps(todo))

    def start():
        proc = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path / "jobs.json"), str(tmp_path / "warm")],
                                stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        return proc

    probe = [(dict(cfg, results_dir=str(tmp_path / "probe")), rep) for cfg, rep in todo]
    (tmp_path / "jobs.json").write_text(json.dumps(probe))
    proc = start()  # how long the whole sweep takes here, measured on a probe store
    t0 = time.perf_counter()
    assert proc.stdout.readline().strip() == "done"
    proc.wait()
    sweep_s = time.perf_counter() - t0
    (tmp_path / "jobs.json").write_text(json.dumps(todo))

    rng = random.Random(9)
    for _ in range(20):
        proc = start()
        time.sleep(rng.uniform(0, 3 * sweep_s / len(todo)))  # within the next ~3 runs: a kill lands anywhere in one
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        store = Store(root)
        for rid in store.run_folders():
            assert rid in expected and store.check_run(rid) is None, (rid, store.check_run(rid))
    made_before_restart = len(Store(root).run_folders())
    assert made_before_restart < len(expected)  # the kills fell inside the sweep
    proc = start()
    assert proc.stdout.readline().strip() == "done"
    assert proc.wait() == 0
    assert Store(root).run_folders() == expected
    code, out, _ = cli(["verify", f"results_dir={root}"], capsys)
    assert code == 0 and f"{len(expected)} runs" in out


def test_verify_is_a_listed_command(capsys):
    code, out, _ = cli(["--help"], capsys)
    assert code == 0 and "verify   check every run" in out
