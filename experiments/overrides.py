"""A sweep's values, expanded by Hydra's own override parser and basic sweeper (never by a split on commas).

``mpadapt run`` checks every job of a sweep before Hydra starts any (:mod:`mpadapt.cli.sweep`), and a figure
reads its sweep from its experiment file (:mod:`mpadapt.experiments.sweeps`); both expand the values here, with
the grammar and the cartesian product that Hydra's launcher then runs (``OverridesParser``,
``BasicSweeper.split_arguments``): ``gamma=0,1e-3`` is ``[0, 0.001]``, ``task.obstacle=[1,2]`` one list,
``null`` None, and quoted commas stay inside their value.
"""

from __future__ import annotations

from typing import Any

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import QuotedString

__all__ = ["expand", "values"]


def expand(overrides: list[str]) -> list[list[str]]:
    """The jobs of a command line's overrides: one list of ``key=value`` overrides per job (Hydra's order).

    Raises
    ------
    hydra.errors.HydraException, omegaconf.errors.OmegaConfBaseException
        For overrides Hydra cannot parse (or a sweep type the basic sweeper does not run).
    """
    if not overrides:
        return [[]]
    parsed = OverridesParser.create().parse_overrides(list(overrides))
    (jobs,) = BasicSweeper.split_arguments(parsed, None)
    return jobs


def values(key: str, text: Any) -> list:
    """The values that ``key=text`` sweeps over, typed by Hydra's grammar (one value: a list of one).

    ``text`` is what an experiment file's ``hydra.sweeper.params`` holds for ``key`` (a string such as
    ``"0,1e-3"``, or a number or list that YAML already read).
    """
    override = OverridesParser.create().parse_override(f"{key}={_as_text(text)}")
    if override.is_sweep_override():
        return [_plain(v) for v in override.sweep_iterator()]
    return [_plain(override.value())]


def _plain(value):
    """A parsed element as a plain value (Hydra keeps a quoted element of a sweep as a ``QuotedString``)."""
    if isinstance(value, QuotedString):
        return value.text
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _as_text(value):
    """A value YAML read, written back as Hydra's grammar reads it (``None`` as ``null``, lists with brackets)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_as_text(v) for v in value) + "]"
    return str(value)
