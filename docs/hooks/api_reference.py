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


#: sections of the page, in reading order: the submodule -> its heading; other submodules get their own section
SECTIONS = {
    "mpadapt.adapter": "Optimisers",
    "mpadapt.reps": "Optimisers",
    "mpadapt.gaussian": "Gaussians (Appendix A.1-A.2)",
    "mpadapt.primitives": "Primitives (eq. 2.1)",
    "mpadapt.combination": "Combining primitives (eq. 2.10, A.10-A.11)",
    "mpadapt.tasks": "Tasks",
}


def sections():
    """list of (heading, [(public name, dotted path)]): the names of ``mpadapt.__all__`` grouped for reading."""
    order = list(dict.fromkeys(SECTIONS.values()))
    grouped = {}
    for name, path in qualified_names():
        module = path if path == f"mpadapt.{name}" else path.rsplit(".", 1)[0]
        heading = SECTIONS.get(module, f"`{module}`")
        if heading not in order:
            order.append(heading)
        grouped.setdefault(heading, []).append((name, path))
    rank = {m: i for i, m in enumerate(SECTIONS)}  # within a section: SECTIONS' order of modules (Adapter first)
    key = lambda entry: rank.get(entry[1].rsplit(".", 1)[0], len(rank))  # noqa: E731
    return [(h, sorted(grouped[h], key=key)) for h in order if h in grouped]


def api_markdown():
    """str: the section headings and mkdocstrings directives that replace :data:`MARKER`."""
    parts = []
    for heading, names in sections():
        parts += [f"## {heading}", ""]
        for name, path in names:
            parts += [f"::: {path}", "    options:", "      heading_level: 3"]
            if path == f"mpadapt.{name}":  # a subpackage (mpadapt.tasks): its public names, not its submodules
                parts += ["      show_root_full_path: true", "      show_submodules: false"]
            parts.append("")
    return "\n".join(parts)


def on_page_markdown(markdown, page, config, files):
    if MARKER in markdown:
        return markdown.replace(MARKER, api_markdown())
    return markdown
