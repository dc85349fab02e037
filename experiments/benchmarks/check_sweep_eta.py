"""How close is a sweep's ETA to the truth?  Runs a sweep (``mpadapt run -m ...``) into a temporary store, keeps
its progress events, and replays them through the monitor: at 10, 20, ..., 90 % of the runs done it prints the
time left that the live line showed against the time the sweep really took from there.

    python -m mpadapt.experiments.benchmarks.check_sweep_eta +experiment=fig3_2
    python -m mpadapt.experiments.benchmarks.check_sweep_eta --events FILE +experiment=fig3_2   # replay only

The issue's bar: within 30 % of the truth after 10 % of the runs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

from mpadapt.process import prepare_process  # loads no numpy: the process is set up first (main)


def replay(events, jobs):
    """list of (runs done, time, ETA s or None, true s left): the monitor's ETA after each finished run."""
    from mpadapt.cli.progress import SweepMonitor

    monitor = SweepMonitor(jobs, verbose=0)
    end = max(ev["t"] for ev in events if ev.get("kind") == "done")
    rows = []
    for ev in sorted(events, key=lambda e: e["t"]):
        monitor.handle([ev])
        if ev.get("kind") == "done":
            rows.append((len(monitor.done), ev["t"], monitor.eta.eta(ev["t"]), end - ev["t"]))
    return rows


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    events_file = None
    if argv[:1] == ["--events"]:
        events_file, argv = argv[1], argv[2:]
    prepare_process()
    from mpadapt.cli.run import CONF_DIR
    from mpadapt.cli.sweep import prevalidate

    with tempfile.TemporaryDirectory() as folder:
        jobs = prevalidate(["-m", *argv, f"results_dir={folder}"], CONF_DIR)
        if events_file is None:
            events_file = os.path.join(folder, "events.jsonl")
            env = dict(os.environ, MPADAPT_PROGRESS_KEEP=events_file)
            subprocess.run([sys.executable, "-m", "mpadapt.cli.main", "run", "-m", *argv, f"results_dir={folder}",
                            "verbose=0"], env=env, check=True)
        with open(events_file) as f:
            events = [json.loads(line) for line in f if line.strip()]
        for job in jobs:
            job["results_dir"] = folder
        rows = replay(events, jobs)
    total = len(rows)
    print(f"{'done':>9} {'ETA s':>8} {'true s':>8} {'ETA/true':>9}")
    for pct in range(10, 100, 10):
        done, _, eta, true = next(r for r in rows if r[0] >= pct / 100 * total)
        ratio = f"{eta / true:9.2f}" if eta is not None and true > 0 else f"{'-':>9}"
        print(f"{done:>5}/{total} {eta if eta is not None else float('nan'):8.1f} {true:8.1f} {ratio}")


if __name__ == "__main__":
    main()
