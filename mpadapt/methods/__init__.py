"""Method registry: ``algorithm=NAME`` -> a :class:`~mpadapt.methods.protocol.Method` (the protocol is there).

A method is one module (its class) plus one ``conf/algorithm/NAME.yaml`` (its ``name`` and its
``algorithm.*`` keys with their defaults, for Hydra and ``--help``).  Three sources, in this order:

- :data:`_REGISTRY`, the methods of this package (one line each);
- the ``mpadapt.methods`` entry-point group: an installed package registers its methods in its
  ``pyproject.toml`` (``[project.entry-points."mpadapt.methods"]``, ``cross_entropy =
  "my_pkg.methods:CrossEntropy"``) and they run by name, ``algorithm=cross_entropy``, with no yaml
  (the CLI makes their config node from the class's defaults);
- an import path in the method's yaml, ``target: my_methods:CrossEntropy`` (``algorithm.target``),
  for a module of your own that is not a package; the target is then part of the run identity,
  as ``task.target`` is for ``task=custom``.

The names of a method's ``algorithm.*`` keys, their defaults and the top-level keys it reads
are read from its class in one place, :func:`mpadapt.methods.protocol.method_spec`.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

from ..plugins import entry_point, load, registered
from .protocol import INFO_KEYS, ROLLOUT_KEYS, RUN_KEYS, Method, MethodSpec, method_spec

__all__ = ["Method", "MethodSpec", "INFO_KEYS", "RUN_KEYS", "ROLLOUT_KEYS", "ENTRY_POINT_GROUP", "BUILTIN", "names",
           "plugins", "find", "spec_of", "algorithm_options", "check_options", "build"]

#: the entry-point group that installed packages register their methods in
ENTRY_POINT_GROUP = "mpadapt.methods"

# name -> "module:class", imported on first use
_REGISTRY = {
    "adapter": "mpadapt.adapter:Adapter",
    "reps": "mpadapt.reps:REPS",
    "cmaes": "mpadapt.cmaes:CMAES",
    "conditioning": "mpadapt.conditioning:Conditioning",
    "cpromp": "mpadapt.cpromp:ConstrainedProMP",
}

#: the names of this package's methods
BUILTIN = tuple(_REGISTRY)

#: keys of an ``algorithm`` mapping that select the method rather than configure it
SELECTORS = ("name", "target")


def plugins() -> dict[str, str]:
    """dict name -> ``"module:attr (distribution)"``: the methods installed packages register (entry points).

    Names that :data:`_REGISTRY` already has are left out (the package's own methods win).
    """
    return registered(ENTRY_POINT_GROUP, _REGISTRY)


def names() -> list[str]:
    """list of str: this package's method names (in registry order), then the entry points' (sorted)."""
    return [*_REGISTRY, *sorted(plugins())]


def find(name: str, target: str | None = None) -> MethodSpec:
    """The :class:`MethodSpec` of method ``name`` (``target``: its import path, for a method of your own).

    Raises
    ------
    ValueError
        For an unknown ``name`` without ``target`` (the message lists the known names), a ``target`` given
        for one of this package's methods, a ``target`` that cannot be imported, or a class that breaks
        the protocol.
    """
    if name in _REGISTRY:
        if target is not None:
            raise ValueError(f"algorithm.target={target!r} is not allowed with algorithm={name}, a method of "
                             "mpadapt; allowed: null (or give your own method a name of its own)")
        module, attr = _REGISTRY[name].split(":")
        return method_spec(name, getattr(importlib.import_module(module), attr))
    if target is not None:
        return method_spec(name, load(target, "algorithm.target"), f"algorithm.target={target}")
    ep = entry_point(ENTRY_POINT_GROUP, name) if isinstance(name, str) else None
    if ep is not None:
        return method_spec(name, ep.load(), f"algorithm={name} ({ep.value})")
    raise ValueError(f"algorithm={name!r} is unknown; known: {', '.join(names())}")


def spec_of(algorithm: Mapping[str, Any]) -> MethodSpec:
    """:func:`find` for an ``algorithm`` mapping (``name``, optionally ``target``, and its keys)."""
    return find(algorithm.get("name"), algorithm.get("target"))


def algorithm_options(name: str, target: str | None = None) -> dict[str, Any]:
    """dict: the ``algorithm.*`` keys of method ``name`` and their defaults, read from its class.

    Parameters
    ----------
    name : str
        A registered method (``adapter``, ``reps``, ``cmaes``, an entry point), or any name with ``target``.
    target : str, optional
        ``"module:Class"`` of a method of your own.

    Returns
    -------
    dict of str -> default
        In the order of the method's signature (empty for REPS).

    Raises
    ------
    ValueError
        For an unknown ``name`` (:func:`find`).
    """
    return dict(find(name, target).options)


def check_options(spec: MethodSpec, algorithm: Mapping[str, Any], hint=lambda key, known: "") -> None:
    """ValueError naming the first key of ``algorithm`` that is not an ``algorithm.*`` key of ``spec``.

    ``hint(key, known)`` may add a suggestion (``"; did you mean X?"``); the message ends with the
    top-level keys the method reads.
    """
    known = list(spec.options)
    for key in algorithm:
        if key not in SELECTORS and key not in known:
            raise ValueError(f"algorithm.{key} is not a key of algorithm={spec.name}{hint(key, known)}; "
                             f"known: {', '.join(known) if known else '(none)'} ({spec.describe_reads()})")


def build(task, algorithm: Mapping[str, Any], **run_keys: Any) -> Method:
    """Build the method that ``algorithm`` names for ``task``.

    Parameters
    ----------
    task : Task
    algorithm : mapping
        ``name`` (and ``target``) plus the method's ``algorithm.*`` keys.
    **run_keys
        The top-level keys of :data:`RUN_KEYS` (the method takes those it reads).

    Returns
    -------
    Method

    Raises
    ------
    ValueError
        Naming the key, the value and what is allowed: an unknown method or ``algorithm.*`` key, and (from
        the method) values it refuses.
    """
    spec = spec_of(algorithm)
    check_options(spec, algorithm)
    missing = [k for k in spec.takes if k not in run_keys]
    if missing:
        raise TypeError(f"build: algorithm={spec.name} reads {', '.join(missing)}, which were not given")
    options = {k: v for k, v in algorithm.items() if k not in SELECTORS}
    return spec.cls.from_task(task, **{k: run_keys[k] for k in spec.takes}, **options)
