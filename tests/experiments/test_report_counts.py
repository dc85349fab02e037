"""What ``mpadapt report`` counts and prices: a sweep's own runs present and sound, its distinct runs, and the
time of every sweep ``--run-missing`` may run."""

import shutil

from mpadapt.experiments import registry
from mpadapt.experiments.sweeps import sweep_run_ids
from mpadapt.store import Store


def _store_with(tiny, tmp_path, *sweeps):
    """A store holding copies of the tiny store's runs of ``sweeps`` (nothing else)."""
    store, _ = tiny
    root = tmp_path / "store"
    (root / "runs").mkdir(parents=True)
    for name in sweeps:
        for rid in sweep_run_ids(name):
            shutil.copytree(store.runs / rid, root / "runs" / rid)
    return Store(root)


def test_a_sweep_counts_only_its_own_runs(tiny, tmp_path, capsys, monkeypatch):
    """fig4_1's runs (gamma 0 and 0.01, 3 repeats in the tiny conf) are selected by fig4_1_gamma's criteria too,
    but fig4_1_gamma makes 2 repeats of each gamma: 4 of its 6 runs are in the store, not 6 (which also said
    "complete"), and --run-missing says so before it runs the sweep."""
    from mpadapt.cli import report

    store = _store_with(tiny, tmp_path, "fig4_1")
    assert len(store.run_ids()) == 6
    todo = report.missing_experiments(store, registry(), ["table4_1_gamma"])
    assert todo == [("fig4_1_gamma", 4, 6)]
    ran = []
    monkeypatch.setattr("mpadapt.cli.run.main", lambda argv, run_lines=True: ran.append(argv))
    report.run_experiments(todo, str(store.root))
    err = capsys.readouterr().err.splitlines()
    assert err[0] == ("mpadapt report: [1/1] mpadapt run -m +experiment=fig4_1_gamma (4 of 6 runs in the store; "
                      "0 s so far)")
    assert ran == [["-m", "+experiment=fig4_1_gamma", f"results_dir={store.root}"]]


def test_a_damaged_run_is_not_counted(tiny, tmp_path):
    """A run folder whose table no longer matches its manifest is not one of the sweep's runs in the store."""
    from mpadapt.experiments.report import incomplete

    store = _store_with(tiny, tmp_path, "fig3_3")
    assert incomplete(store, "fig3_3") == (6, 6)
    first = sweep_run_ids("fig3_3")[0]
    with open(store.runs / first / "metrics.parquet", "ab") as fh:
        fh.write(b"garbage")
    assert incomplete(Store(store.root), "fig3_3") == (5, 6)


def test_every_experiment_file_has_a_sweep_time():
    """Each sweep `report --run-missing` can run (every entry's, the on-demand ones too) and every experiment file
    of the package has a measured time in SWEEP_SECONDS, and SWEEP_SECONDS names no file that is gone: a new
    sweep cannot be priced at the 15 s of an unknown one by being forgotten."""
    from mpadapt.experiments.report import SWEEP_SECONDS
    from mpadapt.experiments.sweeps import CONF

    files = {p.stem for p in (CONF / "experiment").glob("*.yaml")}
    used = {exp for entry in registry().values() for exp in entry.experiments}
    assert used <= files
    assert sorted(files - set(SWEEP_SECONDS)) == [] and sorted(set(SWEEP_SECONDS) - files) == []


def test_the_methods_sweep_is_priced_by_its_measured_time(tmp_path, capsys):
    """An empty store and the methods table: 115 s of sweep + 25 s of drawing (it said 40 s: 15 s for a sweep it
    did not know)."""
    from mpadapt.cli.report import main

    root = tmp_path / "empty"
    root.mkdir()
    main(["--results-dir", str(root), "--out", str(tmp_path / "r"), "--only", "table_methods"])
    assert capsys.readouterr().out.splitlines()[1] == (
        "1 entry needs runs: `mpadapt report --run-missing` (about 3 minutes), or `mpadapt run -m "
        "+experiment=NAME` for one")
