"""Progress on stderr: one live line per sweep on a terminal, a few plain lines elsewhere (CI, logs, SLURM).

Workers never write progress to the terminal.  Each run appends small events (one JSON line, written with
one ``write`` call to a file opened for appending: start, iterations, done) to the sweep's event file
(:class:`EventLog`, its path in ``$MPADAPT_PROGRESS``), and one :class:`SweepMonitor` thread in the process
that started the command reads them and writes every line, so lines of two workers never interleave.

- On a terminal the monitor draws one live line with tqdm: runs done / total, runs per second, the time
  left (:class:`EtaEstimator`) and the runs in flight with the keys that differ between the sweep's runs;
  a single run shows its iterations.  Finished runs print above it.
- Elsewhere it writes the same as plain lines: one per finished run (with the time left), a status line
  after half a minute and then at doubling intervals, and, for a single run that lasts, its iteration every
  ten seconds.

``verbose=1`` names, per finished run, what differs between the sweep's runs (the swept keys, the repeat);
``verbose=2`` adds the run's id and numbers and a line per iteration; ``verbose=0`` prints only warnings.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

from mpadapt.experiment import run_id
from mpadapt.experiments.words import counted
from mpadapt.store import Store

#: environment variable with the path of the event file the runs of a command append to
EVENTS_ENV = "MPADAPT_PROGRESS"
#: environment variable: copy the event file to this path when the command ends (to replay a sweep's ETA)
KEEP_ENV = "MPADAPT_PROGRESS_KEEP"
#: config keys that never tell a sweep's runs apart (operational; the repeat is shown on its own)
_NOT_SWEPT = ("results_dir", "n_jobs", "verbose", "dask_address", "report", "repeats")


def _mean(values):
    return sum(values) / len(values)


def _fmt_s(seconds):
    """``42 s``, ``3 min 5 s``, ``1 h 2 min``."""
    s = max(0, round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60} s"
    return f"{s // 3600} h {s % 3600 // 60} min"


def _took(wall):
    return f"{wall:.1f} s" if not round(wall, 1) < 0.1 else f"{1e3 * wall:.0f} ms"  # 0.09996 s: "0.1 s"


class EventLog:
    """An append-only file of JSON events, one line each, shared by the processes of one command.

    Each :meth:`emit` is one ``os.write`` of one line to a file opened with ``O_APPEND``, so lines of
    concurrent writers never mix.  A writer on another machine (Dask, SLURM) that cannot open the path
    emits nothing; the monitor then still counts the runs in the store.
    """

    def __init__(self, path):
        self.path = Path(path)
        self._offset, self._rest = 0, b""

    def emit(self, kind, **fields):
        line = json.dumps({"kind": kind, "t": time.time(), "pid": os.getpid(), **fields}, default=str) + "\n"
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        except OSError:
            return
        try:
            os.write(fd, line.encode())
        except OSError:
            pass
        finally:
            os.close(fd)

    def read(self):
        """list of dict: the events written since the last call (complete lines only)."""
        try:
            with open(self.path, "rb") as f:
                f.seek(self._offset)
                data = f.read()
        except OSError:
            return []
        self._offset += len(data)
        *lines, self._rest = (self._rest + data).split(b"\n")
        out = []
        for line in lines:
            try:
                out.append(json.loads(line))
            except ValueError:
                continue
        return out


class Progress:
    """Progress of one run, called by the runner after every iteration.

    Sends an ``iter`` event to ``sink`` at most every ``every_s`` seconds (every iteration at verbose=2),
    with the run's time left (:meth:`left_s`).

    Parameters
    ----------
    verbose : int
        0 nothing, 1 an event every ``every_s`` seconds, 2 every iteration.
    every_s : float
    eval_ratio : float
        The post-hoc evaluation's samples in iterations' worth of samples.
    sink : callable, optional
        ``sink(dict)``: receives the events (default: nothing is sent).
    rollouts : bool
        False for a rollout-free method (:attr:`mpadapt.methods.Method.rollouts`): the runner calls back once,
        after its one solve; the event says how long the solve took (``solved_s``), and no time left is
        estimated (what the evaluation costs is unknown before it runs).
    """

    def __init__(self, verbose=1, every_s=0.5, eval_ratio=0.0, clock=time.perf_counter, n_policies=4, sink=None,
                 rollouts=True):
        self.verbose, self.every_s, self.eval_ratio, self.clock = verbose, every_s, eval_ratio, clock
        self.n_policies, self.sink, self.rollouts = n_policies, sink, rollouts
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
        """Called by the runner after each iteration (after the solve of a rollout-free method)."""
        now = self.clock()
        if not self.rollouts:
            if self.sink is not None and self.verbose:
                self.sink({"run_id": run_id, "solved_s": now - self.start, "kl": record["kl_target"]})
            return
        self.best = max(self.best, record["reward_max"])
        if self.previous is not None:
            self.iteration_s.append(now - self.previous)
            if "evaluate_s" in record:
                self.sampling_s.append(record["evaluate_s"])
                self.update_s.append(record.get("update_s", 0.0))
        self.previous = now
        if self.sink is None or self.verbose == 0:
            return
        if self.verbose == 1 and now - self.last < self.every_s and it < total:
            return
        self.last = now
        self.sink({"run_id": run_id, "it": it, "total": total, "reward": record["reward_mean"], "best": self.best,
                   "kl": record["kl_target"], "left_s": self.left_s(it, total, now)})


def swept_keys(jobs):
    """list of str: the config keys whose values differ between ``jobs`` (normalised configs).

    Nested keys are dotted (``task.hole_width``); ``task.name`` and ``algorithm.name`` read ``task`` and
    ``algorithm``.  A key whose values follow another's in every job (``epsilon_w`` with ``epsilon``), and the
    ``task.*`` / ``algorithm.*`` keys when the task or the algorithm itself is swept, are left out.
    """
    flat = [_flatten(cfg) for cfg in jobs]
    keys = []
    for key in dict.fromkeys(k for f in flat for k in f):
        if key.split(".")[0] in _NOT_SWEPT:
            continue
        if len({json.dumps(f.get(key), sort_keys=True, default=str) for f in flat}) > 1:
            keys.append(key)
    for group in ("task", "algorithm"):
        if group in keys:
            keys = [k for k in keys if not k.startswith(group + ".")]
    out, seen = [], set()
    for key in sorted(keys, key=len):  # the shortest of keys whose values go together
        column = json.dumps([f.get(key) for f in flat], default=str)
        if column not in seen:
            seen.add(column)
            out.append(key)
    return [k for k in keys if k in out]


def _flatten(cfg, prefix=""):
    out = {}
    for key, value in cfg.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[("task" if prefix == "task." and key == "name" else
                 "algorithm" if prefix == "algorithm." and key == "name" else f"{prefix}{key}")] = value
    return out


def _show(value):
    if isinstance(value, float):
        return f"{value:g}"
    return json.dumps(value) if isinstance(value, (list, dict)) else str(value)


def job_label(cfg, keys):
    """``gamma=0.01 epsilon=0.25``: the values of ``keys`` in ``cfg``."""
    flat = _flatten(cfg)
    return " ".join(f"{k}={_show(flat.get(k))}" for k in keys)


class EtaEstimator:
    """Time left in a sweep, from the measured times of its runs.

    A run's time is measured per worker process, from the previous run's finish there (or the run's start) to
    its own finish: the optimisation, the evaluation, writing it into the store and what the launcher does
    between two runs.  A run left to do is priced at the median time of the finished runs of its own
    configuration (a worker's first run, which also pays the process's warm-up, only while there is no
    other); a configuration of which no run has finished yet at the median over the configurations that
    share the most of its swept values.  A run in flight costs that less what it has run (or the time
    left that its iterations report).

    The runs are laid out as the launcher runs them: ``units`` in order, each unit's runs one after the other
    in one worker (a job of a multirun and its repeats; or single runs, for the repeats of one configuration
    that joblib spreads over processes).  Units not started yet go, in order, to the worker that is free
    first; there are as many workers as runs were ever seen in flight at once.  The time left is when the
    last worker is done.  The clock is the caller's (``now`` and the event times).

    Parameters
    ----------
    units : list of list of (str, tuple)
        Per unit, its runs as (run id, the configuration's swept values).
    """

    def __init__(self, units):
        self.units = [list(u) for u in units]
        self.config = {rid: cfg for unit in self.units for rid, cfg in unit}
        self.times = {}  # config -> finished run times
        self.started, self.finished, self.left = {}, set(), {}  # run -> slot start; done runs; run -> (t, left)
        self.last = {}  # worker -> time of its latest finish
        self.first = None
        self.workers = 1

    def start(self, run, t, worker=None):
        self.started[run] = self.last.get(worker, t) if worker is not None else t
        self.first = t if self.first is None else min(self.first, t)
        self.workers = max(self.workers, len(self.started))

    def iteration(self, run, t, left_s):
        self.left[run] = (t, left_s)

    def finish(self, run, t, worker=None, made=True):
        """A run finished at ``t``; ``made=False`` for a run that was skipped (it costs no run time)."""
        begun = self.started.pop(run, None)
        self.left.pop(run, None)
        self.finished.add(run)
        first = worker is None or worker not in self.last  # a process's first run also pays its warm-up
        if worker is not None:
            self.last[worker] = t
        if made and begun is not None:
            self.times.setdefault(self.config.get(run), []).append((first, t - begun))

    def _median(self, samples):
        warm = [x for first, x in samples if not first]
        return statistics.median(warm or [x for _, x in samples])

    def run_time(self, config):
        """Estimated seconds of one run of ``config`` (None before any run finished).

        The median of its finished runs, without the first run of each worker process when others exist.
        """
        if config in self.times:
            return self._median(self.times[config])
        if not self.times:
            return None

        def shared(other):
            return sum(a == b for a, b in zip(other or (), config or (), strict=False))

        best = max(shared(c) for c in self.times)
        return self._median([x for c, xs in self.times.items() if shared(c) == best for x in xs])

    def eta(self, now):
        """Seconds left, or None while no run has finished."""
        if not self.times:
            return None
        busy, queued = [], []  # seconds left of the units in flight; of those not started, in order
        for unit in self.units:
            left, begun = 0.0, False
            for rid, cfg in unit:
                if rid in self.finished:
                    begun = True
                    continue
                per = self.run_time(cfg)
                if rid in self.started:
                    begun = True
                    if rid in self.left:
                        t, rest = self.left[rid]
                        left += max(rest - (now - t), 0.0)
                    else:
                        left += max(per - (now - self.started[rid]), 0.0)
                else:
                    left += per
            if begun and left > 0:
                busy.append(left)
            elif not begun:
                queued.append(left)
        free = sorted(busy)[-self.workers:] + [0.0] * max(self.workers - len(busy), 0)
        for cost in queued:  # list scheduling: the next unit goes to the worker that is free first
            free.sort()
            free[0] += cost
        return max(free) if free else 0.0


class SweepMonitor:
    """Reads the runs' events and writes every progress line of one ``mpadapt run`` (a thread).

    Parameters
    ----------
    jobs : list of dict
        The normalised configs of the command's jobs (one for a single run).
    verbose : int
    stream : file, optional
        Default ``sys.stderr``.
    run_lines : bool
        One line per finished run (``mpadapt report --run-missing`` passes False: its sweeps show only the
        live line and their summary).
    tty : bool, optional
        Draw the live line (default: whether ``stream`` is a terminal).
    clock : callable
        Seconds (``time.time``; the events carry the same clock).
    status_every_s : float
        Plain output: seconds to the first status line; each next one comes after twice the wait (at most
        5 minutes), so a long sweep's log stays short.
    """

    def __init__(self, jobs, verbose=1, stream=None, run_lines=True, tty=None, clock=time.time,
                 status_every_s=30.0, iteration_every_s=10.0):
        self.stream = sys.stderr if stream is None else stream
        self.verbose, self.run_lines, self.clock = verbose, run_lines, clock
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)()) if tty is None else tty
        self.status_every_s, self.iteration_every_s = status_every_s, iteration_every_s
        job_runs = [[run_id(cfg, r) for r in range(cfg["repeats"])] for cfg in jobs]
        #: run id -> how many jobs give it (jobs that differ only in keys their method does not read share runs)
        self.shares = Counter(rid for ids in job_runs for rid in ids)
        distinct = {}  # the jobs that make different runs: what tells the runs apart
        for cfg, ids in zip(jobs, job_runs, strict=True):
            distinct.setdefault(tuple(ids), cfg)
        self.keys = swept_keys(list(distinct.values()))
        self.runs = {}  # run id -> (label, cfg, repeat)
        for cfg, ids in zip(jobs, job_runs, strict=True):
            label = job_label(cfg, self.keys) if self.keys else (
                f"task={cfg['task']['name']} algorithm={cfg['algorithm']['name']} gamma={cfg['gamma']:g}")
            for r, rid in enumerate(ids):
                rep = f"repeat {r}" if cfg["repeats"] > 1 else ""
                self.runs.setdefault(rid, (" ".join(p for p in (label, rep) if p), cfg, r))
        self.roots = sorted({cfg["results_dir"] for cfg in jobs})
        self.total = len(self.runs)
        self.single = len(distinct) == 1
        values = {rid: tuple(json.dumps(_flatten(cfg).get(k), default=str) for k in self.keys)
                  for rid, (_, cfg, _r) in self.runs.items()}
        if len(jobs) == 1:
            units = [[rid] for rid in self.runs]
        else:  # a run that several jobs give is laid out once, in the first of them
            seen, units = set(), []
            for ids in job_runs:
                units.append([rid for rid in dict.fromkeys(ids) if rid not in seen])
                seen.update(ids)
        self.eta = EtaEstimator([[(rid, values[rid]) for rid in unit] for unit in units if unit])
        self.done, self.made, self.skipped, self.other = set(), 0, 0, 0
        self.in_flight = {}  # run id -> latest iteration event (or {})
        self.solving = set()  # runs of a rollout-free method (one solve, then the evaluation)
        self.start_t = clock()
        self.last_status = self.start_t
        self.last_iteration_line = {}
        self.bar = None
        self.log = None
        self._thread, self._stop = None, threading.Event()
        self._done0 = self._store_count()
        self._last_count_t = self.start_t

    # ------------------------------------------------------------ lifecycle
    def start(self):
        """Create the event file, export its path (``$MPADAPT_PROGRESS``) and start reading; return the path."""
        fd, path = tempfile.mkstemp(prefix="mpadapt-progress-", suffix=".jsonl")
        os.close(fd)
        self.log = EventLog(path)
        self._env = os.environ.get(EVENTS_ENV)
        os.environ[EVENTS_ENV] = path
        self._thread = threading.Thread(target=self._loop, name="mpadapt-progress", daemon=True)
        self._thread.start()
        return path

    def stop(self, failed=False):
        """Read the last events, close the live line and print the summary."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self.log is not None:
            self.handle(self.log.read())
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        if self._env is None:
            os.environ.pop(EVENTS_ENV, None)
        else:
            os.environ[EVENTS_ENV] = self._env
        if self.log is not None:
            try:
                if os.environ.get(KEEP_ENV):  # for measuring the estimator on a real sweep (check_sweep_eta.py)
                    shutil.copyfile(self.log.path, os.environ[KEEP_ENV])
                self.log.path.unlink()
            except OSError:
                pass
        if not failed:
            self.summary()

    _env = None

    def _loop(self):
        while not self._stop.wait(0.2 if self.tty else 0.5):
            self.handle(self.log.read())
            self.tick()

    # -------------------------------------------------------------- events
    def handle(self, events):
        for ev in events:
            kind, rid = ev.get("kind"), ev.get("run_id")
            if kind == "start":
                self.eta.start(rid, ev["t"], ev.get("pid"))
                self.in_flight.setdefault(rid, {})
                if ev.get("solve"):
                    self.solving.add(rid)
            elif kind == "iter" and "solved_s" in ev:  # a rollout-free run: solved, now evaluated
                self.in_flight[rid] = ev
                self._iteration_line(rid, ev)
            elif kind == "iter":
                self.in_flight[rid] = ev
                self.eta.iteration(rid, ev["t"], ev.get("left_s", 0.0))
                self._iteration_line(rid, ev)
            elif kind == "done":
                self._done(rid, ev)
            elif kind == "in_flight":
                self.in_flight.pop(rid, None)
                self.eta.finish(rid, ev["t"], ev.get("pid"), made=False)
                if self.verbose and self.shares.get(rid, 1) == 1:  # not just another job of this sweep making it
                    self.write(f"{self.label(rid)}: run {rid} is in flight in another process; waiting for it "
                               "at the end")

    def label(self, rid):
        label = self.runs.get(rid, ("",))[0]
        return label or f"run {rid}"

    def _done(self, rid, res):
        self.in_flight.pop(rid, None)
        skipped = bool(res.get("skipped"))
        self.eta.finish(rid, res["t"], res.get("pid"), made=not skipped)
        if rid in self.done:
            return
        self.done.add(rid)
        if skipped:
            self.skipped += not res.get("by_other")
            self.other += bool(res.get("by_other"))
        else:
            self.made += 1
        damaged = res.get("damaged")
        if damaged and not self.verbose:
            self.write(f"mpadapt: warning: {self.label(rid)} run {rid} was damaged ({damaged}); moved to "
                       f"{res['quarantined']} and recomputed")
        if not self.verbose or not self.run_lines:
            return
        if skipped and not (self.single and self.total == 1) and self.verbose < 2 and not res.get("versions_changed"):
            return  # counted in the summary
        self.write(self.done_line(rid, res))

    def done_line(self, rid, res):
        """One line for a finished (or skipped) run: what tells it apart, its time; numbers at verbose=2 or alone."""
        n = len(self.done)
        count = f"[{n}/{self.total}" if self.total > 1 else ""
        if count and not self.tty and n < self.total:
            left = self.eta.eta(self.clock())
            count += f", ~{_fmt_s(left)} left" if left is not None else ""
        count += "] " if count else ""
        label = self.label(rid)
        if res.get("skipped"):
            what = ("made by another process, skipped" if res.get("by_other")
                    else "already in the store, skipped")
            if res.get("versions_changed"):
                what += f" (made with other versions: {res['versions_changed']}; delete it to recompute)"
            return f"{count}{label}: {what} (run {rid})"
        what = f"done in {_took(res['wall_s'])}"
        if self.verbose >= 2 or not self.keys:  # a single configuration: nothing else tells the runs apart
            free = res.get("free")
            free_txt = "" if free is None or free != free else f", collision free {100 * free:.1f} %"
            reward = "" if res["reward"] != res["reward"] else f"reward {res['reward']:.4g}, "  # none without rollouts
            what += f": {reward}KL(pi||pi_d) {res['kl_target']:.4g}{free_txt} (run {rid})"
        if res.get("damaged"):
            what = f"was damaged ({res['damaged']}); moved to {res['quarantined']} and recomputed: " + what
        return f"{count}{label}: {what}"

    def _iteration_line(self, rid, ev):
        """Plain output: a long single run's iteration every ``iteration_every_s`` (every one at verbose=2)."""
        if self.tty or not self.verbose or not self.run_lines:
            return
        if self.verbose < 2:
            if not self.single or self.total > 1 and len(self.in_flight) > 1:
                return
            if "solved_s" in ev:  # one line once the solve is done, if it lasted
                if ev["solved_s"] < 2.0:
                    return
            else:
                begun = self.eta.started.get(rid, ev["t"])
                last = self.last_iteration_line.get(rid, begun - self.iteration_every_s + 2.0)
                if ev["t"] - last < self.iteration_every_s or ev["it"] >= ev["total"]:
                    return
        self.last_iteration_line[rid] = ev["t"]
        self.write(f"  {self.label(rid)}: {self._doing(ev)}")

    @staticmethod
    def _doing(ev):
        """What a run is doing, from its latest event: its iteration and time left, or its solve."""
        if "solved_s" in ev:
            return f"solved in {_took(ev['solved_s'])} (no rollouts), KL(pi||pi_d) {ev['kl']:.4g}; evaluating"
        return (f"iteration {ev['it']}/{ev['total']}, reward {ev['reward']:.4g} (best {ev['best']:.4g}), "
                f"KL(pi||pi_d) {ev['kl']:.4g}, ~{_fmt_s(ev['left_s'])} left")

    # ------------------------------------------------------------- output
    def write(self, line):
        if self.bar is not None:
            self.bar.write(line, file=self.stream)
        else:
            self.stream.write(line + "\n")
            self.stream.flush()

    def _store_count(self):
        return sum(Store(root).is_complete(rid) for root in self.roots for rid, (_, cfg, _r) in self.runs.items()
                   if cfg["results_dir"] == root)

    def n_done(self):
        """Runs done: seen finishing, or (where events cannot reach, e.g. another machine) counted in the store."""
        now = self.clock()
        if now - self._last_count_t >= 3.0:
            self._last_count_t = now
            self._store_done = self._store_count()
        return max(len(self.done), getattr(self, "_store_done", 0))

    def status(self, now=None):
        """``170/400 runs, 9.1 runs/s, ~25 s left; now: gamma=0 n_samples=100 repeat 3 (it 12/30), ...``."""
        now = self.clock() if now is None else now
        done = self.n_done()
        parts = [f"{done}/{self.total} runs"]
        elapsed = now - (self.eta.first if self.eta.first is not None else self.start_t)
        if self.made and elapsed > 0:
            parts.append(f"{self.made / elapsed:.3g} runs/s")
        left = self.eta.eta(now)
        if left is not None and done < self.total:
            parts.append(f"~{_fmt_s(left)} left")
        text = ", ".join(parts)
        if self.in_flight:
            now_runs = []
            for rid, ev in self.in_flight.items():
                now_runs.append(self.label(rid) + self._stage(rid, ev))
            text += "; now: " + ", ".join(now_runs)
        return text

    def _stage(self, rid, ev):
        """`` (it 12/30)``, `` (solving)`` or `` (evaluating)``: where a run in flight is."""
        if "solved_s" in ev:
            return " (evaluating)"
        if ev:
            return f" (it {ev['it']}/{ev['total']})"
        return " (solving)" if rid in self.solving else ""

    def tick(self, now=None):
        """Redraw the live line (terminal) or, every ``status_every_s``, write a status line (plain)."""
        if not self.verbose:
            return
        now = self.clock() if now is None else now
        if self.tty:
            self._draw(now)
        elif now - self.last_status >= self.status_every_s and len(self.done) < self.total:
            self.last_status = now
            self.status_every_s = min(2 * self.status_every_s, 300.0)  # rarer as the sweep goes on
            self.write("sweep: " + self.status(now) if self.total > 1 else "  " + self.status(now))

    def _draw(self, now):
        single_run = self.total == 1
        if single_run:
            ev = next(iter(self.in_flight.values()), None) or {}
            first = next(iter(self.runs))
            begun = self.eta.started.get(first, now)
            if first in self.solving and first in self.in_flight and now - begun >= 2.0:
                self._line(now, first, ev, begun)  # a rollout-free run: what it does, no bar, no ETA
                return
            if not ev or "solved_s" in ev or (self.bar is None and now - begun < 2.0):
                return  # a single run shows its iterations once it has lasted a couple of seconds
            n, total = ev["it"], ev["total"]
            left = max(ev["left_s"] - (now - ev["t"]), 0.0)
            head = f"{self.label(first)}: iteration {n}/{total} "
            tail = f" reward {ev['reward']:.4g}, KL(pi||pi_d) {ev['kl']:.4g}, ~{_fmt_s(left)} left"
        else:
            n, total = self.n_done(), self.total
            status = self.status(now)
            head = f"sweep {n}/{total} "
            tail = " " + status.split(", ", 1)[1] if ", " in status else ""
        # the text around a bar of 16 characters, cut to the terminal's width (tqdm trims the line to ncols)
        self._show(n, total, _braces(head) + "|{bar:16}|" + _braces(tail))

    def _line(self, now, rid, ev, begun):
        """The live line of a rollout-free run: solving, or solved and evaluating, with the time it has run."""
        if "solved_s" in ev:
            text = f"{self.label(rid)}: {self._doing(ev)}, {_fmt_s(now - begun)} so far"
        else:
            text = f"{self.label(rid)}: solving (one solve, no rollouts), {_fmt_s(now - begun)} so far"
        self._show(0, 1, _braces(text))

    def _show(self, n, total, bar_format):
        """Draw the live line (tqdm's ``bar_format``), ``n`` of ``total`` done."""
        width = shutil.get_terminal_size((100, 24)).columns - 1
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=n, file=self.stream, leave=False, mininterval=0, disable=False,
                            ncols=width, bar_format=bar_format)
        self.bar.total, self.bar.n, self.bar.ncols, self.bar.bar_format = total, n, width, bar_format
        self.bar.refresh()

    def shared(self):
        """``" (2 jobs share it)"``: how the sweep's jobs share its runs ("" when each job makes runs of its own)."""
        if sum(self.shares.values()) == self.total:
            return ""
        counts = set(self.shares.values())
        if len(counts) == 1:
            return f" ({counts.pop()} jobs share {'it' if self.total == 1 else 'each'})"
        return f" ({sum(n > 1 for n in self.shares.values())} of them given by several jobs)"

    def summary(self):
        """The closing line of a sweep of more than one run, or of several jobs that share their runs.

        It counts distinct runs: ``sweep: 1 run (2 jobs share it) in 3 s (1 made); it is in the store``."""
        if not self.verbose or self.total <= 1 and not self.shared():
            return
        took = self.clock() - self.start_t
        done = self._store_count()
        parts = [f"{self.made} made"]
        if self.skipped:
            parts.append(f"{self.skipped} already in the store")
        if self.other:
            parts.append(f"{self.other} made by another process")
        if self.total == 1:
            state = "it is in the store" if done else "it is not in the store"
        else:
            state = f"all {self.total} in the store" if done >= self.total else f"{done} of {self.total} in the store"
        self.write(f"sweep: {counted(self.total, 'run')}{self.shared()} in {_fmt_s(took)} ({', '.join(parts)}); "
                   f"{state}")


def _braces(text):
    """``text`` as literal text of a tqdm ``bar_format``."""
    return text.replace("{", "{{").replace("}", "}}")


def emitter():
    """``emit(kind, **fields)`` to the event file of ``$MPADAPT_PROGRESS``, or None without one."""
    path = os.environ.get(EVENTS_ENV)
    return EventLog(path).emit if path else None
