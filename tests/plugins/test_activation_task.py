"""docs/extending.md "With activations": examples/activation_task.py runs with algorithm=adapter, in Python and
through the commands of the page, and --help lists its parameters."""

import re
import shlex
import shutil

import numpy as np
import pytest

from mpadapt.store import Store

from .conftest import ROOT, mpadapt

EXAMPLE = ROOT / "examples" / "activation_task.py"
BASE = ROOT / "examples" / "custom_task.py"  # the example subclasses its CircleReach


def _commands():
    text = (ROOT / "docs" / "extending.md").read_text()
    section = text[text.index("### With activations"):]
    assert '--8<-- "examples/activation_task.py"' in section
    shell = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    return [line for line in shell.splitlines() if line.startswith("mpadapt ")]


def test_the_adapter_learns_where_to_leave_the_demonstration(tmp_path, monkeypatch):
    """Seed 0, 30 iterations x 100 samples, gamma = 0.01: pi+ succeeds in > 80 % of 500 samples where the replayed
    demonstrations succeed in none (the disc sits on their arc); the learned activations are on around the disc
    (via points 2-4) and off at both pinned ends."""
    from mpadapt import tasks
    from mpadapt.runner import execute

    shutil.copy(EXAMPLE, tmp_path)
    shutil.copy(BASE, tmp_path)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    target = "activation_task:CircleReachWithActivations"
    res = execute({"name": "custom", "target": target, "params": {}}, {"name": "adapter"}, 0.01, 0.5, 0.5, 0.0,
                  100, 30, 0, 0, eval_samples=500)
    ev = {row["policy"]: row for row in res.evaluation}
    assert ev["demo_replay"]["success_rate"] == 0.0 and ev["demo_replay"]["collision_free_rate"] == 0.0
    assert ev["combined"]["success_rate"] > 0.8, ev["combined"]
    task = tasks.make("custom", target=target, params={})
    on = task.activation.per_basis(res.policies["activation"].mean[None])[0]
    assert on[0] == on[-1] == 0.0 and np.all(on[2:5] == 1.0), on


@pytest.mark.slow
def test_the_pages_commands_run_the_example_with_algorithm_adapter(tmp_path):
    shutil.copy(EXAMPLE, tmp_path)
    shutil.copy(BASE, tmp_path)
    results = tmp_path / "results"
    outs = [mpadapt(shlex.split(line)[1:], tmp_path, results).stdout for line in _commands()]
    run_help, listing = outs[1], outs[2]
    for key, default in (("n_via", "6"), ("disc", "[0.8, 1.56, 0.2]"), ("demo_std", "0.02"), ("prior_std", "0.2")):
        assert re.search(rf"task\.params\.{key}: +\[default {re.escape(default)}\]", run_help), run_help
    assert "custom:activation_task:CircleReachWithActivations  adapter" in listing
    (rid,) = Store(results).run_ids()
    ev = Store(results).read_table("eval", [rid]).set_index("policy")
    assert ev.loc["combined", "success_rate"] > 0.8 and ev.loc["demo_replay", "success_rate"] == 0.0
