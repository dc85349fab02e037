"""``mpadapt bench --case store``: what listing, selecting, skipping and verifying cost on stores of 1,000+ runs.

A synthetic store is made of real runs: every sound run of a source store (``--store-from``, else the bench's
results folder if it holds runs, else one run of each experiment file's first job, made once into
``<results>/bench/store-source``) is written again under new run ids with its repeat index moved by a multiple
of :data:`STRIDE`, by :func:`mpadapt.experiment.run_one` with the computation replaced by the source run's
stored result (so each copy is the run that ``mpadapt run`` would write for that repeat, through
:meth:`Store.write_run`, and a sweep over those repeats skips it).  The store grows to each size in turn; at
each size, in fresh processes: ``mpadapt ls`` cold (catalog removed) and warm, a filtered ``ls``, the
report's selection for table4_1, the skip check of a sweep of 1,000 done runs (cold catalog as the baseline),
and ``mpadapt verify`` in full and ``--changed``.  Times are CPU seconds (less disturbed by other jobs on a
shared machine): the child process's for a command, the timed operation's alone for the selection and the
skip check (without imports and normalising); the wall clock and peak RSS go into the notes.  With
``--store-before PYTHON`` (an interpreter with another mpadapt installed) the
same operations are timed with that install on the same store, in the peer columns.  The operating system's
file cache is warm throughout (the files were just written); "cold" means without the catalog.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: repeat offset between copies of a source run (real sweeps use repeats well below this)
STRIDE = 100_000
SIZES = (1_000, 3_000, 10_000)
QUICK_SIZES = (40, 120)
PROBE = str(Path(__file__).resolve().with_name("store_probe.py"))
#: the report entry whose selection is timed
ENTRY = "table4_1"


def source_runs(store):
    """list of (job, repeat, result) of every sound run of ``store``: the config :func:`mpadapt.experiment.normalise`
    takes (without ``results_dir``), the repeat, and the run's stored tables as a :class:`mpadapt.runner.RunResult`."""
    import numpy as np

    from mpadapt.runner import RunResult

    out = []
    for rid in store.sound_run_ids():
        man = store.manifest(rid)
        metrics = store.read_table("metrics", [rid]).drop(columns="run_id").to_dict("records")
        ev = store.read_table("eval", [rid]).drop(columns="run_id").to_dict("records")
        basis = None
        if "basis" in man.get("tables", {}):
            b = store.read_table("basis", [rid]).sort_values("step")
            basis = (b["t"].to_numpy(), np.stack(b["phi"].to_numpy()))
        job, repeat = job_of(man["config"])
        out.append((job, repeat, RunResult(metrics, store.policies(rid), ev, basis, float(man.get("wall_s") or 0.0))))
    return out


def make_source(folder, log, quick=False):
    """Make one run of the first job of each experiment file into ``folder`` (kept for the next bench)."""
    from mpadapt.configs import conf_dir
    from mpadapt.experiment import normalise, run_one
    from mpadapt.experiments.sweeps import sweep_configs

    names = sorted(p.stem for p in (conf_dir() / "experiment").glob("*.yaml"))
    if quick:
        names = [n for n in names if n in ("fig3_3", "fig3_1")] or names[:1]
    for name in names:
        cfg = sweep_configs(name)[0]
        cfg.update(results_dir=str(folder), n_jobs=1, verbose=0)
        log(f"store bench: making a source run of {name}")
        run_one(normalise(cfg), 0)


def grow(root, sources, n, made):
    """Add copies of the source runs to the store at ``root`` until ``made`` (its (job, repeat) list) has ``n``.

    Each copy is made by :func:`mpadapt.experiment.run_one` with the run's computation replaced by the source
    run's stored result: its identity, run id, manifest and files are what ``mpadapt run`` writes for that
    repeat (a copy already in a kept store is skipped, as a sweep skips it)."""
    import mpadapt.experiment as experiment

    normalised, real = {}, experiment.execute
    try:
        while len(made) < n:
            i, k = len(made) % len(sources), 1 + len(made) // len(sources)
            job, repeat, result = sources[i]
            if i not in normalised:
                normalised[i] = experiment.normalise(dict(job, results_dir=str(root)))
            experiment.execute = lambda *args, _result=result, **kwargs: _result
            experiment.run_one(normalised[i], repeat + k * STRIDE)
            made.append((job, repeat + k * STRIDE))
    finally:
        experiment.execute = real


def job_of(config):
    """(config for :func:`mpadapt.experiment.normalise` without results_dir, repeat) of a stored config; the run
    keys a method does not read (and so a manifest may lack) get a valid value that its identity leaves out."""
    raw = {k: v for k, v in config.items() if k != "repeat"}
    raw.setdefault("epsilon_w", raw.get("epsilon", 0.5))
    raw.setdefault("epsilon_a", raw.get("epsilon", raw["epsilon_w"]))
    raw.setdefault("epsilon", raw["epsilon_w"])
    raw.setdefault("delta", 0.0)
    raw.update(n_jobs=1, verbose=0, dask_address=None, report=None)
    return raw, int(config.get("repeat", 0))


def _child(argv, env=None):
    """(wall s, CPU s, the child's JSON line) of a probe process."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=err, text=True, env=env)
        out = proc.stdout.read()
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status) != 0:
            err.seek(0)
            last = (err.read().strip().splitlines() or ["no output"])[-1]
            raise RuntimeError(f"{' '.join(argv[2:4])} ... exited with {os.waitstatus_to_exitcode(status)}: {last}")
    return wall, usage.ru_utime + usage.ru_stime, json.loads(out.strip().splitlines()[-1])


def _filter_of(sources):
    """A filter that selects some but not all runs: the most common task and its most common gamma."""
    from collections import Counter

    tasks = Counter(job["task"]["name"] for job, *_ in sources)
    task = tasks.most_common(1)[0][0]
    gammas = Counter(job.get("gamma") for job, *_ in sources if job["task"]["name"] == task)
    return [f"task={task}", f"gamma={gammas.most_common(1)[0][0]:g}"]


def _skipped(res):
    """The skip probe's count: ``"982/982 skipped (18 jobs have another run id in this install)"``."""
    other = res.get("other_identity", 0)
    return f"{res['skipped']}/{res['runs']} skipped" + (f" ({other} jobs have another run id in this install)"
                                                        if other else "")


def _op_cpu(res, process_cpu):
    """CPU seconds of the timed operation alone (the process's also count imports and normalising the configs),
    or the process's for a probe that does not say."""
    return res.get("cpu_seconds", process_cpu)


class _Timer:
    """Times the operations of one store with one interpreter (ours or --store-before's)."""

    def __init__(self, python, root, jobs_file, flt):
        self.python, self.root, self.jobs_file, self.flt = python, str(root), jobs_file, flt
        self.env = dict(os.environ)
        self.env.pop("PYTHONPATH", None)

    def cli(self, *args):
        """(process wall s, CPU s, peak RSS MB, output lines) of ``mpadapt ARGS`` in a fresh process."""
        wall, cpu, res = _child([self.python, PROBE, "cli", self.root, *args], self.env)
        if res["code"] not in (0, None):
            raise RuntimeError(f"mpadapt {' '.join(args)} exited with {res['code']}")
        return wall, cpu, res["rss_mb"], res["lines"]

    def probe(self, *args):
        """(the probe's result, process wall s, CPU s, peak RSS MB)."""
        wall, cpu, res = _child([self.python, PROBE, args[0], self.root, *args[1:]], self.env)
        return res, wall, cpu, res["rss_mb"]

    def uncatalogued(self):
        shutil.rmtree(Path(self.root) / ".catalog", ignore_errors=True)

    def run(self):
        """dict name -> (seconds, CPU s, peak RSS MB, note) of every operation."""
        out = {}
        self.uncatalogued()
        w, c, r, _ = self.cli("ls")
        out["ls cold"] = (w, c, r, "no catalog")
        w, c, r, _ = self.cli("ls")
        out["ls warm"] = (w, c, r, "")
        w, c, r, lines = self.cli("ls", *self.flt)
        out["ls filtered"] = (w, c, r, f"{' '.join(self.flt)}: {max(lines - 2, 0)} runs")
        res, w, c, r = self.probe("selection", ENTRY)
        out[f"report selection {ENTRY}"] = (res["seconds"], _op_cpu(res, c), r, f"{res['runs']} runs selected; "
                                                                                 f"process {w:.2f} s, {c:.2f} s CPU")
        res, w, c, r = self.probe("skip", self.jobs_file)
        out["skip check"] = (res["seconds"], _op_cpu(res, c), r, f"{_skipped(res)}; normalise "
                                                                 f"{res['normalise_s']:.2f} s; process {c:.2f} s CPU")
        self.uncatalogued()
        res, w, c, r = self.probe("skip", self.jobs_file)
        out["skip check cold"] = (res["seconds"], _op_cpu(res, c), r, f"{_skipped(res)}, no catalog; process "
                                                                      f"{c:.2f} s CPU")
        w, c, r, _ = self.cli("verify")
        out["verify"] = (w, c, r, "every file hashed")
        try:
            w, c, r, _ = self.cli("verify", "--changed")
            out["verify --changed"] = (w, c, r, "")
        except RuntimeError:  # an install without --changed
            pass
        return out


def store_rows(ctx, row_type):
    """The rows of the store case (``row_type`` is :class:`suite.Row`)."""
    from mpadapt.store import Store

    sizes = ctx.store_sizes or (QUICK_SIZES if ctx.quick else SIZES)
    src_root = ctx.store_from
    if src_root is None and ctx.results_dir and Store(ctx.results_dir).run_folders():
        src_root = ctx.results_dir
    if src_root is None:
        src_root = Path(ctx.results_dir or tempfile.gettempdir()) / "bench" / "store-source"
        if not Store(src_root).run_folders():
            make_source(src_root, ctx.log, ctx.quick)
    sources = source_runs(Store(src_root))
    if not sources:
        raise ValueError(f"--store-from {src_root}: no sound runs to copy")
    ctx.notes.append(f"store: synthetic stores of {len(sources)} real runs from {src_root}, copied under new run ids "
                     f"(repeat + k x {STRIDE}) by Store.write_run; times are CPU seconds, the wall clock in the notes")
    keep = ctx.store_dir is not None
    base = Path(ctx.store_dir) if keep else Path(tempfile.mkdtemp(prefix="mpadapt-store-bench-"))
    rows = []
    try:
        store = Store(base / "store")
        if len(store.run_folders()) > sizes[0]:
            raise ValueError(f"--store-dir {base} holds {len(store.run_folders())} runs, more than the first size "
                             f"{sizes[0]}; give an empty folder, or sizes from {len(store.run_folders())} up")
        made = []
        flt = _filter_of(sources)
        for n in sizes:
            t0 = time.perf_counter()
            grow(store.root, sources, n, made)
            write_s = time.perf_counter() - t0
            ctx.log(f"store bench: {n} runs written ({write_s:.0f} s); timing")
            size = _folder_bytes(store.runs)
            jobs_file = base / "skip-jobs.json"
            jobs_file.write_text(json.dumps(made[-min(1000, n):]))
            time.sleep(2.1)  # the newest files older than the catalog's racy window, as in a store in use
            ours = _Timer(sys.executable, store.root, str(jobs_file), flt).run()
            before = _Timer(ctx.store_before, store.root, str(jobs_file), flt).run() if ctx.store_before else {}
            for what, (sec, cpu, rss, note) in ours.items():
                row = row_type("store", what, f"{n} runs", cpu, sec, unit="call", x=n, series=f"store: {what}",
                               baseline_note=f"{note}; wall {sec:.2f} s, peak RSS {rss:.0f} MB".lstrip("; "))
                base_of = {"ls warm": "ls cold", "ls filtered": "ls cold", "skip check": "skip check cold",
                           "verify --changed": "verify"}.get(what)
                if base_of in ours:
                    row.baseline_s = ours[base_of][1]
                    row.baseline_note += f"; baseline: {base_of}"
                if what in before:
                    row.peer, row.peer_s = f"mpadapt at {ctx.store_before}", before[what][1]
                    row.peer_note = f"wall {before[what][0]:.2f} s, peak RSS {before[what][2]:.0f} MB"
                rows.append(row)
            added = n - (sizes[sizes.index(n) - 1] if sizes.index(n) else 0)
            ctx.notes.append(f"store: {n} runs, {size / 1e6:.0f} MB; the last {added} written in {write_s:.0f} s "
                             f"({write_s / max(added, 1) * 1e3:.1f} ms per run, through Store.write_run)")
    finally:
        if not keep:
            shutil.rmtree(base, ignore_errors=True)
    return rows


def _folder_bytes(path):
    total = 0
    for entry in os.scandir(path):
        if entry.is_dir(follow_symlinks=False) and not entry.name.startswith("."):
            total += sum(f.stat().st_size for f in os.scandir(entry.path))
    return total
