"""Transparent huge pages for the memory a large kd-tree index was just built in.

Why: a FLANN kd-tree search at 1,000 objects (880k rows) is bound by memory latency, and
most of its misses are TLB misses on the tree nodes and rows, scattered over some 650 MB
of 4 KiB pages. The same memory in 2 MiB pages took the search from 12.8-13.3 to
10.1-10.7 ms of CPU a frame, same neighbours (one process, the same 20 frames, one
search thread, load 5-8), and the bench's matching from 18.8 to 15.0 ms of CPU (load
6.1 and 4.1). OpenCV copies the descriptors into memory of its own
(``cv2.flann_Index`` keeps no reference to the array it is given), so the pages cannot
be chosen before it is filled; instead the anonymous memory that appeared while the index
was built is found in /proc/self/maps afterwards and collapsed into huge pages with
``madvise(MADV_COLLAPSE)`` (Linux 6.1+; its content is unchanged, only the page size).

Everything here is best effort: on another system, an older kernel, or with THP set to
``never``, nothing happens and the index works as before.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import sys
from contextlib import contextmanager
from typing import Iterator

log = logging.getLogger(__name__)

HUGE_PAGE_BYTES = 2 << 20
# linux/mman-common.h (the generic values; x86 and arm use them)
_MADV_HUGEPAGE = 14
_MADV_COLLAPSE = 25


def anonymous_ranges(maps_text: str) -> list[tuple[int, int]]:
    """(start, end) of the private writable anonymous mappings in /proc/<pid>/maps text:
    the lines without a file, and the brk heap."""
    ranges = []
    for line in maps_text.splitlines():
        fields = line.split()
        if len(fields) < 5 or not fields[1].startswith("rw") or fields[1][3:4] != "p":
            continue
        if len(fields) > 5 and fields[5] != "[heap]":
            continue
        start, end = (int(v, 16) for v in fields[0].split("-"))
        ranges.append((start, end))
    return ranges


def new_ranges(after: list[tuple[int, int]],
               before: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The parts of ``after`` covered by no range of ``before`` (a mapping that grew
    gives its new part)."""
    before = sorted(before)
    out = []
    for start, end in sorted(after):
        for b_start, b_end in before:
            if b_end <= start or b_start >= end:
                continue
            if b_start > start:
                out.append((start, b_start))
            start = max(start, b_end)
            if start >= end:
                break
        if start < end:
            out.append((start, end))
    return out


def whole_huge_pages(ranges: list[tuple[int, int]], min_bytes: int) -> list[tuple[int, int]]:
    """Each range shrunk to the huge pages inside it; those smaller than ``min_bytes`` go."""
    out = []
    for start, end in ranges:
        start = -(-start // HUGE_PAGE_BYTES) * HUGE_PAGE_BYTES
        end = end // HUGE_PAGE_BYTES * HUGE_PAGE_BYTES
        if end - start >= max(min_bytes, HUGE_PAGE_BYTES):
            out.append((start, end))
    return out


def _read_maps() -> str | None:
    try:
        with open("/proc/self/maps") as handle:
            return handle.read()
    except OSError:
        return None


@functools.lru_cache(maxsize=1)
def _madvise():
    """libc's madvise, or None off Linux. dlopen(NULL) finds it in the process itself
    (ctypes.util.find_library would run a subprocess)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        madvise = ctypes.CDLL(None, use_errno=True).madvise
    except (OSError, AttributeError):
        return None
    madvise.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    madvise.restype = ctypes.c_int
    return madvise


@contextmanager
def huge_pages_for_new_memory(min_bytes: int = 16 * HUGE_PAGE_BYTES) -> Iterator[dict]:
    """Collapse into huge pages the anonymous memory mapped while the block runs.

    Yields a dict whose ``"bytes"`` is set afterwards to how much was collapsed. Memory
    other threads mapped meanwhile may be collapsed too; that changes no content. Ranges
    under ``min_bytes`` are left alone (small ones gain nothing worth the copy).
    """
    outcome = {"bytes": 0}
    before_text = _read_maps()
    yield outcome
    madvise = _madvise() if before_text is not None else None
    after_text = _read_maps() if madvise is not None else None
    if after_text is None:
        return
    ranges = whole_huge_pages(new_ranges(anonymous_ranges(after_text),
                                         anonymous_ranges(before_text)), min_bytes)
    for start, end in ranges:
        # MADV_HUGEPAGE first: it also makes later faults in the range (a rebuild reusing
        # it) take huge pages directly. Either call may fail (old kernel, THP "never");
        # the memory is then left as it was.
        if madvise(start, end - start, _MADV_HUGEPAGE) != 0:
            continue
        if madvise(start, end - start, _MADV_COLLAPSE) == 0:
            outcome["bytes"] += end - start
        else:
            log.debug("MADV_COLLAPSE of %d MiB failed (errno %d)", (end - start) >> 20,
                      ctypes.get_errno())
