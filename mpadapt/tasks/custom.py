"""``task=custom``: a task of your own, loaded by import path, without forking mpadapt.

``mpadapt run task=custom task.target=my_pkg.tasks:MyTask task.params.x=1`` builds
``MyTask(x=1)`` (``task.params`` are its keyword arguments) and checks it against
:mod:`mpadapt.tasks.protocol`.  The run config keeps the target and the params,
so the run id changes with either.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping

from ..text import suggest
from .protocol import as_task

__all__ = ["custom", "parameters_of"]


def parameters_of(factory):
    """(names of its keyword arguments, whether it takes ``**kwargs``) of a class or function."""
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):  # builtins without a signature: accept anything
        return [], True
    names = [p for p, v in params.items() if v.kind in (v.POSITIONAL_OR_KEYWORD, v.KEYWORD_ONLY)]
    return names, any(v.kind is v.VAR_KEYWORD for v in params.values())


def custom(target: str | None = None, params: Mapping | None = None):
    """Build the task at import path ``target`` with keyword arguments ``params``.

    Parameters
    ----------
    target : str
        ``"package.module:Name"`` of a Task subclass, a protocol class or a function returning a task;
        or the name of a registered task (its ``task.*`` keys then go in ``params``).
    params : mapping, optional
        Keyword arguments of ``target`` (``task.params.KEY=VALUE`` on the command line).

    Raises
    ------
    ValueError
        Naming the key: no target, a target that cannot be imported, a parameter that ``target`` does
        not take (with the nearest one it does), or a task that breaks the protocol.
    """
    from . import factory, load, names

    if target is None:
        raise ValueError("task.target is missing; allowed: an import path 'package.module:Name' "
                         "(e.g. task.target=my_tasks:CircleReach) or a task name")
    params = dict(params or {})
    if ":" not in str(target):
        if str(target) not in names() or target == "custom":
            raise ValueError(f"task.target={target!r} is neither an import path 'package.module:Name' nor a "
                             f"task name; known tasks: {', '.join(n for n in names() if n != 'custom')}")
        make_it = factory(str(target))
    else:
        make_it = load(str(target))
    if not callable(make_it):
        raise ValueError(f"task.target={target!r} is a {type(make_it).__name__}, not a class or function")
    known, any_key = parameters_of(make_it)
    if not any_key:
        for key in params:
            if key not in known:
                raise ValueError(f"task.params.{key} is not a parameter of {target}{suggest(key, known)}; "
                                 f"known: {', '.join(known) or '(none)'}")
    try:
        task = make_it(**params)
    except ValueError:
        raise  # the task's own check of its parameters (it names the key)
    except Exception as exc:  # noqa: BLE001 - a user's constructor may raise anything; one line, exit 2
        raise ValueError(f"task.target={target!r}: building the task raised {type(exc).__name__}: {exc}") from None
    # registered and entry-point tasks come checked from factory(); an import path is checked here
    return task if ":" not in str(target) else as_task(task, f"task.target={target}")
