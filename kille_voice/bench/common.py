"""What the benchmarks share: timing, percentiles, ratios, resident memory, report output.

Each benchmark used to carry its own copy (``_percentile`` in turn.py and live.py,
``_time_ms`` in recognition.py, ``resident_mb`` in soak.py, ``_ratio`` in asr.py,
``resident_bytes`` in memory.py); they live here once so every figure is computed the
same way.
"""

from __future__ import annotations

import json
import os
import resource
import time
from typing import Callable

import numpy as np


def time_ms(fn, *args, cpu: list | None = None):
    """(wall milliseconds, result) of ``fn(*args)``; with ``cpu``, this process's CPU
    milliseconds are appended to it too, since on a shared machine wall time mostly
    measures the neighbours."""
    start, start_cpu = time.perf_counter(), time.process_time()
    result = fn(*args)
    if cpu is not None:
        cpu.append((time.process_time() - start_cpu) * 1000)
    return (time.perf_counter() - start) * 1000, result


def percentile(values, q: float) -> float:
    """The ``q``-th percentile (numpy's linear interpolation); NaN for no values."""
    return float(np.percentile(np.asarray(values), q)) if len(values) else float("nan")


def ratio(num: int, den: int) -> float | None:
    """``num / den`` to four places, or None when there is nothing to divide by."""
    return round(num / den, 4) if den else None


def resident_bytes() -> int:
    """Resident memory now (not the peak), from /proc; FLANN's index and other native
    allocations live outside Python's allocator, so tracemalloc would not see them."""
    try:
        with open("/proc/self/statm") as handle:
            pages = int(handle.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def resident_mb() -> float:
    return resident_bytes() / 2**20


def print_report(report: dict, as_json: bool, text: Callable[[dict], str],
                 indent: int = 1) -> None:
    """The report as JSON (``--json``) or as the benchmark's text."""
    print(json.dumps(report, indent=indent) if as_json else text(report))
