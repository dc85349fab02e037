"""One function per thesis figure or table; each reads the store and returns a matplotlib Figure (or a table).

Register with :func:`figure` / :func:`table`.  ``mpadapt report`` draws every
registered entry whose runs exist and names the ``mpadapt run`` command for
the others.  Functions never recompute results; they only read the store.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Entry", "MissingRuns", "figure", "table", "registry"]

_MODULES = (
    "mpadapt.experiments.fig2_1",
    "mpadapt.experiments.fig3_1",
    "mpadapt.experiments.fig3_2",
    "mpadapt.experiments.fig3_3",
    "mpadapt.experiments.fig3_4",
    "mpadapt.experiments.fig4_1",
    "mpadapt.experiments.fig4_2",
    "mpadapt.experiments.fig4_5",
)


class MissingRuns(LookupError):
    """The store lacks the runs an entry needs."""


@dataclass(frozen=True)
class Entry:
    """A registered figure or table.

    Attributes
    ----------
    name : str
        File stem, e.g. ``fig3_3``.
    kind : {"figure", "table"}
    func : callable
        ``func(store) -> matplotlib.figure.Figure`` or ``-> pandas.DataFrame``.
    command : str
        The ``mpadapt run`` command that makes its runs.
    caption : str
    """

    name: str
    kind: str
    func: Callable
    command: str
    caption: str = ""


_REGISTRY: dict = {}


def _register(kind, name, command, caption):
    def deco(func):
        _REGISTRY[name] = Entry(name, kind, func, command, caption)
        return func
    return deco


def figure(name, command, caption=""):
    """Decorator: register a figure function under ``name``."""
    return _register("figure", name, command, caption)


def table(name, command, caption=""):
    """Decorator: register a table function under ``name``."""
    return _register("table", name, command, caption)


def registry():
    """dict of name -> Entry, importing the figure modules that exist."""
    for mod in _MODULES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
    return dict(sorted(_REGISTRY.items()))
