"""Value checks for task parameters, shared by all tasks.

Every check raises a ``ValueError`` of the form ``task.<key>=<value> must be ...``
(or ``... is unknown; allowed: ...``), naming the configuration key, the value
given and what is allowed, and returns the value converted to its type.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = ["check_int", "check_float", "check_vector", "check_choice", "check_obstacle"]


def check_int(key: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An integer in ``[lo, hi]`` (``hi=None``: no upper bound); bools are refused.

    Raises
    ------
    ValueError
        ``task.<key>=<value> must be an integer [>= lo | in [lo, hi]]``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"task.{key}={value!r} must be an integer")
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"task.{key}={value!r} must be an integer {rng}")
    return int(value)


def check_float(key: str, value: Any, lo: float | None = None, hi: float | None = None,
                lo_open: bool = False) -> float:
    """A finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``; None: unbounded).

    Raises
    ------
    ValueError
        ``task.<key>=<value> must be a number``, ``... must be a number in [lo, hi]`` or ``... must be a
        finite number > lo`` (an unbounded side).
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"task.{key}={value!r} must be a number") from None
    bad = not np.isfinite(v)
    if lo is not None:
        bad |= v <= lo if lo_open else v < lo
    if hi is not None:
        bad |= v > hi
    if bad:
        raise ValueError(f"task.{key}={value!r} must be {_float_range(lo, hi, lo_open)}")
    return v


def _float_range(lo, hi, lo_open):
    """``"a number in [lo, hi]"``, ``"a number > lo"``, ``"a finite number"`` ...: what check_float allows."""
    if lo is not None and hi is not None:
        return f"a number in {'(' if lo_open else '['}{lo}, {hi}]"
    if lo is not None:
        return f"a finite number {'>' if lo_open else '>='} {lo}"
    if hi is not None:
        return f"a finite number <= {hi}"
    return "a finite number"


def check_vector(key: str, value: Any, n: int, positive: bool = False) -> np.ndarray:
    """A list of ``n`` finite numbers (all > 0 with ``positive``), as a float array of shape (n,).

    Raises
    ------
    ValueError
        ``task.<key>=<value> must be a list of <n> [positive] numbers``.
    """
    what = f"a list of {n} {'positive ' if positive else ''}numbers"
    try:
        v = np.array(value, dtype=float)  # a copy
    except (TypeError, ValueError):
        raise ValueError(f"task.{key}={value!r} must be {what}") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)) or (positive and not np.all(v > 0)):
        raise ValueError(f"task.{key}={value!r} must be {what}")
    return v


def check_choice(key: str, value: Any, allowed: Sequence[str]) -> str:
    """One of ``allowed``.

    Raises
    ------
    ValueError
        ``task.<key>=<value> is unknown; allowed: a, b, c``.
    """
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"task.{key}={value!r} is unknown; allowed: {', '.join(allowed)}")
    return value


def check_obstacle(obstacle: Iterable[float] | None) -> tuple[float, float, float, float] | None:
    """None, or an axis-aligned box ``(x_min, y_min, x_max, y_max)`` with ``x_min < x_max``, ``y_min < y_max``.

    Raises
    ------
    ValueError
        ``task.obstacle=<value> must be null or [x_min, y_min, x_max, y_max]`` (or what is wrong with it).
    """
    if obstacle is None:
        return None
    try:
        box = tuple(float(v) for v in obstacle)
    except (TypeError, ValueError):
        raise ValueError(f"task.obstacle={obstacle!r} must be null or [x_min, y_min, x_max, y_max]") from None
    if len(box) != 4 or not all(np.isfinite(box)):
        raise ValueError(f"task.obstacle={obstacle!r} must be null or 4 finite numbers [x_min, y_min, x_max, y_max]")
    if not (box[0] < box[2] and box[1] < box[3]):
        raise ValueError(f"task.obstacle={obstacle!r} must have x_min < x_max and y_min < y_max")
    return box


def check_prior(prior, prior_strength, priors):
    """Validate ``task.prior`` and ``task.prior_strength`` (``"auto"`` or a number >= 0); returns the strength."""
    check_choice("prior", prior, priors)
    if isinstance(prior_strength, str) and prior_strength == "auto":
        return prior_strength
    return check_float("prior_strength", prior_strength, 0.0)


def check_name(task_cls: type, name: Any) -> None:
    """A ``task.name`` given to a task's constructor must be that task's own (None: not given)."""
    if name is not None and name != task_cls.name:
        raise ValueError(f"task.name={name!r} does not match this task ({task_cls.name!r})")


def check_pin_ends(value: Any) -> None:
    """``task.pin_ends`` as :func:`mpadapt.combination.pinned_ends` allows it, the message naming the key."""
    from ..combination import pinned_ends

    try:
        pinned_ends(value)
    except ValueError as err:
        raise ValueError(f"task.{err}") from None
