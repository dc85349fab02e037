"""Every named sweep composes, validates and expands to the jobs its figure needs (read from its file)."""

import functools
import itertools

import pytest

from mpadapt.cli.run import CONF_DIR
from mpadapt.cli.sweep import jobs
from mpadapt.experiments.sweeps import CONF, load_sweep

NAMES = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))


def _cases(name):
    """The sweeps of an experiment file: itself, or the cases of a sweep over config groups."""
    sweep = load_sweep(name)
    return sweep.cases or (sweep,)


def _n_jobs(name):
    return sum(len(list(itertools.product(*case.params.values()))) for case in _cases(name))


#: a sweep's jobs take 0.3-4 s to compose and check: the sweeps of more than 6 jobs are checked in the full suite only
COMPOSED = [name if _n_jobs(name) <= 6 else pytest.param(name, marks=pytest.mark.slow) for name in NAMES]


@functools.cache
def hydra_jobs(name):
    """The configs Hydra composes for ``+experiment=name`` (composed once per session; the tests only read)."""
    return jobs([f"+experiment={name}"], CONF_DIR)


@pytest.mark.parametrize("name", COMPOSED)
def test_experiment_expands_to_the_product_of_its_swept_values(name):
    """One job per combination of the file's swept values, each with the file's fixed keys (a sweep over config
    groups: each case's jobs, in the order Hydra makes them, with the case's keys)."""
    everything = hydra_jobs(name)
    assert len(everything) == _n_jobs(name)
    start = 0
    for sweep in _cases(name):
        n = len(list(itertools.product(*sweep.params.values())))
        cfgs, start = everything[start:start + n], start + n
        assert all(c["experiment"] == name and c["task"]["name"] == sweep.task for c in cfgs)
        for key, value in sweep.criteria.items():
            section, _, sub = key.partition(".")
            got = [c[section][sub] if sub else c[key] for c in cfgs]
            assert all(g == pytest.approx(value) if isinstance(value, float) else g == value for g in got), key
        if "gamma" in sweep.params:
            assert sorted({float(c["gamma"]) for c in cfgs}) == sorted({float(g) for g in sweep.params["gamma"]})


def test_gamma_sweep_spans_zero_to_collapse():
    """Issue 7: at least 8 gammas on a log grid from 0, 5 repeats each, and a stated rule for ours."""
    sweep = load_sweep("fig4_1_gamma")
    gammas = [float(g) for g in sweep.params["gamma"]]
    assert gammas[0] == 0.0 and len(gammas) >= 8 and sweep.repeats >= 5
    assert sweep.report["ours_rule"] == "lowest_kl_near_best_success"
    assert load_sweep("fig4_1").repeats >= 10


def test_command_line_wins_over_experiment_sweep():
    cfgs = jobs(["+experiment=fig3_3", "gamma=0.5"], CONF_DIR)
    assert [c["gamma"] for c in cfgs] == [0.5]


@pytest.mark.slow
def test_fig4_2_pairs_algorithms_and_gammas():
    """The broken-joint sweep is the full product of algorithms and gammas at 30 x 2500."""
    sweep = load_sweep("fig4_2")
    cfgs = hydra_jobs("fig4_2")
    pairs = sorted((c["algorithm"]["name"], float(c["gamma"])) for c in cfgs)
    assert pairs == sorted((a, float(g)) for a in sweep.params["algorithm"] for g in sweep.params["gamma"])
    assert all(c["task"]["name"] == "hole_reach_broken_joint" and c["n_samples"] == 2500 for c in cfgs)


@pytest.mark.parametrize("name", COMPOSED)
def test_hydra_free_expansion_equals_hydras(name):
    """experiments.sweeps.sweep_configs (used by the figure tests) gives exactly the configs Hydra composes."""
    import json

    from mpadapt.experiments.sweeps import sweep_configs

    def key(c):
        return json.dumps(c, sort_keys=True, default=str)

    assert sorted(map(key, sweep_configs(name))) == sorted(map(key, hydra_jobs(name)))
