"""mkdocs hook: the API reference of ``docs/api.md``, one mkdocstrings entry per name in ``mpadapt.__all__``.

The page holds the marker ``<!-- mpadapt:api -->``; this hook replaces it by a ``::: mpadapt.module.Name``
directive for every public name, in the order of ``__all__``, each resolved to the submodule that defines it
(``mpadapt._EXPORTS``), so a name added to the package shows up on the next build.  ``tests/test_docs.py``
checks that the built page has every name.
"""

from __future__ import annotations

import importlib
import inspect

MARKER = "<!-- mpadapt:api -->"


def qualified_names():
    """list of (public name, dotted path of its definition) for ``mpadapt.__all__``."""
    import mpadapt

    out = []
    for name in mpadapt.__all__:
        obj = getattr(mpadapt, name)
        if inspect.ismodule(obj):
            out.append((name, obj.__name__))
        else:
            module = importlib.import_module(obj.__module__)
            assert getattr(module, name) is obj, f"mpadapt.{name} is not {obj.__module__}.{name}"
            out.append((name, f"{obj.__module__}.{name}"))
    return out


def api_markdown():
    """str: the mkdocstrings directives that replace :data:`MARKER`."""
    parts = []
    for name, path in qualified_names():
        parts.append(f"::: {path}")
        if path == f"mpadapt.{name}":  # a subpackage (mpadapt.tasks): its own public names, not its submodules
            parts += ["    options:", "      show_root_full_path: true", "      show_submodules: false"]
        parts.append("")
    return "\n".join(parts)


def on_page_markdown(markdown, page, config, files):
    if MARKER in markdown:
        return markdown.replace(MARKER, api_markdown())
    return markdown
