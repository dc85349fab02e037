"""Progress lines on stderr: at most one every few seconds per run, one per finished run, one per sweep step."""

from __future__ import annotations

import json
import os
import sys
import time

from mpadapt.experiment import run_id
from mpadapt.store import Store

#: environment variable that hands a sweep's runs to the launcher's worker processes
SWEEP_ENV = "MPADAPT_SWEEP"


def _mean(values):
    return sum(values) / len(values)


class Progress:
    """Throttled progress of one run.

    Parameters
    ----------
    verbose : int
        0 silent, 1 a line every ``every_s`` seconds, 2 every iteration.
    every_s : float
    """

    def __init__(self, verbose=1, every_s=5.0, eval_ratio=0.0, clock=time.perf_counter, n_policies=4):
        self.verbose, self.every_s, self.eval_ratio, self.clock = verbose, every_s, eval_ratio, clock
        self.n_policies = n_policies
        self.start = self.last = clock()
        self.previous = None  # clock at the end of the latest iteration
        self.best = -float("inf")
        # per iteration after the first: wall, sampling-and-evaluate and update seconds
        self.iteration_s, self.sampling_s, self.update_s = [], [], []

    def left_s(self, it, total, now):
        """Seconds left in the run after iteration ``it`` of ``total``.

        The remaining iterations cost the mean wall time of the iterations after
        the first (the first also pays the set-up and warm-up).  The post-hoc
        evaluation samples and scores ``n_policies`` policies of ``eval_samples``
        each: ``eval_ratio`` iterations' worth of sampling-and-evaluate time
        (``evaluate_s`` of the metrics), plus, per policy, the iteration's
        diagnostic KLs (its wall time less sampling, evaluation and update).
        Without the split (a caller that passes no timings) the whole iteration
        time stands in for the sampling.
        """
        per = _mean(self.iteration_s) if self.iteration_s else (now - self.start) / it
        if not self.sampling_s:
            return per * (total - it + self.eval_ratio)
        sampling = _mean(self.sampling_s)
        diagnostics = max(per - _mean(self.update_s) - sampling, 0.0)
        return per * (total - it) + self.eval_ratio * sampling + self.n_policies * diagnostics

    def iteration(self, run_id, it, total, record):
        """Called by the runner after each iteration."""
        self.best = max(self.best, record["reward_max"])
        now = self.clock()
        if self.previous is not None:
            self.iteration_s.append(now - self.previous)
            if "evaluate_s" in record:
                self.sampling_s.append(record["evaluate_s"])
                self.update_s.append(record.get("update_s", 0.0))
        self.previous = now
        if self.verbose == 0 or (self.verbose == 1 and now - self.last < self.every_s and it < total):
            return
        if self.verbose == 1 and it == total:
            return  # the finished-run line follows
        self.last = now
        left = self.left_s(it, total, now)
        print(f"  run {run_id}: iteration {it}/{total}, reward {record['reward_mean']:.4g} "
              f"(best {self.best:.4g}), KL(pi||pi_d) {record['kl_target']:.4g}, ~{left:.0f} s left",
              file=sys.stderr, flush=True)

    @staticmethod
    def in_flight(label, res, verbose):
        """One line for a run another process is making."""
        if verbose:
            print(f"{label} run {res['run_id']} is in flight in another process; waiting for it at the end",
                  file=sys.stderr, flush=True)

    @staticmethod
    def run_done(label, res, done, total, start, verbose):
        """One line per finished (or skipped) run; a damaged run that was made again is said even at verbose=0."""
        if verbose == 0:
            if res.get("damaged"):
                print(f"mpadapt: warning: {label} run {res['run_id']} was damaged ({res['damaged']}); moved to "
                      f"{res['quarantined']} and recomputed", file=sys.stderr, flush=True)
            return
        elapsed = time.perf_counter() - start
        left = elapsed / done * (total - done)
        if res.get("skipped"):
            what = ("made by another process, skipped" if res.get("by_other")
                    else "already in the store, skipped")
            if res.get("versions_changed"):
                what += f" (made with other versions: {res['versions_changed']}; delete it to recompute)"
        else:
            free = res.get("free")
            free_txt = "" if free is None or free != free else f", collision free {100 * free:.1f} %"
            wall = res["wall_s"]
            took = f"{wall:.1f} s" if not round(wall, 1) < 0.1 else f"{1e3 * wall:.0f} ms"  # 0.09996 s: "0.1 s"
            what = (f"done in {took}: reward {res['reward']:.4g}, "
                    f"KL(pi||pi_d) {res['kl_target']:.4g}{free_txt}")
            if res.get("damaged"):
                what = f"was damaged ({res['damaged']}); moved to {res['quarantined']} and recomputed: " + what
        count = f"[{done}/{total}] " if total > 1 else ""  # the job's repeats; a single run needs no count
        print(f"{count}{label} run {res['run_id']} {what}"
              + (f" (~{left:.0f} s left)" if done < total else ""), file=sys.stderr, flush=True)


class SweepProgress:
    """The whole sweep's progress: runs in the store of all the sweep's runs, and an ETA.

    The parent process exports the sweep's run ids (:meth:`export`); each job of
    the launcher counts them in the store after each run (:meth:`line`), so the
    count is right whichever process made a run.
    """

    def __init__(self, runs, start, done0, verbose=1):
        self.runs, self.start, self.done0, self.verbose = runs, start, done0, verbose

    @staticmethod
    def export(jobs):
        """Put the run ids of ``jobs`` (normalised configs) into the environment of the workers."""
        runs = {}
        for cfg in jobs:
            runs.setdefault(cfg["results_dir"], []).extend(run_id(cfg, i) for i in range(cfg["repeats"]))
        done0 = sum(Store(root).is_complete(rid) for root, ids in runs.items() for rid in ids)
        os.environ[SWEEP_ENV] = json.dumps({"runs": runs, "start": time.time(), "done0": done0})

    @classmethod
    def from_env(cls, verbose=1):
        """The exported sweep, or None (no sweep, or verbose=0)."""
        text = os.environ.get(SWEEP_ENV)
        if not text or not verbose:
            return None
        try:
            data = json.loads(text)
            return cls(data["runs"], float(data["start"]), int(data["done0"]), verbose)
        except (ValueError, KeyError, TypeError):
            return None

    @property
    def total(self):
        return sum(len(ids) for ids in self.runs.values())

    def done(self):
        return sum(Store(root).is_complete(rid) for root, ids in self.runs.items() for rid in ids)

    def text(self, done=None, now=None):
        """``sweep: D/T runs in the store, ~S s left`` (the ETA from the runs this sweep made)."""
        done = self.done() if done is None else done
        now = time.time() if now is None else now
        made = done - self.done0
        total = self.total
        if done >= total:
            eta = "all done"
        elif made <= 0:
            eta = "ETA after the first run"
        else:
            eta = f"~{(now - self.start) / made * (total - done):.0f} s left"
        return f"sweep: {done}/{total} runs in the store, {eta}"

    def line(self):
        print(self.text(), file=sys.stderr, flush=True)
