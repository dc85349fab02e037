"""``mpadapt verify``: check every run in the store; ``--quarantine`` moves the damaged ones aside."""

from __future__ import annotations

import argparse
import sys

from mpadapt.store import StoreError

from .common import add_results_dir, open_store, split_results_dir
from .errors import CliError


def main(argv):
    """Print one line per damaged run; return 1 if any run is damaged, else 0."""
    parser = argparse.ArgumentParser(
        prog="mpadapt verify",
        description="Check every run in the result store: the manifest parses; the table files exist with their "
                    "sizes and SHA-256; the Parquet files open (page checksums verified) with their row counts; "
                    "the metrics hold one row per iteration.  One line per damaged run; exit 1 if any.")
    parser.add_argument("words", nargs="*", metavar="results_dir=PATH", help="the store, as in mpadapt run")
    add_results_dir(parser)
    parser.add_argument("--quarantine", action="store_true",
                        help="move damaged runs to runs/.corrupt/<run_id>-<time>/ (nothing is deleted); "
                             "`mpadapt run` then makes them again")
    args = parser.parse_args(argv)
    root, rest = split_results_dir(args, args.words)
    if rest:
        raise CliError(f"argument {rest[0]!r} is not understood; allowed: results_dir=PATH, --results-dir PATH, "
                       "--quarantine")
    store = open_store(root)
    folders = store.run_folders()
    bad = 0
    for rid in folders:
        reason = store.check_run(rid)
        if reason is None:
            continue
        bad += 1
        summary = store.summary(rid) or "config unreadable"
        line = f"{rid} ({summary}): {reason}"
        if args.quarantine:
            try:
                lock = store.lock_run(rid)  # not while a `mpadapt run` is replacing it
                if lock is None:
                    line += "; not moved: another process is making this run again"
                else:
                    with lock:
                        if (store.runs / rid).is_dir() and store.check_run(rid) is not None:
                            line += f"; moved to {store.quarantine(rid)}"
                        else:
                            line += "; repaired meanwhile by another process"
            except StoreError as exc:
                raise CliError(str(exc), code=1) from None
        print(line)
    if bad:
        what = "moved aside; `mpadapt run` makes them again" if args.quarantine else \
            "`mpadapt verify --quarantine` moves them aside, or `mpadapt run` replaces them"
        print(f"{bad} of {len(folders)} runs in {root} are damaged; {what}", file=sys.stderr)
        return 1
    print(f"{len(folders)} runs in {root} verified")
    return 0
