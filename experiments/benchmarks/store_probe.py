"""One timed store operation in a fresh process, for ``mpadapt bench --case store``: prints one JSON line.

``python store_probe.py selection ROOT ENTRY``: the run ids the report selects for ``ENTRY`` (as ``mpadapt
report`` does, from a fresh :class:`Store`).  ``python store_probe.py skip ROOT JOBS.json``: the sweep's skip
check, ``run_one(cfg, repeat)`` of every job (all done, so all skipped).  It uses only what every mpadapt
version with a ``Store`` has, so ``--store-before PYTHON`` can time an older install on the same store.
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
    t0 = time.perf_counter()
    try:
        ids = _selected(_Frozen(Store(root)), entries[entry])
    except MissingRuns:
        ids = []
    return {"seconds": time.perf_counter() - t0, "runs": len(ids)}


def skip(root, jobs_file):
    from mpadapt.experiment import normalise, run_one

    with open(jobs_file) as fh:
        jobs = json.load(fh)
    t0 = time.perf_counter()
    made = {}
    for raw, _ in jobs:
        key = json.dumps(raw, sort_keys=True)
        if key not in made:  # a sweep normalises each configuration once (prevalidate)
            made[key] = normalise(dict(raw, results_dir=root))
    t1 = time.perf_counter()
    skipped = sum(bool(run_one(made[json.dumps(raw, sort_keys=True)], repeat)["skipped"]) for raw, repeat in jobs)
    return {"seconds": time.perf_counter() - t1, "normalise_s": t1 - t0, "runs": len(jobs), "skipped": skipped}


if __name__ == "__main__":
    what, *args = sys.argv[1:]
    print(json.dumps({"selection": selection, "skip": skip}[what](*args)), flush=True)
