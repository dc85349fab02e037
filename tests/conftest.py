"""Test-wide settings, loaded by pytest before any test module (and so before numpy).

One BLAS thread: the test problems are 1-400 dimensional, and OpenBLAS's thread pool on 2 shared cores made
them several times slower (measured: the toy_traj1d optimiser test 1.31 s -> 0.17 s, Adapter tests 0.62 s -> 0.17 s
on a loaded machine).  Sweeps need no such setting: joblib's loky workers already get cores // n_jobs threads.
"""

import os
import sys

import pytest

# Bytecode caching for the test run even where the environment sets PYTHONDONTWRITEBYTECODE: each xdist worker
# imports (and pytest assertion-rewrites) mpadapt and the test modules again, and without the git-ignored
# __pycache__ folders every worker compiled them afresh on every run (measured: collection 8.6 s -> 4.7 s per
# process).  Only what is imported after this line is written; CLI subprocesses of the tests read it.
sys.dont_write_bytecode = False

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# Headless MuJoCo rendering (fig4_5_render) whichever test loads mujoco first; where EGL is missing the figure
# says "no render: ..." instead (tests/experiments/test_report_tiny.py accepts that).
os.environ.setdefault("MUJOCO_GL", "egl")

# Property tests (hypothesis): the same examples on every run and machine (derandomize: the examples follow from
# each test's source), no deadline (timings on a shared machine vary), no example database written to the
# working tree.  HYPOTHESIS_PROFILE=explore searches with fresh random examples instead.
try:
    from hypothesis import settings

    settings.register_profile("mpadapt", derandomize=True, deadline=None, database=None, print_blob=True)
    settings.register_profile("explore", deadline=None, database=None, max_examples=1000)
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "mpadapt"))
except ImportError:  # hypothesis is in the dev extra; without it the property tests are skipped
    pass


@pytest.fixture(autouse=True, scope="session")
def _hydra_compositions_memoised():
    """Each command line composed by Hydra once per test process (tests/compose_memo.py)."""
    from mpadapt.cli import sweep

    from .compose_memo import memoised

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(sweep, "_hydra_compose", memoised(sweep._hydra_compose))
        yield
