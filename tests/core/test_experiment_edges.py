"""mpadapt.experiment's edges: each config error word for word, the range boundaries, the types normalise returns,
what identity keeps, the neutral defaults, what run_one writes into the manifest and returns.

Each test's docstring names the mutations of ``mpadapt/experiment.py`` it fails on (mutmut 3, see
``experiments/benchmarks/mutation.py --module experiment``).
"""

import json
import re
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

import mpadapt.experiment as exp
from mpadapt.experiment import KEYS, ConfigError, Key, identity, neutral_defaults, normalise, run_one
from mpadapt.methods import Method
from mpadapt.reps import GAMMA_MAX
from mpadapt.store import Store
from tests.core.test_experiment import TOY, _cfg

KNOWN_TOP = ("gamma, epsilon, epsilon_w, epsilon_a, delta, n_samples, n_iterations, eval_samples, seed, repeats, "
             "n_jobs, dask_address, results_dir, verbose, experiment, report, task, algorithm")


def test_the_allowed_texts_of_the_keys():
    """Kills mutants of ``_range_text`` (brackets, ``>`` / ``>=``, ``an integer``, the two-sided test), of
    ``_num`` (an argument dropped) and of the ranges in ``KEYS``."""
    allowed = {k: v.allowed for k, v in KEYS.items()}
    assert allowed == {
        "gamma": f"a number in [0, {GAMMA_MAX}]", "epsilon": "a number > 0", "epsilon_w": "a number > 0",
        "epsilon_a": "a number > 0", "delta": "a number in [0, 1)", "n_samples": "an integer >= 2",
        "n_iterations": "an integer >= 1", "eval_samples": "an integer >= 1", "seed": "an integer >= 0",
        "repeats": "an integer >= 1", "n_jobs": "an integer >= 1, or -1 for all cores",
        "dask_address": "an address or null", "results_dir": "a writable folder", "verbose": "an integer in [0, 2]",
        "experiment": "null (set it with +experiment=NAME)", "report": "a mapping or null"}
    assert exp._range_text(0, 1, True, True, False) == "a number in (0, 1)"
    assert exp._range_text(None, 1, False, False, True) == "an integer" and exp._range_text(None, None, 0, 0, 0) == (
        "a number")
    assert not Key("m", "a").numeric and Key("m", "a", low=0).numeric and Key("m", "a", high=1).numeric
    assert exp._num("m", low=1, allowed="custom") == Key("m", "custom", 1, None, False, False, False)
    # KEYS is built when the module is imported: a mutant of _num shows only in a call made here
    assert exp._num("m", low=0, high=1, high_open=True, integer=True) == Key("m", "an integer in [0, 1)", 0, 1, False,
                                                                             True, True)


BAD = [
    ({"gamma": True}, "gamma=true is not a number; allowed: a number in [0, 1e+100]"),
    ({"gamma": None}, "gamma=null is not a number; allowed: a number in [0, 1e+100]"),
    ({"gamma": "abc"}, "gamma='abc' is not a number; allowed: a number in [0, 1e+100]"),
    ({"gamma": [1]}, "gamma=[1] is not a number; allowed: a number in [0, 1e+100]"),
    ({"gamma": float("inf")}, "gamma=inf is not allowed; allowed: a number in [0, 1e+100]"),
    ({"gamma": "nan"}, "gamma='nan' is not allowed; allowed: a number in [0, 1e+100]"),
    ({"gamma": -1e-300}, "gamma=-1e-300 is out of range; allowed: a number in [0, 1e+100]"),
    ({"gamma": 1.0000001e100}, "gamma=1.0000001e+100 is out of range; allowed: a number in [0, 1e+100]"),
    ({"seed": 1.5}, "seed=1.5 is not allowed; allowed: an integer >= 0"),
    ({"seed": -1}, "seed=-1 is out of range; allowed: an integer >= 0"),
    ({"n_samples": True}, "n_samples=true is not a number; allowed: an integer >= 2"),
    ({"n_samples": 1}, "n_samples=1 is out of range; allowed: an integer >= 2"),
    ({"epsilon": 0}, "epsilon=0 is out of range; allowed: a number > 0"),
    ({"delta": 1}, "delta=1 is out of range; allowed: a number in [0, 1)"),
    ({"verbose": 3}, "verbose=3 is out of range; allowed: an integer in [0, 2]"),
    ({"n_jobs": 0}, "n_jobs=0 is not allowed; allowed: an integer >= 1, or -1 for all cores"),
    ({"n_jobs": -2}, "n_jobs=-2 is out of range; allowed: an integer >= 1, or -1 for all cores"),
    ({"disc_radius": 1}, f"disc_radius is not a config key; did you mean task.disc_radius?; known: {KNOWN_TOP}"),
    ({"gama": 1}, f"gama is not a config key; did you mean gamma?; known: {KNOWN_TOP}"),
    ({"zzzzzz": 1}, f"zzzzzz is not a config key; known: {KNOWN_TOP}"),
    ({"task": {"name": "nope"}}, "task='nope' is unknown; known tasks: combination, custom, gym, hole_reach, "
                                 "hole_reach_broken_joint, table_wipe, toy_gamma, toy_multimodal, toy_traj1d"),
    ({"task": None}, "task=None is unknown; known tasks: combination, custom, gym, hole_reach, "
                     "hole_reach_broken_joint, table_wipe, toy_gamma, toy_multimodal, toy_traj1d"),
    ({"task": dict(TOY, disc_radus=1)}, "task.disc_radus is not a key of task 'toy_gamma'; did you mean disc_radius?; "
                                        "known: optimum, target_mean, target_std, disc_center, disc_radius, "
                                        "disc_penalty, init_std"),
    ({"task": dict(TOY, disc_radius=-1)}, "task 'toy_gamma': task.disc_radius=-1 must be a finite number > 0.0"),
    ({"algorithm": {"name": "adapter", "expectation_term": 1}},
     "algorithm.expectation_term=1 is not allowed; allowed: true or false"),
    ({"algorithm": {"name": "adapter", "delta_a": 2}},
     "algorithm.delta_a=2 is out of range; allowed: a number in [0, 1)"),
    ({"algorithm": {"name": "adapter", "reward_estimater": "joint"}},
     "algorithm.reward_estimater is not a key of algorithm=adapter; did you mean reward_estimator?; known: delta_a, "
     "reward_estimator, expectation_term, gamma_a (algorithm=adapter reads gamma, epsilon_w, epsilon_a, delta, "
     "n_samples, n_iterations of the top-level keys)"),
    ({"algorithm": {"name": "adapter", "delta_a": None}},
     "algorithm.delta_a=null is not a number; allowed: a number in [0, 1)"),
]


@pytest.mark.parametrize("change, message", BAD, ids=[m.split(" ")[0] for _, m in BAD])
def test_normalise_names_the_key_the_value_and_what_is_allowed(tmp_path, change, message):
    """Kills the message and boundary mutants of ``_number`` (``<=`` / ``<``, ``>=`` / ``>``, ``isfinite``,
    ``x != int(x)``, the bool spelling), ``normalise`` (unknown keys, the task check, ``n_jobs == 0``),
    ``_task_key_hint``, ``_check_keys`` and ``_check_algorithm``."""
    with pytest.raises(ConfigError) as info:
        normalise(_cfg(tmp_path, **change))
    assert str(info.value) == message


@pytest.mark.parametrize("key", ["n_samples", "results_dir", "gamma", "seed"])
def test_a_missing_key_is_named(tmp_path, key):
    """``experiment``, ``report`` and ``dask_address`` may be missing; every other key may not.  Kills mutants of
    ``normalise``'s ``missing`` list and its message."""
    cfg = _cfg(tmp_path)
    del cfg[key]
    allowed = KEYS[key].allowed
    with pytest.raises(ConfigError, match=rf"^{key} is missing from the config; allowed: {re.escape(allowed)}$"):
        normalise(cfg)
    cfg = _cfg(tmp_path)
    for k in ("experiment", "report", "dask_address"):
        del cfg[k]
    assert "experiment" not in normalise(cfg)


def test_normalise_returns_canonical_types_on_a_copy(tmp_path):
    """Numbers as typed become floats or exact ints; boundaries are allowed; ``hydra`` goes; the caller's mappings
    are not changed; ``~`` is expanded.  Kills ``int(x) if spec.integer`` dropped, the exact-int branch,
    ``cfg.pop("hydra")`` and the copies of ``cfg``, ``task`` and ``algorithm``."""
    raw = _cfg(tmp_path, gamma="1", n_samples="2", seed=2**64 + 1, eval_samples=3.0, delta=0, verbose=2,
               epsilon=1e-300, n_jobs=-1, hydra={"x": 1}, results_dir="~/mut-x",
               algorithm={"name": "adapter", "delta_a": "0.5"})
    algorithm = dict(raw["algorithm"])
    cfg = normalise(raw)
    assert cfg["gamma"] == 1.0 and type(cfg["gamma"]) is float
    assert (cfg["n_samples"], cfg["seed"], cfg["eval_samples"]) == (2, 2**64 + 1, 3)
    assert [type(cfg[k]) for k in ("n_samples", "seed", "eval_samples")] == [int, int, int]
    assert cfg["algorithm"]["delta_a"] == 0.5 and raw["algorithm"] == algorithm and raw["gamma"] == "1"
    assert "hydra" not in cfg and "hydra" in raw
    assert cfg["results_dir"] == str(Path.home() / "mut-x")
    assert normalise(_cfg(tmp_path, gamma=GAMMA_MAX))["gamma"] == GAMMA_MAX
    assert type(normalise(_cfg(tmp_path, gamma=1))["gamma"]) is float  # an int for a number key: a float


def test_keyword_names_follow_kwargs_to_the_base_classes():
    """Kills mutants of ``_keyword_names`` (the ``__init__`` in ``vars`` skip, ``self``/``name`` left out, no
    duplicates, ``*args`` / ``**kwargs`` left out, the stop at a class without ``**kwargs``, a plain function)."""
    class A:
        def __init__(self, a, b=1, *args, **kwargs):
            pass

    class B(A):
        def __init__(self, c, name=None, a=0, **kwargs):
            super().__init__(a, **kwargs)

    class C(B):
        pass

    class E(B):
        def __init__(self, e):
            super().__init__(0)

    def factory(x, y=2, **kw):
        return None

    assert exp._keyword_names(C) == ["c", "a", "b"]
    assert exp._keyword_names(E) == ["e"]
    assert exp._keyword_names(factory) == ["x", "y"]


def test_check_keys_lists_none_when_nothing_is_known():
    """Kills mutants of ``_check_keys`` (``"name"`` allowed, ``or '(none)'``)."""
    exp._check_keys("x", "p.", ["name"], [])
    with pytest.raises(ConfigError, match=r"^p\.zz is not a key of x; known: \(none\)$"):
        exp._check_keys("x", "p.", ["zz"], [])


def test_same_value_compares_numbers_by_value_and_booleans_by_identity():
    """Kills mutants of ``_same_value`` (``or`` -> ``and``, ``is`` -> ``is not``, ``float(value) == ...``)."""
    same = exp._same_value
    assert same(0, 0.0) and same(0.5, 0.5) and same(True, True) and same("a", "a") and same(None, None)
    assert not same(True, 1) and not same(1, True) and not same(False, 0.0) and not same(0, "0")
    assert not same(1, 2.0) and not same("a", "b")


def test_neutral_defaults_of_unknown_or_broken_plugins_are_empty(monkeypatch):
    """Kills mutants of ``neutral_defaults`` (the guards, ``task.`` / ``algorithm.`` prefixes, the except
    branches)."""
    assert neutral_defaults("toy_gamma", "adapter") == {"algorithm.gamma_a": 0.0}
    assert neutral_defaults("hole_reach") == {"task.activation_cost": 0.0, "task.switch_cost": 0.0}
    assert neutral_defaults("nope", "nope") == {} and neutral_defaults(None, 3) == {} and neutral_defaults() == {}

    def broken(name):
        raise ImportError(name)

    monkeypatch.setattr(exp.tasks, "factory", broken)
    assert neutral_defaults("hole_reach", "reps") == {}

    def not_loadable(name):
        raise ValueError(name)

    monkeypatch.setattr(exp.methods, "find", not_loadable)
    assert neutral_defaults(None, "adapter") == {}


def test_identity_drops_operational_ignored_and_neutral_keys(monkeypatch):
    """The identity of a hand-made config: operational keys, ``hydra``, the keys the method ignores, keys at their
    neutral default and the task's operational keys go; ``repeat`` is a Python int.  Kills mutants of
    ``identity``."""
    class Task:
        identity_defaults = {"cost": 0.0}
        operational_keys = ("workers",)

    monkeypatch.setattr(exp.tasks, "factory", lambda name: Task)
    monkeypatch.setattr(exp.tasks, "names", lambda: ["t"])
    cfg = {"task": {"name": "t", "x": 1, "cost": 0, "workers": 4}, "algorithm": {"name": "reps", "gamma_a": 0.0},
           "gamma": 0.5, "epsilon": 0.1, "epsilon_w": 0.1, "epsilon_a": 0.2, "delta": 0.0, "n_samples": 10,
           "n_iterations": 2, "eval_samples": 5, "seed": 1, "repeats": 3, "n_jobs": 2, "verbose": 1,
           "results_dir": "/r", "dask_address": None, "experiment": "e", "report": None, "hydra": {}}
    ident = identity(cfg, np.int64(2))
    assert ident == {"task": {"name": "t", "x": 1}, "algorithm": {"name": "reps", "gamma_a": 0.0}, "gamma": 0.5,
                     "epsilon_w": 0.1, "delta": 0.0, "n_samples": 10, "n_iterations": 2, "eval_samples": 5,
                     "seed": 1, "repeat": 2}
    assert type(ident["repeat"]) is int
    assert identity(dict(cfg, task={"name": "t", "cost": 0.5}), 0)["task"] == {"name": "t", "cost": 0.5}
    assert cfg["task"] == {"name": "t", "x": 1, "cost": 0, "workers": 4}  # the caller's config is not changed

    adapter = dict(cfg, algorithm={"name": "adapter", "gamma_a": 0.0})  # the method's neutral default goes
    assert identity(adapter, 0)["algorithm"] == {"name": "adapter"}
    assert identity(dict(cfg, algorithm={"name": "adapter", "gamma_a": 0.1}), 0)["algorithm"]["gamma_a"] == 0.1

    class Plain:  # a task class that declares neither identity_defaults nor operational_keys
        pass

    monkeypatch.setattr(exp.tasks, "factory", lambda name: Plain)
    assert identity(cfg, 0)["task"] == {"name": "t", "x": 1, "cost": 0, "workers": 4}


def test_package_versions_name_every_package_and_none_for_a_missing_one(monkeypatch):
    """Kills mutants of ``_package_versions`` (the names, ``None`` for a missing package) and of
    ``package_versions`` (a copy)."""
    got = exp.package_versions()
    assert list(got) == ["python", *exp._VERSIONED] and got["numpy"] == metadata.version("numpy")
    got["numpy"] = "changed"
    assert exp.package_versions()["numpy"] == metadata.version("numpy")
    real = metadata.version

    def version(name):
        if name == "joblib":
            raise metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(exp.metadata, "version", version)
    fresh = dict(exp._package_versions.__wrapped__())
    assert fresh["joblib"] is None and fresh["scipy"] == real("scipy")


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """(store, cfg, run_one's result) of one three-iteration adapter run (so that ``metrics[1]`` is not the
    last); its evaluation's collision-free rates (NaN for the toy task) set to 0.1, 0.2, ... per policy, so that
    each policy's rate is told apart."""
    root = tmp_path_factory.mktemp("made")
    cfg = normalise(_cfg(root, experiment="fig3_3", repeats=3, epsilon=0.5, n_iterations=3))
    real = exp.execute

    def execute(*args, **kwargs):
        res = real(*args, **kwargs)
        for k, row in enumerate(res.evaluation):
            row["collision_free_rate"] = 0.1 * (k + 1)
        return res

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(exp, "execute", execute)
        return Store(root), cfg, run_one(cfg, 1)


def test_run_one_writes_the_manifest_and_returns_the_final_numbers(made):
    """The manifest holds the identity plus ``experiment``, ``repeats`` and ``epsilon``, the generator, the
    versions, the wall time and a UTC stamp; the result's numbers are the last iteration's and the combined
    policy's.  Kills mutants of ``run_one``'s manifest and return value."""
    store, cfg, res = made
    rid = res["run_id"]
    man = store.manifest(rid)
    assert man["config"] == json.loads(json.dumps(dict(identity(cfg, 1), experiment="fig3_3", repeats=3,
                                                       epsilon=0.5)))
    assert man["rng"] == {"bit_generator": "PCG64", "seed_sequence_entropy": 0, "spawn_key": [1]}
    assert man["versions"] == exp.package_versions() and man["wall_s"] == res["wall_s"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d[+-]\d{4}", man["finished"])
    metrics = store.read_table("metrics", [rid])
    ev = store.read_table("eval", [rid]).set_index("policy")
    assert set(res) == {"run_id", "skipped", "wall_s", "reward", "kl_target", "free"} and res["skipped"] is False
    np.testing.assert_array_equal([res["reward"], res["kl_target"]],  # NaN-safe
                                  [metrics["reward_mean"].iloc[-1], metrics["kl_target"].iloc[-1]])
    assert res["reward"] != metrics["reward_mean"].iloc[0]
    assert res["free"] == ev.loc["combined", "collision_free_rate"] and ev["collision_free_rate"].nunique() == len(ev)


def test_a_run_of_a_method_without_epsilons_has_no_epsilon(tmp_path):
    """``epsilon`` is stored only for a method that reads ``epsilon_w`` or ``epsilon_a``.  Kills ``or`` -> ``and``
    and ``in ident`` -> ``not in`` of that test."""
    cfg = normalise(_cfg(tmp_path, algorithm={"name": "cmaes"}, n_iterations=1, n_samples=4, eval_samples=2))
    res = run_one(cfg, 0)
    assert "epsilon" not in Store(tmp_path).manifest(res["run_id"])["config"]
    cfg = normalise(_cfg(tmp_path, algorithm={"name": "reps"}, n_iterations=1, n_samples=4, eval_samples=2))
    assert Store(tmp_path).manifest(run_one(cfg, 0)["run_id"])["config"]["epsilon"] == 0.5


def test_a_skipped_run_names_each_package_whose_version_changed(made):
    """Sorted, only packages the stored run names, ``old -> new``, joined by ``, ``.  Kills mutants of
    ``_skipped``."""
    store, cfg, res = made
    path = store.runs / res["run_id"] / "manifest.json"
    original = path.read_text()
    man = json.loads(original)
    man["versions"] = dict(man["versions"], scipy="0.2", numpy="0.1", gone="1")
    man["versions"].pop("pandas")
    try:
        path.write_text(json.dumps(man))
        now = exp.package_versions()
        assert run_one(cfg, 1) == {"run_id": res["run_id"], "skipped": True,
                                   "versions_changed": f"numpy 0.1 -> {now['numpy']}, scipy 0.2 -> {now['scipy']}"}
        man.pop("versions")
        path.write_text(json.dumps(man))  # a manifest from before versions were recorded
        assert run_one(cfg, 1)["versions_changed"] == ""
    finally:
        path.write_text(original)


def test_a_primitive_task_stores_its_basis(tmp_path, monkeypatch):
    """The basis that ``execute`` returns is what ``basis.parquet`` holds.  Kills ``write_run(..., None)`` and the
    basis argument dropped in ``run_one``."""
    made = []
    real = exp.execute

    def execute(*args, **kwargs):
        made.append(real(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(exp, "execute", execute)
    cfg = normalise(_cfg(tmp_path, task={"name": "toy_traj1d"}, n_iterations=1, n_samples=4, eval_samples=2))
    rid = run_one(cfg, 0)["run_id"]
    t, phi = made[0].basis
    basis = Store(tmp_path).read_table("basis", [rid])
    assert basis["t"].tolist() == list(t) and np.array_equal(np.stack(basis["phi"].to_numpy()), phi)


#: each range key's "allowed" text, written out (independent of ``_range_text``), and a value it refuses
RANGES = [("gamma", -1, f"a number in [0, {GAMMA_MAX}]"), ("epsilon", 0, "a number > 0"),
          ("epsilon_w", 0, "a number > 0"), ("epsilon_a", 0, "a number > 0"), ("delta", 1, "a number in [0, 1)"),
          ("n_samples", 1, "an integer >= 2"), ("n_iterations", 0, "an integer >= 1"),
          ("eval_samples", 0, "an integer >= 1"), ("seed", -1, "an integer >= 0"), ("repeats", 0, "an integer >= 1"),
          ("verbose", 3, "an integer in [0, 2]")]


@pytest.mark.parametrize("key, value, allowed", RANGES, ids=[k for k, _, _ in RANGES])
def test_a_range_key_built_now_gives_the_same_message(tmp_path, monkeypatch, key, value, allowed):
    """``KEYS`` is built when the module is imported, so a mutant of ``_num`` or ``_range_text`` (which mutmut
    switches on only after the import) shows only in a key built here: each range key rebuilt from its bounds
    by ``_num`` gives normalise's message word for word, and equals the imported key.  Kills ``_num``'s
    ``low_open`` passed as None (``> 0`` becomes ``>= 0``) and ``_range_text``'s ``high_open or True`` and
    ``'XX]XX'`` (gamma, verbose), ``low_open and False`` and ``'XX>XX'`` (the epsilons), ``low_open or True``
    and ``'XX>=XX'`` (n_samples and the other integers)."""
    spec = KEYS[key]
    fresh = exp._num(spec.meaning, low=spec.low, high=spec.high, low_open=spec.low_open, high_open=spec.high_open,
                     integer=spec.integer)
    monkeypatch.setitem(exp.KEYS, key, fresh)
    with pytest.raises(ConfigError, match=rf"^{key}={value} is out of range; allowed: {re.escape(allowed)}$"):
        normalise(_cfg(tmp_path, **{key: value}))
    assert fresh == spec


def test_keyword_names_read_init_not_new():
    """A class's ``task.*`` keys are its ``__init__``'s, also when it defines a ``__new__`` (which
    ``inspect.signature(cls)`` would read instead).  Kills ``klass.__init__ if isinstance(klass, type) and False``
    (the class itself passed to ``inspect.signature``)."""
    class Made:
        def __new__(cls, *args, **kwargs):
            return super().__new__(cls)

        def __init__(self, radius, name=None, width=1.0):
            self.radius, self.width = radius, width

    assert exp._keyword_names(Made) == ["radius", "width"]


def _broken_plugin(root, monkeypatch):
    """An installed distribution (its dist-info on ``sys.path``) that registers task ``broken_plugin`` from a module
    that does not exist."""
    info = root / "site" / "broken_plugin-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[mpadapt.tasks]\nbroken_plugin = no_such_module_of_mpadapt:Task\n")
    monkeypatch.syspath_prepend(str(root / "site"))


def test_an_unknown_key_next_to_a_task_that_cannot_be_imported_gets_no_hint(tmp_path, monkeypatch):
    """The "did you mean task.KEY?" hint is only a hint: a registered task whose module cannot be imported gives
    none, and the unknown key is still named in one line.  Kills ``task_keys = None`` in ``_task_key_hint``'s
    except branch (a TypeError instead)."""
    _broken_plugin(tmp_path, monkeypatch)
    assert "broken_plugin" in exp.tasks.names()
    cfg = _cfg(tmp_path, task={"name": "broken_plugin"}, zzzzzz=1)
    with pytest.raises(ConfigError, match=rf"^zzzzzz is not a config key; known: {re.escape(KNOWN_TOP)}$"):
        normalise(cfg)


def test_run_one_evaluates_with_eval_samples(tmp_path):
    """The stored evaluation samples each policy ``eval_samples`` times (not the runner's default of 500), as its
    ``n_samples`` column says.  Kills ``eval_samples=cfg["eval_samples"]`` dropped from ``run_one``'s call of
    ``execute``."""
    cfg = normalise(_cfg(tmp_path, n_iterations=1, n_samples=4, eval_samples=3))
    rid = run_one(cfg, 0)["run_id"]
    ev = Store(tmp_path).read_table("eval", [rid])
    assert ev["n_samples"].tolist() == [3, 3, 3, 3]


class EpsilonAOnly(Method):
    """A rollout-free method that reads ``epsilon_a`` and not ``epsilon_w``: pi(w) = pi_d."""

    rollouts = False

    def __init__(self, task, epsilon_a):
        self.policy, self.epsilon_a = task.demo_policy, float(epsilon_a)

    def solve(self, rng):
        return {"kl_step": 0.0, "update": "ok"}


def test_a_method_that_reads_epsilon_a_alone_stores_epsilon(tmp_path):
    """``epsilon`` (the shorthand) is stored for a method that reads either epsilon, also ``epsilon_a`` alone.
    Kills ``"epsilon_a" in ident`` -> ``"XXepsilon_aXX"`` / ``"EPSILON_A"`` in ``run_one``."""
    algorithm = {"name": "epsilon_a_only", "target": f"{__name__}:EpsilonAOnly"}
    cfg = normalise(_cfg(tmp_path, algorithm=algorithm, epsilon=0.25, epsilon_w=0.25, epsilon_a=0.25,
                         eval_samples=2))
    config = Store(tmp_path).manifest(run_one(cfg, 0)["run_id"])["config"]
    assert "epsilon_w" not in config and config["epsilon_a"] == 0.25 and config["epsilon"] == 0.25
