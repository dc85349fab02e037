"""User code by import path (``"module:attr"``) or by entry point: what tasks and methods share.

``task=custom task.target=my_tasks:CircleReach`` and ``algorithm.target=my_methods:CrossEntropy`` load an
object by import path (:func:`load`); installed packages register tasks and methods in the entry-point
groups ``mpadapt.tasks`` and ``mpadapt.methods`` (:func:`registered`, :func:`entry_point`).
"""

from __future__ import annotations

import importlib
import os
import sys
from importlib import metadata
from typing import Any

__all__ = ["import_module", "load", "registered", "entry_point"]


def import_module(module_name: str):
    """``importlib.import_module``, finding a module in the current folder too (as with ``python -m``).

    Raises
    ------
    ModuleNotFoundError
        If the module is found neither on ``sys.path`` nor in the current folder.
    """
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name != module_name.split(".")[0] or os.getcwd() in sys.path:
            raise
    sys.path.append(os.getcwd())
    return importlib.import_module(module_name)


def load(target: str, key: str) -> Any:
    """The object at import path ``"package.module:attr"`` (``attr`` may be dotted).

    A module in the current folder is found too (:func:`import_module`).

    Parameters
    ----------
    target : str
    key : str
        The config key that gave ``target`` (``task.target``, ``algorithm.target``), named in the errors.

    Raises
    ------
    ValueError
        For a malformed path, a missing module or a missing attribute.
    """
    if not isinstance(target, str) or target.count(":") != 1 or not all(target.split(":")):
        raise ValueError(f"{key}={target!r} is not an import path; allowed: 'package.module:Name'")
    module_name, attr = target.split(":")
    try:
        module = import_module(module_name)
    except ModuleNotFoundError as exc:
        raise ValueError(f"{key}={target!r}: cannot import {module_name!r} ({exc})") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"{key}={target!r}: module {module_name!r} has no {attr!r}")
        obj = getattr(obj, part)
    return obj


#: (group, the import path and its folders' mtimes) -> the group's entry points, read once per installation state
_ENTRY_POINTS: dict = {}


def _entry_points(group):
    """``importlib.metadata.entry_points(group=group)``, read again only when ``sys.path`` or a folder on it changed
    (installing or removing a distribution changes its site-packages folder): scanning every installed
    distribution took 14 ms, twice per run identity, which was most of a sweep's skip check."""
    stamps = []
    for entry in sys.path:
        try:
            stamps.append((entry, os.stat(entry or ".").st_mtime_ns))
        except OSError:
            stamps.append((entry, None))
    key = (group, tuple(stamps))
    if key not in _ENTRY_POINTS:
        if len(_ENTRY_POINTS) > 32:
            _ENTRY_POINTS.clear()
        _ENTRY_POINTS[key] = tuple(metadata.entry_points(group=group))
    return _ENTRY_POINTS[key]


def registered(group: str, builtin) -> dict[str, str]:
    """dict name -> ``"module:attr (distribution)"``: what installed packages register in entry-point ``group``.

    Names in ``builtin`` are left out (mpadapt's own win).
    """
    out = {}
    for ep in _entry_points(group):
        if ep.name not in builtin and ep.name not in out:
            dist = getattr(ep, "dist", None)
            out[ep.name] = f"{ep.value} ({dist.name})" if dist is not None else ep.value
    return out


def entry_point(group: str, name: str):
    """The first entry point ``name`` of ``group`` (``importlib.metadata.EntryPoint``), or None."""
    return next((ep for ep in _entry_points(group) if ep.name == name), None)
