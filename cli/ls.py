"""``mpadapt ls``: a compact table of the runs in the store (pandas over the manifests and metrics)."""

from __future__ import annotations

import argparse
import os

import pandas as pd

from mpadapt.store import Store, StoreError

from .errors import CliError

COLUMNS = ["run_id", "task", "gamma", "epsilon", "delta", "seed", "repeat", "iterations", "final_reward",
           "final_kl", "free_rate", "status"]


def runs_table(store, filters=()):
    """pandas.DataFrame of the runs matching ``filters`` (list of ``key=value``), in COLUMNS."""
    runs = store.runs_frame()
    if runs.empty:
        return pd.DataFrame(columns=COLUMNS)
    for flt in filters:
        if "=" not in flt:
            raise CliError(f"filter {flt!r} is not key=value (e.g. task=toy_gamma gamma=0.1)")
        key, value = flt.split("=", 1)
        key = {"task": "task.name"}.get(key, key)
        if key not in runs.columns:
            raise CliError(f"filter key {key!r} is unknown; known: {', '.join(sorted(runs.columns))}")
        col = runs[key]
        try:
            mask = col.astype(float) == float(value)
        except (TypeError, ValueError):
            mask = col.astype(str) == value
        runs = runs[mask]
    if runs.empty:
        return pd.DataFrame(columns=COLUMNS)
    metrics = store.read_table("metrics", list(runs["run_id"]))
    last = metrics.sort_values("iteration").groupby("run_id").tail(1).set_index("run_id")
    ev = store.read_table("eval", list(runs["run_id"]))
    free = ev[ev["policy"] == "combined"].set_index("run_id")["collision_free_rate"] if not ev.empty else None
    out = pd.DataFrame({
        "run_id": runs["run_id"].values,
        "task": runs["task.name"].values,
        "gamma": runs["gamma"].values,
        "epsilon": runs.get("epsilon", runs.get("epsilon_w")).values,
        "delta": runs["delta"].values,
        "seed": runs["seed"].values,
        "repeat": runs["repeat"].values,
        "status": runs["status"].values,
    })
    out["iterations"] = out["run_id"].map(last["iteration"])
    out["final_reward"] = out["run_id"].map(last["reward_mean"])
    out["final_kl"] = out["run_id"].map(last["kl_target"])
    out["free_rate"] = out["run_id"].map(free) if free is not None else float("nan")
    return out[COLUMNS].sort_values(["task", "gamma", "seed", "repeat"]).reset_index(drop=True)


def main(argv):
    parser = argparse.ArgumentParser(prog="mpadapt ls", description="List the runs in the result store.")
    parser.add_argument("filters", nargs="*", help="key=value filters on the run config, e.g. task=toy_gamma gamma=1")
    parser.add_argument("--results-dir", default=os.environ.get("MPADAPT_RESULTS", "results"),
                        help="result store (default: $MPADAPT_RESULTS or ./results)")
    parser.add_argument("--csv", action="store_true", help="print CSV instead of a table")
    args = parser.parse_args(argv)
    store = Store(args.results_dir)
    try:
        table = runs_table(store, args.filters)
    except StoreError as exc:
        raise CliError(str(exc)) from None
    if table.empty:
        print(f"no runs in {args.results_dir}" + (" matching " + " ".join(args.filters) if args.filters else ""))
        return
    if args.csv:
        print(table.to_csv(index=False), end="")
    else:
        with pd.option_context("display.max_rows", None, "display.width", 200):
            print(table.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
        print(f"{len(table)} runs in {args.results_dir}")
