"""One function per thesis figure or table; each reads the store and returns a matplotlib Figure (or a table).

Register with :func:`figure` / :func:`table`.  ``mpadapt report`` draws every
registered entry whose runs exist and names the ``mpadapt run`` command for
the others.  Functions never recompute results; they only read the store.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Entry", "MissingRuns", "CannotDraw", "figure", "table", "registry"]

_MODULES = (
    "mpadapt.experiments.fig2_1",
    "mpadapt.experiments.fig3_1",
    "mpadapt.experiments.fig3_2",
    "mpadapt.experiments.fig3_3",
    "mpadapt.experiments.fig3_4",
    "mpadapt.experiments.fig4_1",
    "mpadapt.experiments.fig4_2",
    "mpadapt.experiments.fig4_5",
    "mpadapt.experiments.fig_activations",
    "mpadapt.experiments.ablation_activations",
    "mpadapt.experiments.methods_comparison",
)


class MissingRuns(LookupError):
    """The store lacks the runs an entry needs."""


class CannotDraw(RuntimeError):
    """This install cannot draw the entry (e.g. MuJoCo is missing); the report lists it as skipped.

    Parameters
    ----------
    reason : str
        What is missing here.
    install : str
        The command that enables it (e.g. ``pip install 'mpadapt[mujoco]'``).
    """

    def __init__(self, reason, install=""):
        super().__init__(reason)
        self.reason, self.install = reason, install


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
        What the entry shows (the report prints it under the figure).
    thesis_figure : str
        The thesis figure it reproduces (``"3.3"``; empty for our own additions, then read from the name
        ``figX_Y`` / ``tableX_Y`` if it has that form).
    also : tuple of str
        Further experiment files whose runs the entry reads when they exist (e.g. table4_1's CMA-ES row from
        ``fig4_1_cmaes``): ``--run-missing`` makes them too, and their runs are inputs of the redraw cache.
    on_demand : bool
        ``mpadapt report --run-missing`` makes the entry's runs only when the entry is named with ``--only``
        (an ablation that is not part of the reproduction's budget); it is drawn whenever its runs exist.
    summary : callable or None
        A table's ``summary(table) -> [(heading, paragraph), ...]``: what the index page says of it in words,
        computed from the drawn table (e.g. which method wins where).
    """

    name: str
    kind: str
    func: Callable
    command: str
    caption: str = ""
    thesis_figure: str = ""
    also: tuple = ()
    on_demand: bool = False
    summary: Callable | None = None

    @property
    def experiments(self):
        """tuple of str: :attr:`experiment` (if any) and :attr:`also`."""
        return ((self.experiment,) if self.experiment else ()) + tuple(self.also)

    @property
    def experiment(self):
        """str: the experiment file named by ``command`` (``+experiment=NAME``), or ``""``."""
        for word in self.command.split():
            if word.startswith("+experiment="):
                return word.split("=", 1)[1]
        return ""

    @property
    def thesis(self):
        """str: the thesis figure number (``"4.1"``), from ``thesis_figure`` or the name, or ``""``."""
        if self.thesis_figure:
            return self.thesis_figure
        import re

        found = re.fullmatch(r"(?:fig|table)(\d+)_(\d+)", self.name)
        return f"{found[1]}.{found[2]}" if found else ""


_REGISTRY: dict = {}
#: module name -> SHA-256 of its file when it was imported (the code that draws, even if the file changes later)
SOURCES: dict = {}


def _remember_source(module):
    if module.__name__ not in SOURCES:
        import hashlib
        from pathlib import Path

        try:
            SOURCES[module.__name__] = hashlib.sha256(Path(module.__file__).read_bytes()).hexdigest()
        except (OSError, TypeError):
            SOURCES[module.__name__] = ""


def _register(kind, name, command, caption, thesis_figure, also, on_demand, summary=None):
    def deco(func):
        _REGISTRY[name] = Entry(name, kind, func, command, caption, str(thesis_figure or ""), tuple(also),
                                bool(on_demand), summary)
        return func
    return deco


def figure(name, command, caption="", thesis_figure="", also=(), on_demand=False):
    """Decorator: register a figure function under ``name``.

    ``thesis_figure`` (e.g. ``"4.1"``) names the thesis figure it reproduces; by default it is read from a
    name of the form ``figX_Y``.  ``also`` names further experiment files it reads, ``on_demand`` keeps its
    runs out of ``--run-missing`` unless it is named (:class:`Entry`).
    """
    return _register("figure", name, command, caption, thesis_figure, also, on_demand)


def table(name, command, caption="", thesis_figure="", also=(), on_demand=False, summary=None):
    """Decorator: register a table function under ``name`` (the other arguments as for :func:`figure`;
    ``summary`` as :class:`Entry`)."""
    return _register("table", name, command, caption, thesis_figure, also, on_demand, summary)


def registry():
    """dict of name -> Entry, importing the figure modules that exist."""
    for mod in _MODULES:
        try:
            _remember_source(importlib.import_module(mod))
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
    for entry in _REGISTRY.values():  # modules registered from elsewhere (e.g. a test)
        module = sys.modules.get(entry.func.__module__)
        if module is not None:
            _remember_source(module)
    return dict(sorted(_REGISTRY.items()))
