"""`mpadapt bench` at tiny sizes: the rows, the files, the skips and the errors (timings are not asserted)."""

import sys

import pandas as pd
import pytest

from mpadapt.cli.main import main

from .conftest import run_cli


@pytest.fixture
def pinned(monkeypatch):
    """BLAS variables set, so the bench runs in this process instead of re-starting itself."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
        monkeypatch.setenv(var, "1")
    monkeypatch.delenv("MPADAPT_PEER_PYTHON", raising=False)


def test_reps_and_hole_reach_rows_with_same_run_baselines(tmp_path, pinned, capsys):
    """Each REPS size gives 4 rows (gamma 0 / > 0, ask+tell / tell), each with a baseline slower than ours."""
    code = main(["bench", "--case", "reps,hole_reach", "--sizes", "6x30,12x40", "--iterations", "2",
                 "--samples", "20", "--results-dir", str(tmp_path)])
    assert code == 0
    out = capsys.readouterr().out
    assert "peer not installed" in out
    frame = pd.read_csv(tmp_path / "bench" / "bench.csv")
    reps = frame[frame["case"] == "reps"]
    assert sorted(set(reps["size"])) == ["12x40", "6x30"]
    assert set(reps["what"]) == {"REPS gamma=0 ask+tell", "REPS gamma=0 tell", "REPS gamma=1 ask+tell",
                                 "REPS gamma=1 tell"}
    assert (frame["ours_s"] > 0).all() and (frame["baseline_s"] > 0).all()
    both = reps.set_index(["size", "what"])["ours_s"]
    for size in ("6x30", "12x40"):  # ask + tell includes tell
        assert both[(size, "REPS gamma=0 ask+tell")] >= both[(size, "REPS gamma=0 tell")]
    hole = frame[frame["case"] == "hole_reach"].iloc[0]
    assert hole["unit"] == "rollout" and hole["size"] == "20x200"
    assert hole["baseline_s"] > hole["ours_s"]  # the per-step Python loop is slower (by ~50x)
    md = (tmp_path / "bench" / "bench.md").read_text()
    assert "| REPS gamma=0 tell | 6x30 |" in md and "machine:" in md
    assert not (tmp_path / "bench" / "scaling.png").exists()  # no scaling rows, no plot


@pytest.mark.slow  # a scaling run and its plot, 1.2-1.6 s
def test_scaling_plot_and_the_guarded_cases(tmp_path, pinned, capsys):
    """--quick scaling writes the PNG; table_wipe is skipped with a message until the task is registered."""
    from mpadapt import tasks

    code = main(["bench", "--case", "scaling,table_wipe", "--quick", "--iterations", "3",
                 "--results-dir", str(tmp_path)])
    assert code == 0
    out = capsys.readouterr().out
    png = tmp_path / "bench" / "scaling.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    frame = pd.read_csv(tmp_path / "bench" / "bench.csv")
    assert set(frame["series"].dropna()) == {"samples", "steps", "dims"}
    if "table_wipe" not in tasks.names():
        assert "table_wipe: skipped: task 'table_wipe' is not registered" in out
    else:
        assert "table_wipe evaluate" in set(frame["what"])


def test_peer_interpreter_without_the_peers_says_so(tmp_path, pinned, capsys):
    """A peer interpreter without mushroom_rl gives 'peer not installed: mushroom_rl' in the row.

    The peer is this interpreter behind a wrapper that hides mushroom_rl (a module that fails to import),
    so the test asserts the same whether or not the peers are installed here.
    """
    hide = tmp_path / "hide"
    hide.mkdir()
    (hide / "mushroom_rl.py").write_text("raise ImportError('hidden by the test')\n")
    peer = tmp_path / "peer-python"
    peer.write_text(f'#!/bin/sh\nPYTHONPATH="{hide}" exec "{sys.executable}" "$@"\n')
    peer.chmod(0o755)
    code = main(["bench", "--case", "reps", "--sizes", "4x20", "--iterations", "1", "--peer-python", str(peer),
                 "--results-dir", str(tmp_path)])
    assert code == 0
    frame = pd.read_csv(tmp_path / "bench" / "bench.csv")
    assert len(frame) == 4
    assert frame["peer_note"].str.contains("peer not installed: mushroom_rl").all()
    assert frame["peer_s"].isna().all()


def test_paired_rounds_alternate_the_peer_and_give_the_median_and_range(tmp_path, pinned, capsys, monkeypatch):
    """--rounds 3 with a (fake) peer: the peer runs 3 times, 1, 4 and 2 ms per update; the row's peer time is
    their median (2 ms) and its note gives the range of the per-round ratios ours / peer.  Our side is fixed
    too (1 ms per iteration, 0.5 ms per tell), so the ratios are exact, not timing noise."""
    import re

    from mpadapt.experiments.benchmarks import suite

    monkeypatch.setattr(suite, "_time_reps", lambda ctx, d, n, gamma: (1e-3, 5e-4, 1e-3, ["ok"] * ctx.iterations))

    calls = tmp_path / "calls"
    fake = tmp_path / "fake_peer.py"
    fake.write_text(
        "import json, sys, pathlib\n"
        f"p = pathlib.Path({str(calls)!r}); k = len(p.read_text()) if p.exists() else 0; p.write_text('x' * (k + 1))\n"
        "cases = json.loads(sys.argv[2])['cases']\n"
        "t = [1e-3, 4e-3, 2e-3][k % 3]\n"
        "print(json.dumps({'versions': {'mushroom_rl': 'fake'}, 'results': [{'times': [t] * 3} for _ in cases]}))\n")
    peer = tmp_path / "peer-python"
    peer.write_text(f"#!/bin/sh\nexec {sys.executable} {fake} \"$@\"\n")
    peer.chmod(0o755)
    code = main(["bench", "--case", "reps", "--sizes", "5x20", "--iterations", "2", "--rounds", "3",
                 "--peer-python", str(peer), "--results-dir", str(tmp_path)])
    assert code == 0
    assert calls.read_text() == "xxx"  # one peer run per round
    frame = pd.read_csv(tmp_path / "bench" / "bench.csv")
    assert len(frame) == 4 and (frame["peer_s"] == 2e-3).all()
    for _, row in frame.iterrows():
        lo, hi = map(float, re.search(r"ours / peer per round: ([\d.]+)-([\d.]+) \(3 paired rounds\)",
                                      row["peer_note"]).groups())
        ours = 1e-3 if row["what"].endswith("ask+tell") else 5e-4
        assert row["ours_s"] == ours
        assert (lo, hi) == (round(ours / 4e-3, 2), round(ours / 1e-3, 2))  # each round's ours / that round's peer
        assert row["ours_over_peer"] == pytest.approx(ours / 2e-3)


@pytest.mark.parametrize("args, message", [
    (["--case", "nope"], "--case 'nope' is unknown; known: reps"),
    (["--rounds", "0"], "--rounds=0 must be >= 1"),
    (["--sizes", "60by250"], "--sizes entry '60by250' is not PARAMSxSAMPLES"),
    (["--peer-python", "/no/such/python"], "--peer-python '/no/such/python' does not exist"),
    (["--iterations", "0"], "--iterations=0 must be >= 1"),
])
def test_bad_options_exit_2_with_one_line(tmp_path, pinned, capsys, args, message):
    assert main(["bench", *args, "--results-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.slow
def test_reproduction_row_is_opt_in_and_times_report_run_missing(tmp_path, results):
    """The real CLI (fresh processes): --case reproduction --quick times `report --run-missing --only fig3_3
    table3_3` into an empty temporary store (the full case is the same command without --only, minutes); the
    default case list does not include it."""
    proc = run_cli(["bench", "--case", "reproduction", "--quick", "--no-plot", "--results-dir", str(tmp_path)],
                   results)
    assert proc.returncode == 0, proc.stderr
    row = pd.read_csv(tmp_path / "bench" / "bench.csv").iloc[0]
    assert row["case"] == "reproduction" and row["size"] == "fig3_3 and table3_3 only (--quick)"
    assert row["ours_s"] > 0 and not isinstance(row["baseline_note"], str)  # no "exit N: ..." note: it succeeded
    assert "reproduction" not in run_cli(["bench", "--help"], results).stdout.split("(default:")[1].split(";")[0]


@pytest.mark.slow
def test_store_case_times_every_operation_on_growing_stores(tmp_path, pinned, capsys):
    """--case store on two tiny synthetic stores copied from four runs: every operation has a row per size, the
    copies are real runs (ls lists them, a sweep of their repeats skips them all), and scaling.png is drawn."""
    from mpadapt.store import Store
    from tests.core.test_store_faults import TINY, run_sweep

    source = Store(tmp_path / "source")
    run_sweep(source.root, [*TINY, "gamma=0,0.1", "repeats=2"])
    code = main(["bench", "--case", "store", "--store-from", str(source.root), "--store-sizes", "6,10",
                 "--store-dir", str(tmp_path / "kept"), "--results-dir", str(tmp_path)])
    assert code == 0
    frame = pd.read_csv(tmp_path / "bench" / "bench.csv")
    assert set(frame["size"]) == {"6 runs", "10 runs"}
    assert set(frame["what"]) == {"ls cold", "ls warm", "ls filtered", "report selection table4_1", "skip check",
                                  "skip check cold", "verify", "verify --changed"}
    assert (frame["ours_s"] > 0).all()
    skip = frame[frame["what"] == "skip check"]
    assert list(skip["baseline_note"].str.extract(r"(\d+/\d+) skipped")[0]) == ["6/6", "10/10"]
    assert len(Store(tmp_path / "kept" / "store").sound_run_ids()) == 10
    assert (tmp_path / "bench" / "scaling.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow  # a probe install and its jobs, 1.3-1.7 s
def test_store_probe_times_only_the_jobs_done_for_its_install(tmp_path):
    """The skip probe leaves out a job whose run id is not in the store (an older install that computes another
    identity for it) instead of computing it: one done job skipped, one counted as other_identity, no run made."""
    import json
    import subprocess

    from experiments.benchmarks.store_bench import PROBE, job_of
    from mpadapt.store import Store
    from tests.core.test_store_faults import TINY, run_sweep

    store = Store(tmp_path / "store")
    run_sweep(store.root, [*TINY, "gamma=0.1"])
    (rid,) = store.sound_run_ids()
    job, repeat = job_of(store.manifest(rid)["config"])
    jobs = tmp_path / "jobs.json"
    jobs.write_text(json.dumps([[job, repeat], [job, repeat + 7]]))  # repeat 7 was never run
    proc = subprocess.run([sys.executable, PROBE, "skip", str(store.root), str(jobs)], capture_output=True,
                          text=True, check=True)
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert (res["runs"], res["skipped"], res["other_identity"]) == (1, 1, 1)
    assert store.sound_run_ids() == [rid]
