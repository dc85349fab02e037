"""Select a store's runs by ``key=value`` filters on their config, as ``mpadapt ls`` takes them.

A filter is ``KEY=VALUE``: ``KEY`` is a flattened config key (``gamma``, ``seed``, ``task.n_steps``,
``algorithm.reward_estimator``, ...), ``run_id`` or ``status``, or a short form (``task`` for
``task.name``, ``algorithm`` for ``algorithm.name``); ``VALUE`` is one value or several separated by commas
(any of them), ``null`` for "not set", or a list in brackets (``task.obstacle=[0.3,0.5]``).  Every filter
must hold.  A value is read by the type its key has in the store's runs: a number matches numerically
(``gamma=0.1`` and ``gamma=1e-1`` select the same runs), a boolean is ``true``/``false``; a value of the
wrong type, an unknown key or a filter without a value is a :class:`FilterError` naming the key, the value
and what is allowed, with the nearest known key.  A custom task (``task=custom``) also answers to its
import path as ``ls`` shows it (``task=custom:my_tasks:Reach``, or ``task=my_tasks:Reach``).

:func:`select_runs` is the entry point (``mpadapt ls``, ``mpadapt plot``); it reads the store's catalog only
(:meth:`mpadapt.store.Store.catalog_rows`), so it costs a stat per file of each run, not a read.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from .text import suggest as suggest_key

__all__ = ["FilterError", "Filter", "SHORT", "match_records", "parse_filters", "records_of", "select_runs",
           "suggest_key", "summary_numbers", "task_label", "values_there"]

#: short filter keys: ``task=X`` and ``algorithm=X`` select by the group's name
SHORT = {"task": "task.name", "algorithm": "algorithm.name"}


class FilterError(ValueError):
    """A filter that cannot be applied (syntax, unknown key, a value of the wrong type); one line."""


@dataclass(frozen=True)
class Filter:
    """One parsed filter: ``text`` as typed, ``key`` the column it tests, ``values`` (any of them matches)."""

    text: str
    key: str
    values: tuple


def task_label(record: dict) -> str:
    """str: how a run's task is shown: its name, or ``custom:<import path>`` for ``task=custom``."""
    name = record.get("task.name")
    target = record.get("task.target")
    if name == "custom" and target is not None:
        return f"custom:{target}"
    return "" if name is None else str(name)


def records_of(rows) -> list[dict]:
    """One flat record per sound run of catalog ``rows``: ``run_id``, ``status``, ``wall_s`` and the config."""
    return [{"run_id": r["run_id"], "status": r.get("status"), "wall_s": r.get("wall_s"), **r.get("config", {})}
            for r in rows if r["reason"] is None]


def _kind(values):
    """The type of a key over the runs: "bool", "int", "number", "list", "text", "null" or "mixed"."""
    kinds = set()
    for v in values:
        if v is None:
            continue
        if isinstance(v, bool):
            kinds.add("bool")
        elif isinstance(v, int):
            kinds.add("int")
        elif isinstance(v, float):
            kinds.add("int" if v.is_integer() else "number")
        elif isinstance(v, (list, tuple)):
            kinds.add("list")
        else:
            kinds.add("text")
    if kinds == {"int", "number"}:
        return "number"
    return kinds.pop() if len(kinds) == 1 else ("null" if not kinds else "mixed")


_ALLOWED = {"bool": "true or false", "int": "an integer", "number": "a number", "list": "a list such as [0.3,0.5]"}


def _parse_value(flt, key, text, kind):
    """The value ``text`` as the type ``kind`` of its key (FilterError if it is not one)."""
    if text.lower() in ("null", "none", "~"):
        return None
    if kind == "bool":
        if text.lower() in ("true", "false"):
            return text.lower() == "true"
    elif kind in ("int", "number"):
        try:
            x = float(text)
        except ValueError:
            x = None
        if x is not None and math.isfinite(x) and (kind == "number" or x.is_integer()):
            return x
    elif kind == "list":
        try:
            value = json.loads(text)
        except ValueError:
            value = None
        if isinstance(value, list):
            return value
    else:
        return text
    noun = {"bool": "a boolean", "int": "an integer", "number": "a number", "list": "a list"}[kind]
    raise FilterError(f"filter {flt}: {text!r} is not {noun}; allowed for {key}: {_ALLOWED[kind]} (or null)")


def parse_filters(filters, records) -> list[Filter]:
    """Check every filter's syntax, key and value against the runs' ``records`` (from :func:`records_of`).

    Raises
    ------
    FilterError
        One line: not ``key=value``, no value, an unknown key (with the nearest known one), or a value that is
        not of its key's type in the store (``gamma=abc``).
    """
    if not filters:
        return []
    keys = set()
    for rec in records:
        keys.update(rec)

    def column(key):
        if key == "task.name":  # custom tasks as ls shows them
            return [task_label(rec) for rec in records]
        return [rec.get(key) for rec in records if key in rec]

    parsed = []
    for flt in filters:  # every filter's syntax and key first, so that a typo is reported whatever matches
        if "=" not in flt:
            raise FilterError(f"filter {flt!r} is not key=value (e.g. task=toy_gamma gamma=0.1)")
        word, text = flt.split("=", 1)
        key = SHORT.get(word, word)
        if key not in keys:
            known = sorted(keys | set(SHORT))
            raise FilterError(f"filter key {key!r} is unknown{suggest_key(word, known)}; known: {', '.join(known)}")
        values = column(key)
        kind = _kind(values)
        if text == "":
            raise FilterError(f"filter {flt} has no value; allowed: a value of {key}, or several separated by "
                              f"commas{values_there(key, values)}")
        if kind == "list" or text.startswith("["):
            parts = [text]
        else:
            parts = [p.strip() for p in text.split(",")]
        values = tuple(_parse_value(flt, key, p, kind if kind not in ("mixed", "null") else "text") for p in parts)
        parsed.append(Filter(flt, key, values))
    return parsed


def _equal(stored, wanted, key):
    if wanted is None:
        return stored is None
    if stored is None:
        return False
    if isinstance(wanted, bool) or isinstance(stored, bool):
        return stored is wanted
    if isinstance(wanted, float):
        return isinstance(stored, (int, float)) and math.isclose(float(stored), wanted, rel_tol=1e-12, abs_tol=0.0)
    if isinstance(wanted, list):
        return isinstance(stored, list) and len(stored) == len(wanted) and all(
            _equal(s, w, key) for s, w in zip(stored, wanted, strict=True))
    return str(stored) == wanted


def _matches(rec, flt):
    stored = rec.get(flt.key)
    if flt.key == "task.name":  # a custom task answers to its import path too
        label = task_label(rec)
        return any(_equal(stored, v, flt.key) or (v is not None and v in (label, rec.get("task.target")))
                   for v in flt.values)
    return any(_equal(stored, v, flt.key) for v in flt.values)


def _distinct(key, values):
    """The distinct values of a key (lists too, as text), numbers in numeric order."""
    have = {str(v) for v in values if not (v is None or isinstance(v, float) and math.isnan(v))}  # str: lists
    try:
        return sorted(have, key=float)
    except ValueError:
        return sorted(have)


def values_there(key, values):
    """`` (KEY there: a, b, ...)``: the distinct values of a config key, numbers in numeric order."""
    have = _distinct(key, values)
    if not have:
        return f" (none of them has {key})"
    return f" ({key} there: {', '.join(have[:8])}" + (f", ... ({len(have)} values))" if len(have) > 8 else ")")


def match_records(records, filters) -> tuple[list[dict], str]:
    """(the records matching every filter, a hint why none match or ``""``).

    Parameters
    ----------
    records : list of dict
        From :func:`records_of`.
    filters : list of str
        ``key=value`` as typed.

    Raises
    ------
    FilterError
        See :func:`parse_filters`.
    """
    parsed = parse_filters(filters, records)
    left = list(records)
    for i, flt in enumerate(parsed):
        kept = [rec for rec in left if _matches(rec, flt)]
        if not kept:  # say which filter emptied the selection, and what the runs left have instead
            values = [task_label(r) if flt.key == "task.name" else r.get(flt.key) for r in left]
            hint = f"{flt.text} matches none of the {len(left)} runs{' left' if i else ''}" + values_there(
                flt.key, values)
            texts = [str(v) for v in flt.values if isinstance(v, str)]
            if flt.key in ("task.name", "algorithm.name") and texts:
                hint += suggest_key(texts[0], {str(v) for v in values if v is not None}).replace(
                    "; did you mean ", f"; did you mean {flt.text.split('=')[0]}=")
            return [], hint
        left = kept
    return left, ""


def select_runs(store, filters=()):
    """The runs of ``store`` matching ``filters``, as :meth:`mpadapt.store.Store.runs_frame` lists them.

    Parameters
    ----------
    store : mpadapt.store.Store
    filters : list of str
        ``key=value`` filters (see the module docstring); none selects every sound run.

    Returns
    -------
    pandas.DataFrame
        One row per matching sound run: ``run_id``, ``status``, ``wall_s``, the flattened config, and the
        final iteration's ``iterations``, ``final_reward``, ``final_kl``, ``free_rate`` and ``success_rate``
        (the combined policy's evaluation).  Empty if none match, with ``.attrs["hint"]`` saying which filter
        left nothing and which values the runs have instead.  Damaged runs are left out and recorded in
        ``store.damaged``.

    Raises
    ------
    FilterError
        For a filter that cannot be applied (see :func:`parse_filters`).
    """
    import pandas as pd

    rows = store.catalog_rows()
    chosen, hint = match_records(records_of(rows), list(filters))
    by_id = {r["run_id"]: r for r in rows}
    frame = pd.DataFrame([dict(rec, **summary_numbers(by_id[rec["run_id"]])) for rec in chosen])
    if hint:
        frame.attrs["hint"] = hint
    return frame


def summary_numbers(row: dict) -> dict:
    """dict: the numbers ``ls`` shows of one catalog row: iterations, final reward and KL, the combined policy's
    collision-free and success rates (None where the run or its task has none)."""
    final, ev = row.get("final") or {}, row.get("eval") or {}
    return {"iterations": final.get("iteration"), "final_reward": final.get("reward_mean"),
            "final_kl": final.get("kl_target"), "free_rate": ev.get("collision_free_rate"),
            "success_rate": ev.get("success_rate")}
