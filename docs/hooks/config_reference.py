"""mkdocs hook: the config reference of ``docs/running.md``, generated from the code at build time.

The page holds the marker ``<!-- mpadapt:config-keys -->``; this hook replaces it by

- the top-level keys: meaning and allowed values from :data:`mpadapt.experiment.KEYS` (the table that
  ``mpadapt run --help`` and the config checks use), defaults from ``conf/config.yaml``;
- per algorithm (``conf/algorithm/*.yaml``) and per task (the registry of :mod:`mpadapt.tasks`): every
  ``algorithm.*`` / ``task.*`` key with its default (the YAML file's value, else the constructor's), what it
  allows (the type line of the constructor's numpydoc ``Parameters`` entry) and its meaning (the YAML comment,
  else the first sentence of that entry).

So the page cannot drift from the code: a key added to ``KEYS``, a task or an algorithm shows up on the next
build.  :func:`reference_markdown` is also what ``tests/test_docs.py`` checks.
"""

from __future__ import annotations

import inspect
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "conf"
MARKER = "<!-- mpadapt:config-keys -->"


# ------------------------------------------------------------------ reading the sources
def yaml_comments(path):
    """dict key -> the comment at the end of its line in a YAML file (top-level keys only)."""
    out = {}
    for line in Path(path).read_text().splitlines():
        found = re.match(r"^(\w+):[^#]*#\s*(.+)$", line)
        if found:
            out[found.group(1)] = found.group(2).strip()
    return out


def yaml_values(path):
    """dict key -> value of a YAML file, interpolations (``${...}``) kept as written."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.load(path)
    return {k: v for k, v in OmegaConf.to_container(cfg, resolve=False).items() if k not in ("defaults", "hydra")}


def numpydoc_parameters(obj):
    """dict name -> (type line, description) of the ``Parameters`` section of ``obj``'s numpydoc docstring.

    An entry ``ridge, cov_reg : float`` gives both names.  The class docstring is read for a class (numpydoc
    documents ``__init__``'s parameters there).
    """
    doc = inspect.getdoc(obj) or ""
    section = re.search(r"^Parameters\n-+\n(.*?)(?=^\S[^\n]*\n-+\n|\Z)", doc, re.S | re.M)
    out = {}
    if not section:
        return out
    names, kind, desc = None, "", []

    def flush():
        if names:
            for n in names:
                out[n] = (kind, " ".join(d.strip() for d in desc).strip())

    for line in section.group(1).splitlines():
        if line and not line[0].isspace():  # a new entry: "name : type" or "name"
            flush()
            head, _, kind = line.partition(" : ")
            names, kind, desc = [n.strip() for n in head.split(",")], kind.strip(), []
        elif names is not None:
            desc.append(line)
    flush()
    return out


def first_sentence(text):
    found = re.match(r"(.+?[.;])(\s|$)", text)
    return (found.group(1) if found else text).rstrip(".;")


# ------------------------------------------------------------------ formatting
def _code(value):
    if isinstance(value, str) and "${" in value:  # an interpolation: say what it resolves to
        env = re.fullmatch(r"\$\{oc\.env:(\w+),([^}]*)\}", value)
        if env:
            return f"`${env.group(1)}`, else `{env.group(2)}`"
        ref = re.fullmatch(r"\$\{(\w+)\}", value)
        return f"the value of `{ref.group(1)}`" if ref else f"`{value}`"
    if isinstance(value, (dict, list, tuple)):
        return f"`{json.dumps(value)}`"
    if value is None:
        return "`null`"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if value is inspect.Parameter.empty:
        return "(required)"
    return f"`{value}`"


def _cell(text):
    """Markdown-safe table cell: pipes escaped, code spans kept, ``*`` and ``_`` outside code escaped."""
    text = str(text).replace("|", "\\|")
    parts = re.split(r"(`[^`]*`)", text)
    return "".join(p if p.startswith("`") else
                   re.sub(r"([*_])", r"\\\1", p).replace("<", "&lt;").replace(">", "&gt;") for p in parts)


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) if i else c for i, c in enumerate(row)) + " |" for row in rows]
    return "\n".join(lines)


# ------------------------------------------------------------------ the three tables
def top_level_rows():
    """[(key, meaning, allowed, default)] of :data:`mpadapt.experiment.KEYS`, defaults from conf/config.yaml."""
    from mpadapt.experiment import KEYS

    defaults = yaml_values(CONF / "config.yaml")
    return [(f"`{key}`", spec.meaning, spec.allowed, _code(defaults.get(key))) for key, spec in KEYS.items()]


def _group_rows(factory, yaml_path, skip=()):
    """[(key, meaning, allowed, default)] of one task or algorithm: its YAML file's keys and its signature's."""
    values = yaml_values(yaml_path) if yaml_path.is_file() else {}
    comments = yaml_comments(yaml_path) if yaml_path.is_file() else {}
    params = {n: p for n, p in inspect.signature(factory).parameters.items()
              if n not in skip and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}
    docs = numpydoc_parameters(factory)
    keys = [k for k in values if k != "name"] + [n for n in params if n not in values]
    rows = []
    for key in keys:
        kind, desc = docs.get(key, ("", ""))
        meaning = comments.get(key) or first_sentence(desc)
        default = values[key] if key in values else params[key].default
        rows.append((f"`{key}`", meaning, kind, _code(default)))
    return rows


def algorithm_sections():
    """[(name, description, rows)] for each ``conf/algorithm/NAME.yaml``."""
    from mpadapt import methods

    out = []
    for path in sorted((CONF / "algorithm").glob("*.yaml")):
        spec = methods.find(path.stem)  # the registry: its class, its algorithm.* keys, the top-level keys it reads
        skip = [p for p in inspect.signature(spec.cls).parameters if p not in spec.options]
        description = f"{_yaml_header(path)} It {spec.describe_reads().split(' ', 1)[1]}."
        out.append((spec.name, description, _group_rows(spec.cls, path, skip=skip)))
    return out


def task_sections():
    """[(name, description, rows)] for each task of this package's registry."""
    from mpadapt import tasks

    out = []
    for name in sorted(tasks._REGISTRY):
        factory = tasks.factory(name)
        path = CONF / "task" / f"{name}.yaml"
        out.append((name, _yaml_header(path), _group_rows(factory, path)))
    return out


def _yaml_header(path):
    """The leading comment block of a YAML file, as one paragraph (command examples dropped)."""
    if not path.is_file():
        return ""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        text = line.lstrip("#").strip()
        if text.startswith("mpadapt ") or not text:
            continue
        lines.append(text)
    return " ".join(lines)


def reference_markdown():
    """str: the generated Markdown that replaces :data:`MARKER`."""
    header = ("key", "meaning", "allowed", "default")
    parts = ["### Top-level keys", "",
             "From `mpadapt.experiment.KEYS` (meaning and allowed values; the config checks use the same table) "
             "and `conf/config.yaml` (defaults).", "", _table(header, top_level_rows()), ""]
    parts += ["### Algorithms (`algorithm=NAME`, keys `algorithm.KEY`)", ""]
    for name, desc, rows in algorithm_sections():
        parts += [f"#### `algorithm={name}`", "", _cell(desc), ""]
        parts += [_table(header, rows) if rows else f"`algorithm={name}` has no `algorithm.*` keys.", ""]
    parts += ["### Tasks (`task=NAME`, keys `task.KEY`)", ""]
    for name, desc, rows in task_sections():
        parts += [f"#### `task={name}`", "", _cell(desc), ""]
        parts += [_table(header, rows) if rows else f"`task={name}` has no `task.*` keys.", ""]
    return "\n".join(parts)


# ------------------------------------------------------------------ the mkdocs hook
def on_page_markdown(markdown, page, config, files):
    if MARKER in markdown:
        return markdown.replace(MARKER, reference_markdown())
    return markdown
