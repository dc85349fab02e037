"""Task registry: ``tasks.make(name, **kwargs)`` builds a task by name.

Tasks register a factory under a name; configuration keys map one-to-one to
the factory's keyword arguments.  Three sources, in this order:

- :data:`_REGISTRY`, the tasks of this package (one line each);
- the ``mpadapt.tasks`` entry-point group: an installed package registers its tasks
  in its ``pyproject.toml`` (``[project.entry-points."mpadapt.tasks"]``,
  ``circle_reach = "my_pkg.tasks:CircleReach"``) and they run by name, ``task=circle_reach``;
- an import path ``"module:attr"`` (what ``task=custom task.target=...`` uses).

Tasks from the last two are checked against :mod:`mpadapt.tasks.protocol`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from ..gaussian import pin_dimensions
from ..plugins import entry_point, registered
from ..plugins import import_module as import_module  # gym_task imports it from here
from ..plugins import load as load_path
from .base import Task
from .protocol import TaskProtocol, as_task

__all__ = ["Task", "TaskProtocol", "make", "names", "plugins", "load", "pin_dimensions", "UnknownTaskError",
           "ENTRY_POINT_GROUP"]

#: the entry-point group that installed packages register their tasks in
ENTRY_POINT_GROUP = "mpadapt.tasks"

# name -> "module:factory", imported lazily so that ``names()`` is cheap
_REGISTRY = {
    "toy_gamma": "mpadapt.tasks.toy:ToyGamma",
    "toy_multimodal": "mpadapt.tasks.toy_multimodal:ToyMultimodal",
    "combination": "mpadapt.tasks.combination_task:PrimitiveCombination",
    "hole_reach": "mpadapt.tasks.hole_reach:HoleReach",
    "hole_reach_broken_joint": "mpadapt.tasks.hole_reach:HoleReachBrokenJoint",
    "toy_traj1d": "mpadapt.tasks.toy_traj1d:ToyTraj1D",
    "table_wipe": "mpadapt.tasks.table_wipe:TableWipe",
    "custom": "mpadapt.tasks.custom:custom",
    "gym": "mpadapt.tasks.gym_task:GymTask",
}


class UnknownTaskError(KeyError):
    """Raised by :func:`make` for a name that is not registered."""

    def __str__(self) -> str:
        return str(self.args[0])


def plugins() -> dict[str, str]:
    """dict name -> ``"module:attr (distribution)"``: the tasks installed packages register (entry points).

    Names that :data:`_REGISTRY` already has are left out (the package's own tasks win).
    """
    return registered(ENTRY_POINT_GROUP, _REGISTRY)


def names() -> list[str]:
    """list of str: the registered task names (this package's and the entry points'), sorted."""
    return sorted({*_REGISTRY, *plugins()})


def load(target: str) -> Callable[..., Any]:
    """The object at import path ``"package.module:attr"`` of ``task.target`` (:func:`mpadapt.plugins.load`).

    Raises
    ------
    ValueError
        For a malformed path, a missing module or a missing attribute.
    """
    return load_path(target, "task.target")


def _checked(make_it, where):
    """A factory whose result is checked against the protocol (and wrapped if it is not a Task)."""

    def build(*args, **kwargs):
        return as_task(make_it(*args, **kwargs), where)

    build.__wrapped__ = make_it  # inspect.signature (the task.* keys) follows this
    build.__name__ = getattr(make_it, "__name__", where)
    build.__doc__ = getattr(make_it, "__doc__", None)
    return build


def factory(name: str) -> Callable[..., Task]:
    """The class or function registered under ``name`` (entry points: a checking wrapper around it)."""
    if name in _REGISTRY:
        module, attr = _REGISTRY[name].split(":")
        return getattr(importlib.import_module(module), attr)
    ep = entry_point(ENTRY_POINT_GROUP, name)
    if ep is not None:
        return _checked(ep.load(), f"task {name!r} ({ep.value})")
    raise UnknownTaskError(f"task {name!r} is unknown; known tasks: {', '.join(names())}")


def make(name: str, **kwargs: Any) -> Task:
    """Build the task registered as ``name`` with keyword arguments ``kwargs``.

    Raises
    ------
    UnknownTaskError
        If ``name`` is not registered (the message lists the known names).
    """
    return factory(name)(**kwargs)
