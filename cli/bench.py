"""``mpadapt bench``: time the optimisers and the task evaluation against same-run baselines and peers.

The cases live in :mod:`mpadapt.experiments.benchmarks.suite` (a registry); this module parses the
options, runs the chosen cases, prints the table and writes ``bench.csv``, ``bench.md`` and
``scaling.png`` into ``<results>/bench/``.
"""

from __future__ import annotations

import os
import sys

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def pin_threads():
    """Pin BLAS/OpenMP to one thread (one core) if numpy is not imported yet; return whether that worked."""
    if "numpy" in sys.modules:
        return all(os.environ.get(v) == "1" for v in THREAD_VARS[:2])
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")
    return all(os.environ.get(v) == "1" for v in THREAD_VARS[:2])


def _sizes(text):
    out = []
    for part in text.split(","):
        try:
            d, n = part.lower().split("x")
            out.append((int(d), int(n)))
        except ValueError:
            raise ValueError(part) from None
        if out[-1][0] < 1 or out[-1][1] < 2:
            raise ValueError(part)
    return tuple(out)


def main(argv):
    pinned = pin_threads()
    if not pinned and not os.environ.get("MPADAPT_BENCH_CHILD"):
        # numpy (and its BLAS) was loaded before the variables were set: run again in a fresh interpreter
        import subprocess

        env = dict(os.environ, MPADAPT_BENCH_CHILD="1", MPADAPT_BLAS_THREADS="1", **{v: "1" for v in THREAD_VARS})
        return subprocess.run([sys.executable, "-m", "mpadapt.cli.main", "bench", *argv], env=env).returncode
    import argparse
    import io
    import platform
    from pathlib import Path

    from mpadapt.experiments.benchmarks import suite

    from .common import add_results_dir, pop_results_dir, split_results_dir
    from .errors import CliError

    names = list(suite.CASES)
    defaults = [n for n, c in suite.CASES.items() if c.default]
    parser = argparse.ArgumentParser(
        prog="mpadapt bench", description="Time the optimisers and task evaluation; write <results>/bench/.",
        epilog="cases: " + "; ".join(f"{n}: {c.description}" + ("" if c.default else " (opt-in)")
                                     for n, c in suite.CASES.items()))
    add_results_dir(parser)
    parser.add_argument("--case", default=",".join(defaults),
                        help=f"comma-separated cases (default: {','.join(defaults)}; known: {','.join(names)})")
    parser.add_argument("--sizes", default=None,
                        help="params x samples for reps/adapter, e.g. 60x250,400x500 (default: the thesis's)")
    parser.add_argument("--iterations", type=int, default=None, help="timed iterations per row (default 15)")
    parser.add_argument("--samples", type=int, default=None, help="rollouts per evaluate call (default 2500)")
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run in seconds")
    parser.add_argument("--peer-python", default=os.environ.get("MPADAPT_PEER_PYTHON"),
                        help="interpreter with mushroom-rl 1.10.2 (and fancy_gym 0.3) for the peer columns "
                             "(default: $MPADAPT_PEER_PYTHON)")
    parser.add_argument("--rounds", type=int, default=None,
                        help="reps case with a peer: alternate the peer and ours this many times and give the "
                             "median and range of the per-round ratios (default 3 with a peer, else 1)")
    parser.add_argument("--no-plot", action="store_true", help="do not draw scaling.png")
    parser.add_argument("--store-from", default=None, metavar="DIR",
                        help="store case: copy the runs of this store (default: --results-dir if it holds runs, "
                             "else one run of each experiment file's first job, made once)")
    parser.add_argument("--store-dir", default=None, metavar="DIR",
                        help="store case: build the synthetic stores here and keep them (default: a temporary "
                             "folder, removed)")
    parser.add_argument("--store-sizes", default=None, metavar="N,N",
                        help="store case: runs per synthetic store (default 1000,3000,10000; --quick 40,120)")
    parser.add_argument("--store-before", default=None, metavar="PYTHON",
                        help="store case: an interpreter with another mpadapt installed; it is timed on the "
                             "same stores, in the peer columns")
    argv, given = pop_results_dir(argv)
    args = parser.parse_args(argv)
    root, _ = split_results_dir(args, [f"results_dir={given}"] if given else [])
    chosen = [c.strip() for c in args.case.split(",") if c.strip()]
    unknown = [c for c in chosen if c not in suite.CASES]
    if unknown:
        raise CliError(f"--case {unknown[0]!r} is unknown; known: {', '.join(names)}")
    from .common import check_folder_writable

    check_folder_writable(os.path.join(root, "bench"), "--results-dir")  # before minutes of timing
    try:
        sizes = _sizes(args.sizes) if args.sizes else (suite.QUICK_SIZES if args.quick else suite.THESIS_SIZES)
    except ValueError as exc:
        raise CliError(f"--sizes entry {str(exc)!r} is not PARAMSxSAMPLES with params >= 1, samples >= 2 "
                       "(e.g. 60x250)") from None
    iterations = args.iterations if args.iterations is not None else (4 if args.quick else 15)
    if iterations < 1:
        raise CliError(f"--iterations={iterations} must be >= 1")
    samples = args.samples if args.samples is not None else (200 if args.quick else 2500)
    if samples < 2:
        raise CliError(f"--samples={samples} must be >= 2")
    if args.peer_python and not os.path.exists(args.peer_python):
        raise CliError(f"--peer-python {args.peer_python!r} does not exist; give an interpreter with mushroom-rl "
                       "1.10.2 installed (see docs/performance.md)")
    rounds = args.rounds if args.rounds is not None else (3 if args.peer_python and not args.quick else 1)
    if rounds < 1:
        raise CliError(f"--rounds={rounds} must be >= 1")
    store_sizes = None
    if args.store_sizes:
        try:
            store_sizes = tuple(sorted(int(n) for n in args.store_sizes.split(",")))
        except ValueError:
            store_sizes = ()
        if not store_sizes or store_sizes[0] < 1:
            raise CliError(f"--store-sizes {args.store_sizes!r} is not a list of whole numbers >= 1 (e.g. 1000,10000)")
    for option, path in (("--store-from", args.store_from), ("--store-before", args.store_before)):
        if path and not os.path.exists(path):
            raise CliError(f"{option} {path!r} does not exist")
    if args.store_dir:
        check_folder_writable(args.store_dir, "--store-dir")
    ctx = suite.Context(sizes=sizes, iterations=iterations, baseline_iterations=1 if args.quick else 2,
                        quick=args.quick, peer_python=args.peer_python, hole_samples=samples, rounds=rounds,
                        results_dir=root, store_from=args.store_from, store_dir=args.store_dir,
                        store_before=args.store_before, store_sizes=store_sizes,
                        log=lambda m: print(m, file=sys.stderr))
    rows, skipped = [], []
    for name in chosen:
        print(f"mpadapt bench: {name} ...", file=sys.stderr, flush=True)
        try:
            rows.extend(suite.CASES[name].run(ctx))
        except suite.Skip as exc:
            skipped.append(f"{name}: skipped: {exc}")
    if not args.peer_python:
        ctx.notes.append("peer not installed: give --peer-python PATH (or MPADAPT_PEER_PYTHON) to add MushroomRL "
                         "and fancy_gym columns")
    import numpy as np

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average {load:.1f}, "
               f"Python {platform.python_version()}, numpy {np.__version__}, "
               f"BLAS threads {'1' if pinned else 'not pinned (numpy was imported first)'}")
    lines = suite.table_lines(rows)
    header = [f"mpadapt bench --case {','.join(chosen)}" + (" --quick" if args.quick else "")
              + (f" --sizes {args.sizes}" if args.sizes else ""), f"machine: {machine}"]
    print("\n".join(header + [""] + lines + [""] + ctx.notes + skipped))

    from mpadapt.store import StoreError
    from mpadapt.store import write_atomic as _write

    folder = Path(root) / "bench"
    try:
        import pandas as pd

        frame = pd.DataFrame([r.as_dict() for r in rows])
        written = [_write(folder / "bench.csv", frame.to_csv(index=False)),
                   _write(folder / "bench.md", "\n".join(header + [""] + lines + [""] + ctx.notes + skipped) + "\n")]
        if any(r.series for r in rows) and not args.no_plot:
            fig = suite.scaling_figure(rows)
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=110)
            written.append(_write(folder / "scaling.png", buf.getvalue()))
    except StoreError as exc:
        raise CliError(str(exc), code=1) from None
    print("written: " + ", ".join(str(p) for p in written), file=sys.stderr)
    return 0
