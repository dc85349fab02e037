"""``mpadapt report``: draw every registered figure/table whose runs exist into <results>/report/."""

from __future__ import annotations

import argparse
import io
import sys

import matplotlib

matplotlib.use("Agg")

from mpadapt.experiments.tables import markdown  # noqa: E402
from mpadapt.store import StoreError  # noqa: E402

from .common import add_results_dir, open_store, pop_results_dir, split_results_dir, warn_damaged  # noqa: E402
from .errors import CliError  # noqa: E402


def write_entry(entry, result, store):
    """Write the drawn ``result`` of one entry through the store; return the paths (StoreError if it cannot)."""
    paths = []
    if entry.kind == "figure":
        for ext in ("png", "pdf"):
            buf = io.BytesIO()
            result.savefig(buf, format=ext, dpi=110)
            paths.append(store.write_report_file(f"{entry.name}.{ext}", buf.getvalue()))
    else:
        for ext, text in (("csv", result.to_csv(index=False)), ("md", markdown(result, digits=4))):
            paths.append(store.write_report_file(f"{entry.name}.{ext}", text))
    return paths


def main(argv):
    from mpadapt.experiments import MissingRuns, registry

    entries = registry()
    parser = argparse.ArgumentParser(prog="mpadapt report",
                                     description="Regenerate the thesis figures and tables from the result store.")
    add_results_dir(parser)
    parser.add_argument("--only", nargs="*", default=None, metavar="NAME",
                        help=f"draw only these (known: {', '.join(entries)})")
    parser.epilog = "results_dir=PATH is the same as --results-dir PATH (as in mpadapt run)."
    argv, given = pop_results_dir(argv)
    args = parser.parse_args(argv)
    root, _ = split_results_dir(args, [f"results_dir={given}"] if given else [])
    names = list(entries) if args.only is None else args.only
    unknown = [n for n in names if n not in entries]
    if unknown:
        raise CliError(f"figure {unknown[0]!r} is unknown; known: {', '.join(entries)}")
    store = open_store(root)
    store.sound_run_ids()  # finds the damaged runs once; every entry skips them
    warn_damaged(store)
    missing = []
    for name in names:
        entry = entries[name]
        try:
            result = entry.func(store)
        except MissingRuns:
            missing.append(entry)
            continue
        except StoreError as exc:
            raise CliError(str(exc)) from None
        try:
            paths = write_entry(entry, result, store)
        except StoreError as exc:
            raise CliError(str(exc), code=1) from None
        print(f"{name}: " + ", ".join(str(p) for p in paths))
    for entry in missing:
        print(f"{entry.name}: no runs yet; make them with: {entry.command}", file=sys.stderr)

