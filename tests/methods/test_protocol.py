"""The method protocol (mpadapt.methods): one rule for a method's keys, the registry, and the rollout-free path."""

import dataclasses
import inspect
import math

import numpy as np
import pandas as pd
import pytest
import yaml

from mpadapt import experiment, methods, runner, tasks
from mpadapt.adapter import Adapter
from mpadapt.cmaes import CMAES
from mpadapt.conditioning import Conditioning
from mpadapt.cpromp import ConstrainedProMP
from mpadapt.experiment import ConfigError, identity, normalise, run_id, run_one
from mpadapt.methods import INFO_KEYS, Method, method_spec
from mpadapt.reps import REPS
from mpadapt.runner import evaluate_policy, execute, make_rng
from mpadapt.store import Store

from .rollout_free import TARGET, DemoPrior, tiny_cfg

CONF = __import__("pathlib").Path(__file__).resolve().parents[2] / "conf" / "algorithm"


def test_algorithm_options_are_read_in_one_place():
    """runner's and experiment's algorithm_options are the registry's one function, read from from_task."""
    assert runner.algorithm_options is experiment.algorithm_options is methods.algorithm_options
    assert list(methods.algorithm_options("adapter").items()) == [
        ("delta_a", 0.0), ("reward_estimator", "joint"), ("expectation_term", True), ("gamma_a", 0.0)]
    assert methods.algorithm_options("reps") == {}
    assert methods.algorithm_options("cmaes") == {"sigma0": 1.0, "search": "joint"}
    assert runner.ALGORITHMS == methods.BUILTIN == ("adapter", "reps", "cmaes", "conditioning", "cpromp")


@pytest.mark.parametrize("name, cls", [("adapter", Adapter), ("reps", REPS), ("cmaes", CMAES),
                                       ("conditioning", Conditioning), ("cpromp", ConstrainedProMP)])
def test_defaults_agree_with_the_constructor_and_the_yaml(name, cls):
    """from_task's option defaults are the constructor's, and conf/algorithm/NAME.yaml repeats exactly them."""
    options = methods.algorithm_options(name)
    init = inspect.signature(cls).parameters
    assert {k: init[k].default for k in options} == options
    assert yaml.safe_load((CONF / f"{name}.yaml").read_text()) == {"name": name, **options}


def test_each_method_says_which_run_keys_it_reads():
    reads = {name: methods.find(name).reads for name in methods.BUILTIN}
    assert reads == {"adapter": ("gamma", "epsilon_w", "epsilon_a", "delta", "n_samples", "n_iterations"),
                     "reps": ("gamma", "epsilon_w", "delta", "n_samples", "n_iterations"),
                     "cmaes": ("gamma", "n_samples", "n_iterations"), "conditioning": (), "cpromp": ()}
    assert methods.find("cmaes").ignores() == ("epsilon_w", "epsilon_a", "delta")
    assert methods.find("cmaes").describe_reads() == (
        "algorithm=cmaes reads gamma, n_samples, n_iterations of the top-level keys, not epsilon, epsilon_w, "
        "epsilon_a, delta")
    spec = methods.find("demo_prior", TARGET)
    assert (spec.takes, spec.reads, spec.options, spec.rollouts) == (("gamma",), ("gamma",), {"shrink": 1.0}, False)


def test_the_runner_reads_what_a_method_samples_from_policy_a():
    """policy_a is part of the protocol: None for REPS (the base class's), lambda(a) for the Adapter."""
    task = tasks.make("toy_gamma")
    reps = runner.build_optimizer(task, {"name": "reps"}, 0.0, 0.5, 0.5, 0.0)
    adapter = runner.build_optimizer(task, {"name": "adapter"}, 0.0, 0.5, 0.5, 0.0)
    cmaes_w = runner.build_optimizer(tasks.make("hole_reach", use_activation=False), {"name": "cmaes"}, 0, 0.5, 0.5, 0)
    assert reps.policy_a is None and cmaes_w.policy_a is None
    assert adapter.policy_a is adapter.policy_a and adapter.policy_a.dim == task.dim_a
    assert all(isinstance(m, Method) and m.rollouts for m in (reps, adapter, cmaes_w))


class _NoTask(Method):
    def __init__(self, policy):
        self.policy = policy


class _AnyKeys(Method):
    def __init__(self, task, **keys):
        self.policy = task.demo_policy


class _Required(Method):
    def __init__(self, task, step):
        self.policy = task.demo_policy


@pytest.mark.parametrize("cls, match", [
    (dict, r"^algorithm=x: <class 'dict'> is not a subclass of mpadapt.methods.Method$"),
    (_NoTask, r"^algorithm=x: _NoTask's first argument must be the task, got \(policy\)$"),
    (_AnyKeys, r"^algorithm=x: _AnyKeys takes \*\*keys; name its algorithm.\* keys instead$"),
    (_Required, r"^algorithm=x: algorithm.step has no default; give it one in _Required$"),
])
def test_a_class_that_breaks_the_protocol_is_named(cls, match):
    with pytest.raises(ValueError, match=match):
        method_spec("x", cls)


@pytest.mark.parametrize("name, target, match", [
    ("sgd", None, r"^algorithm='sgd' is unknown; known: adapter, reps, cmaes"),
    ("reps", TARGET, r"^algorithm.target='tests.methods.rollout_free:DemoPrior' is not allowed with algorithm=reps"),
    ("mine", "no_such_module:X", r"^algorithm.target='no_such_module:X': cannot import 'no_such_module'"),
    ("mine", "tests.methods.rollout_free:Nope", r"^algorithm.target='tests.methods.rollout_free:Nope': module "),
    ("mine", "tests.methods.rollout_free", r"^algorithm.target='tests.methods.rollout_free' is not an import path"),
])
def test_unknown_methods_and_targets_are_named(name, target, match):
    with pytest.raises(ValueError, match=match):
        methods.find(name, target)


def test_a_rollout_free_method_has_one_metrics_row_with_every_column(tmp_path):
    """solve is called once; the sample columns are NaN, the policy columns are measured, evaluate_s is 0."""
    task_cfg = {"name": "hole_reach"}
    res = execute(task_cfg, {"name": "demo_prior", "target": TARGET}, 0.0, 0.5, 0.5, 0.0, 20, 5, 3, 1,
                  eval_samples=40)
    sampled = execute(task_cfg, {"name": "reps"}, 0.0, 0.5, 0.5, 0.0, 20, 1, 3, 1, eval_samples=40)
    (row,) = res.metrics
    assert list(row) == list(sampled.metrics[0])  # the same columns, in the same order
    assert row["iteration"] == 1 and row["update"] == "ok" and row["evaluate_s"] == 0.0 and row["update_s"] > 0
    for col in ("reward_mean", "reward_max", "collision_rate", "success_rate", "kl_step_sample", "eta_w", "eta_a",
                "ess"):
        assert math.isnan(row[col]), col
    task = tasks.make("hole_reach")
    assert row["kl_target"] == pytest.approx(0.0, abs=1e-9) and row["kl_traj"] == pytest.approx(0.0, abs=1e-9)
    assert row["reward_policy_mean"] == task.evaluate(task.demo_policy.mean[None])["reward"][0]
    assert set(res.policies) == {"demo", "demo_replay", "init", "optimized", "combined"}  # no lambda(a)
    assert res.policies["optimized"] is res.policies["combined"]


def test_a_rollout_free_method_is_evaluated_by_sampling_like_every_method():
    """eval rows are evaluate_policy of the four policies on the run's generator, in order (recomputed here)."""
    res = execute({"name": "toy_gamma"}, {"name": "demo_prior", "target": TARGET, "shrink": 0.25}, 0.0, 0.5, 0.5,
                  0.0, 20, 5, 7, 2, eval_samples=300)
    task, rng = tasks.make("toy_gamma"), make_rng(7, 2)
    rng.random()  # the one number DemoPrior.solve draws
    again = [evaluate_policy(task, name, res.policies[name], 300, rng)
             for name in ("demo", "demo_replay", "optimized", "combined")]
    pd.testing.assert_frame_equal(pd.DataFrame(res.evaluation), pd.DataFrame(again), check_exact=True)
    opt = res.policies["optimized"]
    np.testing.assert_array_equal(opt.cov, 0.25 * task.demo_policy.cov)
    # KL(N(mu, c S) || N(mu, S)) = d (c - 1 - log c) / 2, eq. A.5 with equal means
    assert res.evaluation[2]["kl_target"] == pytest.approx(0.5 * 2 * (0.25 - 1 - math.log(0.25)), rel=1e-12)
    assert res.metrics[0]["kl_step"] == opt.kl(task.init_policy_w()) == opt.kl(res.policies["init"])


def test_a_rollout_free_run_does_not_hold_n_samples_or_n_iterations(tmp_path):
    cfg = normalise(tiny_cfg(tmp_path))
    ident = identity(cfg, 0)
    assert "n_samples" not in ident and "n_iterations" not in ident and ident["gamma"] == 0.0
    assert "epsilon_w" not in ident and "delta" not in ident
    assert run_id(normalise(tiny_cfg(tmp_path, n_samples=40, n_iterations=9, delta=0.5)), 0) == run_id(cfg, 0)
    assert run_id(normalise(tiny_cfg(tmp_path, gamma=0.1)), 0) != run_id(cfg, 0)  # it reads gamma
    assert run_id(normalise(tiny_cfg(tmp_path, seed=1)), 0) != run_id(cfg, 0)


def test_a_rollout_free_run_is_stored_with_its_evaluation(tmp_path):
    cfg = normalise(tiny_cfg(tmp_path))
    done = run_one(cfg, 0)
    store = Store(tmp_path)
    assert store.check_run(done["run_id"]) is None
    metrics = store.read_table("metrics", [done["run_id"]])
    ev = store.read_table("eval", [done["run_id"]])
    assert len(metrics) == 1 and list(ev["policy"]) == ["demo", "demo_replay", "optimized", "combined"]
    assert (ev["n_samples"] == 50).all() and ev["reward_mean"].notna().all()  # toy_gamma defines no success
    config = store.manifest(done["run_id"])["config"]
    assert config["algorithm"] == {"name": "demo_prior", "target": TARGET, "shrink": 1.0}
    assert "epsilon" not in config and "n_samples" not in config


def test_rollout_free_methods_refuse_ask_and_sampling_methods_refuse_solve():
    task = tasks.make("toy_gamma")
    with pytest.raises(NotImplementedError, match="DemoPrior asks for no rollouts"):
        DemoPrior(task, 0.0).ask(5, np.random.default_rng(0))
    with pytest.raises(NotImplementedError, match="REPS asks for rollouts"):
        REPS.from_task(task, 0.0, 0.5, 0.0).solve(np.random.default_rng(0))


@pytest.mark.parametrize("change, match", [
    ({"algorithm": {"name": "demo_prior", "target": TARGET, "shrink": -1}}, r"^algorithm.shrink=-1 is out of range"),
    ({"algorithm": {"name": "demo_prior", "target": TARGET, "shrnk": 1}},
     r"^algorithm.shrnk is not a key of algorithm=demo_prior; did you mean shrink\?; known: shrink \(algorithm="
     r"demo_prior reads gamma of the top-level keys, not epsilon, epsilon_w, epsilon_a, delta, n_samples, "
     r"n_iterations\)$"),
    ({"algorithm": {"name": "demo_prior"}}, r"^algorithm='demo_prior' is unknown; known: adapter, reps, cmaes"),
])
def test_normalise_names_the_bad_key_of_a_method_of_your_own(tmp_path, change, match):
    with pytest.raises(ConfigError, match=match):
        normalise(tiny_cfg(tmp_path, **change))


def test_info_keys_are_the_stores_metrics_columns():
    res = execute({"name": "toy_gamma"}, {"name": "reps"}, 0.0, 0.5, 0.5, 0.0, 10, 1, 0, 0, eval_samples=10)
    assert set(INFO_KEYS) <= set(res.metrics[0])


def test_a_sweep_counts_only_runs_made_under_their_methods_identity_rule(tmp_path, monkeypatch):
    """fig4_1_cmaes selects CMA-ES runs without epsilon and delta: a 0.1.0 run that held them is not counted
    twice beside its 0.2.0 twin (the 0.1.0 rule is reproduced by ignoring nothing; its id is 0.1.0's)."""
    from mpadapt.experiments.sweeps import load_sweep, select_sweep, sweep_configs
    from mpadapt.methods.protocol import MethodSpec

    sweep = load_sweep("fig4_1_cmaes")
    assert sweep.unread == ("epsilon_w", "epsilon_a", "delta") and not {"epsilon_w", "delta"} & set(sweep.criteria)
    fig4_5 = load_sweep("fig4_5")
    assert fig4_5.per_algorithm["reps"]["epsilon_a"] is None and fig4_5.per_algorithm["adapter"]["epsilon_a"] == 0.5
    cfg = normalise(sweep_configs("fig4_1_cmaes", results_dir=str(tmp_path), verbose=0, n_iterations=2,
                                  eval_samples=20)[0])
    sweep = dataclasses.replace(sweep, criteria={**sweep.criteria, "n_iterations": 2, "eval_samples": 20})
    new = run_one(cfg, 0)["run_id"]
    with monkeypatch.context() as m:
        m.setattr(MethodSpec, "ignores", lambda self: ())
        old = run_one(cfg, 0)["run_id"]
    store = Store(tmp_path)
    assert old != new and {"epsilon_w", "delta"} <= set(store.manifest(old)["config"])
    assert list(select_sweep(store, sweep)["run_id"]) == [new]
