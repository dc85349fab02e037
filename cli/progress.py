"""Progress lines on stderr: at most one every few seconds per run, one per finished run."""

from __future__ import annotations

import sys
import time


class Progress:
    """Throttled progress of one run.

    Parameters
    ----------
    verbose : int
        0 silent, 1 a line every ``every_s`` seconds, 2 every iteration.
    every_s : float
    """

    def __init__(self, verbose=1, every_s=5.0):
        self.verbose, self.every_s = verbose, every_s
        self.start = self.last = time.perf_counter()
        self.best = -float("inf")

    def iteration(self, run_id, it, total, record):
        """Called by the runner after each iteration."""
        self.best = max(self.best, record["reward_max"])
        now = time.perf_counter()
        if self.verbose == 0 or (self.verbose == 1 and now - self.last < self.every_s and it < total):
            return
        if self.verbose == 1 and it == total:
            return  # the finished-run line follows
        self.last = now
        left = (now - self.start) / it * (total - it)
        print(f"  run {run_id}: iteration {it}/{total}, reward {record['reward_mean']:.4g} "
              f"(best {self.best:.4g}), KL(pi||pi_d) {record['kl_target']:.4g}, ~{left:.0f} s left",
              file=sys.stderr, flush=True)

    @staticmethod
    def run_done(label, res, done, total, start, verbose):
        """One line per finished (or skipped) run."""
        if verbose == 0:
            return
        elapsed = time.perf_counter() - start
        left = elapsed / done * (total - done)
        if res.get("skipped"):
            what = "already in the store, skipped"
            if res.get("versions_changed"):
                what += f" (made with other versions: {res['versions_changed']}; delete it to recompute)"
        else:
            free = res.get("free")
            free_txt = "" if free is None or free != free else f", collision free {100 * free:.1f} %"
            what = (f"done in {res['wall_s']:.1f} s: reward {res['reward']:.4g}, "
                    f"KL(pi||pi_d) {res['kl_target']:.4g}{free_txt}")
        print(f"[{done}/{total}] {label} run {res['run_id']} {what}"
              + (f" (~{left:.0f} s left)" if done < total else ""), file=sys.stderr, flush=True)
