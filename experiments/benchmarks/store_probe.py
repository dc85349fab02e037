"""One timed store operation in a fresh process, for ``mpadapt bench --case store``: prints one JSON line.

``python store_probe.py selection ROOT ENTRY``: the run ids the report selects for ``ENTRY`` (as ``mpadapt
report`` does, from a fresh :class:`Store`).  ``python store_probe.py skip ROOT JOBS.json``: the sweep's skip
check, ``run_one(cfg, repeat)`` of every job that is done for this install (so all skipped).  ``python
store_probe.py cli ROOT ARGS...``: ``mpadapt ARGS --results-dir ROOT`` as the console script runs it (its
output discarded).  Each also reports the process's peak RSS (``VmHWM``: the parent's pages before ``exec`` do
not count, unlike ``ru_maxrss``).  It uses only what every mpadapt version with a ``Store`` has, so
``--store-before PYTHON`` can time an older install on the same store.
"""

from __future__ import annotations

import json
import sys
import time


def selection(root, entry):
    from mpadapt.experiments import MissingRuns, registry
    from mpadapt.experiments.report import _Frozen, _selected
    from mpadapt.store import Store

    entries = registry()
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        ids = _selected(_Frozen(Store(root)), entries[entry])
    except MissingRuns:
        ids = []
    return {"seconds": time.perf_counter() - t0, "cpu_seconds": time.process_time() - c0, "runs": len(ids)}


def skip(root, jobs_file):
    """The skip check of the jobs that are done for this install.  A job whose run identity this install computes
    differently (an older install, after a method's identity changed) has no run in the store and would be
    computed, not skipped: it is left out of the timing (``other_identity``) and nothing is written."""
    import os

    from mpadapt.experiment import identity, normalise, run_id_of, run_one

    with open(jobs_file) as fh:
        jobs = json.load(fh)
    t0 = time.perf_counter()
    made = {}
    for raw, _ in jobs:
        key = json.dumps(raw, sort_keys=True)
        if key not in made:  # a sweep normalises each configuration once (prevalidate)
            made[key] = normalise(dict(raw, results_dir=root))
    t1 = time.perf_counter()
    done = [(made[json.dumps(raw, sort_keys=True)], repeat) for raw, repeat in jobs]
    done = [(cfg, repeat) for cfg, repeat in done
            if os.path.isdir(os.path.join(root, "runs", run_id_of(identity(cfg, repeat))))]
    t2, c2 = time.perf_counter(), time.process_time()
    skipped = sum(bool(run_one(cfg, repeat)["skipped"]) for cfg, repeat in done)
    return {"seconds": time.perf_counter() - t2, "cpu_seconds": time.process_time() - c2, "normalise_s": t1 - t0,
            "runs": len(done), "skipped": skipped, "other_identity": len(jobs) - len(done)}


def cli(root, *argv):
    import io
    from contextlib import redirect_stdout

    import mpadapt.cli.main as cli_main

    # as the installed console script runs it (``console``, where the install has one, freezes what is alive
    # before the process exits)
    entry = getattr(cli_main, "console", None) or cli_main.main
    sys.argv = ["mpadapt", *argv, "--results-dir", root]
    t0 = time.perf_counter()
    with redirect_stdout(io.StringIO()) as out:
        code = entry()
    return {"seconds": time.perf_counter() - t0, "code": code, "lines": len(out.getvalue().splitlines())}


def peak_rss_mb():
    """Peak resident memory of this process since it started (VmHWM), in MB."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


if __name__ == "__main__":
    what, *args = sys.argv[1:]
    result = {"selection": selection, "skip": skip, "cli": cli}[what](*args)
    print(json.dumps(dict(result, rss_mb=peak_rss_mb())), flush=True)
