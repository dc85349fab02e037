"""Validate and normalise a resolved run configuration before anything is written.

Every check names the key, the value and what is allowed.  Normalisation makes
numbers canonical (``gamma=0`` and ``gamma=0.0``, ``1e-7`` and ``1e-07`` are the
same run) and splits the config into the run's *identity* (hashed into its
run_id) and operational keys (results folder, n_jobs, verbosity, ...).
"""

from __future__ import annotations

import inspect
import math
from pathlib import Path

from mpadapt import tasks
from mpadapt.runner import ALGORITHMS

from .errors import CliError

OPERATIONAL_KEYS = ("results_dir", "n_jobs", "verbose", "dask_address", "repeats", "experiment", "epsilon", "report")


def _number(cfg, key, low=None, high=None, low_open=False, high_open=False, integer=False, prefix=""):
    value = cfg[key]
    key = prefix + key
    allowed = _range_text(low, high, low_open, high_open, integer)
    if isinstance(value, bool) or value is None:
        raise CliError(f"{key}={value!r} is not a number; allowed: {allowed}")
    if integer and isinstance(value, int):
        x = value  # exact, also beyond 2**53
    else:
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise CliError(f"{key}={value!r} is not a number; allowed: {allowed}") from None
        if not math.isfinite(x) or (integer and x != int(x)):
            raise CliError(f"{key}={value!r} is not allowed; allowed: {allowed}")
    bad = (low is not None and (x <= low if low_open else x < low)) or \
          (high is not None and (x >= high if high_open else x > high))
    if bad:
        raise CliError(f"{key}={value!r} is out of range; allowed: {allowed}")
    return int(x) if integer else x


def _range_text(low, high, low_open, high_open, integer):
    kind = "an integer" if integer else "a number"
    if low is not None and high is not None:
        return f"{kind} in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    if low is not None:
        return f"{kind} {'>' if low_open else '>='} {low}"
    return kind


def validate(cfg):
    """Check a resolved config (plain dict) and return its normalised copy.

    Raises
    ------
    CliError
        One line naming the key, the value and the allowed values.
    """
    cfg = dict(cfg)
    task = dict(cfg.get("task") or {})
    name = task.get("name")
    if name not in tasks.names():
        raise CliError(f"task={name!r} is unknown; known tasks: {', '.join(tasks.names())}")
    algorithm = dict(cfg.get("algorithm") or {})
    if algorithm.get("name") not in ALGORITHMS:
        raise CliError(f"algorithm={algorithm.get('name')!r} is unknown; known: {', '.join(ALGORITHMS)}")
    cfg["gamma"] = _number(cfg, "gamma", low=0)
    for key in ("epsilon", "epsilon_w", "epsilon_a"):
        cfg[key] = _number(cfg, key, low=0, low_open=True)
    cfg["delta"] = _number(cfg, "delta", low=0, high=1, high_open=True)
    cfg["n_samples"] = _number(cfg, "n_samples", low=2, integer=True)
    cfg["n_iterations"] = _number(cfg, "n_iterations", low=1, integer=True)
    cfg["eval_samples"] = _number(cfg, "eval_samples", low=1, integer=True)
    cfg["repeats"] = _number(cfg, "repeats", low=1, integer=True)
    cfg["seed"] = _number(cfg, "seed", low=0, integer=True)
    cfg["n_jobs"] = _number(cfg, "n_jobs", low=-1, integer=True)
    if cfg["n_jobs"] == 0:
        raise CliError("n_jobs=0 is not allowed; allowed: an integer >= 1, or -1 for all cores")
    cfg["verbose"] = _number(cfg, "verbose", low=0, high=2, integer=True)
    algorithm = _check_algorithm(algorithm)
    _check_keys(f"task {name!r}", "task.", task, tasks.factory(name))
    try:
        made = tasks.make(name, **{k: v for k, v in task.items() if k != "name"})
    except (TypeError, ValueError) as exc:
        raise CliError(f"task {name!r}: {exc}") from None
    if algorithm["name"] == "adapter" and made.activation is None:
        raise CliError(f"algorithm=adapter needs activations and task={name!r} has none here; "
                       "use algorithm=reps or turn the task's activations on")
    cfg["task"], cfg["algorithm"] = task, algorithm
    cfg["results_dir"] = str(Path(str(cfg["results_dir"])).expanduser().resolve())  # workers may run elsewhere
    return cfg


def _check_keys(what, prefix, given, factory):
    """Every key but ``name`` must be a keyword argument of ``factory``."""
    known = _keyword_names(factory)
    for key in given:
        if key != "name" and key not in known:
            raise CliError(f"{prefix}{key} is not a key of {what}; known: {', '.join(known) or '(none)'}")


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


#: Adapter arguments set as algorithm.* (in conf/algorithm/adapter.yaml's order); the others come from the
#: task or from top-level keys.  tests/cli/test_identity.py checks this against Adapter's signature.
ADAPTER_OPTIONS = ("reward_estimator", "expectation_term", "delta_a")


def _check_algorithm(algorithm):
    """Validate the optimiser options against the optimiser (the keys beyond the top-level ones)."""
    from mpadapt.adapter import REWARD_ESTIMATORS

    algorithm = dict(algorithm)
    if algorithm["name"] == "reps":
        extra = [k for k in algorithm if k != "name"]
        if extra:
            raise CliError(f"algorithm.{extra[0]} is not a key of algorithm=reps; it has none besides "
                           "the top-level gamma, epsilon, delta")
        return algorithm
    allowed = ADAPTER_OPTIONS
    for key in algorithm:
        if key != "name" and key not in allowed:
            raise CliError(f"algorithm.{key} is not a key of algorithm=adapter; known: {', '.join(allowed)}")
    if "reward_estimator" in algorithm and algorithm["reward_estimator"] not in REWARD_ESTIMATORS:
        raise CliError(f"algorithm.reward_estimator={algorithm['reward_estimator']!r} is unknown; "
                       f"known: {', '.join(REWARD_ESTIMATORS)}")
    if "expectation_term" in algorithm and not isinstance(algorithm["expectation_term"], bool):
        raise CliError(f"algorithm.expectation_term={algorithm['expectation_term']!r} is not allowed; "
                       "allowed: true or false")
    if "delta_a" in algorithm:
        algorithm["delta_a"] = _number(algorithm, "delta_a", low=0, high=1, high_open=True, prefix="algorithm.")
    return algorithm


def identity(cfg, repeat):
    """The part of a normalised config that defines a run (hashed into its run_id).

    Keys that do not act are left out (``epsilon_a`` of a single-policy REPS
    run); :func:`mpadapt.store.run_id_of` makes numbers canonical when hashing.
    """
    ident = {k: v for k, v in cfg.items() if k not in OPERATIONAL_KEYS and k != "hydra"}
    if cfg["algorithm"]["name"] == "reps":
        ident.pop("epsilon_a", None)
    ident["repeat"] = int(repeat)
    return ident
