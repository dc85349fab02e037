"""docs/extending.md "Your own method": its two files and its commands, run exactly as the page shows them."""

import re
import shlex
import shutil
import sys

import numpy as np
import pytest
import yaml

from mpadapt.store import Store

from ..plugins.conftest import ROOT, mpadapt

PAGE = ROOT / "docs" / "extending.md"


def docs_example():
    """(the python block, the yaml block, its path under conf/, the command lines of the sh block)."""
    text = PAGE.read_text()
    start = text.index("## Your own method\n")
    end = text.find("\n## ", start + 1)
    section = text[start:] if end < 0 else text[start:end]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    config = re.search(r"```yaml\n(.*?)```", section, re.S).group(1)
    path = re.search(r"and its config, `(conf/algorithm/\w+\.yaml)`", section).group(1)
    shell = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    return code, config, path, [line for line in shell.splitlines() if line.startswith("mpadapt ")]


def _setup(tmp_path):
    """The two files of the example in a folder of their own; a copy of conf/ that $MPADAPT_CONF points at."""
    code, config, path, commands = docs_example()
    (tmp_path / "my_methods.py").write_text(code)
    shutil.copytree(ROOT / "conf", tmp_path / "conf")
    (tmp_path / path).write_text(config)
    return commands


@pytest.mark.slow
def test_docs_method_runs_in_a_sweep_and_is_listed(tmp_path, monkeypatch):
    code, _, path, _ = docs_example()
    assert 25 <= len(code.splitlines()) <= 35 and path == "conf/algorithm/cross_entropy.yaml"  # "about 30 lines"
    commands = _setup(tmp_path)
    monkeypatch.setenv("MPADAPT_CONF", str(tmp_path / "conf"))
    results = tmp_path / "results"
    outs = [mpadapt(shlex.split(line)[1:], tmp_path, results) for line in commands]
    assert "algorithm=cross_entropy reads n_samples, n_iterations of the top-level keys" in outs[1].stderr
    ls = outs[-1].stdout  # mpadapt ls, the last command
    assert ls.count("cross_entropy") == 3 and ls.count("complete") == 4  # epsilon=0.5,1.0 made one run
    store = Store(results)
    runs = store.runs_frame()
    ev = store.read_table("eval").merge(runs, on="run_id")
    opt = ev[ev["policy"] == "optimized"]
    cem = opt[opt["algorithm.name"] == "cross_entropy"].set_index("algorithm.elite")
    reps = opt[opt["algorithm.name"] == "reps"].iloc[0]
    assert sorted(cem.index) == [0.1, 0.2, 0.3] and cem["gamma"].isna().all() and cem["epsilon_w"].isna().all()
    # the page's numbers (seed 0): 94, 97, 98 % collision-free at KL 192, 136, 116; REPS 99 % at KL 311
    assert (cem["collision_free_rate"] > 0.9).all() and reps["collision_free_rate"] > 0.97
    assert cem.loc[0.3, "kl_target"] < cem.loc[0.1, "kl_target"] < 0.8 * reps["kl_target"]
    metrics = store.read_table("metrics", list(cem["run_id"]))
    assert (metrics.groupby("run_id")["iteration"].max() == 20).all() and metrics["eta_w"].isna().all()
    np.testing.assert_array_equal(metrics["ess"].unique(), [10.0, 20.0, 30.0])  # round(elite * 100) samples


@pytest.fixture
def in_example_folder(tmp_path, monkeypatch):
    """The example's folder as the current one, with ``my_methods`` imported afresh from it (and forgotten after)."""
    _setup(tmp_path)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "my_methods", raising=False)
    yield tmp_path
    sys.modules.pop("my_methods", None)


def test_docs_method_help_and_a_mistyped_key(in_example_folder):
    """What ``mpadapt run ... --help`` prints and the one line a mistyped key gets (the CLI's functions, in-process)."""
    from mpadapt.cli.errors import CliError
    from mpadapt.cli.help import run_help
    from mpadapt.cli.sweep import prevalidate

    conf = str(in_example_folder / "conf")
    text = run_help(["algorithm=cross_entropy"], conf)
    assert "algorithm: adapter, cmaes, conditioning, cpromp, cross_entropy, reps" in text
    assert "algorithm.elite:  share of each iteration's samples that pi(w) is refitted to [now 0.2]" in text
    assert "algorithm=cross_entropy reads n_samples, n_iterations of the top-level keys, not gamma" in text
    with pytest.raises(CliError) as bad:
        prevalidate(["algorithm=cross_entropy", "algorithm.elit=0.5"], conf)
    assert bad.value.line == (
        "mpadapt: error: algorithm.elit is not a key of algorithm=cross_entropy; did you mean elite?; known: "
        "elite, keep (algorithm=cross_entropy reads n_samples, n_iterations of the top-level keys, not gamma, "
        "epsilon, epsilon_w, epsilon_a, delta)")
    with pytest.raises(CliError, match=r"algorithm.elite=0 is out of range; allowed: a number in \(0, 1\]"):
        prevalidate(["algorithm=cross_entropy", "algorithm.elite=0"], conf)


def test_docs_method_in_the_library(in_example_folder):
    """The class alone: the runner builds it from the yaml's keys and drives it (no CLI)."""
    from mpadapt import methods
    from mpadapt.runner import execute

    algorithm = yaml.safe_load(docs_example()[1])
    spec = methods.spec_of(algorithm)
    assert spec.options == {k: v for k, v in algorithm.items() if k not in ("name", "target")}
    assert spec.reads == ("n_samples", "n_iterations")
    res = execute({"name": "toy_gamma"}, algorithm, 0.0, 0.5, 0.5, 0.0, 50, 15, 0, 0, eval_samples=200)
    assert res.metrics[-1]["reward_mean"] > res.metrics[0]["reward_mean"]
    assert all(row["update"] == "ok" and row["ess"] == 10.0 for row in res.metrics)
    mean = res.policies["optimized"].mean
    np.testing.assert_allclose(mean, [2.0, 2.0], atol=0.05)  # toy_gamma's optimum
