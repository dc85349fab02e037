"""Helpers to run the real CLI in subprocesses against a temporary store."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def run_cli(args, results, timeout=300, **kwargs):
    """Run ``mpadapt ARGS`` in a fresh process; return CompletedProcess (text)."""
    env = dict(os.environ, MPADAPT_RESULTS=str(results), PYTHONUNBUFFERED="1")
    return subprocess.run([sys.executable, "-m", "mpadapt.cli.main", *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout, **kwargs)


@pytest.fixture
def results(tmp_path):
    return tmp_path / "results"
