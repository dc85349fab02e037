"""Process tuning for mpadapt's processes: one BLAS thread and glibc malloc thresholds, set before numpy loads.

Every ``mpadapt`` command calls :func:`prepare_process` first; so do the benchmark scripts, and so may your
own scripts (``import mpadapt.process`` loads no numpy: ``mpadapt``'s ``__init__`` is lazy).
"""

from __future__ import annotations

import os
import sys

__all__ = ["BLAS_THREADS_ENV", "MALLOC_ENV", "limit_blas_threads", "tune_malloc", "prepare_process"]


#: BLAS threads per mpadapt process (override with this environment variable)
BLAS_THREADS_ENV = "MPADAPT_BLAS_THREADS"


def limit_blas_threads():
    """One BLAS thread per process, unless $MPADAPT_BLAS_THREADS says otherwise.

    mpadapt's matrices are at most a few hundred wide, where OpenBLAS's thread pool costs more than it gives, and
    on a shared machine its spinning threads make things far worse: one table-wiping run (400 parameters, 30 x
    500 samples) took 66 s with the default pool and 16 s with one thread, on 2 busy cores.  Parallelism comes
    from the processes instead (repeats and sweeps over the cores).  Child processes inherit the setting.
    """
    value = os.environ.get(BLAS_THREADS_ENV, "1")
    if not value.isdigit() or int(value) < 1:
        raise ValueError(f"{BLAS_THREADS_ENV}={value!r} must be a whole number >= 1")
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = value  # over a value the shell may have: BLAS reads it when numpy loads, after this
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=int(value), user_api="blas")  # for callers that loaded numpy already (tests)


#: glibc malloc settings of every mpadapt process (a value already in the environment wins)
MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": 64 << 20, "MALLOC_TRIM_THRESHOLD_": 128 << 20}


def tune_malloc():
    """Keep arrays of up to 64 MiB on the heap (glibc ``mallopt``), for this process and its children.

    An optimiser iteration allocates the same few arrays of 1-2 MB again and again (samples, normals,
    weighted covariances). glibc serves blocks above its mmap threshold (128 KiB, raised dynamically as
    blocks are freed) with fresh pages that fault in on first touch, so whether an iteration pays for them
    depends on the history of the heap: in one bench run the 50 x 2500 REPS iteration took 3.4-3.7 ms, and
    2.7 ms with these settings (400 x 500 tell 3-8 % less, a table-wiping iteration 5-15 % less). A fixed
    threshold of 64 MiB reuses freed blocks instead, and a trim threshold of 128 MiB keeps freed memory for
    the next iteration rather than returning it to the system. Worker processes read the variables when they
    start; this process applies them with ``mallopt``. Elsewhere than glibc, nothing happens; with
    ``MPADAPT_MALLOC=default``, neither (glibc keeps its dynamic thresholds).
    """
    if os.environ.get("MPADAPT_MALLOC") == "default":  # the opt-out: glibc's own (dynamic) thresholds
        return
    for var, value in MALLOC_ENV.items():
        os.environ.setdefault(var, str(value))
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        mallopt = ctypes.CDLL("libc.so.6").mallopt
        values = {var: int(os.environ[var]) for var in MALLOC_ENV}
    except (OSError, AttributeError, ValueError):  # not glibc, or a value that glibc would ignore as well
        return
    mallopt(-3, values["MALLOC_MMAP_THRESHOLD_"])  # M_MMAP_THRESHOLD
    mallopt(-1, values["MALLOC_TRIM_THRESHOLD_"])  # M_TRIM_THRESHOLD


def prepare_process():
    """What every ``mpadapt`` command does before it loads numpy: :func:`tune_malloc` and :func:`limit_blas_threads`.

    For scripts that time mpadapt outside the CLI (``experiments/benchmarks/``) and for your own, so that they
    run as the CLI's processes do: call it before the first ``import numpy``.

    Raises
    ------
    ValueError
        For a ``$MPADAPT_BLAS_THREADS`` that is not a whole number >= 1.
    """
    tune_malloc()
    limit_blas_threads()
