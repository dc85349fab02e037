"""Small helpers shared by the report's figures and the bench's plot."""

from __future__ import annotations

from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

__all__ = ["plain_log_ticks"]


def plain_log_ticks(axis):
    """Label a log axis with plain numbers at 1, 2, 3 and 5 times the powers of ten (``2``, ``30``, ``0.5``).

    Matplotlib labels an axis spanning less than a decade or two with minor ticks such as ``3x10^1``; plain
    numbers read faster.  For axes of a few decades at most (more would crowd the ticks).

    Parameters
    ----------
    axis : matplotlib.axis.Axis
        ``ax.xaxis`` or ``ax.yaxis`` of log-scaled axes.
    """
    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 3.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())
