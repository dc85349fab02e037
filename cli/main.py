"""``mpadapt``: dispatch on the first word (run | ls | report | verify | bench)."""

from __future__ import annotations

import os
import sys

USAGE = """usage: mpadapt [--version] {run,ls,report,verify,bench} ...

  run      run experiments (Hydra: key=value overrides, -m for sweeps); `mpadapt run --help`
  ls       list the runs in the result store; `mpadapt ls --help`
  report   draw every thesis figure whose runs exist; `mpadapt report --help`
  verify   check every run in the store (exit 1 if any is damaged); `mpadapt verify --help`
  bench    time optimisers and task evaluation against baselines and peers; `mpadapt bench --help`

The result store is $MPADAPT_RESULTS (default ./results), or results_dir=PATH / --results-dir PATH
in every command.  Exit codes: 0 done, 1 failed while working, 2 bad input.
"""


#: BLAS threads per mpadapt process (override with this environment variable)
BLAS_THREADS_ENV = "MPADAPT_BLAS_THREADS"


def limit_blas_threads():
    """One BLAS thread per process, unless $MPADAPT_BLAS_THREADS says otherwise.

    mpadapt's matrices are at most a few hundred wide, where OpenBLAS's thread pool costs more than it gives, and
    on a shared machine its spinning threads make things far worse: one table-wiping run (400 parameters, 30 x
    500 samples) took 66 s with the default pool and 16 s with one thread, on 2 busy cores.  Parallelism comes
    from the processes instead (repeats and sweeps over the cores).  Child processes inherit the setting.
    """
    value = os.environ.get(BLAS_THREADS_ENV, "1")
    if not value.isdigit() or int(value) < 1:
        from .errors import CliError

        raise CliError(f"{BLAS_THREADS_ENV}={value!r} must be a whole number >= 1")
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = value  # over a value the shell may have: BLAS reads it when numpy loads, after this
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=int(value), user_api="blas")  # for callers that loaded numpy already (tests)


#: glibc malloc settings of every mpadapt process (a value already in the environment wins)
MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": 64 << 20, "MALLOC_TRIM_THRESHOLD_": 128 << 20}


def tune_malloc():
    """Keep arrays of up to 64 MiB on the heap (glibc ``mallopt``), for this process and its children.

    An optimiser iteration allocates the same few arrays of 1-2 MB again and again (samples, normals,
    weighted covariances). glibc serves blocks above its mmap threshold (128 KiB, raised dynamically as
    blocks are freed) with fresh pages that fault in on first touch, so whether an iteration pays for them
    depends on the history of the heap: in one bench run the 50 x 2500 REPS iteration took 3.4-3.7 ms, and
    2.7 ms with these settings (400 x 500 tell 3-8 % less, a table-wiping iteration 5-15 % less). A fixed
    threshold of 64 MiB reuses freed blocks instead, and a trim threshold of 128 MiB keeps freed memory for
    the next iteration rather than returning it to the system. Worker processes read the variables when they
    start; this process applies them with ``mallopt``. Elsewhere than glibc, nothing happens; with
    ``MPADAPT_MALLOC=default``, neither (glibc keeps its dynamic thresholds).
    """
    if os.environ.get("MPADAPT_MALLOC") == "default":  # the opt-out: glibc's own (dynamic) thresholds
        return
    for var, value in MALLOC_ENV.items():
        os.environ.setdefault(var, str(value))
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        mallopt = ctypes.CDLL("libc.so.6").mallopt
        values = {var: int(os.environ[var]) for var in MALLOC_ENV}
    except (OSError, AttributeError, ValueError):  # not glibc, or a value that glibc would ignore as well
        return
    mallopt(-3, values["MALLOC_MMAP_THRESHOLD_"])  # M_MMAP_THRESHOLD
    mallopt(-1, values["MALLOC_TRIM_THRESHOLD_"])  # M_TRIM_THRESHOLD


def prepare_process():
    """What every ``mpadapt`` command does before it loads numpy: :func:`tune_malloc` and :func:`limit_blas_threads`.

    For scripts that time mpadapt outside the CLI (``experiments/benchmarks/``), so that they measure the
    process the CLI runs: call it before the first ``import numpy``.
    """
    tune_malloc()
    limit_blas_threads()


def main(argv=None):
    """Console entry point."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0 if argv else 2
    if argv[0] in ("-V", "--version"):
        from mpadapt import __version__

        print(f"mpadapt {__version__}")
        return 0
    command, rest = argv[0], argv[1:]
    from .errors import CliError

    tune_malloc()
    try:
        limit_blas_threads()  # before anything loads numpy (mpadapt's own __init__ does not)
    except CliError as exc:
        print(exc.line, file=sys.stderr)
        return exc.code
    from mpadapt.store import StoreError

    try:
        if command == "run":
            from .run import main as run_main

            run_main(rest)
        elif command == "ls":
            from .ls import main as ls_main

            ls_main(rest)
        elif command == "report":
            from .report import main as report_main

            report_main(rest)
        elif command == "verify":
            from .verify import main as verify_main

            return verify_main(rest)
        elif command == "bench":
            from .bench import main as bench_main

            return bench_main(rest)
        else:
            print(f"mpadapt: error: command {command!r} is unknown; known: run, ls, report, verify, bench",
                  file=sys.stderr)
            return 2
    except CliError as exc:
        print(exc.line, file=sys.stderr)
        return exc.code
    except StoreError as exc:  # e.g. no space left on device while writing a run
        print(f"mpadapt: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `mpadapt ls | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("mpadapt: interrupted; finished runs are in the store, a new start resumes", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
