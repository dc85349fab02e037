"""One tiny store for every figure test: the real experiment files with small sizes, run once per session.

The copy of conf/ keeps each experiment file's swept values and replaces only the sizes (iterations,
samples, repeats, evaluation samples) and, for the broken joint, the rule's tolerances, so that the
figures' selection, statistics and drawing run on a store made in seconds.  Tests that use it get
$MPADAPT_CONF pointing at the copy for their duration.
"""

import os

# One BLAS thread: the tiny problems are 2-30 dimensional, and OpenBLAS's thread pool on 2 shared cores made
# each triangular solve ~5x slower (measured: fig3_2's tiny sweep 26 s -> 5 s).  Set before numpy loads.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import contextlib  # noqa: E402
import fcntl  # noqa: E402
import functools  # noqa: E402
import shutil  # noqa: E402
from collections.abc import Mapping  # noqa: E402

import pytest  # noqa: E402
import yaml  # noqa: E402

from mpadapt import experiment  # noqa: E402
from mpadapt.experiment import normalise, run_one  # noqa: E402
from mpadapt.experiments.report import _Frozen  # noqa: E402
from mpadapt.experiments.sweeps import CONF, load_sweep, sweep_configs  # noqa: E402
from mpadapt.store import Store  # noqa: E402

#: per experiment file: keys to replace (``params`` replaces swept values)
TINY = {
    "fig2_1": {"n_iterations": 4, "n_samples": 40, "repeats": 2, "eval_samples": 100},
    "fig3_1": {},
    "fig3_2": {"repeats": 3, "eval_samples": 20, "params": {"n_iterations": "10,20"}},
    "fig3_3": {"n_iterations": 3, "n_samples": 30},
    "fig3_4": {"n_iterations": 4, "n_samples": 40, "repeats": 2, "eval_samples": 100},
    "fig4_1": {"n_iterations": 3, "n_samples": 30, "repeats": 3, "eval_samples": 60},
    "fig4_1_gamma": {"n_iterations": 3, "n_samples": 30, "repeats": 2, "eval_samples": 60,
                     "params": {"gamma": "0,0.01,0.3"}},
    "fig4_1_estimators": {"n_iterations": 3, "n_samples": 30, "repeats": 1, "eval_samples": 60},
    "fig4_2": {"n_iterations": 2, "n_samples": 30, "repeats": 1, "eval_samples": 60,
               "report": {"ours_rule": "lowest_kl_reaching_goal", "goal_distance": 10.0, "start_deviation": 10.0}},
    "fig4_5": {"n_iterations": 2, "n_samples": 40, "repeats": 2, "eval_samples": 40},
    # the activation ablation: half its factorial (the cost fixed at 0), at sizes no other tiny sweep has, so
    # that the tests selecting a study's runs by its sizes do not see them
    "activations_wipe": {"n_iterations": 2, "n_samples": 36, "repeats": 2, "eval_samples": 40,
                         "params": {"task.activation_cost": "0"}},
    "activations_obstacle": {"n_iterations": 3, "n_samples": 32, "repeats": 1, "eval_samples": 60,
                             "params": {"task.activation_cost": "0"}},
    "activations_broken": {"n_iterations": 2, "n_samples": 32, "repeats": 1, "eval_samples": 60,
                           "params": {"task.activation_cost": "0"}},
    "methods": {},
}

#: per option file of a config group that an experiment sweeps (conf/<group>/<option>.yaml): keys to replace
#: (a mapping value, e.g. ``algorithm``, is merged into the file's)
TINY_OPTIONS = {
    "comparison/scene/obstacle": {"n_iterations": 3, "n_samples": 30, "repeats": 2, "eval_samples": 60},
    "comparison/scene/broken_joint": {"n_iterations": 2, "n_samples": 30, "repeats": 2, "eval_samples": 60},
    "comparison/scene/table_wipe": {"n_iterations": 2, "n_samples": 40, "repeats": 2, "eval_samples": 40},
    "comparison/method/cpromp": {"algorithm": {"max_outer": 1, "sub_iters": 3, "step_stride": 40}},
}


def shrink(conf, name, sizes):
    """Rewrite ``conf/experiment/<name>.yaml`` with ``sizes`` (``params`` updates the swept values)."""
    path = conf / "experiment" / f"{name}.yaml"
    head, body = path.read_text().split("\n", 1)  # keep "# @package _global_"
    data = yaml.safe_load(body)
    sizes = dict(sizes)
    if "params" in sizes:
        data["hydra"]["sweeper"]["params"].update(sizes.pop("params"))
    data.update(sizes)
    path.write_text(head + "\n" + yaml.safe_dump(data, sort_keys=False))


def shrink_option(conf, option, sizes):
    """Rewrite ``conf/<option>.yaml`` (an option of a config group, e.g. ``comparison/scene/obstacle``) with
    ``sizes``."""
    path = conf / f"{option}.yaml"
    head, body = path.read_text().split("\n", 1)  # keep "# @package _global_"
    data = yaml.safe_load(body)
    for key, value in sizes.items():
        if isinstance(value, dict):
            data.setdefault(key, {}).update(value)
        else:
            data[key] = value
    path.write_text(head + "\n" + yaml.safe_dump(data, sort_keys=False))


def _tiny_runs(root):
    """[(cfg, repeat)]: every run of every sweep of TINY into ``root``, once per run id, in TINY's order (the first
    sweep that names a run writes it, so its manifest's experiment is the same as in a serial build)."""
    runs = {}
    for name in TINY:
        sweep = load_sweep(name)
        for raw in sweep_configs(name, results_dir=str(root), verbose=0):
            cfg = normalise(raw)
            for rep in range(int(raw.get("repeats", sweep.repeats))):  # a case of a group sweep has its own
                runs.setdefault(experiment.run_id(cfg, rep), (cfg, rep))
    return list(runs.values())


def _run_throwaway(cfg, repeat, conf):
    """run_one into a throw-away store: no fsync (durability is tests/core/test_store_faults.py's) and package
    versions looked up once (importlib.metadata per run); together about 40 % of the build.  Restores both."""
    saved = os.fsync, experiment.package_versions, os.environ.get("MPADAPT_CONF")
    os.fsync, experiment.package_versions = (lambda fd: None), functools.cache(experiment.package_versions)
    os.environ["MPADAPT_CONF"] = conf
    try:
        run_one(cfg, repeat, wait=True)
    finally:
        os.fsync, experiment.package_versions = saved[:2]
        if saved[2] is None:
            os.environ.pop("MPADAPT_CONF", None)
        else:
            os.environ["MPADAPT_CONF"] = saved[2]


def _build(root):
    """Run every sweep of TINY (with $MPADAPT_CONF at the shrunk copy) into ``root``, on both cores."""
    from joblib import Parallel, delayed

    conf = os.environ["MPADAPT_CONF"]
    Parallel(n_jobs=2)(delayed(_run_throwaway)(cfg, rep, conf) for cfg, rep in _tiny_runs(root))


def _inputs_key():
    """str: hash of what the tiny store depends on (mpadapt's sources, conf/, this file, the numeric packages)."""
    import hashlib
    from importlib import metadata
    from pathlib import Path

    package = Path(experiment.__file__).resolve().parent
    h = hashlib.sha256()
    for folder, pattern in ((package, "*.py"), (Path(CONF), "*.yaml")):
        for path in sorted(folder.rglob(pattern)):
            if "experiments" in path.relative_to(folder).parts[:1]:
                continue  # the figure modules only read the store
            h.update(str(path.relative_to(folder)).encode() + path.read_bytes())
    h.update(Path(__file__).read_bytes())
    for name in ("numpy", "scipy", "pandas", "pyarrow"):
        h.update(f"{name}={metadata.version(name)}".encode())
    return h.hexdigest()[:16]


@contextlib.contextmanager
def _build_lock(kept):
    """An exclusive flock beside ``kept`` (nothing to lock when there is nowhere to keep the store)."""
    if kept is None:
        yield
        return
    kept.parent.mkdir(parents=True, exist_ok=True)
    with open(kept.with_name(f".{kept.name}.lock"), "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield


@pytest.fixture(scope="session")
def tiny_env(tmp_path_factory, request):
    """(Store, conf folder): every sweep of TINY run into one store (its runs_frame read once, as the report does).

    The store is kept in pytest's cache folder under a hash of everything it depends on (:func:`_inputs_key`),
    so a second session copies it instead of making it again; MPADAPT_TEST_FRESH=1 (or ``-p no:cacheprovider``)
    makes it afresh.
    """
    conf = tmp_path_factory.mktemp("conf") / "conf"
    shutil.copytree(CONF, conf)
    for name, sizes in TINY.items():
        shrink(conf, name, sizes)
    for option, sizes in TINY_OPTIONS.items():
        shrink_option(conf, option, sizes)
    root = tmp_path_factory.mktemp("store") / "store"
    old = os.environ.get("MPADAPT_CONF")
    os.environ["MPADAPT_CONF"] = str(conf)
    cache = getattr(request.config, "cache", None)
    kept = None  # where a finished store is kept for the next session, or for the other xdist workers of this one
    if cache is not None and not os.environ.get("MPADAPT_TEST_FRESH"):
        kept = cache.mkdir("mpadapt_tiny_store") / _inputs_key()
    elif os.environ.get("PYTEST_XDIST_WORKER"):
        kept = tmp_path_factory.getbasetemp().parent / "mpadapt_tiny_store"  # shared by this session's workers
    try:
        with _build_lock(kept):  # one xdist worker builds (on both cores); the others wait and copy
            if kept is not None and (kept / "complete").is_file():
                shutil.copytree(kept / "store", root)
            else:
                _build(root)
                if kept is not None:  # keep a copy; a concurrent session may have kept one first
                    tmp = kept.with_name(f".{kept.name}.{os.getpid()}")
                    shutil.rmtree(tmp, ignore_errors=True)
                    shutil.copytree(root, tmp / "store")
                    (tmp / "complete").write_text("")
                    try:
                        os.replace(tmp, kept) if not kept.exists() else shutil.rmtree(tmp)
                    except OSError:
                        shutil.rmtree(tmp, ignore_errors=True)
                    if cache is not None:  # the stores of earlier sources are never read again (122 MB each)
                        for stale in kept.parent.iterdir():
                            if stale.name != kept.name and not stale.name.startswith("."):
                                shutil.rmtree(stale, ignore_errors=True)
    finally:
        if old is None:
            os.environ.pop("MPADAPT_CONF", None)
        else:
            os.environ["MPADAPT_CONF"] = old
    yield _Frozen(Store(root)), conf
    # This worker's copies go when its tests are done, while the other worker still runs: pytest would delete them
    # only at the exit of a session three sessions later, with everything else of this one (most of its files).
    shutil.rmtree(root.parent, ignore_errors=True)
    shutil.rmtree(conf.parent, ignore_errors=True)


def _draw(entry, store):
    """What ``entry`` returns, or the CannotDraw it raised (e.g. no MuJoCo render in this process)."""
    from mpadapt.experiments import CannotDraw

    try:
        return entry.func(store)
    except CannotDraw as exc:
        return exc


class _Drawn(Mapping):
    """name -> what registered entry ``name`` returns on the tiny store, drawn on first use and kept.

    Every xdist worker draws only the entries its own tests read (drawing all 29 took about 9 s in each worker).
    """

    def __init__(self, store, conf):
        from mpadapt.experiments import registry

        self._entries, self._store, self._conf, self._out = registry(), store, str(conf), {}

    def __getitem__(self, name):
        if name not in self._out:
            entry = self._entries[name]  # KeyError for a name that is not registered
            old = os.environ.get("MPADAPT_CONF")
            os.environ["MPADAPT_CONF"] = self._conf
            try:
                self._out[name] = _draw(entry, self._store)
            finally:
                if old is None:
                    os.environ.pop("MPADAPT_CONF", None)
                else:
                    os.environ["MPADAPT_CONF"] = old
        return self._out[name]

    def __iter__(self):
        return iter(self._entries)

    def __len__(self):
        return len(self._entries)

    def clear(self):
        """Drop every drawn figure and table."""
        self._out.clear()


@pytest.fixture(scope="session")
def drawn(tiny_env):
    """name -> what every registered entry returns on the tiny store (a Mapping), each drawn once per session
    when a test first reads it.

    Figures are matplotlib Figures, tables DataFrames; tests read them (a test that changes one must copy it).
    """
    figures = _Drawn(*tiny_env)
    yield figures
    # The figures go now, not when the last reference to the mapping does: a frame of the MuJoCo import kept the
    # mapping alive to the end of the session, and pytest's five closing gc.collect() calls then walked its
    # ~230,000 matplotlib objects (about 0.2 s each, at the end of every run).
    figures.clear()


@pytest.fixture
def tiny(tiny_env, monkeypatch):
    """(Store, conf folder) of the tiny store, with $MPADAPT_CONF set to its conf for this test."""
    monkeypatch.setenv("MPADAPT_CONF", str(tiny_env[1]))
    return tiny_env


@pytest.fixture
def small(tiny):
    """The tiny Store alone."""
    return tiny[0]
