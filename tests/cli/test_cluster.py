"""Beyond one machine: Hydra's submitit launcher (local executor) and repeats on a local Dask cluster."""

import pandas as pd
import pytest

from mpadapt.runner import TIMING_COLUMNS
from mpadapt.store import Store

from .conftest import run_cli

FAST = ["task=toy_gamma", "n_iterations=2", "n_samples=20", "eval_samples=20", "verbose=0"]


@pytest.mark.slow
def test_submitit_local_launcher_runs_the_sweep(results):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher", reason="pip install -e '.[cluster]'")
    proc = run_cli(["run", "-m", *FAST, "gamma=0,1", "hydra/launcher=submitit_local",
                    f"hydra.launcher.submitit_folder={results}/.submitit"], results, timeout=400)
    assert proc.returncode == 0, proc.stderr[-2000:]
    runs = Store(results).runs_frame()
    assert sorted(runs["gamma"]) == [0.0, 1.0]


def test_slurm_launcher_config_composes():
    from hydra import compose, initialize_config_dir

    from mpadapt.cli.run import CONF_DIR

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["hydra/launcher=slurm", "hydra.launcher.partition=short"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher.partition == "short" and launcher.cpus_per_task == 2 and launcher.mem_gb == 8
    assert "SlurmLauncher" in launcher._target_


@pytest.mark.slow
def test_repeats_on_local_dask_cluster_equal_local_processes(tmp_path):
    distributed = pytest.importorskip("distributed", reason="pip install -e '.[cluster]'")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        a, b = tmp_path / "dask", tmp_path / "local"
        proc = run_cli(["run", *FAST, "repeats=2", f"dask_address={cluster.scheduler_address}"], a)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert run_cli(["run", *FAST, "repeats=2", "n_jobs=1"], b).returncode == 0
    finally:
        cluster.close()
    ma = Store(a).read_table("metrics").drop(columns=list(TIMING_COLUMNS)).sort_values(["run_id", "iteration"])
    mb = Store(b).read_table("metrics").drop(columns=list(TIMING_COLUMNS)).sort_values(["run_id", "iteration"])
    assert len(ma) == 4
    pd.testing.assert_frame_equal(ma.reset_index(drop=True), mb.reset_index(drop=True))
