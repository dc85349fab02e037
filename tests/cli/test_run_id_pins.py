"""Run ids that must not change: computed on main before the methods moved onto mpadapt.methods (0.1.0).

A run's id is the hash of its identity (mpadapt.experiment.identity), so a change here means that existing stores
no longer find their runs.  CMA-ES's ids changed once, in 0.2.0, when its runs stopped holding the keys it does
not read (epsilon, epsilon_w, epsilon_a, delta; CHANGELOG.md): those are pinned from 0.2.0 on.
"""

import hashlib

import pytest

from mpadapt.cli.run import CONF_DIR
from mpadapt.cli.sweep import jobs
from mpadapt.cli.validate import force_params, validate
from mpadapt.experiment import identity
from mpadapt.store import run_id_of


def _ids(*overrides):
    (cfg,) = jobs(force_params(list(overrides)), CONF_DIR)
    cfg = validate(cfg)
    return [run_id_of(identity(cfg, r)) for r in (0, 1)]


@pytest.mark.parametrize("overrides, ids", [
    ((), ["abf982dfae76", "e4e18465d149"]),
    (("algorithm=reps",), ["b907a26cc4f6", "d8d842e59b7b"]),
    (("algorithm=reps", "gamma=0.01", "task=hole_reach"), ["c0d741d3a87f", "96870470735a"]),
    (("algorithm=adapter", "task=hole_reach", "gamma=0.01", "epsilon=0.25"), ["d183479fc83e", "082cd5da5c50"]),
    (("task=hole_reach_broken_joint", "algorithm=adapter", "gamma=0.001", "task.use_activation=true"),
     ["cc0e13675f94", "d3077f322f73"]),
    (("task=table_wipe", "algorithm=reps", "delta=0.5", "n_samples=30"), ["6cfc8fa52b1b", "c572ef25236d"]),
    (("algorithm=adapter", "algorithm.reward_estimator=mean", "task=toy_gamma", "gamma=1.0"),
     ["d00236fe30f0", "e2b064c8c272"]),
    (("task=toy_traj1d", "algorithm=reps", "task.n_basis=8"), ["7deae2d795bd", "4f03b22e6424"]),
    (("task=hole_reach", "task.n_basis=10", "algorithm=reps", "seed=3"), ["b3ad21bf2f9f", "f20775ea9f57"]),
    (("task=custom", "task.target=mpadapt.tasks.toy:ToyGamma", "task.params.init_std=1.5", "algorithm=reps"),
     ["a22296163dbe", "e2ad701d7a3d"]),
    (("task=custom", "task.target=hole_reach", "task.params.n_basis=6", "gamma=0.01"),
     ["a8fb7619f319", "9e58fafc1e6b"]),
])
def test_reps_and_adapter_run_ids_are_those_of_0_1_0(overrides, ids):
    assert _ids(*overrides) == ids


@pytest.mark.parametrize("overrides, ids", [
    (("algorithm=cmaes", "task=hole_reach"), ["341217192f34", "e5b5be1b10fd"]),
    (("algorithm=cmaes", "task=hole_reach", "algorithm.sigma0=0.5"), ["b309a3249b9d", "838ee37160c2"]),
    (("algorithm=cmaes", "task=toy_gamma"), ["f9734c0f6366", "3d8d520f53d4"]),
])
def test_cmaes_run_ids_of_0_2_0(overrides, ids):
    """0.1.0 had 59cd1b878090, 747886dea0bd and 117887883b63 for repeat 0 (they held epsilon and delta)."""
    assert _ids(*overrides) == ids


def test_keys_cmaes_does_not_read_make_one_run():
    cfgs = [validate(c) for c in jobs(["-m", "algorithm=cmaes", "task=hole_reach", "epsilon=0.5,1.0",
                                       "delta=0,0.5", "epsilon_a=0.1,0.2"], CONF_DIR)]
    assert len(cfgs) == 8 and {run_id_of(identity(c, 0)) for c in cfgs} == {"341217192f34"}
    seeds = [validate(c) for c in jobs(["-m", "algorithm=cmaes", "seed=0,1", "algorithm.sigma0=0.5,1"], CONF_DIR)]
    assert len({run_id_of(identity(c, 0)) for c in seeds}) == 4  # the keys it reads still make runs of their own


def _sweep_digest(name):
    ids = []
    for raw in jobs(["-m", f"+experiment={name}"], CONF_DIR):
        cfg = validate(raw)
        ids += [run_id_of(identity(cfg, r)) for r in range(cfg["repeats"])]
    return len(ids), hashlib.sha256(" ".join(sorted(ids)).encode()).hexdigest()[:16]


@pytest.mark.parametrize("name, n, digest", [
    # adapter and reps swept together; 0.1.0's 40b31377fd6928c5 changed in 0.2.0 with the study's activations
    # (task.activation_kind: sigmoid_diff in fig4_5.yaml, CHANGELOG.md)
    ("fig4_5", 20, "fefb5a1250ea5aea"),
    ("fig3_3", 6, "19b56c0ddb218ec4"),
    pytest.param("fig4_2", 36, "b7f6b2b36939bc4e", marks=pytest.mark.slow),
    pytest.param("fig3_2", 400, "625caa0c8e8d9ee0", marks=pytest.mark.slow),
    pytest.param("fig4_1_gamma", 50, "97e70f1b0a6c08d5", marks=pytest.mark.slow),
    pytest.param("fig4_1_estimators", 20, "d7174083571220a3", marks=pytest.mark.slow),
    pytest.param("fig3_4", 15, "204ebc55d7ec3de2", marks=pytest.mark.slow),
    pytest.param("fig2_1", 5, "5106e0b8fad768e8", marks=pytest.mark.slow),
])
def test_the_thesis_sweeps_keep_their_run_ids(name, n, digest):
    """The sorted run ids of every job and repeat of a named sweep, hashed (values of 0.1.0)."""
    assert _sweep_digest(name) == (n, digest)
