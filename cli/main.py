"""``mpadapt``: dispatch on the first word (run | ls | report)."""

from __future__ import annotations

import sys

USAGE = """usage: mpadapt {run,ls,report} ...

  run      run experiments (Hydra: key=value overrides, -m for sweeps); `mpadapt run --help`
  ls       list the runs in the result store; `mpadapt ls --help`
  report   draw every thesis figure whose runs exist; `mpadapt report --help`

The result store is $MPADAPT_RESULTS (default ./results).
"""


def main(argv=None):
    """Console entry point."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    from .errors import CliError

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
        else:
            print(f"mpadapt: error: command {command!r} is unknown; known: run, ls, report", file=sys.stderr)
            return 2
    except CliError as exc:
        print(f"mpadapt: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mpadapt: interrupted; finished runs are in the store, a new start resumes", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
