"""A sweep through the real CLI: methods' run identities hold only the keys they read; a rollout-free method runs."""

import shutil

import pytest

from mpadapt.store import Store

from ..cli.conftest import REPO, run_cli
from .rollout_free import TARGET


@pytest.mark.slow
def test_a_sweep_over_keys_a_method_does_not_read_makes_one_run(tmp_path, monkeypatch):
    shutil.copytree(REPO / "conf", tmp_path / "conf")
    (tmp_path / "conf" / "algorithm" / "demo_prior.yaml").write_text(
        f"name: demo_prior\ntarget: {TARGET}\nshrink: 0.5   # pi_d's covariance times this\n")
    monkeypatch.setenv("MPADAPT_CONF", str(tmp_path / "conf"))
    results = tmp_path / "results"
    proc = run_cli(["run", "-m", "algorithm=demo_prior,cmaes", "n_samples=10,20", "epsilon=0.5,1.0",
                    "n_iterations=2", "eval_samples=20", "verbose=0", "hydra.launcher.n_jobs=1"], results)
    assert proc.returncode == 0, proc.stderr
    notes = [line for line in proc.stderr.splitlines() if line.startswith("mpadapt run: note:")]
    assert notes == [
        "mpadapt run: note: algorithm=demo_prior reads gamma of the top-level keys, not epsilon, epsilon_w, epsilon_a, "
        "delta, n_samples, n_iterations; epsilon, n_samples, n_iterations on the command line do not change its runs",
        "mpadapt run: note: algorithm=cmaes reads gamma, n_samples, n_iterations of the top-level keys, not epsilon, "
        "epsilon_w, epsilon_a, delta; epsilon on the command line does not change its runs"]
    store = Store(results)
    runs = store.runs_frame()
    assert sorted(runs["algorithm.name"]) == ["cmaes", "cmaes", "demo_prior"]  # 8 jobs, 3 runs
    assert sorted(runs.loc[runs["algorithm.name"] == "cmaes", "n_samples"]) == [10, 20]
    (prior,) = runs.loc[runs["algorithm.name"] == "demo_prior", "run_id"]
    assert len(store.read_table("metrics", [prior])) == 1
    ev = store.read_table("eval", [prior]).set_index("policy")
    assert ev.loc["optimized", "kl_target"] == pytest.approx(0.5 * 2 * (0.5 - 1 - __import__("math").log(0.5)))
