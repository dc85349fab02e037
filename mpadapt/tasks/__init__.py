"""Task registry: ``tasks.make(name, **kwargs)`` builds a task by name.

Tasks register a factory under a name; configuration keys map one-to-one to
the factory's keyword arguments.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from ..gaussian import pin_dimensions
from .base import Task

__all__ = ["Task", "make", "names", "pin_dimensions", "UnknownTaskError"]

# name -> "module:factory", imported lazily so that ``names()`` is cheap
_REGISTRY = {
    "toy_gamma": "mpadapt.tasks.toy:ToyGamma",
    "toy_multimodal": "mpadapt.tasks.toy_multimodal:ToyMultimodal",
    "combination": "mpadapt.tasks.combination_task:PrimitiveCombination",
    "hole_reach": "mpadapt.tasks.hole_reach:HoleReach",
    "hole_reach_broken_joint": "mpadapt.tasks.hole_reach:HoleReachBrokenJoint",
    "toy_traj1d": "mpadapt.tasks.toy_traj1d:ToyTraj1D",
    "table_wipe": "mpadapt.tasks.table_wipe:TableWipe",
}


class UnknownTaskError(KeyError):
    """Raised by :func:`make` for a name that is not registered."""

    def __str__(self) -> str:
        return str(self.args[0])


def names() -> list[str]:
    """list of str: the registered task names, sorted."""
    return sorted(_REGISTRY)


def factory(name: str) -> Callable[..., Task]:
    """The class or function registered under ``name``."""
    if name not in _REGISTRY:
        raise UnknownTaskError(f"task {name!r} is unknown; known tasks: {', '.join(names())}")
    module, attr = _REGISTRY[name].split(":")
    return getattr(importlib.import_module(module), attr)


def make(name: str, **kwargs: Any) -> Task:
    """Build the task registered as ``name`` with keyword arguments ``kwargs``.

    Raises
    ------
    UnknownTaskError
        If ``name`` is not registered (the message lists the known names).
    """
    return factory(name)(**kwargs)
