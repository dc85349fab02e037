"""Select runs from the store by config values (figures never depend on how runs were launched)."""

from __future__ import annotations

import numpy as np

from . import MissingRuns


def select_runs(store, command, **criteria):
    """Runs whose config matches ``criteria`` (``task`` means ``task.name``; floats compared with isclose).

    Raises
    ------
    MissingRuns
        If none match; the message gives ``command``.
    """
    runs = store.runs_frame()
    if runs.empty:
        raise MissingRuns(command)
    for key, value in criteria.items():
        col = {"task": "task.name"}.get(key, key)
        if col not in runs.columns:
            raise MissingRuns(command)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            runs = runs[np.isclose(runs[col].astype(float), float(value))]
        else:
            runs = runs[runs[col] == value]
    if runs.empty:
        raise MissingRuns(command)
    return runs
