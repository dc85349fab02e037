"""``mpadapt``: dispatch on the first word (run | ls | plot | report | verify | bench)."""

from __future__ import annotations

import gc
import sys

# process tuning lives in the library, so that scripts and benchmarks need not import the CLI; the names stay
# importable from here (mpadapt.process loads no numpy: mpadapt/__init__ is lazy)
from mpadapt.process import (  # noqa: F401
    BLAS_THREADS_ENV,
    MALLOC_ENV,
    limit_blas_threads,
    prepare_process,
    tune_malloc,
)

USAGE = """usage: mpadapt [--version] {run,ls,plot,report,verify,bench} ...

  run      run experiments (Hydra: key=value overrides, -m for sweeps); `mpadapt run --help`
  ls       list the runs in the result store; `mpadapt ls --help`
  plot     draw any runs against iteration, grouped by their swept keys; `mpadapt plot --help`
  report   draw every thesis figure whose runs exist; `mpadapt report --help`
  verify   check every run in the store (exit 1 if any is damaged); `mpadapt verify --help`
  bench    time optimisers and task evaluation against baselines and peers; `mpadapt bench --help`

The result store is $MPADAPT_RESULTS (default ./results), or results_dir=PATH / --results-dir PATH
in every command.  Exit codes: 0 done, 1 failed while working, 2 bad input.
"""


def console():
    """The ``mpadapt`` console script: :func:`main`, then exit without the interpreter's last full collection.

    A listing of 10,000 runs leaves some 300,000 small objects alive; the collection that Python runs as it
    shuts down walks all of them (0.1 s of a 0.8 s ``mpadapt ls``).  Freezing them first skips that walk;
    reference counting still frees them and atexit handlers still run.  Only the console script does this
    (:func:`main` is also called in-process, by tests and scripts).
    """
    code = main()
    gc.freeze()
    return code


def main(argv=None):
    """Entry point: run one command with ``argv`` (default ``sys.argv[1:]``); return its exit code."""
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
    except ValueError as exc:  # a bad $MPADAPT_BLAS_THREADS: one line, exit 2
        print(CliError(str(exc)).line, file=sys.stderr)
        return 2
    from mpadapt.store import StoreError

    try:
        if command == "run":
            from .run import main as run_main

            run_main(rest)
        elif command == "ls":
            from .ls import main as ls_main

            ls_main(rest)
        elif command == "plot":
            from .plot import main as plot_main

            plot_main(rest)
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
            print(f"mpadapt: error: command {command!r} is unknown; known: run, ls, plot, report, verify, bench",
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
