"""``mpadapt verify``: check every run in the store; ``--quarantine`` moves the damaged ones aside."""

from __future__ import annotations

import argparse
import sys
import time

from mpadapt.store import StoreError

from .common import add_results_dir, open_store, split_results_dir
from .errors import CliError


class Ticker:
    """Progress of a long check on stderr: nothing for the first ``after`` seconds; then one live line on a
    terminal, or a plain line every ``every`` seconds elsewhere (logs, SLURM)."""

    def __init__(self, stream=None, after=2.0, every=10.0):
        self.stream = sys.stderr if stream is None else stream
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start, self.after, self.every = time.monotonic(), after, every
        self.last, self.shown = float("-inf"), False

    def __call__(self, done, total):
        now = time.monotonic()
        elapsed = now - self.start
        if elapsed < self.after or now - self.last < (0.2 if self.tty else self.every) or done >= total:
            return
        self.last = now
        left = elapsed / done * (total - done)
        text = f"verify: {done}/{total} runs checked, {done / elapsed:.0f} runs/s, ~{left:.0f} s left"
        self.stream.write(f"\r{text}\033[K" if self.tty else text + "\n")
        self.stream.flush()
        self.shown = True

    def close(self):
        if self.shown and self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()


def main(argv):
    """Print one line per damaged run; return 1 if any run is damaged, else 0."""
    parser = argparse.ArgumentParser(
        prog="mpadapt verify",
        description="Check every run in the result store: the manifest parses; the table files exist with their "
                    "sizes and SHA-256; the Parquet files open (page checksums verified) with their row counts; "
                    "the metrics hold one row per iteration.  One line per damaged run; exit 1 if any.")
    parser.add_argument("words", nargs="*", metavar="results_dir=PATH", help="the store, as in mpadapt run")
    add_results_dir(parser)
    parser.add_argument("--changed", action="store_true",
                        help="check only the runs whose files changed (size, modification time or inode) since "
                             "they were last checked; without it every file of every run is hashed")
    parser.add_argument("--quarantine", action="store_true",
                        help="move damaged runs to runs/.corrupt/<run_id>-<time>/ (nothing is deleted); "
                             "`mpadapt run` then makes them again")
    args = parser.parse_args(argv)
    root, rest = split_results_dir(args, args.words)
    if rest:
        raise CliError(f"argument {rest[0]!r} is not understood; allowed: results_dir=PATH, --results-dir PATH, "
                       "--changed, --quarantine")
    store = open_store(root)
    ticker = Ticker()
    try:
        rows = store.catalog_rows(full=not args.changed, progress=ticker)
    finally:
        ticker.close()
    bad = 0
    for row in rows:
        rid, reason = row["run_id"], row["reason"]
        if reason is None:
            continue
        bad += 1
        summary = row.get("summary") or store.summary(rid) or "config unreadable"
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
    what = "verified" + (" (read again: the runs whose files changed since their last check)" if args.changed else "")
    if bad:
        how = "moved aside; `mpadapt run` makes them again" if args.quarantine else \
            "`mpadapt verify --quarantine` moves them aside, or `mpadapt run` replaces them"
        print(f"{bad} of {len(rows)} runs in {root} are damaged; {how}", file=sys.stderr)
        return 1
    print(f"{len(rows)} runs in {root} {what}")
    return 0
