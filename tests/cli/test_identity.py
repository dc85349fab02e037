"""Run identity: what is hashed into a run_id and what is not."""

import functools

import numpy as np
import pytest

from mpadapt.cli.errors import CliError
from mpadapt.cli.run import CONF_DIR
from mpadapt.cli.sweep import jobs
from mpadapt.cli.validate import validate
from mpadapt.experiment import identity, run_one
from mpadapt.store import run_id_of


@functools.cache  # the same command lines recur: Hydra's part is memoised (tests/compose_memo.py), this skips the rest
def _rid(*overrides, repeat=0):
    (cfg,) = jobs(list(overrides), CONF_DIR)
    return run_id_of(identity(validate(cfg), repeat))


def test_same_value_written_differently_is_the_same_run():
    assert _rid("gamma=1e-7") == _rid("gamma=1e-07") == _rid("gamma=0.0000001")
    assert _rid("task.disc_penalty=4") == _rid("task.disc_penalty=4.0") == _rid()
    assert _rid("epsilon=0.3") == _rid("epsilon_w=0.3", "epsilon_a=0.3")


def test_operational_keys_are_not_identity():
    assert _rid("n_jobs=1", "verbose=0", "repeats=7", "results_dir=/tmp/x") == _rid()


def test_every_scientific_key_is_identity():
    base = _rid()
    for ov in ("gamma=0.1", "seed=1", "n_samples=101", "delta=0.5", "task.init_std=1.5",
               "algorithm.reward_estimator=mean", "algorithm=reps"):
        assert _rid(ov) != base, ov
    assert _rid(repeat=1) != base


@pytest.mark.parametrize("task", ["hole_reach", "hole_reach_broken_joint", "table_wipe"])
def test_new_activation_keys_at_their_neutral_default_keep_the_run_id(task):
    """gamma_a, activation_cost and switch_cost at 0 (what the code did before they existed) are not identity,
    so every stored run keeps its id; any other value is."""
    from mpadapt.experiment import neutral_defaults

    assert neutral_defaults(task, "adapter") == {"task.activation_cost": 0.0, "task.switch_cost": 0.0,
                                                 "algorithm.gamma_a": 0.0}
    base = _rid(f"task={task}")
    (cfg,) = jobs([f"task={task}"], CONF_DIR)
    ident = identity(validate(cfg), 0)
    assert "gamma_a" not in ident["algorithm"] and not {"activation_cost", "switch_cost"} & set(ident["task"])
    assert _rid(f"task={task}", "algorithm.gamma_a=0") == _rid(f"task={task}", "task.switch_cost=0.0") == base
    for ov in ("algorithm.gamma_a=0.01", "task.activation_cost=0.1", "task.switch_cost=0.05"):
        assert _rid(f"task={task}", ov) != base, ov


def test_reps_ignores_epsilon_a_and_large_seeds_stay_exact():
    assert _rid("algorithm=reps", "epsilon_a=0.9") == _rid("algorithm=reps")
    assert _rid(f"seed={2**53 + 1}") != _rid(f"seed={2**53}")


def test_relative_results_dir_is_made_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (cfg,) = jobs(["results_dir=rel"], CONF_DIR)
    assert validate(cfg)["results_dir"] == str(tmp_path / "rel")


def test_validate_names_key_value_and_range():
    (cfg,) = jobs([], CONF_DIR)
    with pytest.raises(CliError, match=r"n_jobs=0 is not allowed; allowed: an integer >= 1, or -1"):
        validate(dict(cfg, n_jobs=0))
    with pytest.raises(CliError, match=r"algorithm.delta_a=1.5 is out of range; allowed: a number in \[0, 1\)"):
        validate(dict(cfg, algorithm=dict(cfg["algorithm"], delta_a=1.5)))


def test_skipped_run_made_with_other_versions_says_so(tmp_path):
    import json

    (raw,) = jobs(["n_iterations=2", f"results_dir={tmp_path}"], CONF_DIR)
    cfg = validate(raw)
    first = run_one(cfg, 0)
    assert not first["skipped"]
    path = tmp_path / "runs" / first["run_id"] / "manifest.json"
    man = json.loads(path.read_text())
    assert run_one(cfg, 0) == {"run_id": first["run_id"], "skipped": True, "versions_changed": ""}
    man["versions"]["numpy"] = "0.1"
    path.write_text(json.dumps(man))
    again = run_one(cfg, 0)
    assert again["skipped"] and again["versions_changed"].startswith("numpy 0.1 -> ")


def _outcome(cfg, tmp_path):
    """(run_id, final policy mean, evaluation rewards) of repeat 0 of ``cfg``, made in a fresh store."""
    from mpadapt.store import Store

    res = run_one(dict(cfg, results_dir=str(tmp_path)), 0)
    store = Store(tmp_path)
    pol = store.policies(res["run_id"])
    final = pol.get("optimized", next(iter(pol.values())))
    ev = store.read_table("eval", [res["run_id"]]).sort_values("policy")
    return res["run_id"], final.mean, ev["reward_mean"].to_numpy()


@pytest.mark.parametrize("method", ["adapter", "reps", "cmaes"])
@pytest.mark.parametrize("key, value", [("gamma", 0.3), ("epsilon_w", 0.9), ("epsilon_a", 0.9), ("delta", 0.5),
                                        ("n_samples", 12), ("n_iterations", 3)])
def test_a_run_key_is_in_the_run_id_exactly_when_it_changes_the_results(method, key, value, tmp_path):
    """The identity rule by its behaviour, not its text: changing one run key changes the run_id if and only if
    it changes what the run computes (the final policy and the evaluation rewards), for every built-in method.
    A rule that dropped a key a method reads would merge different runs; one that kept a key it ignores would
    compute the same run twice (algorithm=cmaes epsilon=0.5,1.0)."""
    (raw,) = jobs([f"algorithm={method}", "n_samples=10", "n_iterations=2", "eval_samples=5", "verbose=0",
                   "n_jobs=1"], CONF_DIR)
    base = validate(raw)
    try:
        changed = validate(dict(raw, **{key: value}))
    except CliError:
        pytest.skip(f"algorithm={method} refuses {key}={value} (its own check)")
    rid0, mean0, ev0 = _outcome(base, tmp_path / "a")
    rid1, mean1, ev1 = _outcome(changed, tmp_path / "b")
    same_results = mean0.shape == mean1.shape and np.array_equal(mean0, mean1) and np.array_equal(ev0, ev1)
    assert (rid0 == rid1) == same_results, (method, key, rid0 == rid1, same_results)
