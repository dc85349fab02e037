"""One resolved experiment config -> checked config, run identity, versions, repeats, runner, store.

This is the orchestration layer between the configs (plain mappings, e.g. from
Hydra) and :mod:`mpadapt.runner` / :mod:`mpadapt.store`.  It imports neither
Hydra nor anything that writes to the terminal: progress is reported through a
callback.

- :func:`normalise` checks a config and returns its canonical copy; a bad value
  raises :class:`ConfigError` (a ``ValueError``) naming the key, the value and
  what is allowed.
- :func:`identity` is the part of a config hashed into its run_id (everything
  but :data:`OPERATIONAL_KEYS`).
- :func:`run_one` makes one repeat of a config and writes it into the store,
  holding the store's per-run lock, and skips runs that are complete and sound
  (or, with ``wait=False``, in flight in another process); a damaged run is
  moved to ``runs/.corrupt/`` and made again.
"""

from __future__ import annotations

import functools
import inspect
import math
import platform
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from . import methods, tasks
from .methods import algorithm_options
from .reps import GAMMA_MAX
from .runner import build_optimizer, execute
from .store import Store, run_id_of
from .text import suggest

__all__ = ["ConfigError", "KEYS", "OPERATIONAL_KEYS", "Key", "algorithm_options", "identity", "neutral_defaults",
           "normalise",
           "package_versions", "run_id", "run_one", "suggest"]

#: keys that do not change results: left out of a run's identity (its run_id)
OPERATIONAL_KEYS = ("results_dir", "n_jobs", "verbose", "dask_address", "repeats", "experiment", "epsilon", "report")

_VERSIONED = ("mpadapt", "numpy", "scipy", "pandas", "pyarrow", "hydra-core", "omegaconf", "joblib", "matplotlib")

class ConfigError(ValueError):
    """A bad config value; the message names the key, the value and what is allowed."""


@dataclass(frozen=True)
class Key:
    """A top-level config key: what it means and what it allows (used by :func:`normalise` and ``--help``)."""

    meaning: str
    allowed: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    @property
    def numeric(self):
        return self.low is not None or self.high is not None


def _num(meaning, low=None, high=None, low_open=False, high_open=False, integer=False, allowed=None):
    return Key(meaning, allowed or _range_text(low, high, low_open, high_open, integer), low, high, low_open,
               high_open, integer)


def _range_text(low, high, low_open, high_open, integer):
    kind = "an integer" if integer else "a number"
    if low is not None and high is not None:
        return f"{kind} in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    if low is not None:
        return f"{kind} {'>' if low_open else '>='} {low}"
    return kind


#: the top-level keys of a run config (besides the groups ``task`` and ``algorithm``), in conf/config.yaml's order
KEYS = {
    "gamma": _num("weight of KL(pi || pi_d) in the objective (eq. 2.3); 0 = REPS without the penalty", low=0,
                  high=GAMMA_MAX),
    "epsilon": _num("KL step bound of both sub-policies (sets epsilon_w and epsilon_a)", low=0, low_open=True),
    "epsilon_w": _num("KL step bound of pi(w) alone", low=0, low_open=True),
    "epsilon_a": _num("KL step bound of lambda(a) alone (not used by algorithm=reps)", low=0, low_open=True),
    "delta": _num("covariance limiter: Sigma = delta Sigma_old + (1 - delta) Sigma_fit (chapter 4.1)", low=0, high=1,
                  high_open=True),
    "n_samples": _num("samples per iteration", low=2, integer=True),
    "n_iterations": _num("iterations of the optimiser", low=1, integer=True),
    "eval_samples": _num("samples per policy in the post-hoc evaluation (eval.parquet)", low=1, integer=True),
    "seed": _num("base seed; repeat i uses SeedSequence(seed).spawn(...)[i]", low=0, integer=True),
    "repeats": _num("independent repeats of this configuration, each its own run", low=1, integer=True),
    "n_jobs": _num("processes for the repeats (joblib); ignored inside a multirun job", low=-1, integer=True,
                   allowed="an integer >= 1, or -1 for all cores"),
    "dask_address": Key("a Dask scheduler address (tcp://host:port): run the repeats on that cluster",
                        "an address or null"),
    "results_dir": Key("the result store (default $MPADAPT_RESULTS or ./results)", "a writable folder"),
    "verbose": _num("0 quiet, 1 progress every few seconds, 2 every iteration", low=0, high=2, integer=True),
    "experiment": Key("set by +experiment=NAME (informational, not part of the run identity)",
                      "null (set it with +experiment=NAME)"),
    "report": Key("settings only the report reads, set by some experiment files (not part of the run identity)",
                  "a mapping or null"),
}


def _number(cfg, key, spec, prefix=""):
    value = cfg[key]
    name = prefix + key
    if isinstance(value, bool) or value is None:
        shown = "null" if value is None else str(value).lower()  # as it was typed (YAML / Hydra spelling)
        raise ConfigError(f"{name}={shown} is not a number; allowed: {spec.allowed}")
    if spec.integer and isinstance(value, int):
        x = value  # exact, also beyond 2**53
    else:
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{name}={value!r} is not a number; allowed: {spec.allowed}") from None
        if not math.isfinite(x) or (spec.integer and x != int(x)):
            raise ConfigError(f"{name}={value!r} is not allowed; allowed: {spec.allowed}")
    low, high = spec.low, spec.high
    bad = (low is not None and (x <= low if spec.low_open else x < low)) or \
          (high is not None and (x >= high if spec.high_open else x > high))
    if bad:
        raise ConfigError(f"{name}={value!r} is out of range; allowed: {spec.allowed}")
    return int(x) if spec.integer else x


def _keyword_names(factory):
    """Keyword arguments of a class, following ``**kwargs`` that are passed on to base classes."""
    known = []
    for klass in getattr(factory, "__mro__", (factory,)):
        init = klass.__init__ if isinstance(klass, type) else klass
        if isinstance(klass, type) and "__init__" not in vars(klass):
            continue
        params = inspect.signature(init).parameters
        known += [p for p, v in params.items() if p not in ("self", "name") and p not in known
                  and v.kind not in (inspect.Parameter.VAR_KEYWORD, inspect.Parameter.VAR_POSITIONAL)]
        if not any(v.kind is inspect.Parameter.VAR_KEYWORD for v in params.values()):
            break
    return known


def _check_keys(what, prefix, given, known):
    for key in given:
        if key != "name" and key not in known:
            raise ConfigError(f"{prefix}{key} is not a key of {what}{suggest(key, known)}; "
                              f"known: {', '.join(known) or '(none)'}")


def _method(algorithm):
    """The :class:`~mpadapt.methods.MethodSpec` that an ``algorithm`` mapping names, or a ConfigError."""
    try:
        return methods.spec_of(algorithm)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _check_algorithm(algorithm):
    """The ``algorithm.*`` keys against the method's (:func:`mpadapt.methods.algorithm_options`); booleans must be
    booleans."""
    algorithm = dict(algorithm)
    spec = _method(algorithm)
    try:
        methods.check_options(spec, algorithm, hint=suggest)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    for key, default in spec.options.items():
        if key in algorithm and isinstance(default, bool) and not isinstance(algorithm[key], bool):
            raise ConfigError(f"algorithm.{key}={algorithm[key]!r} is not allowed; allowed: true or false")
        if key.startswith("delta") and key in algorithm:
            algorithm[key] = _number(algorithm, key, KEYS["delta"], prefix="algorithm.")
    return algorithm


def _task_key_hint(cfg, key):
    """``"; did you mean task.KEY?"`` when ``KEY`` is a key of the config's task (``task=gym env_id=...``)."""
    name = (cfg.get("task") or {}).get("name")
    try:
        task_keys = _keyword_names(tasks.factory(name)) if name in tasks.names() else []
    except Exception:  # noqa: BLE001 -- only a hint
        task_keys = []
    return f"; did you mean task.{key}?" if key in task_keys else ""


def normalise(cfg):
    """Check a resolved config (plain dict) and return its normalised copy.

    Numbers are made canonical (``gamma=0`` and ``gamma=0.0`` are the same run),
    ``results_dir`` is made absolute, and the task and the optimiser are built
    once, so every value they reject is rejected here, before anything runs.

    Raises
    ------
    ConfigError
        One line naming the key, the value and what is allowed (with the
        nearest known key for an unknown one).
    """
    cfg = dict(cfg)
    cfg.pop("hydra", None)
    known = [*KEYS, "task", "algorithm"]
    for key in cfg:
        if key not in known:
            raise ConfigError(f"{key} is not a config key{suggest(key, known) or _task_key_hint(cfg, key)}; "
                              f"known: {', '.join(known)}")
    task = dict(cfg.get("task") or {})
    name = task.get("name")
    if name not in tasks.names():
        raise ConfigError(f"task={name!r} is unknown; known tasks: {', '.join(tasks.names())}")
    algorithm = dict(cfg.get("algorithm") or {})
    _method(algorithm)  # an unknown method is named before any other key
    missing = [k for k in (*KEYS, "results_dir") if k not in cfg and k not in ("experiment", "report",
                                                                                  "dask_address")]
    if missing:
        raise ConfigError(f"{missing[0]} is missing from the config; allowed: {KEYS[missing[0]].allowed}")
    for key, spec in KEYS.items():
        if spec.numeric:
            cfg[key] = _number(cfg, key, spec)
    if cfg["n_jobs"] == 0:
        raise ConfigError(f"n_jobs=0 is not allowed; allowed: {KEYS['n_jobs'].allowed}")
    algorithm = _check_algorithm(algorithm)
    _check_keys(f"task {name!r}", "task.", task, _keyword_names(tasks.factory(name)))
    try:
        made = tasks.make(name, **{k: v for k, v in task.items() if k != "name"})
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"task {name!r}: {exc}") from None
    try:  # the optimiser's own checks (activations needed, estimator names, ranges)
        build_optimizer(made, algorithm, cfg["gamma"], cfg["epsilon_w"], cfg["epsilon_a"], cfg["delta"])
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from None
    cfg["task"], cfg["algorithm"] = task, algorithm
    cfg["results_dir"] = str(Path(str(cfg["results_dir"])).expanduser().resolve())  # workers may run elsewhere
    return cfg


def _same_value(value, default):
    """Whether a config value equals a neutral default (numbers by value: 0 and 0.0 are the same)."""
    if isinstance(value, bool) or isinstance(default, bool):
        return value is default
    if isinstance(value, (int, float)) and isinstance(default, (int, float)):
        return float(value) == float(default)
    return value == default


def neutral_defaults(task_name=None, algorithm_name=None):
    """dict: flattened keys (``task.activation_cost``, ``algorithm.gamma_a``) -> the value that reproduces the
    behaviour from before the key existed.

    A task class or an optimiser declares them in ``identity_defaults``: keys added after runs were stored.
    While such a key holds that value it is left out of the run's identity (:func:`identity`), so the run ids
    of every existing configuration stay, and a stored run without the key counts as having that value
    (``experiments.selection``).
    """
    out = {}
    if task_name is not None and task_name in tasks.names():
        try:
            factory = tasks.factory(task_name)
        except Exception:  # noqa: BLE001 -- a plugin that cannot be imported declares nothing
            factory = None
        out.update({f"task.{k}": v for k, v in (getattr(factory, "identity_defaults", None) or {}).items()})
    if isinstance(algorithm_name, str) and algorithm_name in methods.names():
        try:
            cls = methods.find(algorithm_name).cls
        except ValueError:  # a method that cannot be loaded declares nothing
            cls = None
        out.update({f"algorithm.{k}": v for k, v in (getattr(cls, "identity_defaults", None) or {}).items()})
    return out


def identity(cfg, repeat):
    """The part of a normalised config that defines a run (hashed into its run_id).

    The run keys the method does not read are left out (:meth:`mpadapt.methods.MethodSpec.ignores`:
    ``epsilon_a`` of a single-policy REPS run; ``epsilon_w``, ``epsilon_a`` and ``delta`` of CMA-ES;
    ``n_samples`` and ``n_iterations`` of a rollout-free method); :func:`mpadapt.store.run_id_of` makes
    numbers canonical when hashing.  Keys at their neutral default (:func:`neutral_defaults`) are left out
    too, so a key added after runs were stored keeps their ids.
    """
    ident = {k: v for k, v in cfg.items() if k not in OPERATIONAL_KEYS and k != "hydra"}
    groups = {"task": (ident.get("task") or {}).get("name"), "algorithm": (ident.get("algorithm") or {}).get("name")}
    neutral = neutral_defaults(groups["task"], groups["algorithm"])
    for group in ("task", "algorithm"):
        if isinstance(ident.get(group), dict):
            ident[group] = {k: v for k, v in ident[group].items()
                            if not (f"{group}.{k}" in neutral and _same_value(v, neutral[f"{group}.{k}"]))}
    if isinstance(ident.get("task"), dict):  # the task's own keys that do not change results (Task docstring)
        drop = getattr(tasks.factory(ident["task"]["name"]), "operational_keys", ())
        ident["task"] = {k: v for k, v in ident["task"].items() if k not in drop}
    for key in methods.spec_of(cfg["algorithm"]).ignores():
        ident.pop(key, None)
    ident["repeat"] = int(repeat)
    return ident


def run_id(cfg, repeat):
    """str: the run_id of repeat ``repeat`` of normalised config ``cfg``."""
    return run_id_of(identity(cfg, repeat))


def package_versions():
    """dict: versions of the packages that determine results, plus Python's (read once per process)."""
    return dict(_package_versions())


@functools.cache
def _package_versions():
    out = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return tuple(out.items())


def _skipped(store, rid):
    old = store.manifest(rid).get("versions", {})
    now = package_versions()
    changed = sorted(k for k in now if k in old and old[k] != now[k])
    note = ", ".join(f"{k} {old[k]} -> {now[k]}" for k in changed)
    return {"run_id": rid, "skipped": True, "versions_changed": note}


def run_one(cfg, repeat, progress=None, wait=False, verbose=None):
    """Execute repeat ``repeat`` of normalised config ``cfg`` and store it; return a summary dict.

    Parameters
    ----------
    cfg : dict
        A config returned by :func:`normalise`.
    repeat : int
    progress : callable, optional
        ``progress(run_id, iteration, n_iterations, record)`` after every iteration.
    wait : bool
        When another process holds the run's lock: wait for it (and skip the run
        if that process completed it), instead of returning at once.
    verbose : ignored
        Accepted for callers of the former ``cli.run.run_one``; the library prints nothing.

    Returns
    -------
    dict
        ``run_id`` and ``skipped``; a skipped run has ``versions_changed`` (the
        packages whose versions differ from the stored run's, or ``""``) and
        ``by_other`` when another process completed it while this one waited;
        a run in flight elsewhere (``wait=False``) has ``in_flight=True``; a
        made run has ``wall_s``, ``reward``, ``kl_target``, ``free``, and, if it
        replaced a damaged run (which is moved to ``runs/.corrupt/``, see
        :meth:`mpadapt.store.Store.check_run`), ``damaged`` (the reason) and
        ``quarantined`` (where the damaged run now is).

    Raises
    ------
    mpadapt.store.StoreError
        If the run cannot be written (e.g. no space left on device); nothing
        of it is then visible in the store.
    """
    store = Store(cfg["results_dir"])
    ident = identity(cfg, repeat)
    rid = run_id_of(ident)
    if (store.runs / rid).is_dir() and store.check_run(rid) is None:
        return _skipped(store, rid)
    lock = store.lock_run(rid, wait=wait)
    if lock is None:
        return {"run_id": rid, "skipped": False, "in_flight": True}
    repaired = {}
    with lock:
        if (store.runs / rid).is_dir():
            reason = store.check_run(rid)
            if reason is None:  # completed by the process we waited for
                return dict(_skipped(store, rid), by_other=True)
            # a damaged run counts as missing: moved aside (nothing deleted) and made again
            repaired = {"damaged": reason, "quarantined": str(store.quarantine(rid))}
        res = execute(cfg["task"], cfg["algorithm"], cfg["gamma"], cfg["epsilon_w"], cfg["epsilon_a"], cfg["delta"],
                      cfg["n_samples"], cfg["n_iterations"], cfg["seed"], repeat, eval_samples=cfg["eval_samples"],
                      progress=progress, run_id=rid)
        config = dict(ident, experiment=cfg.get("experiment"), repeats=cfg["repeats"])
        if "epsilon_w" in ident or "epsilon_a" in ident:  # the shorthand, for a method that reads an epsilon
            config["epsilon"] = cfg["epsilon"]
        rng = {"bit_generator": "PCG64", "seed_sequence_entropy": cfg["seed"], "spawn_key": [repeat]}
        manifest = {"config": config, "rng": rng, "versions": package_versions(), "wall_s": res.wall_s,
                    "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        store.write_run(rid, manifest, res.metrics, res.policies, res.evaluation, res.basis)
    last = res.metrics[-1]
    ev = {row["policy"]: row for row in res.evaluation}
    return {"run_id": rid, "skipped": False, "wall_s": res.wall_s, "reward": last["reward_mean"],
            "kl_target": last["kl_target"], "free": ev["combined"]["collision_free_rate"], **repaired}
