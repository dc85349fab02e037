"""The README: a short front door whose code runs, whose test command is CI's, and whose links resolve."""

import contextlib
import io
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _library_block():
    return re.search(r"## The library in ten lines\n\n```python\n(.*?)```", README.read_text(), re.S).group(1)


def test_library_example_runs_and_reaches_the_new_via_point():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(_library_block(), "README.md", "exec"), {})
    numbers = [float(x) for x in re.findall(r"[-+]?\d+\.\d+(?:e[-+]?\d+)?", out.getvalue())]
    y_at_via, kl = numbers[0], numbers[-1]
    assert abs(y_at_via - 1.3) < 0.06  # the demonstrations pass y = 1.0 +- 0.1 there
    assert 0 < kl < 20


def test_library_example_is_the_examples_file():
    """The README shows examples/library.py verbatim (the docs include the file, a test runs it)."""
    assert _library_block() == (ROOT / "examples" / "library.py").read_text()


def test_readme_is_short_and_its_test_command_is_the_one_ci_runs():
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    command = 'pip install -e ".[dev]" && python -m pytest'
    assert command in text
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if not line.startswith("#")]
    assert command in ci


def test_readme_links_point_at_files_that_exist():
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README.read_text())
    local = [link for link in links if "://" not in link]
    assert len(local) >= 8  # the docs pages
    for link in local:
        assert (ROOT / link).is_file(), link
