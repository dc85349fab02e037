"""docs/extending.md "Your own task": examples/custom_task.py and the page's commands, run exactly as shown."""

import re
import shlex

import numpy as np
import pytest

from mpadapt.store import Store

from .conftest import ROOT, mpadapt


def _section(title):
    text = (ROOT / "docs" / "extending.md").read_text()
    start = text.index(f"## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def readme_example():
    """(examples/custom_task.py, the command lines of the sh block of docs/extending.md's "Your own task")."""
    section = _section("Your own task")
    assert '--8<-- "examples/custom_task.py"' in section  # the page shows the file
    code = (ROOT / "examples" / "custom_task.py").read_text()
    shell = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    return code, [line for line in shell.splitlines() if line.startswith("mpadapt ")]


@pytest.mark.slow
def test_readme_example_runs_and_is_listed(tmp_path):
    code, commands = readme_example()
    assert len(code.splitlines()) <= 60  # a short example
    (tmp_path / "custom_task.py").write_text(code)
    results = tmp_path / "results"
    out = ""
    for line in commands:
        out = mpadapt(shlex.split(line)[1:], tmp_path, results).stdout
    # mpadapt ls, the last command: a custom task is listed by its import path
    assert out.count("custom:custom_task:CircleReach") == 3 and out.count("complete") == 3
    store = Store(results)
    runs = store.runs_frame()[["run_id", "gamma", "algorithm.name"]]
    ev = store.read_table("eval").merge(runs, on="run_id")
    opt = ev[ev["policy"] == "optimized"].set_index(["algorithm.name", "gamma"])
    assert len(opt) == 3 and {"miss_mean", "miss_at_mean"} <= set(opt.columns)
    free, penalised = opt.loc[("reps", 0.0)], opt.loc[("reps", 0.01)]
    # seed 0: 99.6 % at KL 51 against 83 % at KL 12 (mpadapt ls); seeded bounds around them
    assert free["success_rate"] > 0.95 and free["kl_target"] > 35
    assert 0.7 < penalised["success_rate"] < free["success_rate"] and penalised["kl_target"] < 0.4 * free["kl_target"]
    assert np.isfinite(opt.loc[("cmaes", 0.0), "kl_target"])

def test_readme_example_builds_and_is_batched(tmp_path, monkeypatch):
    from mpadapt import tasks

    code, _ = readme_example()
    (tmp_path / "custom_task.py").write_text(code)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    task = tasks.make("custom", target="custom_task:CircleReach", params={"n_via": 4})
    assert task.dim_w == 8
    out = task.evaluate(task.demo_policy.sample(7, np.random.default_rng(0)))
    assert out["reward"].shape == (7,) and out["collision"].dtype == bool
    assert bool(task.evaluate(task.demo_policy.mean[None])["collision"][0])  # the disc sits on the demonstrated arc
