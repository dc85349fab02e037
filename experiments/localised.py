"""The localisation measures of stored runs (:mod:`mpadapt.localisation`), as the tables read them.

Runs made since the runner records them carry ``activation_inside``, ``activation_outside``, ``match``
and ``region_share`` in eval.parquet; for a run stored before that, the same numbers are measured from its
stored policies (the task rebuilt from its manifest, pi_d's replayed samples drawn with the module's fixed
seed), so every run of a sweep is read alike.  Shares are returned in per cent.
"""

from __future__ import annotations

import numpy as np

from mpadapt.localisation import LOCALISATION_COLUMNS, evaluation_columns

from .selection import task_of

__all__ = ["LOCALISATION_COLUMNS", "localisation_percent"]


def localisation_percent(store, run_id, policy, eval_rows=None):
    """dict: :data:`LOCALISATION_COLUMNS` of one stored run's policy, in per cent (NaN where undefined).

    Parameters
    ----------
    store : Store
    run_id : str
    policy : str
        ``combined`` (pi+), ``optimized`` (pi*) or ``demo_replay``.
    eval_rows : pandas.DataFrame, optional
        The run's eval.parquet rows indexed by policy (read if not given).
    """
    if eval_rows is None:
        eval_rows = store.read_table("eval", [run_id]).set_index("policy")
    row = eval_rows.loc[policy]
    if "region_share" in eval_rows.columns and np.isfinite(float(row["region_share"])):
        values = {c: float(row[c]) for c in LOCALISATION_COLUMNS}
    else:  # stored before the runner measured it: the same measure from the stored policies
        values = evaluation_columns(task_of(store, run_id), store.policies(run_id), [policy]).get(policy)
        values = values or dict.fromkeys(LOCALISATION_COLUMNS, float("nan"))
    return {c: 100.0 * v for c, v in values.items()}
