"""examples/ and the code of the docs pages run, and print what the pages say they print."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _run(script, *args, cwd=EXAMPLES):
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    env.pop("PYTHONPATH", None)
    done = subprocess.run([sys.executable, str(script), *args], cwd=cwd, capture_output=True, text=True, env=env,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def _python_blocks(page):
    """The ```python blocks of a docs page, without the ones that include a file (--8<--)."""
    text = (ROOT / "docs" / page).read_text()
    return [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if not b.startswith("--8<--")]


def test_library_example_prints_the_via_point_and_the_kl():
    out = _run(EXAMPLES / "library.py")
    y, kl = (float(x) for x in re.findall(r"[-+]?\d+\.\d+", out))
    assert abs(y - 1.3) < 0.06 and 5 < kl < 15  # "about [1.27] and 9.4"


def test_custom_task_example_trades_success_for_closeness():
    out = _run(EXAMPLES / "custom_task.py")
    rows = re.findall(r"gamma=([\d.]+): (\d+)% of the samples succeed, KL\(pi \|\| pi_d\) = ([\d.]+)", out)
    assert [r[0] for r in rows] == ["0.0", "0.01"]
    (_, free, kl_free), (_, pen, kl_pen) = [(g, int(s), float(k)) for g, s, k in rows]
    assert free > 90 and pen < free and kl_pen < 0.3 * kl_free
    page = (ROOT / "docs" / "extending.md").read_text()
    for line in out.strip().splitlines():  # the page shows this output
        assert line in page


def test_the_method_loop_of_extending_runs():
    (block,) = [b for b in _python_blocks("extending.md") if "tasks.make" in b]
    ns = {}
    exec(compile(block, "extending.md", "exec"), ns)
    assert ns["info"]["kl_target"] > 0 and ns["opt"].policy.dim == 2


@pytest.mark.slow
def test_sweep_example_and_the_store_snippets(tmp_path):
    """examples/sweep_pandas.py makes a store and prints KL per gamma; docs/store.md's snippets read it back."""
    out = _run(EXAMPLES / "sweep_pandas.py", str(tmp_path / "results"))
    gammas = re.findall(r"^(\d\.\d)\s+\S+\s+\S+\s+([\d.]+)\s+([\d.]+)\s*$", out, re.M)
    assert [g[0] for g in gammas] == ["0.0", "0.1", "1.0"], out
    kls = [float(g[1]) for g in gammas]
    assert kls[0] > kls[1] > kls[2]  # the higher gamma, the closer pi stays to pi_d (Fig. 3.3)
    blocks = _python_blocks("store.md")
    assert len(blocks) == 4  # select_runs, pandas, pyarrow, DuckDB
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        ns = {}
        for block in blocks:
            exec(compile(block, "store.md", "exec"), ns)
    finally:
        os.chdir(cwd)
    assert len(ns["chosen"]) == 6 and set(ns["chosen"]["gamma"]) == {0.0, 1.0}
    assert (ns["chosen"]["final_kl"] > 0).all()
    assert len(ns["runs"]) == 9 and set(ns["final"]["gamma"]) == {0.0, 0.1, 1.0}
    assert ns["pi_star"].dim == 2 and set(ns["evals"]["policy"]) >= {"optimized"}
    assert ns["table"].num_rows == 9 * 20 and ns["table"].column_names[0] == "run_id"
    df = ns["df"]
    assert list(df["gamma"]) == [0.0, 0.1, 1.0] and list(df["runs"]) == [3, 3, 3]
    assert abs(df["final_kl"].iloc[0] - kls[0]) < 1e-3 * kls[0]  # DuckDB and pandas agree
