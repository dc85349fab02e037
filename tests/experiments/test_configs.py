"""Every named sweep composes, validates and expands to the jobs its figure needs."""

import pytest

from cli.run import CONF_DIR
from cli.sweep import jobs


@pytest.mark.parametrize("name, n_jobs, key, values", [
    ("fig3_3", 6, "gamma", [0.0, 0.01, 0.1, 1.0, 10.0, 100.0]),
    ("fig4_1", 2, "gamma", [0.0, 1e-6]),
    ("fig4_1_gamma", 7, "gamma", [0.0, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2]),
    ("fig4_2", 4, "gamma", [0.0, 0.0, 50.0, 50.0]),
])
def test_experiment_expands(name, n_jobs, key, values):
    cfgs = jobs([f"+experiment={name}"], CONF_DIR)
    assert len(cfgs) == n_jobs
    assert sorted(float(c[key]) for c in cfgs) == sorted(values)
    assert all(c["experiment"] == name for c in cfgs)


def test_command_line_wins_over_experiment_sweep():
    cfgs = jobs(["+experiment=fig3_3", "gamma=0.5"], CONF_DIR)
    assert [c["gamma"] for c in cfgs] == [0.5]


def test_fig4_2_pairs_algorithms_and_gammas():
    cfgs = jobs(["+experiment=fig4_2"], CONF_DIR)
    pairs = sorted((c["algorithm"]["name"], c["gamma"]) for c in cfgs)
    assert pairs == [("adapter", 0), ("adapter", 50), ("reps", 0), ("reps", 50)]
    assert all(c["task"]["name"] == "hole_reach_broken_joint" and c["n_samples"] == 2500 for c in cfgs)
