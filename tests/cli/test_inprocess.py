"""The CLI's rough edges, tested in-process through its entry function ``cli.main.main`` (no subprocesses).

Messages that come from the library are matched on the key and the value, not on their exact wording.
"""

import os
import re
import stat
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mpadapt.cli.errors import CliError
from mpadapt.cli.main import main
from mpadapt.cli.run import CONF_DIR
from mpadapt.cli.sweep import jobs
from mpadapt.cli.validate import validate
from mpadapt.experiment import KEYS, run_one
from mpadapt.store import Store

TINY = ["task=toy_gamma", "n_iterations=2", "n_samples=20", "eval_samples=20", "verbose=0"]


def cli(args, capsys):
    """(exit code, stdout, stderr lines) of ``mpadapt ARGS`` run in this process."""
    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, [line for line in err.splitlines() if line.strip()]


@pytest.fixture
def env_results(tmp_path, monkeypatch):
    results = tmp_path / "results"
    monkeypatch.setenv("MPADAPT_RESULTS", str(results))
    return results


def _make(root, *overrides, repeats=1):
    """Make the runs of ``overrides`` into ``root`` in this process (library only); return their configs."""
    out = []
    for raw in jobs([*TINY, f"results_dir={root}", *overrides], CONF_DIR):
        cfg = validate(raw)
        for rep in range(repeats):
            run_one(cfg, rep)
        out.append(cfg)
    return out


@pytest.fixture(scope="module")
def small_store(tmp_path_factory):
    """Two adapter runs (gamma 0 and 1), one REPS run, and one run of fig3_3's sweep (gamma 0)."""
    root = tmp_path_factory.mktemp("store") / "results"
    _make(root, "gamma=0")
    _make(root, "gamma=1")
    _make(root, "algorithm=reps", "gamma=0")
    for raw in jobs(["+experiment=fig3_3", "gamma=0", "verbose=0", "n_iterations=20", f"results_dir={root}"],
                    CONF_DIR):
        run_one(validate(raw), 0)
    return root


BAD = [
    (["gama=1"], r"gama is not a config key; did you mean gamma\?"),
    (["+gama=1"], r"gama is not a config key; did you mean gamma\?"),
    (["n_sample=10"], r"n_sample is not a config key; did you mean n_samples\?"),
    (["task.typo=3"], r"task\.typo is not a key of task 'toy_gamma'"),
    (["task.optimun=[1,1]"], r"task\.optimun is not a key of task 'toy_gamma'; did you mean optimum\?"),
    (["+task.typo=3"], r"task\.typo is not a key of task 'toy_gamma'; known: optimum"),
    (["algorithm.foo=1"], r"algorithm\.foo is not a key of algorithm=adapter; known: .*reward_estimator"),
    (["+algorithm.foo=1"], r"algorithm\.foo is not a key of algorithm=adapter; known: .*reward_estimator"),
    (["algorithm=reps", "+algorithm.delta_a=0.1"], r"algorithm\.delta_a is not a key of algorithm=reps"),
    (["+experiment=fig3_3"], r"fig3_3 defines a sweep of 6 jobs; add -m"),
    (["gamma=0,1"], r"gamma=0,1 is a sweep; add -m"),
    (["task=nope"], r"task='nope' is unknown; known: .*toy_gamma"),
    (["+experiment=nope"], r"experiment='nope' is unknown; known: .*fig3_3"),
    (["task=hole_reech"], r"task='hole_reech' is unknown; did you mean hole_reach\?; known: combination, "),
    (["algorithm=rep"], r"algorithm='rep' is unknown; did you mean reps\?; known: adapter, cmaes, conditioning, "
                        r"cpromp, reps$"),
    (["+experiment=fig41"], r"experiment='fig41' is unknown; did you mean fig4_1\?; known: "),
    (["gamma=-1"], r"gamma=-1 is out of range; allowed: a number in \[0, 1e\+100\]"),
    (["gamma=1e300"], r"gamma=1e\+300 is out of range; allowed: a number in \[0, 1e\+100\]"),
    (["gamma=abc"], r"gamma='abc' is not a number"),
    (["gamma=null"], r"gamma=null is not a number; allowed: a number in \[0, 1e\+100\]"),
    (["n_samples=true"], r"n_samples=true is not a number; allowed: an integer >= 2"),
    (["-x"], r"option -x is unknown; known: -m/--multirun \(a sweep\), --results-dir PATH, --help"),
    (["--multi-run", "gamma=0,1"], r"option --multi-run is unknown"),
    (["gamma=1", "gamma=2"], r"gamma is given twice \(gamma=1, gamma=2\); give it once"),
    (["-m", "seed=0,1", "+seed=2"], r"seed is given twice \(seed=0,1, \+seed=2\)"),
    (["epsilon=0"], r"epsilon=0 is out of range; allowed: a number > 0"),
    (["delta=1"], r"delta=1 is out of range; allowed: a number in \[0, 1\)"),
    (["n_samples=1"], r"n_samples=1 is out of range; allowed: an integer >= 2"),
    (["n_iterations=0"], r"n_iterations=0 is out of range; allowed: an integer >= 1"),
    (["n_jobs=0"], r"n_jobs=0 is not allowed; allowed: an integer >= 1, or -1"),
    (["-m", "gamma=0,-1"], r"gamma=-1 is out of range"),
    (["results_dir=/proc/mpadapt-no"], r"results_dir='/proc/mpadapt-no' is not writable"),
    (["--results-dir", "/proc/mpadapt-no"], r"results_dir='/proc/mpadapt-no' is not writable"),
    (["--results-dir=/proc/mpadapt-no"], r"results_dir='/proc/mpadapt-no' is not writable"),
    (["algorithm.expectation_term=maybe"], r"expectation_term='maybe' is not allowed; allowed: true or false"),
    (["algorithm.delta_a=1.5"], r"algorithm\.delta_a=1\.5 is out of range; allowed: a number in \[0, 1\)"),
    (["algorithm.reward_estimator=best"], r"reward_estimator='best'.*joint"),  # the Adapter's own check
    (["task=hole_reach", "task.use_activation=false"], r"adapter.*activations.*hole_reach"),  # build_optimizer's
    (["task=hole_reach", "task.hole_width=0.9"], r"hole_width=0\.9"),
    (["gamma=["], r"cannot parse the overrides"),
    (["--config-name", "other"], r"option --config-name is not supported"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_run_input_is_one_line_exit_2_and_writes_nothing(env_results, capsys, args, message):
    code, out, err = cli(["run", *args, "n_iterations=1" if "n_iterations=0" not in args else "seed=0"], capsys)
    assert code == 2
    assert len(err) == 1 and err[0].startswith("mpadapt: error: "), err
    assert re.search(message, err[0]), err[0]
    assert not env_results.exists()


def test_plus_unknown_key_would_have_made_a_new_run_without_the_check():
    """``+gama=1`` composes (Hydra appends the key); the library's check is what refuses it."""
    (raw,) = jobs(["+gama=1"], CONF_DIR)
    assert raw["gama"] == 1
    with pytest.raises(ValueError, match=r"gama .*did you mean gamma"):
        from mpadapt.experiment import normalise

        normalise(raw)


def test_experiment_with_a_command_line_value_for_its_swept_key_needs_no_m(env_results, capsys):
    """``+experiment=fig3_3 gamma=1`` is a single job: the check passes it on (help shows that job)."""
    from mpadapt.cli.sweep import prevalidate

    (cfg,) = prevalidate(["+experiment=fig3_3", "gamma=1"], CONF_DIR)
    assert cfg["gamma"] == 1.0 and cfg["experiment"] == "fig3_3"


def test_help_has_one_line_per_key_with_meaning_allowed_and_default(env_results, capsys):
    code, out, _ = cli(["run", "--help"], capsys)
    assert code == 0
    lines = out.splitlines()
    for key, spec in KEYS.items():
        (line,) = [ln for ln in lines if ln.strip().startswith(f"{key}:") and "default " in ln]
        assert spec.meaning in line and spec.allowed in line, line
    assert any("gamma:" in ln and "[a number in [0, 1e+100]; default 0.0]" in ln for ln in lines)
    assert any(ln.strip().startswith("task: ") and "toy_gamma" in ln for ln in lines)
    assert any(ln.strip().startswith("experiment: ") and "fig3_3" in ln for ln in lines)
    assert any("algorithm.reward_estimator:" in ln and "joint | mean" in ln for ln in lines)
    code, out, _ = cli(["run", "task=hole_reach", "gamma=0.5", "--help"], capsys)
    assert "task.hole_width:" in out and "default 0.0; now 0.5" in out
    code, out, _ = cli(["--help"], capsys)
    assert code == 0 and all(w in out for w in ("run", "ls", "report"))


def test_help_says_where_the_settings_come_from_and_a_custom_tasks_parameters(env_results, capsys):
    _, out, _ = cli(["run", "+experiment=fig4_1", "gamma=0.05", "--help"], capsys)
    assert ("  experiment fig4_1: conf/experiment/fig4_1.yaml over conf/config.yaml's defaults, then the command "
            "line (gamma=0.05)") in out.splitlines()
    assert "mpadapt run +experiment=fig4_1 gamma=0.01" in out and "default 20; now 40" in out  # n_iterations
    _, out, _ = cli(["run", "task=hole_reach", "--help"], capsys)
    assert "conf/config.yaml's defaults and the command line: not a thesis study's settings" in out
    assert "mpadapt run +experiment=fig4_1 gamma=0.05   # one setting of a thesis study" in out
    _, out, _ = cli(["run", "task=custom", "task.target=mpadapt.tasks.toy:ToyGamma", "task.params.target_std=0.5",
                     "--help"], capsys)
    lines = out.splitlines()
    head = lines.index("== task.params.* keys of task.target=mpadapt.tasks.toy:ToyGamma (its keyword arguments) ==")
    params = [ln.split(":")[0].strip() for ln in lines[head + 1:lines.index("", head)]]
    import inspect

    from mpadapt.tasks.toy import ToyGamma

    assert params == [f"task.params.{k}" for k in inspect.signature(ToyGamma).parameters]
    assert any(ln.startswith("  task.params.target_std:") and "; now 0.5]" in ln for ln in lines)


# --------------------------------------------------------------------------------------------- ls


def test_ls_shows_algorithm_n_samples_experiment_and_filters_by_short_form(small_store, capsys):
    code, out, _ = cli(["ls", f"--results-dir={small_store}", "--csv"], capsys)
    assert code == 0
    from io import StringIO

    table = pd.read_csv(StringIO(out))
    assert {"algorithm", "n_samples", "experiment"} <= set(table.columns)
    assert sorted(table["algorithm"]) == ["adapter", "adapter", "adapter", "reps"]
    assert sorted(table["n_samples"]) == [20, 20, 20, 200]
    assert list(table["experiment"].dropna()) == ["fig3_3"]
    code, out, _ = cli(["ls", f"results_dir={small_store}", "algorithm=reps"], capsys)
    assert code == 0 and "1 run in" in out and " reps " in out and "adapter" not in out
    code, out, _ = cli(["ls", "--results-dir", str(small_store), "algorithm=adapter", "gamma=0", "--csv"], capsys)
    assert len(pd.read_csv(StringIO(out))) == 2


def test_ls_unknown_filter_key_suggests_the_nearest(small_store, capsys):
    code, _, err = cli(["ls", f"results_dir={small_store}", "algoritm=reps"], capsys)
    assert code == 2 and len(err) == 1 and "did you mean algorithm?" in err[0]


def test_ls_says_which_filter_matched_nothing_and_what_the_store_has(small_store, capsys):
    code, out, _ = cli(["ls", f"results_dir={small_store}", "task=nosuch"], capsys)
    assert code == 0 and out.strip() == (f"no runs in {small_store} matching task=nosuch: task=nosuch matches none "
                                         "of the 4 runs (task.name there: toy_gamma)")
    code, out, _ = cli(["ls", f"results_dir={small_store}", "algorithm=adapter", "seed=99"], capsys)
    assert re.search(r": seed=99 matches none of the 3 runs left \(seed there: [\d, ]+\)$", out.strip()), out
    code, _, err = cli(["ls", f"results_dir={small_store}", "task=nosuch", "gammma=1"], capsys)  # every key checked
    assert code == 2 and "did you mean gamma?" in err[0]


def test_ls_hint_lists_numbers_in_numeric_order_and_list_valued_keys():
    """The values of a key in the hint: numbers sorted as numbers, lists (task.obstacle) as text, no crash."""
    from mpadapt.cli.ls import _values_there

    gammas = pd.Series([10.0, 0.001, 0.1, 1e-05, None])
    assert _values_there("gamma", gammas) == " (gamma there: 1e-05, 0.001, 0.1, 10.0)"
    lists = pd.Series([[0.3, 0.5], [0.3, 0.5], [0.1, 0.2]], dtype=object)
    assert _values_there("task.obstacle", lists) == " (task.obstacle there: [0.1, 0.2], [0.3, 0.5])"
    assert _values_there("task.x", pd.Series([None, None], dtype=object)) == " (none of them has task.x)"
    many = pd.Series(range(12))
    assert _values_there("seed", many).endswith("7, ... (12 values))")


@pytest.mark.parametrize("command", ["ls", "report"])
def test_ls_and_report_on_a_missing_folder_or_a_file_name_the_path(tmp_path, capsys, command):
    missing = tmp_path / "nope"
    for spelling in ([f"results_dir={missing}"], ["--results-dir", str(missing)]):
        code, out, err = cli([command, *spelling], capsys)
        assert code == 2 and len(err) == 1 and f"results_dir={str(missing)!r} does not exist" in err[0], err
    afile = tmp_path / "file"
    afile.write_text("x")
    code, out, err = cli([command, f"results_dir={afile}"], capsys)
    assert code == 2 and len(err) == 1 and f"{str(afile)!r} is not a folder" in err[0]
    assert not missing.exists()


def test_ls_on_an_empty_folder_says_no_runs(tmp_path, capsys):
    code, out, _ = cli(["ls", f"results_dir={tmp_path}"], capsys)
    assert code == 0 and out.startswith(f"no runs in {tmp_path}")


# ----------------------------------------------------------------------------------------- report


def test_report_writes_through_the_store_with_either_spelling(small_store, capsys):
    code, out, err = cli(["report", f"results_dir={small_store}", "--only", "fig3_3"], capsys)
    assert code == 0, err
    png = small_store / "report" / "fig3_3.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (small_store / "report" / "fig3_3.pdf").is_file()
    assert not [p for p in (small_store / "report").iterdir() if p.name.startswith(".")]  # no temporary files
    before = png.stat().st_mtime_ns
    code, out, err = cli(["report", "--results-dir", str(small_store), "--only", "fig3_3"], capsys)
    assert code == 0 and png.stat().st_mtime_ns >= before
    assert out.splitlines()[0] == f"report: nothing changed; fig3_3 kept in {small_store}/report/; open " \
        f"{small_store}/report/index.html"


def test_report_on_a_read_only_store_is_one_line_exit_1(small_store, tmp_path, capsys):
    import shutil

    ro = tmp_path / "ro"
    shutil.copytree(small_store, ro)
    shutil.rmtree(ro / "report", ignore_errors=True)
    (ro / "report").write_text("")  # a file where the report folder goes: unwritable, also for root
    code, out, err = cli(["report", f"results_dir={ro}", "--only", "fig3_3"], capsys)
    assert code == 1 and len(err) == 1, err
    assert err[0].startswith("mpadapt: error: cannot write ") and str(ro / "report" / "fig3_3.png") in err[0]
    if os.geteuid() != 0:  # permissions bind only other users
        (ro / "report").unlink()
        os.chmod(ro, stat.S_IRUSR | stat.S_IXUSR)
        try:
            code, out, err = cli(["report", f"results_dir={ro}", "--only", "fig3_3"], capsys)
            assert code == 1 and len(err) == 1 and "cannot write" in err[0]
        finally:
            os.chmod(ro, stat.S_IRWXU)


def test_report_tables_print_blanks_for_nan(tmp_path):
    """What the report writes for a table: NaN is an empty cell in .md (e.g. pi_d's gamma in table4_1)."""
    from mpadapt.cli.report import write_entry
    from mpadapt.experiments import Entry

    entry = Entry("t", "table", None, "mpadapt run ...")
    frame = pd.DataFrame({"policy": ["pi_d", "ours"], "gamma": [np.nan, 0.01234567]})
    (csv, md) = write_entry(entry, frame, Store(tmp_path))
    assert md == tmp_path / "report" / "t.md"
    assert md.read_text().splitlines()[2:] == ["| pi_d |  |", "| ours | 0.01235 |"]
    assert "nan" not in md.read_text()


def test_the_documented_keys_are_the_configs_keys():
    """mpadapt.experiment.KEYS (checks and --help) and conf/config.yaml name the same top-level keys."""
    (raw,) = jobs([], CONF_DIR)
    assert set(raw) - {"task", "algorithm"} == set(KEYS)


def test_run_eta_leaves_out_the_set_up_and_counts_the_evaluation():
    """Set-up 10 s, then 1 s per iteration, evaluation worth 2 iterations: after 4 of 20, 16 + 2 = 18 s are left."""
    from mpadapt.cli.progress import Progress

    now = [0.0]
    progress = Progress(verbose=0, eval_ratio=2.0, clock=lambda: now[0])
    for it in range(1, 5):
        now[0] = 10.0 + it
        progress.iteration("r", it, 20, {"reward_max": 0.0})
    assert progress.left_s(4, 20, now[0]) == pytest.approx(18.0)


def test_run_eta_prices_the_evaluation_by_the_measured_sampling_time():
    """Iterations of 1 s: 0.5 s sampling-and-evaluate, 0.3 s update, 0.2 s diagnostics.  The post-hoc evaluation
    is 10 iterations' worth of samples (eval_ratio) for 4 policies: 10 * 0.5 + 4 * 0.2 = 5.8 s after the last one,
    and 16 + 5.8 s after iteration 4 of 20 (the issue's 20 % point; the run's true remainder by construction)."""
    from mpadapt.cli.progress import Progress

    now = [0.0]
    progress = Progress(verbose=0, eval_ratio=10.0, clock=lambda: now[0])
    for it in range(1, 5):
        now[0] = 10.0 + it
        progress.iteration("r", it, 20, {"reward_max": 0.0, "evaluate_s": 0.5, "update_s": 0.3})
    assert progress.left_s(4, 20, now[0]) == pytest.approx(21.8)
    assert progress.left_s(20, 20, now[0]) == pytest.approx(5.8)


def test_runner_times_sampling_and_update_within_each_iteration():
    """evaluate_s and update_s are positive and never exceed the iteration's own wall time."""
    from mpadapt.runner import execute

    res = execute({"name": "toy_gamma"}, {"name": "adapter"}, 0.0, 0.5, 0.5, 0.0, 30, 4, 0, 0, eval_samples=10)
    walls = [0.0] + [m["wall_s"] for m in res.metrics]
    for m, before in zip(res.metrics, walls, strict=False):
        assert 0 < m["evaluate_s"] and 0 < m["update_s"]
        assert m["evaluate_s"] + m["update_s"] <= m["wall_s"] - before + 1e-9


def test_report_takes_results_dir_after_only(small_store, capsys):
    code, out, err = cli(["report", "--only", "fig3_3", f"results_dir={small_store}"], capsys)
    assert code == 0 and (f"fig3_3 kept in {small_store}/report/" in out or "drew fig3_3 in" in out), (out, err)


def test_version_is_printed(capsys):
    """`mpadapt --version` prints the package version and exits 0."""
    from mpadapt import __version__
    from mpadapt.cli.main import main

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"mpadapt {__version__}"


_AT_NUMPY_IMPORT = """
import importlib.abc, os, sys
seen = []
class Spy(importlib.abc.MetaPathFinder):  # records the BLAS variable when numpy is first imported
    def find_spec(self, name, path=None, target=None):
        if name == "numpy" and not seen:
            seen.append(os.environ.get("OPENBLAS_NUM_THREADS"))
        return None
sys.meta_path.insert(0, Spy())
import mpadapt.cli.main as m
assert "numpy" not in sys.modules, "importing the CLI loaded numpy"
m.main(["ls", "--results-dir", sys.argv[1]])
import numpy  # noqa: E402,F401  (ls of an empty store loads no numpy; whatever loads it next sees the variables)
print(seen)
"""


@pytest.mark.parametrize("preset, wanted", [({}, "1"), ({"OPENBLAS_NUM_THREADS": "2"}, "1"),
                                            ({"OPENBLAS_NUM_THREADS": "1", "MPADAPT_BLAS_THREADS": "2"}, "2")])
def test_the_cli_sets_the_blas_threads_before_numpy_loads(tmp_path, preset, wanted):
    """In a fresh interpreter, OpenBLAS sees $MPADAPT_BLAS_THREADS (default 1) when numpy loads, whatever the shell
    had set: a pool limited after numpy loaded keeps a spinning thread, so the CLI must set it first."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS") and k != "MPADAPT_BLAS_THREADS"}
    out = subprocess.run([sys.executable, "-c", _AT_NUMPY_IMPORT, str(tmp_path)], capture_output=True, text=True,
                         env={**env, **preset}, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == repr([wanted])


_SCRIPT_AT_NUMPY_IMPORT = """
import importlib.abc, os, runpy, sys
class Spy(importlib.abc.MetaPathFinder):  # the BLAS and malloc variables when numpy is first imported, and stop
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            print([(os.environ.get("OPENBLAS_NUM_THREADS"), os.environ.get("MALLOC_MMAP_THRESHOLD_"))], flush=True)
            os._exit(0)
        return None
sys.meta_path.insert(0, Spy())
sys.argv = [sys.argv[1], "--help"]
try:
    runpy.run_path(sys.argv[0], run_name="__main__")
except SystemExit:
    pass
print([])  # numpy never imported
"""


@pytest.mark.parametrize("script", ["bench_hole_reach", "bench_kinematics", "bench_store", "bench_table_wipe",
                                    "profile_hot", "reps_pieces"])
def test_benchmark_scripts_prepare_the_process_as_the_cli_does(script):
    """Each timing script outside the CLI sets one BLAS thread (over the shell's 3) and the CLI's malloc threshold
    before numpy loads, so it measures the process that ``mpadapt`` runs."""
    import subprocess
    import sys

    from mpadapt.cli.main import MALLOC_ENV

    path = Path(__file__).resolve().parents[2] / "experiments" / "benchmarks" / f"{script}.py"
    env = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_") and k != "MPADAPT_BLAS_THREADS"}
    out = subprocess.run([sys.executable, "-c", _SCRIPT_AT_NUMPY_IMPORT, str(path)], capture_output=True, text=True,
                         env={**env, "OPENBLAS_NUM_THREADS": "3"}, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == repr([("1", str(MALLOC_ENV["MALLOC_MMAP_THRESHOLD_"]))])


def test_the_cli_runs_with_one_blas_thread_unless_told_otherwise(monkeypatch, capsys):
    """limit_blas_threads: 1 by default, $MPADAPT_BLAS_THREADS otherwise; a bad value is one line, exit 2."""
    from threadpoolctl import threadpool_info

    from mpadapt.cli.main import limit_blas_threads

    monkeypatch.delenv("MPADAPT_BLAS_THREADS", raising=False)
    limit_blas_threads()
    assert {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"} == {1}
    monkeypatch.setenv("MPADAPT_BLAS_THREADS", "two")
    code, _, err = cli(["ls"], capsys)
    assert code == 2 and err == ["mpadapt: error: MPADAPT_BLAS_THREADS='two' must be a whole number >= 1"]


@pytest.mark.parametrize("args, option", [(["report", "--out"], "--out"), (["bench", "--case", "reps", "--quick",
                                                                           "--results-dir"], "--results-dir")])
def test_an_unwritable_output_folder_is_refused_before_any_work(tmp_path, capsys, args, option):
    """report --out / bench --results-dir under a regular file: one line naming the option and path, exit 2."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code, out, err = cli([*args, str(blocker / "sub")], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith(f"mpadapt: error: {option} {blocker / 'sub'}")
    assert "cannot write there" in err[0] and out == ""


def test_an_output_folder_that_is_a_file_says_so(tmp_path, capsys):
    """report --out FILE: 'is a file, not a folder' (not the OS's 'File exists'), exit 2, the file untouched."""
    blocker = tmp_path / "a-file"
    blocker.write_text("keep")
    code, out, err = cli(["report", "--out", str(blocker)], capsys)
    assert code == 2 and err == [f"mpadapt: error: --out {blocker}: is a file, not a folder"] and out == ""
    assert blocker.read_text() == "keep"


def test_repeated_keys_are_refused_but_hydras_delete_then_add_is_not():
    from mpadapt.cli.sweep import _refuse_repeated_keys

    for ok in (["~gamma", "+gamma=1"], ["~gamma=0.0", "+gamma=1"], ["task=hole_reach", "task.hole_width=0.5"],
               ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"], ["+experiment=fig3_3", "gamma=1"]):
        _refuse_repeated_keys(ok)
    with pytest.raises(CliError, match=r"^task.params.x is given twice \(task.params.x=1, \+task.params.x=2\)"):
        _refuse_repeated_keys(["++task.params.x=1", "+task.params.x=2"])



def test_malloc_settings_go_to_the_environment_and_a_preset_value_wins(monkeypatch):
    """tune_malloc: the glibc thresholds (64 MiB mmap, 128 MiB trim) for the workers, unless already set."""
    from mpadapt.cli.main import MALLOC_ENV, tune_malloc

    monkeypatch.delenv("MALLOC_MMAP_THRESHOLD_", raising=False)
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "1048576")
    tune_malloc()
    assert os.environ["MALLOC_MMAP_THRESHOLD_"] == str(64 * 2**20) == str(MALLOC_ENV["MALLOC_MMAP_THRESHOLD_"])
    assert os.environ["MALLOC_TRIM_THRESHOLD_"] == "1048576"
    monkeypatch.setenv("MALLOC_MMAP_THRESHOLD_", "not-a-number")  # glibc would ignore it; so do we, silently
    tune_malloc()
    monkeypatch.delenv("MALLOC_MMAP_THRESHOLD_")
    monkeypatch.setenv("MPADAPT_MALLOC", "default")  # the opt-out sets nothing
    tune_malloc()
    assert "MALLOC_MMAP_THRESHOLD_" not in os.environ
