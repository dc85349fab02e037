"""Benchmark: rollouts per second of the hole-reaching reward on one core.

Run ``python experiments/benchmarks/bench_hole_reach.py [--samples 2500] [--repeats 7]``.
Pins BLAS to one thread (and sets the CLI's malloc) before numpy is imported, times
``task.evaluate(w, a, rng)`` (combination + rollout + exact collision checks +
reward terms) on a batch of samples of the initial policies, and compares with
a naive baseline measured in the same run: a straightforward per-sample,
per-step Python loop (forward kinematics and segment tests with ``math``), on a
few samples, extrapolated.  Not a test; prints a small table.
"""

from mpadapt.process import prepare_process

prepare_process()  # one BLAS thread and the CLI's malloc settings, before numpy loads

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from mpadapt import tasks  # noqa: E402
from mpadapt.experiments.benchmarks.baselines import loop_hole_reach_collisions  # noqa: E402
from mpadapt.experiments.benchmarks.timing import timed  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2500)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--naive-samples", type=int, default=50)
    parser.add_argument("--n-steps", type=int, default=200)
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    task = tasks.make("hole_reach", n_steps=args.n_steps)
    build = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    w = task.init_policy_w().sample(args.samples, rng)
    a = task.init_policy_a().sample(args.samples, rng)
    n = args.samples

    task.evaluate(w[:64], a[:64], np.random.default_rng(1))  # warm-up
    best, med, _ = timed(lambda: task.evaluate(w, a, np.random.default_rng(1)), args.repeats)
    best_w, med_w, _ = timed(lambda: task.evaluate_weights(w), args.repeats)

    m = args.naive_samples
    t_naive, _, _ = timed(lambda: loop_hole_reach_collisions(task, w[:m]), 1)
    ref = loop_hole_reach_collisions(task, w[:m]).any(1)
    agree = np.mean(ref == task.evaluate_weights(w[:m])["collision"])

    rate = n / best
    rate_naive = m / t_naive
    print(f"task construction (first, uncached): {build * 1e3:.1f} ms")
    print(f"samples x steps: {n} x {task.n_steps}, obstacle {task.obstacle}, one thread")
    print(f"{'method':44s} {'time/batch':>12s} {'rollouts/s':>12s}")
    print(f"{'task.evaluate(w, a, rng)  (best / median)':44s} {best * 1e3:9.1f} ms {rate:12,.0f}"
          f"   (median {n / med:,.0f}/s)")
    print(f"{'task.evaluate_weights(w)  (best / median)':44s} {best_w * 1e3:9.1f} ms {n / best_w:12,.0f}"
          f"   (median {n / med_w:,.0f}/s)")
    print(f"{'naive per-sample/per-step loop (' + str(m) + ' samples)':44s} {t_naive / m * n * 1e3:9.1f} ms"
          f" {rate_naive:12,.0f}   (extrapolated to {n})")
    print(f"speed-up over naive: {rate / rate_naive:.0f}x; naive and vectorised collisions agree on {agree:.0%} of {m}")
    target = 150_000  # rollouts/s per core at 2500 x 200, the speed the benchmark checks
    print(f"target >= {target:,} rollouts/s (best time): {'met' if rate >= target else 'NOT met'}")


if __name__ == "__main__":
    main()
