"""mpadapt.process: the process tuning of every mpadapt command, in the library (no CLI, no numpy at import)."""

import subprocess
import sys

import pytest

from mpadapt import process


def test_importing_the_process_tuning_loads_neither_numpy_nor_the_cli():
    code = ("import sys, mpadapt.process; "
            "print(sorted(m for m in ('numpy', 'mpadapt.cli', 'hydra') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "[]", out.stderr


def test_a_bad_thread_count_is_a_value_error_naming_the_variable(monkeypatch):
    monkeypatch.setenv(process.BLAS_THREADS_ENV, "0")
    with pytest.raises(ValueError, match=r"^MPADAPT_BLAS_THREADS='0' must be a whole number >= 1$"):
        process.prepare_process()


def test_the_cli_names_are_the_librarys():
    from mpadapt.cli import main

    assert main.prepare_process is process.prepare_process and main.MALLOC_ENV is process.MALLOC_ENV
