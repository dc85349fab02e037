"""Profile the hot paths with pyinstrument: REPS ask+tell at the thesis sizes, hole-reaching evaluate.

Run ``python experiments/benchmarks/profile_hot.py [--iterations 30] [--top 3]``.  Pins BLAS to one
thread, runs each case for ``--iterations`` ask+tell steps (or evaluate calls) under pyinstrument and
prints the hottest functions by self time.  Needs ``pip install pyinstrument``.  Not a test.
"""

from mpadapt.process import prepare_process

prepare_process()  # one BLAS thread and the CLI's malloc settings, before numpy loads

import argparse  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402

from mpadapt import REPS, Gaussian, tasks  # noqa: E402


def hottest(session, top):
    """(function, file:line, self seconds) of the ``top`` frames with most self time."""
    acc = {}

    def walk(frame):
        real = [c for c in frame.children if not c.is_synthetic]
        own = frame.time - sum(c.time for c in real)  # time in this frame's own code ([self] leaves)
        if not frame.is_synthetic:
            key = (frame.function, f"{os.path.basename(frame.file_path or '?')}:{frame.line_no}")
            acc[key] = acc.get(key, 0.0) + own
        for child in real:
            walk(child)

    walk(session.root_frame())
    total = session.duration
    rows = sorted(acc.items(), key=lambda kv: -kv[1])[:top]
    return [(f, loc, t, t / total) for (f, loc), t in rows]


def reps_case(d, n, iterations, gamma):
    rng = np.random.default_rng(0)
    target = rng.standard_normal(d)
    pd = Gaussian(np.zeros(d), np.eye(d))
    opt = REPS(Gaussian(np.zeros(d), np.eye(d)), epsilon=0.5, target=pd if gamma else None, gamma=gamma)

    def run():
        for _ in range(iterations):
            x = opt.ask(n, rng)
            opt.tell(x, -np.sum((x - target) ** 2, axis=1))
    return run


def hole_case(n, iterations):
    task = tasks.make("hole_reach", n_steps=200)
    rng = np.random.default_rng(0)
    w = task.init_policy_w().sample(n, rng)
    a = task.init_policy_a().sample(n, rng)

    def run():
        for _ in range(iterations):
            task.evaluate(w, a, np.random.default_rng(1))
    return run


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] + " Needs pyinstrument.")
    parser.add_argument("--iterations", type=int, default=30, help="iterations per case (default 30)")
    parser.add_argument("--top", type=int, default=3, help="functions listed per case (default 3)")
    args = parser.parse_args(argv)
    try:
        from pyinstrument import Profiler
    except ImportError:
        sys.exit("profile_hot.py needs pyinstrument, which mpadapt does not install: pip install pyinstrument")
    cases = [(f"REPS gamma=0 {d}x{n}", reps_case(d, n, args.iterations, 0.0)) for d, n in
             ((60, 250), (400, 500), (50, 2500))]
    cases.append(("REPS gamma=0.1 60x250", reps_case(60, 250, args.iterations, 0.1)))
    cases.append(("hole_reach evaluate 2500x200", hole_case(2500, max(3, args.iterations // 5))))
    for name, fn in cases:
        prof = Profiler(interval=0.0005)
        prof.start()
        fn()
        prof.stop()
        print(f"== {name}: {prof.last_session.duration:.2f} s")
        for f, loc, t, frac in hottest(prof.last_session, args.top):
            print(f"   {f:32s} {loc:28s} {t:7.3f} s {frac:6.1%}")


if __name__ == "__main__":
    main()
