"""``mpadapt report``: draw every registered figure/table whose runs exist, and index.html, into <results>/report/.

Reads only the store (:mod:`mpadapt.experiments.report` does the work).  ``--run-missing`` first runs the
``mpadapt run -m +experiment=NAME`` sweeps whose runs are missing or incomplete, at the sizes of their
experiment files, through the same code as ``mpadapt run``; then it reports.
"""

from __future__ import annotations

import argparse
import sys
import time

import matplotlib

matplotlib.use("Agg")

from mpadapt.store import StoreError  # noqa: E402

from .common import (  # noqa: E402
    add_results_dir,
    check_folder_writable,
    open_store,
    pop_results_dir,
    split_results_dir,
    warn_damaged,
)
from .errors import CliError  # noqa: E402


def write_entry(entry, result, store):
    """Write the drawn ``result`` of one entry through the store; return the paths (StoreError if it cannot)."""
    from mpadapt.experiments.report import _render

    return [store.write_report_file(name, data) for name, data in _render(entry, result).items()]


def missing_experiments(store, entries, names, named=False):
    """list of (experiment, have, want): the sweeps behind ``names`` whose runs are missing or incomplete.

    Entries marked ``on_demand`` (an ablation outside the reproduction's budget) count only when ``named``
    (the user listed them with ``--only``)."""
    from mpadapt.experiments.report import incomplete

    out, seen = [], set()
    for name in names:
        if entries[name].on_demand and not named:
            continue
        for exp in entries[name].experiments:
            if exp in seen:
                continue
            seen.add(exp)
            have, want = incomplete(store, exp)
            if have < want:
                out.append((exp, have, want))
    return out


def run_experiments(todo, root, recount=None):
    """Run ``mpadapt run -m +experiment=NAME results_dir=ROOT`` for each (in this process, with its progress:
    the live line on a terminal and one summary line per sweep; no line per run).

    ``recount(name) -> (have, want)`` counts again just before each sweep (an earlier sweep may have made
    some of its runs); a sweep that is complete by then is skipped.
    """
    from hydra.core.global_hydra import GlobalHydra

    from .run import main as run_main

    start = time.perf_counter()
    for i, (exp, have, want) in enumerate(todo, 1):
        if recount is not None:
            have, want = recount(exp)
        if have >= want:
            print(f"mpadapt report: [{i}/{len(todo)}] +experiment={exp}: all {want} runs in the store now",
                  file=sys.stderr, flush=True)
            continue
        print(f"mpadapt report: [{i}/{len(todo)}] mpadapt run -m +experiment={exp} ({have} of {want} runs in the "
              f"store; {time.perf_counter() - start:.0f} s so far)", file=sys.stderr, flush=True)
        GlobalHydra.instance().clear()
        argv = sys.argv
        try:
            run_main(["-m", f"+experiment={exp}", f"results_dir={root}"], run_lines=False)
        finally:
            sys.argv = argv
            GlobalHydra.instance().clear()
    if todo:
        print(f"mpadapt report: ran {len(todo)} sweeps in {time.perf_counter() - start:.0f} s", file=sys.stderr)


def main(argv):
    from mpadapt.experiments import registry
    from mpadapt.experiments.report import build

    entries = registry()
    parser = argparse.ArgumentParser(prog="mpadapt report",
                                     description="Regenerate the thesis figures and tables from the result store: "
                                                 "PNG + PDF per figure, CSV + Markdown per table, and index.html.")
    add_results_dir(parser)
    parser.add_argument("--only", nargs="*", default=None, metavar="NAME",
                        help=f"draw only these (known: {', '.join(entries)})")
    parser.add_argument("--out", default=None, metavar="DIR", help="write here (default: <results>/report)")
    parser.add_argument("--force", action="store_true", help="redraw everything, even what is unchanged")
    parser.add_argument("--run-missing", action="store_true",
                        help="first run the sweeps whose runs are missing (at the experiment files' sizes)")
    parser.add_argument("--verbose", action="store_true",
                        help="a line per entry, and the command of each sweep whose runs are missing")
    parser.epilog = ("results_dir=PATH is the same as --results-dir PATH (as in mpadapt run). An entry is redrawn "
                     "only when its runs, its experiment file or its code changed. Exit code 1 if any entry failed.")
    argv, given = pop_results_dir(argv)
    args = parser.parse_args(argv)
    root, _ = split_results_dir(args, [f"results_dir={given}"] if given else [])
    names = list(entries) if args.only is None else args.only
    unknown = [n for n in names if n not in entries]
    if unknown:
        raise CliError(f"figure {unknown[0]!r} is unknown; known: {', '.join(entries)}")
    if args.only is not None and not names:
        raise CliError(f"--only needs at least one name; known: {', '.join(entries)}")
    if args.out is not None:  # before any sweep runs: an unwritable folder would only fail at the end
        check_folder_writable(args.out, "--out")
    if args.run_missing:
        from mpadapt.store import Store

        store = Store(root)
        try:
            store.check_writable()
        except StoreError as exc:
            raise CliError(str(exc), code=1) from None
        from mpadapt.experiments.report import incomplete

        run_experiments(missing_experiments(store, entries, names, named=args.only is not None), root,
                        recount=lambda exp: incomplete(Store(root), exp))
    store = open_store(root)
    store.sound_run_ids()  # finds the damaged runs once; every entry skips them
    warn_damaged(store)
    start = time.perf_counter()
    try:
        outcomes = build(store, out=args.out, names=names, force=args.force,
                         progress=print if args.verbose else None)
    except StoreError as exc:
        raise CliError(str(exc), code=1) from None
    folder = args.out or f"{root}/report"
    summarise(outcomes, entries, store, root, folder, time.perf_counter() - start, verbose=args.verbose)
    failed = [o for o in outcomes if o.status == "failed"]
    if failed:
        raise CliError(f"{len(failed)} of {len(outcomes)} entries failed: "
                       + "; ".join(f"{o.name} ({o.error})" for o in failed), code=1)


def _names(names, most=6):
    return ", ".join(names) if len(names) <= most else f"{', '.join(names[:most])} and {len(names) - most} more"


def summarise(outcomes, entries, store, root, folder, seconds, verbose=False):
    """What ``mpadapt report`` prints when it has drawn: first what it drew and where, then one line for the
    entries that need runs (the commands, one per sweep, with ``--verbose``), one per entry that this install
    cannot draw, and one per failed entry."""
    from mpadapt.experiments.report import entries_count, minutes_to_run

    drawn = [o.name for o in outcomes if o.status == "drawn"]
    kept = [o.name for o in outcomes if o.status == "cached"]
    if not store.run_ids():
        print(f"report: the store {root} is empty; nothing to draw")
    elif drawn:
        also = f" (and kept {entries_count(len(kept))}, unchanged)" if kept else ""
        print(f"report: drew {_names(drawn)}{also} in {folder}/ ({seconds:.0f} s); open {folder}/index.html")
    elif kept:
        print(f"report: nothing changed; {_names(kept)} kept in {folder}/; open {folder}/index.html")
    else:
        print(f"report: none of the entries has its runs in {root} yet; {folder}/index.html says what makes them")
    missing = {}  # the command that makes the runs -> the entries waiting for them (one line per sweep)
    for o in outcomes:
        if o.status == "missing":
            missing.setdefault(entries[o.name].command, []).append(o.name)
    if missing:
        n = sum(map(len, missing.values()))
        todo = missing_experiments(store, entries, [name for names in missing.values() for name in names])
        count = entries_count(n).replace(" ", " more " if drawn or kept else " ", 1)
        print(f"{count} need{'s' if n == 1 else ''} runs: `mpadapt report --run-missing` "
              f"({minutes_to_run([exp for exp, _, _ in todo])}), or `mpadapt run -m +experiment=NAME` for one")
        if verbose:
            width = max(map(len, missing))
            for command, names in missing.items():
                print(f"  {command:<{width}}  # {', '.join(names)}")
    for o in outcomes:
        if o.status == "skipped":
            print(f"{o.name}: skipped, this install cannot draw it: {o.error}"
                  + (f"; `{o.install}` enables it" if o.install else ""))
