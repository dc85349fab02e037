"""The issue's scenario through the real CLI (subprocesses, a Hydra multirun): damaged runs found and remade."""

import os

import pytest

from mpadapt.store import Store
from tests.core.test_store_faults import flip_byte, garbage_manifest, truncate_metrics

from .conftest import run_cli

SWEEP = ["-m", "task=toy_gamma", "n_iterations=2", "n_samples=10", "eval_samples=10", "gamma=0,0.1,0.2,0.3"]


@pytest.mark.slow
def test_ls_verify_and_a_rerun_of_the_sweep_repair_exactly_the_damaged_runs(results):
    made = run_cli(["run", *SWEEP], results)
    assert made.returncode == 0, made.stderr
    store = Store(results)
    rids = store.run_folders()
    assert len(rids) == 4
    good, *bad = rids
    truncate_metrics(store.runs / bad[0])
    garbage_manifest(store.runs / bad[1])
    flip_byte(store.runs / bad[2])

    ls = run_cli(["ls"], results)
    assert ls.returncode == 0 and good in ls.stdout and "1 run in" in ls.stdout
    warnings = ls.stderr.splitlines()
    assert len(warnings) == 3 and all("mpadapt verify" in w for w in warnings)
    assert sorted(w.split()[3] for w in warnings) == sorted(bad)

    verify = run_cli(["verify"], results)
    assert verify.returncode == 1
    assert sorted(line.split()[0] for line in verify.stdout.splitlines()) == sorted(bad)

    again = run_cli(["run", *SWEEP], results)
    assert again.returncode == 0, again.stderr
    repaired = [line for line in again.stderr.splitlines() if "was damaged" in line]
    assert sorted(next(r for r in bad if r in line) for line in repaired) == sorted(bad)  # named in the path
    assert "(3 made, 1 already in the store)" in again.stderr  # the sound run is skipped, the sweep line counts it
    assert len(list((store.runs / ".corrupt").iterdir())) == 3

    verify = run_cli(["verify"], results)
    assert verify.returncode == 0 and "4 runs" in verify.stdout, verify.stdout + verify.stderr


@pytest.mark.slow
def test_disk_full_in_a_multirun_is_one_error_line_and_nothing_partial(results, tmp_path, monkeypatch):
    """ENOSPC in every write (a sitecustomize in the launcher's workers too): one line, exit 1, no run folder."""
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(
        "import errno, os\n"
        "import mpadapt.store as s\n"
        "def _full(*a, **k):\n"
        "    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))\n"
        "s._write_bytes = _full\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(hook), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    proc = run_cli(["run", *SWEEP[:-1], "gamma=0,0.1", "verbose=0"], results)
    assert proc.returncode == 1, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("mpadapt: error: cannot write run "), lines
    assert "No space left on device" in lines[0]
    assert Store(results).run_folders() == []
