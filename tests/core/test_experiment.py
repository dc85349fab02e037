"""mpadapt.experiment: checked configs, run identity, progress callbacks, the per-run lock; no Hydra, no terminal."""

import os
import threading
import time

import pytest

from mpadapt.experiment import (
    KEYS,
    OPERATIONAL_KEYS,
    ConfigError,
    identity,
    normalise,
    run_id,
    run_one,
    suggest,
)
from mpadapt.store import Store

TOY = {"name": "toy_gamma", "optimum": [2.0, 2.0], "target_mean": [-1.0, -1.0], "target_std": 0.3,
       "disc_center": [0.5, 0.5], "disc_radius": 0.8, "disc_penalty": 4.0, "init_std": 2.0}


def _cfg(root, **kw):
    cfg = {"task": dict(TOY), "algorithm": {"name": "adapter", "reward_estimator": "joint", "expectation_term": True,
                                            "delta_a": 0.0},
           "gamma": 0.0, "epsilon": 0.5, "epsilon_w": 0.5, "epsilon_a": 0.5, "delta": 0.0, "n_samples": 20,
           "n_iterations": 2, "eval_samples": 20, "seed": 0, "repeats": 1, "n_jobs": 1, "dask_address": None,
           "results_dir": str(root), "verbose": 0, "experiment": None, "report": None}
    cfg.update(kw)
    return cfg


def test_run_id_of_a_fixed_config_is_unchanged(tmp_path):
    """The hash of a run's identity is the one the store already holds (computed before the move to the library)."""
    cfg = normalise(_cfg(tmp_path, n_samples=100, n_iterations=20, eval_samples=500))
    assert run_id(cfg, 0) == "abf982dfae76"
    assert run_id(normalise(dict(cfg, n_jobs=2, verbose=1, repeats=5, results_dir="/elsewhere")), 0) == "abf982dfae76"
    assert not set(OPERATIONAL_KEYS) & set(identity(cfg, 0))


@pytest.mark.parametrize("change, key, value", [
    ({"gama": 1}, "gama", "gamma"),
    ({"gamma": -1}, "gamma", "-1"),
    ({"n_samples": 1.5}, "n_samples", "1.5"),
    ({"algorithm": {"name": "adapter", "reward_estimator": "best"}}, "reward_estimator", "'best'"),
    ({"algorithm": {"name": "adapter", "expectation_term": "maybe"}}, "expectation_term", "'maybe'"),
    ({"algorithm": {"name": "reps", "delta_a": 0.1}}, "algorithm.delta_a", "reps"),
    ({"algorithm": {"name": "sgd"}}, "algorithm", "'sgd'"),
    ({"task": dict(TOY, disc_radus=1)}, "task.disc_radus", "disc_radius"),
])
def test_normalise_raises_a_value_error_naming_key_and_value(tmp_path, change, key, value):
    with pytest.raises(ValueError) as info:
        normalise(_cfg(tmp_path, **change))
    assert isinstance(info.value, ConfigError)
    assert key in str(info.value) and value in str(info.value)


def test_normalise_builds_the_optimizer_once(tmp_path):
    """The optimiser's own checks (activations needed, estimator names) run in normalise, not copies of them."""
    import mpadapt.runner as runner

    seen = []
    real = runner.build_optimizer

    def spy(*args, **kw):
        seen.append(args[1]["name"])
        return real(*args, **kw)

    import mpadapt.experiment as experiment

    experiment.build_optimizer, old = spy, experiment.build_optimizer
    try:
        normalise(_cfg(tmp_path))
    finally:
        experiment.build_optimizer = old
    assert seen == ["adapter"]


def test_keys_and_options_come_from_one_place():
    assert suggest("gama", KEYS) == "; did you mean gamma?" and suggest("zzz", KEYS) == ""
    assert all(spec.meaning and spec.allowed for spec in KEYS.values())


def test_run_one_reports_progress_by_callback_and_skips_a_complete_run(tmp_path, capsys):
    calls = []
    cfg = normalise(_cfg(tmp_path))
    res = run_one(cfg, 0, progress=lambda rid, it, total, rec: calls.append((rid, it, total)))
    assert calls == [(res["run_id"], 1, 2), (res["run_id"], 2, 2)]
    assert capsys.readouterr() == ("", "")  # the library prints nothing
    assert run_one(cfg, 0) == {"run_id": res["run_id"], "skipped": True, "versions_changed": ""}


def test_run_in_flight_elsewhere_is_left_to_it_or_waited_for(tmp_path):
    cfg = normalise(_cfg(tmp_path))
    store = Store(tmp_path)
    rid = run_id(cfg, 0)
    lock = store.lock_run(rid)
    assert store.lock_run(rid) is None  # a second holder is refused, also in one process
    assert run_one(cfg, 0) == {"run_id": rid, "skipped": False, "in_flight": True}
    assert not store.is_complete(rid)
    out = {}
    waiter = threading.Thread(target=lambda: out.update(run_one(cfg, 0, wait=True)))
    waiter.start()
    time.sleep(0.3)
    assert waiter.is_alive()  # waiting for the holder
    lock.release()  # the holder gives up without completing: the waiter makes the run
    waiter.join(60)
    assert not out["skipped"] and store.is_complete(rid)
    assert not [p for p in (tmp_path / "runs").iterdir() if p.name.startswith(".")]


def test_a_waiter_skips_what_the_holder_completed(tmp_path):
    cfg = normalise(_cfg(tmp_path, repeats=1))
    store = Store(tmp_path)
    rid = run_id(cfg, 0)
    lock = store.lock_run(rid)
    out = {}
    waiter = threading.Thread(target=lambda: out.update(run_one(cfg, 0, wait=True)))
    waiter.start()
    time.sleep(0.2)
    other = Store(tmp_path / "other")
    made = run_one(normalise(_cfg(tmp_path / "other")), 0)  # make the same run elsewhere, move it in
    os.rename(other.runs / made["run_id"], store.runs / rid)
    lock.release()
    waiter.join(60)
    assert out["skipped"] and out["by_other"]
