"""Helpers of the plugin tests: the CLI of the current environment."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def mpadapt(args, cwd, results, check=True, path=()):
    """Run ``mpadapt ARGS`` in ``cwd`` with the store ``results`` (and the folders ``path`` on PYTHONPATH);
    return the CompletedProcess."""
    env = dict(os.environ, MPADAPT_RESULTS=str(results), PYTHONWARNINGS="ignore")
    env.pop("PYTHONPATH", None)
    if path:
        env["PYTHONPATH"] = os.pathsep.join(path)
    proc = subprocess.run([sys.executable, "-m", "mpadapt.cli.main", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"mpadapt {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture
def cli():
    return mpadapt
