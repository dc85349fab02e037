"""Wording shared by messages, legends and titles (no numpy: ``mpadapt ls`` imports it)."""

from __future__ import annotations

__all__ = ["counted"]


def counted(n, noun):
    """``"1 run"``, ``"3 runs"``: a count and its noun, singular for one (for messages, legends and titles)."""
    return f"{n} {noun}" + ("" if n == 1 else "s")
