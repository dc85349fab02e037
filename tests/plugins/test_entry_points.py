"""A user package with one task and one method, installed into this environment: listed by --help, run by name."""

import functools
import importlib
import shutil
import subprocess
import sys

import pytest

from .conftest import ROOT, mpadapt

PKG = ROOT / "tests" / "plugins" / "user_pkg"


def _pip(*args):
    return subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def plugin_cli(tmp_path_factory):
    """tests/plugins/user_pkg installed by pip into a folder of its own (``--target``: a real distribution with its
    dist-info and entry points, seen by this process through sys.path and by the CLI through PYTHONPATH, and by no
    other test process running beside this one); returns the ``mpadapt`` runner that sees it."""
    if _pip("--version").returncode != 0:
        pytest.skip("pip is not available in this environment: python -m ensurepip")
    src = tmp_path_factory.mktemp("build") / "user_pkg"
    shutil.copytree(PKG, src)  # a copy, so no build files land in the repository
    target = tmp_path_factory.mktemp("site")
    done = _pip("install", "--no-deps", "--no-build-isolation", "--no-index", "-q", "--target", str(target),
                str(src))
    if done.returncode != 0:
        errors = [line.strip() for line in done.stderr.splitlines() if "error" in line.lower()]
        pytest.skip(f"cannot install the test package: {'; '.join(errors[:3]) or done.stderr[-300:]}")
    sys.path.insert(0, str(target))
    importlib.invalidate_caches()
    try:
        yield functools.partial(mpadapt, path=[str(target)])
    finally:
        sys.path.remove(str(target))
        importlib.invalidate_caches()


@pytest.mark.slow
def test_installed_task_is_listed_and_runs_by_name(plugin_cli, tmp_path):
    from mpadapt import tasks

    assert "ring_reach" in tasks.names() and "mpadapt_user_tasks:RingReach" in tasks.plugins()["ring_reach"]
    results = tmp_path / "results"
    help_text = plugin_cli(["run", "--help"], tmp_path, results).stdout
    assert "ring_reach" in help_text and "mpadapt-user-tasks" in help_text
    keys = plugin_cli(["run", "task=ring_reach", "--help"], tmp_path, results).stdout
    assert "task.radius:" in keys and "task.demo_std:" in keys  # the factory's defaults are the task.* keys
    plugin_cli(["run", "task=ring_reach", "task.radius=1.5", "algorithm=reps", "n_iterations=5", "n_samples=30",
             "eval_samples=50", "verbose=0"], tmp_path, results)
    plugin_cli(["run", "-m", "task=ring_reach", "task.radius=1.0,2.5", "algorithm=reps", "n_iterations=3",
             "n_samples=20", "eval_samples=20", "verbose=0"], tmp_path, results)  # sweeps compose it in workers
    bad = plugin_cli(["run", "task=ring_reach", "task.radiuss=1.5", "verbose=0"], tmp_path, results, check=False)
    assert bad.returncode == 2 and "did you mean radius" in bad.stderr
    ls = plugin_cli(["ls"], tmp_path, results).stdout
    assert "ring_reach" in ls and ls.count("complete") == 3
    task = tasks.make("ring_reach", radius=1.5)
    assert task.dim_w == 2 and task.evaluate([[1.5, 0.0]])["success"][0]


@pytest.mark.slow
def test_installed_method_is_listed_and_runs_by_name(plugin_cli, tmp_path):
    from mpadapt import methods

    assert "hill_climb" in methods.names() and "mpadapt_user_tasks:HillClimb" in methods.plugins()["hill_climb"]
    assert methods.algorithm_options("hill_climb") == {"shrink": 0.8}
    results = tmp_path / "results"
    help_text = plugin_cli(["run", "algorithm=hill_climb", "--help"], tmp_path, results).stdout
    assert "algorithm=hill_climb is installed by a package: mpadapt_user_tasks:HillClimb" in help_text
    assert "algorithm.shrink: [now 0.8]" in help_text  # the class's default is the key's (no yaml)
    plugin_cli(["run", "-m", "task=ring_reach", "algorithm=hill_climb", "algorithm.shrink=0.5,0.9", "n_iterations=8",
             "n_samples=20", "eval_samples=50", "verbose=0"], tmp_path, results)
    bad = plugin_cli(["run", "task=ring_reach", "algorithm=hill_climb", "algorithm.shrnk=1", "verbose=0"], tmp_path,
                  results, check=False)
    assert bad.returncode == 2 and "did you mean shrink" in bad.stderr
    from mpadapt.store import Store

    store = Store(results)
    ev = store.read_table("eval").merge(store.runs_frame(), on="run_id")
    opt = ev[ev["policy"] == "optimized"]
    assert sorted(opt["algorithm.shrink"]) == [0.5, 0.9] and (opt["algorithm.name"] == "hill_climb").all()
    assert (opt["reward_mean"] > ev[ev["policy"] == "demo"]["reward_mean"].max()).all()  # it climbs towards the ring


def test_entry_point_names_do_not_shadow_the_packages_tasks_and_methods():
    from mpadapt import methods, tasks

    assert set(tasks.plugins()).isdisjoint(tasks._REGISTRY)
    assert set(methods.plugins()).isdisjoint(methods.BUILTIN)
