"""Summaries a reviewer accepts: mean +- std over repeats and paired differences with 95 % intervals."""

from __future__ import annotations

import numpy as np

from .words import counted

__all__ = ["counted", "mean_std", "paired_difference", "repeats_label"]


def mean_std(values):
    """(mean, sample std) of the finite entries; std is 0 for a single value, NaN for none.

    Parameters
    ----------
    values : array-like, shape (n,)

    Returns
    -------
    mean, std : float
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan")
    return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0


def paired_difference(treated, control, level=0.95):
    """Mean of the paired differences ``treated - control`` with a Student-t interval.

    The pairs share their seed and repeat index, so the differences remove the
    variation that both runs of a pair have in common (the same demonstrations
    and the same random numbers where the runs agree).

    Parameters
    ----------
    treated, control : array-like, shape (n,)
        Values of the two conditions, aligned pair by pair.
    level : float
        Coverage of the interval (default 0.95).

    Returns
    -------
    dict
        ``mean``, ``lo``, ``hi`` (the interval; NaN for fewer than 2 pairs) and ``n``.
    """
    if np.shape(treated) != np.shape(control):
        raise ValueError(f"paired values must have equal shapes, got {np.shape(treated)} and {np.shape(control)}")
    d = np.asarray(treated, dtype=float) - np.asarray(control, dtype=float)
    d = d[np.isfinite(d)]
    n = d.size
    if n == 0:
        return {"mean": float("nan"), "lo": float("nan"), "hi": float("nan"), "n": 0}
    mean = float(d.mean())
    if n < 2:
        return {"mean": mean, "lo": float("nan"), "hi": float("nan"), "n": 1}
    from scipy import stats  # here: scipy.stats takes 0.3 s to import, and `mpadapt ls` needs only counted

    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * d.std(ddof=1) / np.sqrt(n))
    return {"mean": mean, "lo": mean - half, "hi": mean + half, "n": n}


def repeats_label(counts):
    """``"3 repeats"`` if every setting has as many runs, else ``"3-5 repeats"``: for legends and titles.

    Parameters
    ----------
    counts : iterable of int
        Runs per setting (e.g. ``frame.groupby("gamma").size()``).
    """
    counts = [int(c) for c in counts]
    lo, hi = min(counts), max(counts)
    return counted(lo, "repeat") if lo == hi else f"{lo}-{hi} repeats"
