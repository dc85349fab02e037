"""``mpadapt ls``: a compact table of the runs in the store (pandas over the manifests and metrics)."""

from __future__ import annotations

import argparse

import pandas as pd

from mpadapt.experiment import suggest
from mpadapt.experiments.stats import counted
from mpadapt.store import StoreError

from .common import add_results_dir, open_store, split_results_dir, warn_damaged
from .errors import CliError

COLUMNS = ["run_id", "experiment", "task", "algorithm", "gamma", "epsilon", "delta", "n_samples", "seed", "repeat",
           "iterations", "final_reward", "final_kl", "free_rate", "status"]
#: short filter keys: ``task=X`` and ``algorithm=X`` select by the group's name
SHORT = {"task": "task.name", "algorithm": "algorithm.name"}


def runs_table(store, filters=()):
    """pandas.DataFrame of the runs matching ``filters`` (list of ``key=value``), in COLUMNS."""
    runs = store.runs_frame()
    if runs.empty:
        return pd.DataFrame(columns=COLUMNS)
    parsed = []
    for flt in filters:  # every filter's syntax and key first, so that a typo is reported whatever matches
        if "=" not in flt:
            raise CliError(f"filter {flt!r} is not key=value (e.g. task=toy_gamma gamma=0.1)")
        key, value = flt.split("=", 1)
        key = SHORT.get(key, key)
        if key not in runs.columns:
            known = sorted(set(runs.columns) | set(SHORT))
            raise CliError(f"filter key {key!r} is unknown{suggest(key, known)}; known: {', '.join(known)}")
        parsed.append((flt, key, value))
    for i, (flt, key, value) in enumerate(parsed):
        col = runs[key]
        try:
            mask = col.astype(float) == float(value)
        except (TypeError, ValueError):
            mask = col.astype(str) == value
        if not mask.any():  # say which filter emptied the selection, and what the runs left have instead
            empty = pd.DataFrame(columns=COLUMNS)
            empty.attrs["hint"] = f"{flt} matches none of the {len(runs)} runs{' left' if i else ''}" + _values_there(
                key, col)
            return empty
        runs = runs[mask]
    if runs.empty:
        return pd.DataFrame(columns=COLUMNS)
    metrics = store.read_table("metrics", list(runs["run_id"]))
    last = metrics.sort_values("iteration").groupby("run_id").tail(1).set_index("run_id")
    ev = store.read_table("eval", list(runs["run_id"]))
    free = ev[ev["policy"] == "combined"].set_index("run_id")["collision_free_rate"] if not ev.empty else None
    out = pd.DataFrame({
        "run_id": runs["run_id"].values,
        "experiment": runs["experiment"].fillna("").values if "experiment" in runs else "",
        "task": _task_labels(runs),
        "algorithm": runs["algorithm.name"].values,
        "gamma": runs["gamma"].values,
        "epsilon": runs.get("epsilon", runs.get("epsilon_w")).values,
        "delta": runs["delta"].values,
        "n_samples": runs["n_samples"].values,
        "seed": runs["seed"].values,
        "repeat": runs["repeat"].values,
        "status": runs["status"].values,
    })
    out["iterations"] = out["run_id"].map(last["iteration"])
    out["final_reward"] = out["run_id"].map(last["reward_mean"])
    out["final_kl"] = out["run_id"].map(last["kl_target"])
    out["free_rate"] = out["run_id"].map(free) if free is not None else float("nan")
    return out[COLUMNS].sort_values(["task", "algorithm", "gamma", "seed", "repeat"]).reset_index(drop=True)


def _values_there(key, col):
    """`` (KEY there: a, b, ...)``: the distinct values of a config column (lists too), numbers in numeric order."""
    values = {str(v) for v in col.dropna()}  # str: list-valued keys (task.obstacle) are not hashable
    if not values:
        return f" (none of them has {key})"
    try:
        have = sorted(values, key=float)
    except ValueError:
        have = sorted(values)
    return f" ({key} there: {', '.join(have[:8])}" + (f", ... ({len(have)} values))" if len(have) > 8 else ")")


def _task_labels(runs):
    """The task column: the task's name, and for ``task=custom`` its import path (``custom:my_tasks:Reach``)."""
    names = runs["task.name"].astype(str)
    if "task.target" not in runs:
        return names.values
    target = runs["task.target"]
    custom = (names == "custom") & target.notna()
    return names.where(~custom, "custom:" + target.astype(str)).values


def main(argv):
    parser = argparse.ArgumentParser(prog="mpadapt ls", description="List the runs in the result store.")
    parser.add_argument("filters", nargs="*",
                        help="key=value filters on the run config, e.g. task=toy_gamma algorithm=reps gamma=1 "
                             "(results_dir=PATH selects the store)")
    add_results_dir(parser)
    parser.add_argument("--csv", action="store_true", help="print CSV instead of a table")
    args = parser.parse_args(argv)
    root, filters = split_results_dir(args, args.filters)
    store = open_store(root)
    try:
        table = runs_table(store, filters)
    except StoreError as exc:
        raise CliError(str(exc)) from None
    finally:
        warn_damaged(store)
    if table.empty:
        hint = table.attrs.get("hint")
        print(f"no runs in {root}" + (" matching " + " ".join(filters) if filters else "")
              + (f": {hint}" if hint else ""))
        return
    if args.csv:
        print(table.to_csv(index=False), end="")
    else:
        with pd.option_context("display.max_rows", None, "display.width", 200):
            print(table.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
        print(f"{counted(len(table), 'run')} in {root}")
