"""Plain-text renderings of result tables (no extra dependencies)."""

from __future__ import annotations

import numbers

__all__ = ["format_cell", "markdown"]


def format_cell(value, digits):
    """A table cell: a float with ``digits`` significant digits (NaN empty, -0.0 as 0), anything else as ``str``."""
    if isinstance(value, numbers.Real) and not isinstance(value, (bool, numbers.Integral)):
        return "" if value != value else f"{value + 0.0:.{digits}g}"  # NaN -> empty; -0.0 (a rounded -1e-11) -> 0
    return str(value)


def markdown(df, digits=None):
    """A GitHub-flavoured Markdown table of a DataFrame.

    Parameters
    ----------
    df : pandas.DataFrame
    digits : int, optional
        Significant digits of floats (default: ``str(value)``); NaN becomes an empty cell.

    Returns
    -------
    str
    """
    fmt = (lambda v: str(v)) if digits is None else (lambda v: format_cell(v, digits))
    head = "| " + " | ".join(map(str, df.columns)) + " |"
    sep = "| " + " | ".join("---" for _ in df.columns) + " |"
    rows = ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, sep, *rows]) + "\n"
