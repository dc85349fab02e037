"""Select the runs of a figure from the store by config values (not by how the runs were launched).

A figure takes every complete run whose config matches its sweep's keys
(any seed and repeat) and whose task keys equal the defaults in
``conf/task/<task>.yaml``, so a run made by hand with the same settings counts
and a run with any other setting does not.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from mpadapt import tasks
from mpadapt.configs import conf_dir, file_stamp
from mpadapt.experiment import _same_value, neutral_defaults

from . import MissingRuns


def _equal(column, value):
    """Boolean mask: entries of ``column`` equal to ``value`` (floats with isclose, lists elementwise).

    A numeric column is compared at once; otherwise each distinct entry is compared once (a store of 10,000
    runs holds few distinct values per key: this made the report's selection 5x faster)."""
    if value is None:
        return column.isna()
    if isinstance(value, (int, float)) and not isinstance(value, bool) and column.dtype.kind in "iuf":
        return column.notna() & np.isclose(column.to_numpy(float), float(value), rtol=1e-12, atol=0.0)
    if not isinstance(value, (list, tuple, int, float)) or isinstance(value, bool):
        return column == value
    seen = {}
    return column.map(lambda v: seen[k] if (k := _key(v)) in seen else seen.setdefault(k, _same(v, value)))


def _key(v):
    """A hashable stand-in for a config entry (lists and arrays as tuples; the type kept: 1 is not True)."""
    if isinstance(v, (list, tuple, np.ndarray)):
        return ("seq", tuple(_key(x) for x in v))
    try:
        hash(v)
    except TypeError:
        return ("repr", repr(v))
    return (type(v).__name__, v)


def _same(v, value):
    """One entry against ``value``, as :func:`_equal` compares (the element-wise definition)."""
    if isinstance(value, (list, tuple)):
        return (isinstance(v, (list, tuple, np.ndarray)) and len(v) == len(value)
                and bool(np.allclose(np.asarray(v, float), np.asarray(value, float))))
    return (isinstance(v, (int, float)) and not isinstance(v, bool)
            and bool(np.isclose(float(v), float(value), rtol=1e-12, atol=0.0)))


def matches(runs, col, value, neutral):
    """Boolean mask of the runs whose ``col`` equals ``value``; a run without the key (stored before it existed,
    or left out of its identity at its neutral default, :func:`mpadapt.experiment.neutral_defaults`) counts as
    having its neutral value."""
    absent = runs[col].isna() if col in runs.columns else pd.Series(True, index=runs.index)
    if col in neutral and _same_value(value, neutral[col]):
        return absent | (_equal(runs[col], value) if col in runs.columns else False)
    if col not in runs.columns:
        return absent if value is None else ~absent
    return _equal(runs[col], value)


def select_runs(store, command, task, default_task=True, skip=(), **criteria):
    """Runs of task ``task`` whose config matches ``criteria``.

    Parameters
    ----------
    store : Store
    command : str
        The ``mpadapt run`` command that makes the runs (for the MissingRuns message).
    task : str
        ``task.name``.
    default_task : bool
        Require every task key to equal its value in ``conf/task/<task>.yaml``.
    skip : iterable of str
        Flattened keys not to require (e.g. the task keys a sweep varies).
    **criteria
        Flattened config keys (``gamma``, ``n_samples``, ``algorithm.name``, ...); dots may be written
        as double underscores.

    Raises
    ------
    MissingRuns
        If none match.
    """
    runs = store.runs_frame()
    if runs.empty or "task.name" not in runs.columns:
        raise MissingRuns(command)
    runs = runs[runs["task.name"] == task]
    given = {key.replace("__", "."): value for key, value in criteria.items()}
    wanted = {}
    if default_task:
        path = conf_dir() / "task" / f"{task}.yaml"
        key = (str(path), file_stamp(path))
        if key not in _TASK_DEFAULTS:
            _TASK_DEFAULTS[key] = OmegaConf.to_container(OmegaConf.load(path))
        wanted.update({f"task.{k}": v for k, v in _TASK_DEFAULTS[key].items() if k != "name"})
    wanted.update(given)  # an experiment file's own task keys win over the task's defaults
    neutral = neutral_defaults(task, given.get("algorithm.name"))
    for key in skip:
        wanted.pop(key, None)
    for col, value in wanted.items():
        if runs.empty:
            break
        runs = runs[matches(runs, col, value, neutral)]
    if runs.empty:
        raise MissingRuns(command)
    return runs


#: (path, stamp) -> a task file's defaults, read again when the file changes
_TASK_DEFAULTS: dict = {}


def task_of(store, run_id):
    """The task object a run was made with, rebuilt from its manifest's config."""
    cfg = dict(store.manifest(run_id)["config"]["task"])
    return tasks.make(cfg.pop("name"), **cfg)
