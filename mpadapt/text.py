"""Wording shared by the library's error messages (tasks, orchestration, filters and the CLI alike)."""

from __future__ import annotations

import difflib

__all__ = ["edit_distance", "suggest"]


def edit_distance(a: str, b: str) -> int:
    """Edit distance of two strings: insertions, deletions, substitutions and swaps of neighbours (``sede``
    -> ``seed`` is one edit), each counting 1 (optimal string alignment)."""
    d = [[i + j if i * j == 0 else 0 for j in range(len(b) + 1)] for i in range(len(a) + 1)]
    for i in range(1, len(a) + 1):
        for j in range(1, len(b) + 1):
            d[i][j] = min(d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] != b[j - 1]))
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                d[i][j] = min(d[i][j], d[i - 2][j - 2] + 1)
    return d[-1][-1]


def suggest(word, known) -> str:
    """``"; did you mean X?"`` for the known word nearest to ``word``, or ``""``.

    Nearest: a known word that ``word`` abbreviates (``eps`` -> ``epsilon``, the shortest such), else one whose
    last dotted part is ``word`` (``n_steps`` -> ``task.n_steps``), else the smallest edit distance if it is at
    most a third of the longer word (ties: the more similar by :mod:`difflib`).
    """
    word = str(word)
    known = sorted({str(k) for k in known if str(k) != word})
    if not word or not known:
        return ""
    prefixed = [k for k in known if k.startswith(word) or k.split(".")[-1].startswith(word)]
    if prefixed:
        return f"; did you mean {min(prefixed, key=lambda k: (len(k), k))}?"
    tails = [k for k in known if k.split(".")[-1] == word]
    if tails:
        return f"; did you mean {tails[0]}?"

    def score(k):
        return edit_distance(word, k), -difflib.SequenceMatcher(None, word, k).ratio()

    best = min(known, key=score)
    return f"; did you mean {best}?" if score(best)[0] <= max(1, max(len(word), len(best)) // 3) else ""
