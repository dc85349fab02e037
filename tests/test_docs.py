"""The documentation site: generated pages cover the code, the site builds strictly, the version has one source."""

import importlib.util
import inspect
import os
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _hook(name):
    spec = importlib.util.spec_from_file_location(f"_docs_hook_{name}", DOCS / "hooks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_api_reference_has_a_directive_for_every_public_name():
    import mpadapt

    api = _hook("api_reference")
    names = dict(api.qualified_names())
    assert list(names) == list(mpadapt.__all__)
    listed = [name for _, group in api.sections() for name, _ in group]
    assert sorted(listed) == sorted(mpadapt.__all__)  # every name once, grouped for reading
    assert api.sections()[0][1][0][0] == "Adapter"  # the page opens with the optimisers
    text = api.api_markdown()
    for name, path in names.items():
        assert f"::: {path}\n" in text
        assert path.rsplit(".", 1)[-1] == name  # the entry's heading is the public name
    assert names["Adapter"] == "mpadapt.adapter.Adapter" and names["tasks"] == "mpadapt.tasks"
    assert api.MARKER in (DOCS / "api.md").read_text()


def test_config_reference_lists_every_key_task_and_algorithm():
    from mpadapt import tasks
    from mpadapt.experiment import KEYS

    ref = _hook("config_reference")
    text = ref.reference_markdown()
    top = {row[0].strip("`"): row for row in ref.top_level_rows()}
    assert list(top) == list(KEYS)
    assert top["gamma"][2] == KEYS["gamma"].allowed and top["n_samples"][3] == "`100`"  # conf/config.yaml
    for name in tasks._REGISTRY:
        assert f"#### `task={name}`" in text
    for path in (ROOT / "conf" / "algorithm").glob("*.yaml"):
        assert f"#### `algorithm={path.stem}`" in text
    # a task's rows: every constructor argument, with the YAML file's default and the docstring's allowed values
    rows = {name: rows for name, _, rows in ref.task_sections()}
    hole = {r[0].strip("`"): r for r in rows["hole_reach"]}
    params = inspect.signature(tasks.factory("hole_reach")).parameters
    assert set(params) - {"name"} <= set(hole)  # name is the group choice, task=NAME
    assert hole["n_basis"][2] == "int, >= 4" and hole["n_basis"][3] == "`10`"
    assert hole["prior"][2] == '{"shrinkage", "floor", "ridge"}'
    adapter = {r[0].strip("`"): r for r in dict((n, r) for n, _, r in ref.algorithm_sections())["adapter"]}
    assert adapter["reward_estimator"][3] == "`joint`" and "joint" in adapter["reward_estimator"][2]
    assert ref.MARKER in (DOCS / "running.md").read_text()


def test_numpydoc_parameters_reads_grouped_names_and_descriptions():
    ref = _hook("config_reference")

    def f(a, b, c):
        """Do it.

        Parameters
        ----------
        a, b : float
            Two numbers. The second sentence.
        c : {"x", "y"}

        Returns
        -------
        int
        """

    got = ref.numpydoc_parameters(f)
    assert got == {"a": ("float", "Two numbers. The second sentence."), "b": ("float", "Two numbers. The second "
                   "sentence."), "c": ('{"x", "y"}', "")}
    assert ref.first_sentence(got["a"][1]) == "Two numbers"


def test_version_has_one_source_and_the_changelog_names_it():
    import mpadapt

    assert metadata.version("mpadapt") == mpadapt.__version__, "reinstall: pip install -e . (stale metadata)"
    out = subprocess.run([sys.executable, "-m", "mpadapt.cli.main", "--version"], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == f"mpadapt {mpadapt.__version__}"
    releases = re.findall(r"^## \[(\d+\.\d+\.\d+)\]", (ROOT / "CHANGELOG.md").read_text(), re.M)
    assert releases[0] == mpadapt.__version__ == "0.2.0"
    assert "[Unreleased]" in (ROOT / "CHANGELOG.md").read_text()


def test_user_facing_text_has_no_work_log():
    """README, CHANGELOG and the docs speak of the software: no issue numbers, no session narration."""
    pattern = re.compile(r"issue [0-9]|last stop|earlier hour|earlier session|as it always did", re.I)
    pages = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted(DOCS.rglob("*.md"))]
    found = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}" for p in pages
             for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not found, "\n".join(found)


@pytest.mark.slow
def test_site_builds_strictly_with_every_name_and_the_maths(tmp_path):
    pytest.importorskip("mkdocs", reason="pip install -e '.[docs]'")
    pytest.importorskip("mkdocstrings", reason="pip install -e '.[docs]'")
    import mpadapt

    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)], cwd=ROOT,
                          capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    api = (site / "api.html").read_text()
    ids = set(re.findall(r'id="([\w.]+)"', api))
    for name, path in _hook("api_reference").qualified_names():
        assert path in ids, f"{path} ({name}) is not on the API page"
    assert "mpadapt.adapter.Adapter.tell" in ids  # members are documented too
    running = (site / "running.html").read_text()
    assert "mpadapt:config-keys" not in running and "epsilon_w" in running
    for page in ("index", "method", "running", "store", "reproducing", "extending", "performance", "api"):
        assert (site / f"{page}.html").is_file()
    assert (site / "javascripts" / "katex" / "katex.min.js").is_file()  # maths render offline
    # navigation works from the file system: every relative link and asset of every page resolves to a file
    for page in (p for p in site.glob("*.html") if p.name != "404.html"):  # 404.html is for a server: absolute
        for ref in re.findall(r'(?:href|src)="([^"#?]+)[^"]*"', page.read_text()):
            if "://" not in ref and not ref.startswith(("mailto:", "data:", "javascript:")):
                assert (page.parent / ref).resolve().exists(), f"{page.name} -> {ref}"
    assert 'href="method.html"' in (site / "index.html").read_text()  # the navigation
    assert len(mpadapt.__all__) >= 14


def test_sphinx_roles_become_code_spans_on_the_site():
    pytest.importorskip("griffe", reason="pip install -e '.[docs]'")
    roles = _hook("griffe_sphinx_roles")
    assert roles.plain("see :func:`mpadapt.reps.dual` and :meth:`~mpadapt.adapter.Adapter.tell`.") == \
        "see `mpadapt.reps.dual` and `tell`."
    assert roles.plain(":data:`INFO_KEYS` (:py:class:`Gaussian`)") == "`INFO_KEYS` (`Gaussian`)"
    assert roles.plain("no role: ``x``") == "no role: ``x``"


def _resolve(dotted):
    """The object a dotted ``mpadapt....`` name refers to (the longest importable module, then attributes)."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def test_every_code_name_the_docs_give_exists():
    """Each `mpadapt.x.y` that README and the docs name (the method page's code beside each equation) resolves."""
    pages = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
    names = {n.rstrip(".") for p in pages for n in re.findall(r"`(mpadapt(?:\.\w+)+)(?:\(|`)", p.read_text())}
    names -= {"mpadapt.conf"}  # the YAML configs: package data, not a module
    assert len(names) >= 20
    missing = []
    for name in sorted(names):
        try:
            _resolve(name)
        except (ImportError, AttributeError):
            missing.append(name)
    assert not missing, missing
