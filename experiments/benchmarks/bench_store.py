"""What the durable, self-checking store costs: the time of ``Store.write_run`` per run, and of reading a store.

Run ``python experiments/benchmarks/bench_store.py [--runs 200]``.  One 2-iteration ``toy_gamma`` run is
computed once and written ``--runs`` times under fresh run ids into a temporary store (every write fsyncs
each file, the folder and ``runs/``); then ``runs_frame()`` plus ``read_table("metrics")`` read it back,
which re-hashes and checksum-verifies every run.  The run itself is timed for scale.
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))

from mpadapt.process import prepare_process  # noqa: E402

prepare_process()  # one BLAS thread and the CLI's malloc settings, before numpy loads

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from mpadapt.experiments.benchmarks.timing import timed  # noqa: E402
from mpadapt.runner import execute  # noqa: E402
from mpadapt.store import Store  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    args = parser.parse_args(argv)
    algo = {"name": "adapter", "reward_estimator": "joint", "expectation_term": True, "delta_a": 0.0}
    run_s, _, _ = timed(lambda: execute({"name": "toy_gamma"}, algo, 0.0, 0.5, 0.5, 0.0, 100, 2, 0, 0,
                                        eval_samples=500), 3)
    res = execute({"name": "toy_gamma"}, algo, 0.0, 0.5, 0.5, 0.0, 100, 2, 0, 0, eval_samples=500)
    manifest = {"config": {"task": {"name": "toy_gamma"}, "n_iterations": 2}, "wall_s": res.wall_s}
    with tempfile.TemporaryDirectory() as root:
        store = Store(root)
        writes = []
        for i in range(args.runs):
            t0 = time.perf_counter()
            store.write_run(f"bench{i:08d}", manifest, res.metrics, res.policies, res.evaluation, res.basis)
            writes.append(time.perf_counter() - t0)
        read_s, _, _ = timed(lambda: (Store(root).runs_frame(), Store(root).read_table("metrics")), 3)
    print(f"one 2-iteration toy_gamma run (best of 3): {run_s * 1e3:.0f} ms")
    print(f"Store.write_run, {args.runs} runs: median {np.median(writes) * 1e3:.1f} ms, "
          f"best {min(writes) * 1e3:.1f} ms ({np.median(writes) / run_s:.1%} of the run)")
    print(f"runs_frame() + read_table('metrics') over {args.runs} runs (best of 3): {read_s:.2f} s")


if __name__ == "__main__":
    main()
