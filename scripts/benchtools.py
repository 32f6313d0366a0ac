"""What every benchmark script prints beside its figures: the machine, its load, and a timer.

Imported by the benchmark scripts next to it (`python scripts/bench_batch.py` puts this folder on
`sys.path`); not part of the `vistrack` package.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def machine() -> str:
    """CPU model, core count and the versions that decide kernel speed."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    import numba

    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}, "
            f"numba {numba.__version__}")


def load() -> str:
    """The machine's 1, 5 and 15 minute load averages (other jobs share its cores)."""
    try:
        return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg())
    except (OSError, AttributeError):
        return "load average unknown"


def timed_cpu(step: Callable[[int], Any], seconds: float) -> tuple[float, float]:
    """(calls per wall second, calls per CPU second of this process) of step(k), run for about
    `seconds` after a warm-up call. On a machine loaded by other jobs the first falls with the
    share of the cores this process gets; the second much less."""
    step(0)
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        step(n)
        n += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return n / elapsed, n / max(time.process_time() - c0, 1e-9)


def timed(step: Callable[[int], Any], seconds: float) -> float:
    """Calls per wall second of step(k), run for about `seconds` after a warm-up call."""
    return timed_cpu(step, seconds)[0]
