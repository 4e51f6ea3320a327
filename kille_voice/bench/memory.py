"""Resident memory of this process, as the benchmarks report it."""

from __future__ import annotations

import os


def resident_bytes() -> int:
    """Resident memory now (not the peak), from /proc; FLANN's index and other native
    allocations live outside Python's allocator, so tracemalloc would not see them."""
    try:
        with open("/proc/self/statm") as handle:
            pages = int(handle.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
