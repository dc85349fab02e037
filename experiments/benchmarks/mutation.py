"""Mutation testing of the core with mutmut 3: how many of a module's possible bugs the test suite catches.

Run ``python experiments/benchmarks/mutation.py --module gaussian`` (or ``--module all``; ``--list`` names the
modules).  The modules, their source files and the tests that may kill their mutants are in ``pyproject.toml``
(``[tool.mpadapt.mutation.modules]``); mutants judged equivalent (no observable behaviour changes) are listed,
each with its reason, in ``experiments/benchmarks/mutation_equivalents/<module>.toml``.

For each module the script

1. lays out a work folder ``build/mutation/<module>/`` with the package as it installs (``mpadapt/`` with
   ``cli/``, ``experiments/`` and ``conf/`` inside it), the tests and a ``pyproject.toml`` whose
   ``[tool.mutmut]`` section mutates only that module and selects its tests (``-m "not slow"``);
   ``--rev REV`` takes the sources and tests of a git revision instead of the working tree (a "before");
2. runs ``nice -n 10 mutmut run`` there (``--max-children``, default 2; mutmut runs, per mutant, only the
   tests that execute the mutated function, and stops at the first failure);
3. reads every mutant's status (``mutmut results --all true``) and the diff of each surviving one
   (``mutmut show``), matches the diffs against the equivalents file, and prints one table row:

   ``module  mutants  killed  survived  no_tests  equivalent  score``

   with ``score = killed / (mutants - equivalent)``; a mutant that times out counts as killed, one that no
   selected test executes counts as not killed.  ``--survivors`` also prints every surviving mutant's diff
   that is not judged equivalent (what a new test has to kill).

This is a benchmark, not part of ``.ci/run``: a module takes minutes to an hour on two idle cores (hours on a
shared machine).  The work folder stays: mutmut resumes where it stopped, and a resumed run without ``--rev``
copies the current tests in first, so that mutmut re-tests the survivors of the functions that new tests cover
(``--fresh`` starts over).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: one TOML file of judged-equivalent mutants per module (format: README.md in that folder)
EQUIVALENTS = Path(__file__).with_name("mutation_equivalents")
#: the folders that install inside the package (pyproject.toml's package-dir), laid out as installed
INSTALLED_INSIDE = ("cli", "experiments", "conf")
#: folders that tests read by their path in the repository (tests/methods reads docs/extending.md), copied unmutated
READ_BY_TESTS = ("docs",)
#: what a work folder takes from the source tree (the package, the tests and the folders above)
COPIED = ("mpadapt", "tests", *INSTALLED_INSIDE, *READ_BY_TESTS)


def _section(pyproject=ROOT / "pyproject.toml"):
    return tomllib.loads(Path(pyproject).read_text()).get("tool", {}).get("mpadapt", {}).get("mutation", {})


def modules(pyproject=ROOT / "pyproject.toml"):
    """name -> {"source": [paths], "tests": [paths]} from ``[tool.mpadapt.mutation.modules]``."""
    table = _section(pyproject).get("modules", {})
    return {name: {"source": list(v["source"]), "tests": list(v["tests"])} for name, v in table.items()}


def deselected(pyproject=ROOT / "pyproject.toml"):
    """Test ids that cannot run on mutmut's trampolines (``[tool.mpadapt.mutation] deselect``)."""
    return list(_section(pyproject).get("deselect", []))


@dataclass
class Equivalent:
    """A surviving mutant judged equivalent: its function and the lines it removes and adds."""

    module: str
    function: str
    before: list[str]
    after: list[str]
    reason: str


def equivalents(path=EQUIVALENTS):
    """The judged-equivalent mutants (a list of :class:`Equivalent`) of every ``*.toml`` in the folder ``path``
    (or of the one file ``path``)."""
    path = Path(path)
    files = sorted(path.glob("*.toml")) if path.is_dir() else [path] if path.is_file() else []
    out = []
    for e in (e for f in files for e in tomllib.loads(f.read_text()).get("equivalent", [])):
        before = e["before"] if isinstance(e["before"], list) else [e["before"]]
        after = e["after"] if isinstance(e["after"], list) else [e["after"]]
        out.append(Equivalent(e["module"], e["function"], [_norm(x) for x in before], [_norm(x) for x in after],
                              e["reason"]))
    return out


def _norm(line):
    return " ".join(line.split())


def function_of(mutant):
    """The function (``name`` or ``Class.name``) of a mutmut 3 mutant name such as
    ``mpadapt.gaussian.xǁGaussianǁkl__mutmut_3`` or ``mpadapt.reps.x_dual__mutmut_12``."""
    tail = mutant.rsplit(".", 1)[-1]
    tail = re.sub(r"__mutmut_\d+$", "", tail)
    if tail.startswith("xǁ"):
        return ".".join(tail[2:].split("ǁ"))
    return tail[2:] if tail.startswith("x_") else tail


def diff_lines(diff):
    """(removed, added) code lines of a unified diff, whitespace-normalised."""
    removed, added = [], []
    for line in diff.splitlines():
        if line.startswith(("---", "+++", "@@")):
            continue
        if line.startswith("-"):
            removed.append(_norm(line[1:]))
        elif line.startswith("+"):
            added.append(_norm(line[1:]))
    return removed, added


@dataclass
class Result:
    module: str
    statuses: dict = field(default_factory=dict)  # mutant -> status
    diffs: dict = field(default_factory=dict)  # surviving mutant -> diff
    equivalent: dict = field(default_factory=dict)  # surviving mutant -> reason

    def count(self, *names):
        return sum(1 for s in self.statuses.values() if s in names)

    @property
    def killed(self):
        return self.count("killed", "timeout")

    @property
    def survivors(self):
        """Mutants not killed and not judged equivalent: name -> diff."""
        return {m: self.diffs.get(m, "") for m, s in self.statuses.items()
                if s not in ("killed", "timeout") and m not in self.equivalent}

    def row(self):
        n, eq = len(self.statuses), len(self.equivalent)
        score = self.killed / (n - eq) if n > eq else float("nan")
        return (f"{self.module:<12} {n:>7} {self.killed:>7} {self.count('survived'):>8} "
                f"{self.count('no tests'):>8} {eq:>10} {100 * score:>6.1f} %")


HEADER = f"{'module':<12} {'mutants':>7} {'killed':>7} {'survived':>8} {'no_tests':>8} {'equivalent':>10} {'score':>8}"


def layout(work, module, spec, rev=None):
    """Make the work folder of ``module``: the package as installed, the tests, a pyproject for mutmut.

    ``cli/``, ``experiments/`` and ``conf/`` go inside ``mpadapt/`` (where they install, so the tests import
    them from the copy) and, unmutated, beside it too (tests that read ``conf/`` or run a script by its path);
    :data:`READ_BY_TESTS` goes beside it, unmutated.
    """
    work.mkdir(parents=True, exist_ok=True)
    for old in COPIED:
        shutil.rmtree(work / old, ignore_errors=True)
    if rev is None:
        src = ROOT
    else:
        src = work / ".rev"
        shutil.rmtree(src, ignore_errors=True)
        src.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, *COPIED],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    skip = shutil.ignore_patterns("__pycache__")
    for sub in COPIED:
        shutil.copytree(src / sub, work / sub, ignore=skip)
    for sub in INSTALLED_INSIDE:
        shutil.copytree(src / sub, work / "mpadapt" / sub, ignore=skip)
    if rev is not None:
        shutil.rmtree(src)
    sources = [s for s in spec["source"] if (work / s).exists()]
    if not sources:
        raise SystemExit(f"mutation: module {module!r}: none of {spec['source']} exists")
    only = [f"{s.rstrip('/')}/*" if (work / s).is_dir() else s for s in sources]
    tests = [t for t in spec["tests"] if (work / t).exists()]
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    pytest_ini = pyproject["tool"]["pytest"]["ini_options"]
    text = "\n".join([
        "[tool.mutmut]",
        'source_paths = ["mpadapt"]',
        f"also_copy = {_toml_list(INSTALLED_INSIDE + READ_BY_TESTS)}",
        f"only_mutate = {_toml_list(only)}",
        f"pytest_add_cli_args_test_selection = {_toml_list(tests)}",
        "pytest_add_cli_args = " + _toml_list(["-p", "no:cacheprovider", "-m", "not slow",
                                               *(f"--deselect={t}" for t in deselected())]),
        "",
        "[tool.pytest.ini_options]",
        f"testpaths = {_toml_list(pytest_ini['testpaths'])}",
        f"markers = {_toml_list(pytest_ini['markers'])}",
        "",
    ])
    (work / "pyproject.toml").write_text(text)
    return sources, tests


def _toml_list(items):
    return "[" + ", ".join('"' + str(i).replace("\\", "\\\\").replace('"', '\\"') + '"' for i in items) + "]"


#: one BLAS thread per mutant process, as the test suite's conftest sets
_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _mutmut(work, *args, check=True):
    """``mutmut ARGS`` in ``work``, its output captured (the report commands)."""
    return subprocess.run([sys.executable, "-m", "mutmut", *args], cwd=work, check=check, capture_output=True,
                          text=True, env=dict(os.environ, **_ENV))


def run(module, spec, max_children=2, rev=None, fresh=False):
    """Run mutmut on ``module`` (resuming a previous run unless ``fresh``) and collect its :class:`Result`."""
    tag = module if rev is None else f"{module}@{rev}"
    work = ROOT / "build" / "mutation" / tag.replace("/", "_")
    if fresh:
        shutil.rmtree(work, ignore_errors=True)
    if not (work / "mutants").is_dir():
        layout(work, module, spec, rev)
    elif rev is None:  # resuming: the current tests (mutmut re-tests the survivors of functions new tests cover)
        shutil.rmtree(work / "tests")
        shutil.copytree(ROOT / "tests", work / "tests", ignore=shutil.ignore_patterns("__pycache__"))
    with open(work / "run.log", "a") as log:  # mutmut's progress, for a look while it runs
        done = subprocess.run(["nice", "-n", "10", sys.executable, "-m", "mutmut", "run", "--max-children",
                               str(max_children)], cwd=work, check=False, stdout=log, stderr=subprocess.STDOUT,
                              env=dict(os.environ, **_ENV))
    if done.returncode != 0:  # e.g. a selected test fails on the unmutated code: no statuses to report
        tail = (work / "run.log").read_text(errors="replace").replace("\r", "\n").strip().splitlines()[-15:]
        raise SystemExit(f"mutation: mutmut run for {module} stopped (exit {done.returncode}); "
                         f"{work / 'run.log'} ends:\n" + "\n".join(tail))
    return collect(module, work)


#: ``mutmut show`` for many mutants in one process (one ``mutmut show`` call costs an interpreter start and a
#: parse of the mutated module: seconds each, half an hour for a module's few hundred survivors)
_SHOW_ALL = """
import json, sys
from mutmut.__main__ import find_mutant
from mutmut.mutation.diff_apply import get_diff_for_mutant
paths, out = {}, {}
for name in json.load(sys.stdin):
    module = name.rsplit(".", 1)[0]
    if module not in paths:
        paths[module] = find_mutant(name).path
    out[name] = get_diff_for_mutant(name, path=paths[module])
json.dump(out, sys.stdout)
"""


def show_all(work, names):
    """name -> unified diff of each mutant in ``names`` (what ``mutmut show NAME`` prints), one process."""
    if not names:
        return {}
    done = subprocess.run([sys.executable, "-c", _SHOW_ALL], cwd=work, input=json.dumps(list(names)),
                          capture_output=True, text=True, check=True, env=dict(os.environ, **_ENV))
    return json.loads(done.stdout)


def collect(module, work):
    """Statuses of every mutant of a finished (or interrupted) run in ``work``, and the survivors' diffs."""
    res = Result(module)
    out = _mutmut(work, "results", "--all", "true").stdout
    for line in out.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            res.statuses[name] = status.strip()
    judged = [e for e in equivalents() if e.module == module]
    res.diffs = show_all(work, [n for n, s in res.statuses.items() if s not in ("killed", "timeout")])
    for name, diff in res.diffs.items():
        removed, added = diff_lines(diff)
        fn = function_of(name)
        for e in judged:
            if e.function == fn and e.before == removed and e.after == added:
                res.equivalent[name] = e.reason
                break
    return res


def main(argv=None):
    table = modules()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--module", action="append", help=f"one of {', '.join(table)} or all (repeatable)")
    ap.add_argument("--list", action="store_true", help="list the modules, their sources and tests")
    ap.add_argument("--rev", help="mutate and test the sources and tests of this git revision")
    ap.add_argument("--max-children", type=int, default=2, help="mutants tested in parallel (default 2)")
    ap.add_argument("--fresh", action="store_true", help="discard a previous run of the module")
    ap.add_argument("--survivors", action="store_true", help="print the non-equivalent survivors' diffs")
    ap.add_argument("--collect-only", action="store_true", help="report a previous run without running mutmut")
    args = ap.parse_args(argv)
    if args.list:
        for name, spec in table.items():
            print(f"{name}: {' '.join(spec['source'])}  <-  {' '.join(spec['tests'])}")
        return 0
    names = [m for a in (args.module or []) for m in (table if a == "all" else [a])]
    unknown = [m for m in names if m not in table]
    if not names or unknown:
        ap.error(f"--module: {', '.join(unknown) or 'missing'}; known: {', '.join(table)}, all")
    results = []
    print(HEADER, flush=True)
    for name in names:
        if args.collect_only:
            tag = name if args.rev is None else f"{name}@{args.rev}"
            res = collect(name, ROOT / "build" / "mutation" / tag.replace("/", "_"))
        else:
            res = run(name, table[name], args.max_children, args.rev, args.fresh)
        results.append(res)
        print(res.row(), flush=True)
    if args.survivors:
        for res in results:
            for diff in res.survivors.values():
                print(f"\n{diff.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
