"""Timing for the benchmark scripts: best and median of repeated calls (these machines are noisy)."""

from __future__ import annotations

import time

import numpy as np


def samples(fn, repeats):
    """(wall seconds, process-CPU seconds, what ``fn()`` returned), one entry per call of ``repeats`` calls."""
    wall, cpu, out = [], [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out.append(fn())
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu, out


def timed(fn, repeats):
    """Best wall, median wall and best process-CPU time [s] of ``fn()`` over ``repeats`` calls."""
    wall, cpu, _ = samples(fn, repeats)
    return min(wall), float(np.median(wall)), min(cpu)
