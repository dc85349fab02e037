"""Translate the library's config checks into the CLI's one-line error; make installed tasks and methods composable.

The checks themselves live in :func:`mpadapt.experiment.normalise`; this module adds none of its own.
Tasks and methods that installed packages register (the ``mpadapt.tasks`` and ``mpadapt.methods`` entry
points) have no file in ``conf/task/`` or ``conf/algorithm/``; :func:`register_plugins` gives each a node
in Hydra's ConfigStore, so that ``task=NAME`` and ``algorithm=NAME`` compose like the built-in ones, with the
factory's keyword defaults as their ``task.*`` / ``algorithm.*`` keys.  This module is imported by every
command that composes a config (run, its sweep check and --help).
"""

from __future__ import annotations

import inspect

from mpadapt.experiment import normalise

from .errors import CliError

_PLAIN = (bool, int, float, str, type(None))


def _plain(value):
    if isinstance(value, _PLAIN):
        return True
    if isinstance(value, (list, tuple)):
        return all(_plain(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    return False


def plugin_defaults(name):
    """dict: the ``task.*`` keys of installed task ``name`` with their defaults (``???`` where required)."""
    from mpadapt import tasks

    node = {"name": name}
    try:
        params = inspect.signature(tasks.factory(name)).parameters
    except (TypeError, ValueError):
        return node
    for key, p in params.items():
        if key in ("self", "name") or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        if p.default is inspect.Parameter.empty:
            node[key] = "???"
        elif _plain(p.default):
            node[key] = list(p.default) if isinstance(p.default, tuple) else p.default
    return node


def method_defaults(name):
    """dict: the ``algorithm.*`` keys of installed method ``name`` with their defaults (plain values only)."""
    from mpadapt import methods

    node = {"name": name}
    for key, default in methods.algorithm_options(name).items():
        if _plain(default):
            node[key] = list(default) if isinstance(default, tuple) else default
    return node


def register_plugins():
    """Store a ``task/NAME`` / ``algorithm/NAME`` node in Hydra's ConfigStore for every entry-point task and
    method; return their names.

    One whose module fails to import is left out (``mpadapt run task=NAME`` then names the error).
    """
    from hydra.core.config_store import ConfigStore

    from mpadapt import methods, tasks

    done = []
    for group, found, defaults in (("task", tasks.plugins(), plugin_defaults),
                                   ("algorithm", methods.plugins(), method_defaults)):
        for name in found:
            try:
                node = defaults(name)
            except Exception:  # noqa: BLE001 -- a broken plugin must not break the other commands
                continue
            ConfigStore.instance().store(group=group, name=name, node=node)
            done.append(name)
    return done


register_plugins()


def force_params(argv):
    """``task.params.KEY=V`` as ``++task.params.KEY=V``: ``task.params`` of ``task=custom`` takes any key.

    (Hydra refuses a key its config lacks unless it is added with ``+``; ``++`` adds or overrides.)
    """
    return ["++" + a if a.startswith("task.params.") and "=" in a else a for a in argv]


def validate(cfg):
    """:func:`mpadapt.experiment.normalise`, with its ValueError as a one-line CliError (exit 2)."""
    try:
        return normalise(cfg)
    except ValueError as exc:
        raise CliError(str(exc)) from None
