"""The store's identity property for every config (hypothesis): any config that ``normalise`` accepts, written
with ``write_run``, reads back with the same run_id, the same stored identity and the same tables."""

import tempfile
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="pip install '.[dev]' (hypothesis)")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from mpadapt import Gaussian  # noqa: E402
from mpadapt.experiment import ConfigError, identity, normalise, run_id  # noqa: E402
from mpadapt.store import Store  # noqa: E402


def spelled(values):
    """A number as a user may write it: int or float as such, or as text (Hydra passes strings through)."""
    return st.one_of(values, values.map(repr), values.map(str))


def _floats(lo, hi, **kw):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, **kw)


@st.composite
def configs(draw):
    """A run config of the toy_gamma task with any values (most of them valid; normalise decides)."""
    algorithm = draw(st.sampled_from([{"name": "reps"}, {"name": "adapter", "reward_estimator": "joint",
                                                         "expectation_term": True, "delta_a": 0.0},
                                      {"name": "adapter", "reward_estimator": "mean", "expectation_term": False,
                                       "delta_a": 0.5}]))
    task = {"name": "toy_gamma", "optimum": draw(st.lists(_floats(-5, 5) | st.integers(-5, 5), min_size=2, max_size=2)),
            "target_mean": [-1.0, -1.0], "target_std": draw(_floats(0.05, 2.0)), "disc_center": [0.5, 0.5],
            "disc_radius": draw(_floats(0.1, 1.5)), "disc_penalty": 4.0, "init_std": draw(_floats(0.1, 5.0))}
    eps = draw(spelled(_floats(1e-3, 5.0) | st.integers(1, 3)))
    return {"task": task, "algorithm": algorithm,
            "gamma": draw(spelled(st.sampled_from([0, 0.0, 1, 1e-7]) | _floats(0.0, 1e3))),
            "epsilon": eps, "epsilon_w": draw(st.sampled_from([eps, 0.25])),
            "epsilon_a": draw(spelled(_floats(1e-3, 5.0))),
            "delta": draw(spelled(st.sampled_from([0, 0.5]) | _floats(0.0, 0.99))),
            "n_samples": draw(spelled(st.integers(2, 500))), "n_iterations": draw(spelled(st.integers(1, 30))),
            "eval_samples": draw(spelled(st.integers(1, 1000))), "seed": draw(spelled(st.integers(0, 2**63))),
            "repeats": draw(st.integers(1, 5)), "n_jobs": 1, "dask_address": None, "verbose": 0,
            "experiment": draw(st.sampled_from([None, "fig3_3"])), "report": None}


@settings(max_examples=25, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(configs(), st.integers(0, 4))
def test_every_accepted_config_round_trips_with_its_run_id(tmp_path, raw, repeat):
    """normalise(raw) -> run_id -> write_run -> read: the folder is named by the run_id, the stored config is the
    run's identity (its run_id recomputed from the manifest alone is the same; so is normalising the stored
    config again with the operational keys put back), the runs table lists it once, and the tables read back
    equal what was written.  Spellings of one number (1, 1.0, "1.0"; also inside the task's lists) give one
    run_id.  Fails if the run_id hashes the numbers as typed (not canonical) or depends on the keys' order."""
    root = Path(tempfile.mkdtemp(dir=tmp_path)) / "results"  # a fresh store per example (hypothesis replays some)
    try:
        cfg = normalise(dict(raw, results_dir=str(root)))
    except ConfigError:
        hypothesis.event("rejected by normalise")
        return  # not accepted: nothing to round-trip
    hypothesis.event(f"accepted: {cfg['algorithm']['name']}")
    rid = run_id(cfg, repeat)
    ident = identity(cfg, repeat)
    store = Store(root)
    policy = Gaussian(np.array([0.5, -1.0]), np.array([[0.3, 0.1], [0.1, 0.2]]))
    n_it = cfg["n_iterations"]  # the store checks one metrics row per iteration 1..n_iterations
    metrics = [{"iteration": i, "reward_mean": -float(i), "kl_target": 0.1 * i} for i in range(1, n_it + 1)]
    evaluation = [{"policy": "optimized", "reward_mean": -1.5, "collision_free_rate": 0.75}]
    store.write_run(rid, {"config": dict(ident, experiment=cfg.get("experiment"), repeats=cfg["repeats"])},
                    metrics, {"optimized": policy}, evaluation)
    assert (store.runs / rid).is_dir() and store.check_run(rid) is None
    man = store.manifest(rid)
    assert man["run_id"] == rid
    stored = {k: v for k, v in man["config"].items() if k not in ("experiment", "repeats")}
    assert stored == ident
    assert store.runs_frame()["run_id"].tolist() == [rid]
    kept = {k: v for k, v in stored.items() if k != "repeat"}
    again = normalise(dict(kept, **{k: v for k, v in cfg.items() if k not in kept}))  # operational keys back
    assert run_id(again, stored["repeat"]) == rid
    back = store.policies(rid)["optimized"]
    np.testing.assert_array_equal(back.mean, policy.mean)
    np.testing.assert_array_equal(back.cov, policy.cov)
    m = store.read_table("metrics", [rid]).sort_values("iteration")
    np.testing.assert_array_equal(m["kl_target"].to_numpy(), [0.1 * i for i in range(1, n_it + 1)])
    respelled = dict(raw, results_dir=str(root), gamma=float(cfg["gamma"]), n_samples=str(cfg["n_samples"]),
                     task=dict(raw["task"], optimum=[float(v) for v in raw["task"]["optimum"]]))
    assert run_id(normalise(respelled), repeat) == rid
