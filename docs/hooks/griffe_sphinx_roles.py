"""Griffe extension: the docstrings' Sphinx roles (``:func:`mpadapt.reps.dual```) as code spans on the site.

The numpydoc docstrings cross-reference with Sphinx roles, which mkdocstrings would show verbatim. This turns
``:role:`target``` into ```target``` (``:role:`~a.b.c``` into ```c```) when the docs are built; the source
keeps its roles.
"""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:py:)?(?:data|func|meth|class|mod|attr|obj|exc|const):`(~?)([^`]+)`")


def plain(text: str) -> str:
    """``text`` with every Sphinx role replaced by a code span."""
    return ROLE.sub(lambda m: f"`{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}`", text)


class SphinxRolesAsCode(griffe.Extension):
    def on_instance(self, *, obj, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain(obj.docstring.value)
