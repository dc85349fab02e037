"""Benchmark: one optimiser iteration of the table-wiping task (500 samples, 400 parameters) on one core.

Run ``python experiments/benchmarks/bench_table_wipe.py [--samples 500] [--repeats 7]``.
Pins BLAS to one thread (and sets the CLI's malloc) before numpy is imported and times one full
iteration of the Adapter: ``ask`` (500 weight and activation samples),
``task.evaluate(w, a, rng)`` (combination with fresh pi_d samples, end-state
pins, float32 FK of the sponge at every step, collision, contact, joint-limit
and acceleration terms) and ``tell`` (the joint dual and both weighted
updates).  The baseline, measured in the same run, is a straightforward
per-sample, per-step Python loop over the same reward's kinematic part (4x4
DH products per joint with numpy, scalar distance tests with ``math``), on a
few samples, extrapolated.  Not a test; prints a small table.  The target is
< 0.3 s per iteration.
"""

from mpadapt.process import prepare_process

prepare_process()  # one BLAS thread and the CLI's malloc settings, before numpy loads

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from mpadapt import tasks  # noqa: E402
from mpadapt.adapter import Adapter  # noqa: E402
from mpadapt.experiments.benchmarks.baselines import loop_table_wipe_terms  # noqa: E402
from mpadapt.experiments.benchmarks.timing import timed  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--naive-samples", type=int, default=4)
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    task = tasks.make("table_wipe")
    build = time.perf_counter() - t0
    n = args.samples
    adapter = Adapter(task.init_policy_w(), task.init_policy_a(), task.demo_policy, 1e-3, 0.5, 0.5)
    rng = np.random.default_rng(0)

    def iteration():
        w, a = adapter.ask(n, rng)
        out = task.evaluate(w, a, rng)
        adapter.tell(w, a, out["reward"])

    iteration()  # warm-up
    best, med, cpu = timed(iteration, args.repeats)
    w, a = adapter.ask(n, rng)
    best_e, med_e, _ = timed(lambda: task.evaluate(w, a, np.random.default_rng(1)), args.repeats)
    best_w, _, _ = timed(lambda: task.evaluate_weights(w), args.repeats)

    m = args.naive_samples
    t0 = time.perf_counter()
    ref = loop_table_wipe_terms(task, w[:m])  # timed once, and its result kept as the reference
    t_naive = time.perf_counter() - t0
    fast = task.evaluate_weights(w[:m])
    agree = np.mean([h == c for (h, _, _), c in zip(ref, fast["collision"], strict=True)])
    naive_batch = t_naive / m * n

    print(f"task construction (first, uncached: demonstrations by IK, pi_d): {build:.2f} s")
    print(f"samples x steps: {n} x {task.n_steps}, parameters {task.dim_w} + {task.dim_a}, one thread")
    print(f"{'part':52s} {'best':>9s} {'median':>9s}")
    print(f"{'one iteration: ask + evaluate + tell':52s} {best * 1e3:7.1f} ms {med * 1e3:7.1f} ms"
          f"  (cpu {cpu * 1e3:.1f} ms)")
    print(f"{'task.evaluate(w, a, rng) (combination + reward)':52s} {best_e * 1e3:7.1f} ms {med_e * 1e3:7.1f} ms")
    print(f"{'task.evaluate_weights(w) (reward only)':52s} {best_w * 1e3:7.1f} ms")
    print(f"{'naive per-sample/per-step loop (' + str(m) + ' samples, extrapolated)':52s} {naive_batch * 1e3:7.0f} ms")
    print(f"speed-up of evaluate_weights over the naive loop: {naive_batch / best_w:.0f}x; collision flags agree on "
          f"{agree:.0%} of {m}")
    print(f"target < 300 ms per iteration: {'met' if best < 0.3 else 'NOT met'} (best), "
          f"{'met' if med < 0.3 else 'NOT met'} (median)")


if __name__ == "__main__":
    main()
