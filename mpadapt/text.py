"""Wording shared by the library's error messages (tasks and orchestration alike)."""

from __future__ import annotations

import difflib

__all__ = ["suggest"]


def suggest(key, known) -> str:
    """``"; did you mean X?"`` for the nearest of ``known`` (difflib, cutoff 0.6), or ``""``."""
    close = difflib.get_close_matches(str(key), [str(k) for k in known], n=1, cutoff=0.6)
    return f"; did you mean {close[0]}?" if close else ""
