"""``mpadapt ls`` for large stores and new users: success column, --limit/--sort/--format and the count line,
typed filter values, "did you mean" for keys and group options, custom tasks by target, the experiment column;
and :func:`mpadapt.filters.select_runs`, the same selection as a frame."""

import json
import math
import random
from io import StringIO

import numpy as np
import pandas as pd
import pytest

from mpadapt.cli.ls import sort_rows, table_text
from mpadapt.cli.main import main
from mpadapt.filters import FilterError, select_runs, suggest_key
from mpadapt.gaussian import Gaussian
from mpadapt.store import Store


def write(store, rid, task="toy_gamma", success=None, gamma=0.0, seed=0, experiment=None, algorithm="adapter",
          n_iter=2, **task_keys):
    """One run with known numbers: final reward -1/n_iter, final KL 10 n_iter, combined free rate 0.5."""
    metrics = [{"iteration": i, "reward_mean": -1.0 / i, "kl_target": 10.0 * i} for i in range(1, n_iter + 1)]
    ev = [{"policy": "combined", "n_samples": 10, "collision_free_rate": 0.5,
           "success_rate": float("nan") if success is None else success}]
    cfg = {"task": {"name": task, **task_keys}, "algorithm": {"name": algorithm, "expectation_term": True},
           "gamma": gamma, "epsilon": 0.5, "epsilon_w": 0.5, "delta": 0.0, "n_samples": 10, "n_iterations": n_iter,
           "seed": seed, "repeat": 0, "repeats": 1, "experiment": experiment}
    store.write_run(rid, {"config": cfg, "wall_s": 0.1}, metrics, {"optimized": Gaussian(np.zeros(2), np.eye(2))}, ev)


@pytest.fixture(scope="module")
def five(tmp_path_factory):
    """Five runs: three toy_gamma (gammas 0, 0.1, 0.2; seeds 2, 1, 0), one hole_reach with a success rate from
    fig4_1, one custom task."""
    store = Store(tmp_path_factory.mktemp("ls") / "results")
    write(store, "aaaa00000001", gamma=0.0, seed=2)
    write(store, "aaaa00000002", gamma=0.1, seed=1, n_iter=4)
    write(store, "aaaa00000003", gamma=0.2, seed=0)
    write(store, "bbbb00000001", task="hole_reach", success=0.75, gamma=0.01, experiment="fig4_1", n_iter=3)
    write(store, "cccc00000001", task="custom", target="my_tasks:Reach", algorithm="reps")
    return store


def ls(store, capsys, *args):
    try:
        code = main(["ls", f"results_dir={store.root}", *args])
    except SystemExit as exc:  # --help, or argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, [line for line in err.splitlines() if line.strip()]


def header_and_rows(out):
    lines = out.strip().splitlines()
    return lines[0].split(), lines[1:-1], lines[-1]


def test_the_success_column_is_shown_where_the_task_has_one(five, capsys):
    code, out, _ = ls(five, capsys, "task=toy_gamma")
    head, rows, count = header_and_rows(out)
    assert code == 0 and "success" not in head and "free_rate" in head and count == f"3 runs in {five.root} " \
        "matching task=toy_gamma"
    code, out, _ = ls(five, capsys)
    head, rows, _ = header_and_rows(out)
    i = head.index("success")
    cells = {r.split()[0]: r.split()[i] for r in rows}
    assert cells["bbbb00000001"] == "0.75" and cells["aaaa00000001"] == "-"
    code, out, _ = ls(five, capsys, "--format", "csv", "task=toy_gamma")
    assert "success" in pd.read_csv(StringIO(out)).columns  # machine formats keep every column


def test_limit_sort_and_the_count_line(five, capsys):
    code, out, _ = ls(five, capsys, "task=toy_gamma", "--sort=-gamma", "--limit", "2")
    head, rows, count = header_and_rows(out)
    assert [r.split()[0] for r in rows] == ["aaaa00000003", "aaaa00000002"]
    assert count == f"2 of 3 runs in {five.root} matching task=toy_gamma (--limit 2)"
    code, out, _ = ls(five, capsys, "task=toy_gamma", "--sort", "seed")
    assert [r.split()[0] for r in header_and_rows(out)[1]] == ["aaaa00000003", "aaaa00000002", "aaaa00000001"]
    code, out, _ = ls(five, capsys, "--sort", "iterations,run_id", "--format", "csv")
    table = pd.read_csv(StringIO(out))
    assert list(table["iterations"]) == [2, 2, 2, 3, 4] and list(table["run_id"][:3]) == sorted(table["run_id"][:3])
    code, _, err = ls(five, capsys, "--sort", "gama")
    assert code == 2 and len(err) == 1 and "--sort gama is not a column; did you mean gamma?" in err[0]
    code, _, err = ls(five, capsys, "--limit", "0")
    assert code == 2 and "--limit 0 is not allowed" in err[0]


def test_json_and_csv_formats_hold_the_numbers(five, capsys):
    code, out, err = ls(five, capsys, "--format", "json")
    rows = {r["run_id"]: r for r in json.loads(out)}
    assert err == [f"5 runs in {five.root}"]  # the count goes to stderr: stdout stays valid JSON
    hole = rows["bbbb00000001"]
    assert hole["final_reward"] == pytest.approx(-1 / 3) and hole["final_kl"] == 30.0 and hole["iterations"] == 3
    assert hole["free_rate"] == 0.5 and hole["success"] == 0.75 and rows["aaaa00000001"]["success"] is None
    code, out, _ = ls(five, capsys, "--csv")
    table = pd.read_csv(StringIO(out)).set_index("run_id")
    assert table.loc["aaaa00000002", "final_reward"] == pytest.approx(-0.25)
    assert math.isnan(table.loc["aaaa00000002", "success"])
    code, _, err = ls(five, capsys, "--csv", "--format", "json")
    assert code == 2 and "contradict" in err[0]


@pytest.mark.parametrize("flt, message", [
    ("gamma=abc", "filter gamma=abc: 'abc' is not a number; allowed for gamma: a number (or null)"),
    ("seed=1.5", "filter seed=1.5: '1.5' is not an integer; allowed for seed: an integer (or null)"),
    ("algorithm.expectation_term=maybe", "'maybe' is not a boolean; allowed for algorithm.expectation_term: "
                                         "true or false"),
    ("gamma", "filter 'gamma' is not key=value"),
])
def test_filter_values_are_checked_against_their_type(five, capsys, flt, message):
    code, out, err = ls(five, capsys, flt)
    assert code == 2 and out == "" and len(err) == 1 and message in err[0]


def test_typed_filters_match_numerically_and_take_several_values(five, capsys):
    code, out, _ = ls(five, capsys, "gamma=1e-1,0.2", "--format", "csv")
    assert sorted(pd.read_csv(StringIO(out))["run_id"]) == ["aaaa00000002", "aaaa00000003"]
    code, out, _ = ls(five, capsys, "experiment=null", "algorithm.expectation_term=true", "--format", "csv")
    assert len(pd.read_csv(StringIO(out))) == 4


def test_did_you_mean_for_group_options(five, capsys):
    code, out, _ = ls(five, capsys, "task=hole_reech")
    assert code == 0 and out.strip().endswith("(task.name there: custom:my_tasks:Reach, hole_reach, toy_gamma); "
                                              "did you mean task=hole_reach?")
    code, out, _ = ls(five, capsys, "algorithm=adaptr")
    assert out.strip().endswith("did you mean algorithm=adapter?")
    code, out, err = ls(five, capsys, "algorithm=")
    assert code == 2 and len(err) == 1 and "filter algorithm= has no value" in err[0] and "adapter, reps" in err[0]


@pytest.mark.parametrize("typed, meant", [("eps", "epsilon"), ("gama", "gamma"), ("algoritm", "algorithm"),
                                          ("target", "task.target"), ("n_iteration", "n_iterations")])
def test_filter_keys_suggest_the_nearest_by_abbreviation_or_edit_distance(five, capsys, typed, meant):
    code, _, err = ls(five, capsys, f"{typed}=1")
    assert code == 2 and len(err) == 1 and f"did you mean {meant}?" in err[0], err


def test_suggest_key_prefers_abbreviations_then_edit_distance():
    known = ["epsilon", "epsilon_a", "epsilon_w", "repeats", "repeat", "seed", "task.n_steps", "gamma"]
    assert suggest_key("eps", known) == "; did you mean epsilon?"  # repeats is as many edits away (4)
    assert suggest_key("n_steps", known) == "; did you mean task.n_steps?"
    assert suggest_key("sede", known) == "; did you mean seed?"
    assert suggest_key("zzzzzz", known) == ""


def test_a_custom_task_is_shown_and_selected_by_its_target(five, capsys):
    code, out, _ = ls(five, capsys, "algorithm=reps")
    head, rows, _ = header_and_rows(out)
    assert rows[0].split()[head.index("task")] == "custom:my_tasks:Reach"
    for flt in ("task=custom:my_tasks:Reach", "task=my_tasks:Reach", "task=custom", "task.target=my_tasks:Reach"):
        code, out, _ = ls(five, capsys, flt, "--format", "csv")
        assert list(pd.read_csv(StringIO(out))["run_id"]) == ["cccc00000001"], flt


def test_the_experiment_column_says_where_the_settings_came_from(five, capsys):
    code, out, _ = ls(five, capsys)
    head, rows, _ = header_and_rows(out)
    col = {r.split()[0]: r.split()[head.index("experiment")] for r in rows}
    assert col["bbbb00000001"] == "fig4_1" and col["aaaa00000001"] == "-"
    code, out, _ = ls(five, capsys, "experiment=fig4_1", "--format", "json")
    assert [r["experiment"] for r in json.loads(out)] == ["fig4_1"]
    code, out, _ = ls(five, capsys, "--help")
    assert "+experiment=NAME" in out


def test_select_runs_is_the_same_selection_as_a_frame(five):
    frame = select_runs(Store(five.root), ["task=toy_gamma", "gamma=0,0.2"])
    assert sorted(frame["run_id"]) == ["aaaa00000001", "aaaa00000003"]
    assert {"task.name", "gamma", "seed", "final_reward", "final_kl", "success_rate"} <= set(frame.columns)
    assert frame.set_index("run_id").loc["aaaa00000003", "final_kl"] == 20.0
    empty = select_runs(Store(five.root), ["gamma=7"])
    assert empty.empty
    assert empty.attrs["hint"] == "gamma=7 matches none of the 5 runs (gamma there: 0.0, 0.01, 0.1, 0.2)"
    with pytest.raises(FilterError, match=r"filter key 'gama' is unknown; did you mean gamma\?"):
        select_runs(Store(five.root), ["gama=1"])


def _sorted_by_reference(rows, keys):
    """The order ``sort_rows`` promises, written out: per key (last first) a stable sort with numbers before
    text before missing values (None, NaN), numbers by value and text as text; ``-KEY`` reverses the present
    values and leaves the missing ones last."""
    def rank(v):
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return None
        return (0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v))

    for key in reversed(keys):
        col = key.lstrip("-")
        present = [r for r in rows if rank(r[col]) is not None]
        missing = [r for r in rows if rank(r[col]) is None]
        rows = sorted(present, key=lambda r: rank(r[col]), reverse=key.startswith("-")) + missing
    return rows


@pytest.mark.parametrize("keys", [["a"], ["b", "a"], ["-a"], ["-b", "a"], ["a", "-b", "c"], ["c", "b", "a"]])
def test_sort_rows_equals_the_written_out_order(keys):
    """Mixed columns (ints, floats, NaN, None, text, booleans) in 300 seeded rows, ascending and descending keys
    mixed: ``sort_rows`` gives exactly the reference order, also among ties (stability; each row carries its
    index).  Fails if a column's keys are computed once for the wrong rows, if NaN sorts among the numbers, or
    if a descending key moves the missing values first."""
    rng = random.Random(3)
    pool = [0, 1, 2, 2.5, -1.0, float("nan"), None, "x", "b", True, 10**6]
    rows = [{"i": i, "a": rng.choice(pool), "b": rng.choice(pool[:5] + [None]), "c": rng.choice(["p", "q", None])}
            for i in range(300)]
    got = [r["i"] for r in sort_rows(rows, keys)]
    assert got == [r["i"] for r in _sorted_by_reference(rows, keys)]
    assert sorted(got) == list(range(300))



def test_table_text_equals_the_written_out_table():
    """Numbers right-aligned (ints, floats to 4 significant digits, None and NaN as ``-``), text and booleans
    left-aligned, each column as wide as its widest cell or its name, trailing blanks cut.  Fails if a column
    is padded to another column's width, if a boolean column counts as numeric, or if NaN prints as ``nan``."""
    rows = [{"id": "ab", "n": 3, "x": 0.123456, "flag": True, "t": "long text"},
            {"id": "c", "n": None, "x": float("nan"), "flag": False, "t": ""},
            {"id": "defg", "n": 12345, "x": -1e-7, "flag": None, "t": "z"}]
    assert table_text(rows, ["id", "n", "x", "flag", "t"]).split("\n") == [
        "id        n       x  flag   t",
        "ab        3  0.1235  True   long text",
        "c         -       -  False",
        "defg  12345  -1e-07  -      z",
    ]
