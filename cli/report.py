"""``mpadapt report``: draw every registered figure/table whose runs exist into <results>/report/."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from experiments.tables import markdown  # noqa: E402
from mpadapt.store import Store, StoreError  # noqa: E402

from .errors import CliError  # noqa: E402


def write_entry(entry, store, out_dir):
    """Draw one entry; return the written paths. Raises MissingRuns."""
    result = entry.func(store)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    if entry.kind == "figure":
        for ext in ("png", "pdf"):
            path = out_dir / f"{entry.name}.{ext}"
            tmp = path.with_name(f".{path.name}.tmp.{ext}")
            result.savefig(tmp, dpi=110)
            os.replace(tmp, path)
            paths.append(path)
    else:
        for ext, text in (("csv", result.to_csv(index=False)), ("md", markdown(result, digits=4))):
            path = out_dir / f"{entry.name}.{ext}"
            tmp = path.with_name(f".{path.name}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
            paths.append(path)
    return paths


def main(argv):
    from experiments import MissingRuns, registry

    entries = registry()
    parser = argparse.ArgumentParser(prog="mpadapt report",
                                     description="Regenerate the thesis figures and tables from the result store.")
    parser.add_argument("--results-dir", default=os.environ.get("MPADAPT_RESULTS", "results"),
                        help="result store (default: $MPADAPT_RESULTS or ./results)")
    parser.add_argument("--only", nargs="*", default=None, metavar="NAME",
                        help=f"draw only these (known: {', '.join(entries)})")
    args = parser.parse_args(argv)
    names = list(entries) if args.only is None else args.only
    unknown = [n for n in names if n not in entries]
    if unknown:
        raise CliError(f"figure {unknown[0]!r} is unknown; known: {', '.join(entries)}")
    store = Store(args.results_dir)
    out_dir = Path(args.results_dir) / "report"
    missing = []
    for name in names:
        entry = entries[name]
        try:
            paths = write_entry(entry, store, out_dir)
        except MissingRuns:
            missing.append(entry)
            continue
        except StoreError as exc:
            raise CliError(str(exc)) from None
        print(f"{name}: " + ", ".join(str(p) for p in paths))
    for entry in missing:
        print(f"{entry.name}: no runs yet; make them with: {entry.command}", file=sys.stderr)
