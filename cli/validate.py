"""Translate the library's config checks into the CLI's one-line error.

The checks themselves live in :func:`mpadapt.experiment.normalise`; this module adds none of its own.
"""

from __future__ import annotations

from mpadapt.experiment import normalise

from .errors import CliError


def validate(cfg):
    """:func:`mpadapt.experiment.normalise`, with its ValueError as a one-line CliError (exit 2)."""
    try:
        return normalise(cfg)
    except ValueError as exc:
        raise CliError(str(exc)) from None
