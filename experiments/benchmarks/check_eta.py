"""How close is a run's progress ETA to the truth?  Runs one configuration and compares, after each iteration,
the ETA that ``mpadapt run`` would print with the time the run really took to finish (store write included).

    python -m mpadapt.experiments.benchmarks.check_eta task=hole_reach gamma=0.01
    python -m mpadapt.experiments.benchmarks.check_eta task=hole_reach algorithm=reps n_samples=250 n_iterations=50

The issue's bar: within 30 % of the truth once 20 % of the iterations are done.  The store is a temporary folder.
"""

from __future__ import annotations

import sys
import tempfile
import time

from mpadapt.process import prepare_process  # loads no numpy: the process is set up first (main)


def measure(overrides):
    """list of (iteration, n_iterations, eta_s, true_s) for one run of ``overrides``."""
    from mpadapt.cli import progress as progress_module
    from mpadapt.cli.run import CONF_DIR, run_repeat
    from mpadapt.cli.sweep import prevalidate

    with tempfile.TemporaryDirectory() as folder:
        (cfg,) = prevalidate([*overrides, f"results_dir={folder}"], CONF_DIR)
        log = []
        printing = progress_module.Progress.iteration

        def spy(self, run_id, it, total, record):
            self.verbose = 0
            printing(self, run_id, it, total, record)
            log.append((it, total, self.previous, self.left_s(it, total, self.previous)))

        progress_module.Progress.iteration = spy
        try:
            run_repeat(cfg, 0, verbose=0)
        finally:
            progress_module.Progress.iteration = printing
        end = time.perf_counter()
    return [(it, total, eta, end - at) for it, total, at, eta in log]


USAGE = """usage: python -m mpadapt.experiments.benchmarks.check_eta [KEY=VALUE ...]

Runs one configuration of `mpadapt run` (the same KEY=VALUE overrides, e.g. task=hole_reach gamma=0.01) into
a temporary store and prints, for some iterations, the ETA the progress line would show against the time
the run really took to finish, and the verdict at 20 % of the iterations (the bar: within 30 %)."""


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if any(a in ("-h", "--help") for a in argv):
        print(USAGE)
        return
    prepare_process()  # one BLAS thread and the malloc settings, as every mpadapt command has
    rows = measure(argv)
    total = rows[-1][1]
    at_20 = next(r for r in rows if r[0] >= 0.2 * total)
    print(f"{'iteration':>10} {'ETA s':>8} {'true s':>8} {'ETA/true':>9}")
    for it, _, eta, true in rows:
        if it <= 2 or it % max(1, total // 10) == 0 or it == at_20[0]:
            print(f"{it:>6}/{total:<3} {eta:8.2f} {true:8.2f} {eta / true:9.2f}")
    ratio = at_20[2] / at_20[3]
    verdict = "within" if abs(ratio - 1) <= 0.3 else "OUTSIDE"
    print(f"at 20 % (iteration {at_20[0]}): ETA/true = {ratio:.2f}, {verdict} 30 %")


if __name__ == "__main__":
    main()
