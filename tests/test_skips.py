"""pytest says why a test skips, in words a user can act on: -rs in the config, and every skip reason that an
optional package decides names the command that installs it."""

import ast
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: modules every install has (dependencies of mpadapt): skipping on them needs no install command
DEPENDENCIES = {"omegaconf", "scipy.spatial.transform"}


def test_pytest_reports_skips_with_their_reasons():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "-rs" in config["addopts"].split()


def test_every_skip_on_an_optional_package_names_its_install_command():
    """Each ``pytest.importorskip(module)`` of an optional package has ``reason="pip install ..."``, and each
    ``pytest.skip(...)`` says what to do (a command or a variable after a colon)."""
    bad = []
    for path in sorted((ROOT / "tests").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and isinstance(node.func.value, ast.Name) and node.func.value.id == "pytest"):
                continue
            where = f"{path.relative_to(ROOT)}:{node.lineno}"
            if node.func.attr == "importorskip":
                module = node.args[0].value if node.args and isinstance(node.args[0], ast.Constant) else None
                reason = next((k.value for k in node.keywords if k.arg == "reason"), None)
                if module not in DEPENDENCIES and not (isinstance(reason, ast.Constant)
                                                       and "pip install" in reason.value):
                    bad.append(f"{where}: importorskip({module!r}) without a 'pip install' reason")
            elif node.func.attr == "skip" and node.args and isinstance(node.args[0], ast.Constant):
                if ":" not in node.args[0].value:
                    bad.append(f"{where}: skip({node.args[0].value!r}) does not say what to do")
    assert not bad, "\n".join(bad)
