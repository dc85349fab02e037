"""``mpadapt ls``: a table of the runs in the store, read from its catalog (a run is read only if it changed).

The filters are :mod:`mpadapt.filters` (shared with ``mpadapt plot``).  This path imports neither numpy nor
pandas nor pyarrow unless a run has to be checked in full.
"""

from __future__ import annotations

import argparse
import json
import math

from mpadapt.catalog import paused_gc
from mpadapt.experiments.words import counted
from mpadapt.filters import FilterError, match_records, records_of, summary_numbers, task_label
from mpadapt.filters import values_there as _values_there  # noqa: F401  (the hint's wording, tested here)
from mpadapt.store import StoreError

from .common import add_results_dir, open_store, split_results_dir, warn_damaged
from .errors import CliError

COLUMNS = ["run_id", "experiment", "task", "algorithm", "gamma", "epsilon", "delta", "n_samples", "seed", "repeat",
           "iterations", "final_reward", "final_kl", "free_rate", "success", "status"]
#: the columns that are rates of a task's evaluation: the table shows them only if a listed run has one
RATES = ("free_rate", "success")
#: the order of the listing unless --sort says otherwise
DEFAULT_SORT = ("task", "algorithm", "gamma", "seed", "repeat")
FORMATS = ("table", "csv", "json")


def listing(store, filters=()):
    """(rows, hint): the runs matching ``filters`` as dicts of :data:`COLUMNS`, and why none match (or "").

    Raises
    ------
    CliError
        For a filter that cannot be applied (one line, exit 2).
    """
    rows = [r for r in store.catalog_rows() if r["reason"] is None]
    hint = ""
    if filters:
        try:
            chosen, hint = match_records(records_of(rows), list(filters))
        except FilterError as exc:
            raise CliError(str(exc)) from None
        keep = {rec["run_id"] for rec in chosen}
        rows = [r for r in rows if r["run_id"] in keep]
    out = []
    for row in rows:
        cfg, nums = row["config"], summary_numbers(row)
        out.append({
            "run_id": row["run_id"], "experiment": cfg.get("experiment"), "task": task_label(cfg),
            "algorithm": cfg.get("algorithm.name"), "gamma": cfg.get("gamma"),
            "epsilon": cfg.get("epsilon", cfg.get("epsilon_w")), "delta": cfg.get("delta"),
            "n_samples": cfg.get("n_samples"), "seed": cfg.get("seed"), "repeat": cfg.get("repeat"),
            "iterations": nums["iterations"], "final_reward": nums["final_reward"], "final_kl": nums["final_kl"],
            "free_rate": nums["free_rate"], "success": nums["success_rate"], "status": row.get("status")})
    return out, hint


def _missing(v):
    return v is None or (isinstance(v, float) and math.isnan(v))


def _order(values):
    """The sort keys of one column: numbers first (as numbers), then text, then missing values (None, NaN).

    ``v != v`` is :func:`_missing`'s NaN test written inline (a call per value is a fifth of a 10,000-run sort)."""
    return [(2, 0, "") if v is None or v != v else (0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v))
            for v in values]


def sort_rows(rows, keys):
    """Sort ``rows`` by ``keys`` (column names; ``-KEY`` descending); missing values last, numbers as numbers."""
    if not any(k.startswith("-") for k in keys):  # one sort on all keys, each column's keys made once
        order = list(zip(*(_order([r[k] for r in rows]) for k in keys), strict=True))
        return [rows[i] for i in sorted(range(len(rows)), key=order.__getitem__)]
    for key in reversed(keys):  # stable sorts, the last key first
        col = key.lstrip("-")
        have = [r for r in rows if not _missing(r[col])]
        order = _order([r[col] for r in have])
        have = [have[i] for i in sorted(range(len(have)), key=order.__getitem__, reverse=key.startswith("-"))]
        rows = have + [r for r in rows if _missing(r[col])]
    return rows


def table_text(rows, columns):
    """str: ``rows`` as an aligned text table (numbers right-aligned, 4 significant digits; ``-`` if missing)."""
    cells, spec = [], []
    for c in columns:
        values = [r[c] for r in rows]
        # a cell: '-' if missing (None, NaN), floats to 4 significant digits (inline: a call per cell is slow)
        col = ["-" if v is None or v != v else f"{v:.4g}" if type(v) is float else str(v) for v in values]
        numeric = all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in values)
        width = max(len(c), max(map(len, col), default=0))
        spec.append("{:" + (">" if numeric else "<") + str(width) + "}")
        cells.append(col)
    line = "  ".join(spec).format  # one format call per line, not a pad per cell
    return "\n".join([line(*columns).rstrip()] + [line(*row).rstrip() for row in zip(*cells, strict=True)])


def csv_text(rows, columns):
    """str: ``rows`` as CSV with a header (missing values empty, numbers in full precision)."""
    import csv
    import io

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for r in rows:
        writer.writerow(["" if _missing(r[c]) else repr(r[c]) if isinstance(r[c], float) else r[c] for c in columns])
    return buf.getvalue()


def json_text(rows, columns):
    """str: ``rows`` as a JSON list of objects (missing values null)."""
    return json.dumps([{c: None if _missing(r[c]) else r[c] for c in columns} for r in rows], indent=1) + "\n"


def main(argv):
    parser = argparse.ArgumentParser(
        prog="mpadapt ls", description="List the runs in the result store.",
        epilog="Columns: experiment is the experiment file (+experiment=NAME) whose settings a run was made with "
               "(- for the defaults of conf/config.yaml and the command line); task shows a custom task as "
               "custom:<import path>; iterations, final_reward and final_kl are the last iteration's; free_rate "
               "and success are the combined policy's evaluation (collision-free and success rates), shown where "
               "the task has them.")
    parser.add_argument("filters", nargs="*",
                        help="key=value filters on the run config, e.g. task=toy_gamma algorithm=reps gamma=0,0.1 "
                             "(commas: any of; results_dir=PATH selects the store)")
    add_results_dir(parser)
    parser.add_argument("--sort", default=None, metavar="KEY[,KEY]",
                        help=f"sort by these columns, -KEY descending (default: {','.join(DEFAULT_SORT)}; "
                             f"columns: {', '.join(COLUMNS)})")
    parser.add_argument("--limit", type=int, default=None, metavar="N", help="show the first N runs only")
    parser.add_argument("--format", default=None, choices=FORMATS, help="table (default), csv or json")
    parser.add_argument("--csv", action="store_true", help="the same as --format csv")
    args = parser.parse_intermixed_args(argv)  # filters before and after the options
    fmt = args.format or ("csv" if args.csv else "table")
    if args.csv and args.format not in (None, "csv"):
        raise CliError(f"--csv and --format {args.format} contradict each other; give one")
    if args.limit is not None and args.limit < 1:
        raise CliError(f"--limit {args.limit} is not allowed; allowed: a whole number >= 1")
    keys = [k.strip() for k in args.sort.split(",") if k.strip()] if args.sort is not None else list(DEFAULT_SORT)
    for key in keys:
        if key.lstrip("-") not in COLUMNS:
            from mpadapt.text import suggest

            raise CliError(f"--sort {key} is not a column{suggest(key.lstrip('-'), COLUMNS)}; "
                           f"allowed: {', '.join(COLUMNS)} (-KEY for descending)")
    root, filters = split_results_dir(args, args.filters)
    store = open_store(root)
    try:
        with paused_gc():  # 10,000 rows of small dicts and tuples, no cycles (see paused_gc)
            rows, hint = listing(store, filters)
            rows = sort_rows(rows, keys)
    except StoreError as exc:
        raise CliError(str(exc)) from None
    finally:
        warn_damaged(store)
    if not rows:
        print(f"no runs in {root}" + (" matching " + " ".join(filters) if filters else "")
              + (f": {hint}" if hint else ""))
        return
    total = len(rows)
    rows = rows[:args.limit]
    count = (f"{len(rows)} of {counted(total, 'run')}" if len(rows) < total else counted(total, "run")) + \
        f" in {root}" + (f" matching {' '.join(filters)}" if filters else "")
    if fmt == "csv":
        print(csv_text(rows, COLUMNS), end="")
    elif fmt == "json":
        print(json_text(rows, COLUMNS), end="")
    else:
        shown = [c for c in COLUMNS if c not in RATES or any(not _missing(r[c]) for r in rows)]
        print(table_text(rows, shown))
        print(count + (f" (--limit {args.limit})" if len(rows) < total else ""))
        return
    import sys

    print(count, file=sys.stderr)
