"""cli/sweep.py's composer: one Hydra composition per choice of config groups, values applied by Hydra's own
function; the jobs equal Hydra's full composition of each job."""

import pytest

from mpadapt.cli import sweep
from mpadapt.cli.errors import CliError
from mpadapt.cli.run import CONF_DIR
from mpadapt.cli.sweep import jobs


def _hydra_jobs(argv, monkeypatch, conf=CONF_DIR):
    """``jobs(argv, conf)`` with every job composed by Hydra in full (the composer's reference)."""
    with monkeypatch.context() as patch:
        patch.setattr(sweep._Composer, "_once", lambda self, overrides: sweep._hydra_compose(overrides))
        return jobs(argv, str(conf))


def _counted(monkeypatch):
    """A list that gets the overrides of every full Hydra composition from now on."""
    seen = []
    full = sweep._hydra_compose
    monkeypatch.setattr(sweep, "_hydra_compose", lambda overrides: seen.append(list(overrides)) or full(overrides))
    return seen


#: command lines whose jobs mix group choices, values, additions, deletions, a dict value and a sweep
ARGVS = [
    ["-m", "+experiment=fig3_3", "gamma=0,10"],  # the command line's sweep wins over the experiment's
    ["-m", "task=hole_reach,table_wipe", "gamma=0,0.1", "task.init_std=1.5", "seed=3"],
    ["algorithm=reps", "+task.params={a: 1}", "n_samples=11"],
    ["~delta", "task=hole_reach_broken_joint", "algorithm.reward_estimator=mean"],
    ["gama=1", "task.typo=3"],  # keys the config lacks: composed as +gama=1 (the library's check names them)
]


@pytest.mark.parametrize("argv", ARGVS, ids=" ".join)
def test_the_jobs_equal_hydras_full_composition(argv, monkeypatch):
    """Mutation: applying the values before the group choices' composition (or not at all), or sharing one
    composition between different group choices, changes a job here."""
    assert jobs(argv, CONF_DIR) == _hydra_jobs(argv, monkeypatch)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["activations_wipe", "fig3_2", "fig4_5", "methods"])
def test_the_experiment_files_give_hydras_jobs(name, monkeypatch):
    """Sweeps of values under one group choice (activations_wipe: 16 jobs, fig3_2), of a config group and values
    (fig4_5: algorithm x gamma) and over cases of config groups (methods).  All 15 files agreed when this was
    written (about 27 s of compositions)."""
    argv = ["-m", f"+experiment={name}", "seed=2"]
    assert jobs(argv, CONF_DIR) == _hydra_jobs(argv, monkeypatch)


def test_jobs_that_differ_only_in_values_share_one_composition(monkeypatch):
    """Four jobs of two group choices: two full compositions (the values of each job applied to a copy), and a
    job's values never leak into the next job's copy."""
    seen = _counted(monkeypatch)
    out = jobs(["-m", "task=hole_reach,table_wipe", "gamma=0,0.5"], CONF_DIR)
    assert seen == [["task=hole_reach"], ["task=table_wipe"]]
    assert [(c["task"]["name"], c["gamma"]) for c in out] == [
        ("hole_reach", 0), ("hole_reach", 0.5), ("table_wipe", 0), ("table_wipe", 0.5)]


def test_a_hydra_key_takes_the_full_composition(monkeypatch):
    """``hydra.`` keys may change the search path, which decides what a config group is: no shared copy."""
    seen = _counted(monkeypatch)
    (cfg,) = jobs(["hydra.job.chdir=false", "gamma=0.5"], CONF_DIR)
    assert len(seen) == 1 and seen[0][0].startswith("hydra.job.chdir=") and cfg["gamma"] == 0.5


@pytest.mark.parametrize(("argv", "message"), [
    (["task=hole_reech"], r"^task='hole_reech' is unknown; did you mean hole_reach\?; known: "),
    (["+gamma=1"], r"Could not append to config\. An item is already at 'gamma'"),
    (["~experiment", "delta=0.25"], r"^Could not delete 'experiment'\. No match in the defaults list"),
])
def test_bad_overrides_say_what_hydra_says(argv, message, monkeypatch):
    """The same one-line errors as Hydra's full composition."""
    with pytest.raises(CliError, match=message) as fast:
        jobs(argv, CONF_DIR)
    with pytest.raises(CliError) as full:
        _hydra_jobs(argv, monkeypatch)
    assert str(fast.value) == str(full.value)


def test_a_config_group_from_another_search_path_folder_is_composed_as_a_group(tmp_path, monkeypatch):
    """conf/config.yaml naming a further folder in ``hydra.searchpath``, whose group ``scene`` conf/ lacks: the
    group override composes that group's file (classified by conf/ alone it would be a plain value)."""
    import shutil

    import yaml

    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    (tmp_path / "more" / "scene").mkdir(parents=True)
    (tmp_path / "more" / "scene" / "wide.yaml").write_text("# @package _global_\ndelta: 0.375\n")
    data = yaml.safe_load((conf / "config.yaml").read_text())
    data.setdefault("hydra", {})["searchpath"] = [f"file://{tmp_path / 'more'}"]
    (conf / "config.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    argv = ["-m", "+scene=wide", "gamma=0,0.5"]
    out = jobs(argv, str(conf))
    assert [(c["delta"], c["gamma"]) for c in out] == [(0.375, 0), (0.375, 0.5)]
    assert _hydra_jobs(argv, monkeypatch, conf) == out
