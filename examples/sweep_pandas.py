"""sweep_pandas.py: run a gamma sweep with the CLI, then read it back with pandas.

    python sweep_pandas.py [RESULTS_DIR]     # default: a new temporary folder

The sweep is `mpadapt run -m task=toy_gamma gamma=0,0.1,1 repeats=3` (9 runs, a few seconds); the table is
the final iteration's mean reward and KL(pi || pi_d) per gamma, mean and std over the repeats.
"""
import subprocess
import sys
import tempfile

from mpadapt.store import Store

results = sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="mpadapt-sweep-")
subprocess.run([sys.executable, "-m", "mpadapt.cli.main", "run", "-m", "task=toy_gamma", "gamma=0,0.1,1",
                "repeats=3", "verbose=0", f"results_dir={results}"], check=True, stdout=subprocess.DEVNULL)

store = Store(results)
runs = store.runs_frame()[["run_id", "gamma", "repeat"]]        # one row per run: its config as columns
metrics = store.read_table("metrics").merge(runs, on="run_id")  # one row per run and iteration
final = metrics[metrics["iteration"] == metrics["iteration"].max()]
print(final.groupby("gamma")[["reward_mean", "kl_target"]].agg(["mean", "std"]).round(3))
