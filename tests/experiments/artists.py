"""What a drawn matplotlib figure holds, read back from its artists (for tests that compare it with the store)."""

import numpy as np


def lines(ax, marker=None):
    """The Line2D artists of ``ax`` in drawing order, those with ``marker`` only if given (e.g. ``"+"``)."""
    return [ln for ln in ax.get_lines() if marker is None or ln.get_marker() == marker]


def ydata(ax, marker=None, linestyle=None):
    """y-data of the plain lines of ``ax`` (no errorbar caps), drawing order: a list of arrays."""
    return [np.asarray(ln.get_ydata(), dtype=float) for ln in lines(ax, marker)
            if linestyle is None or ln.get_linestyle() == linestyle]


def points(ax, marker):
    """The (x, y) of every single-point line with ``marker`` (e.g. the ``"r+"`` at each policy mean): (n, 2)."""
    pts = [np.asarray(ln.get_xydata(), dtype=float) for ln in lines(ax, marker)]
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def errorbar_xy(ax, label):
    """(x, y) of the data points of the errorbar container labelled ``label`` (its first line): (n, 2)."""
    for c in ax.containers:
        if c.get_label() == label:
            return np.asarray(c.lines[0].get_xydata(), dtype=float)
    raise AssertionError(f"no errorbar labelled {label!r}; have {[c.get_label() for c in ax.containers]}")


def same_rows(a, b, **tol):
    """Assert that two (n, k) arrays hold the same rows in any order (sorted lexicographically)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    np.testing.assert_allclose(a[np.lexsort(a.T[::-1])], b[np.lexsort(b.T[::-1])], **tol)
