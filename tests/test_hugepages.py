"""The kd-tree index's move to huge pages: which memory it finds, and that a moved index
answers exactly as one left in small pages."""

from __future__ import annotations

import mmap

import numpy as np
import pytest

from kille_voice.perception.hugepages import (HUGE_PAGE_BYTES, anonymous_ranges,
                                              huge_pages_for_new_memory, new_ranges,
                                              whole_huge_pages)
from kille_voice.perception.match import FLANN_LINEAR, MatcherSettings, _Segment

MAPS = """\
55d0c0000000-55d0c0021000 r--p 00000000 08:01 1234    /usr/bin/python3.11
55d0c0021000-55d0c0400000 rw-p 00021000 08:01 1234    /usr/bin/python3.11
55d0c2000000-55d0c8000000 rw-p 00000000 00:00 0       [heap]
7f0000000000-7f0010000000 rw-p 00000000 00:00 0
7f0010000000-7f0014000000 ---p 00000000 00:00 0
7f0020000000-7f0020400000 rw-s 00000000 00:05 99      /dev/shm/x (deleted)
7ffc00000000-7ffc00021000 rw-p 00000000 00:00 0       [stack]
"""


def test_anonymous_ranges_are_private_writable_without_a_file_or_the_heap():
    assert anonymous_ranges(MAPS) == [(0x55d0c2000000, 0x55d0c8000000),
                                      (0x7f0000000000, 0x7f0010000000)]


def test_new_ranges_give_new_mappings_and_the_grown_part_of_old_ones():
    before = [(100, 200), (300, 400)]
    after = [(100, 250), (300, 400), (500, 600), (50, 120)]
    assert new_ranges(after, before) == [(50, 100), (200, 250), (500, 600)]
    assert new_ranges(before, before) == []


def test_whole_huge_pages_shrink_inwards_and_drop_small_ranges():
    h = HUGE_PAGE_BYTES
    assert whole_huge_pages([(h - 1, 5 * h + 1)], min_bytes=0) == [(h, 5 * h)]
    assert whole_huge_pages([(1, 2 * h)], min_bytes=0) == [(h, 2 * h)]
    assert whole_huge_pages([(1, h + 5)], min_bytes=0) == []
    assert whole_huge_pages([(0, 3 * h)], min_bytes=4 * h) == []


def _maps() -> list[tuple[int, int]]:
    with open("/proc/self/maps") as handle:
        return anonymous_ranges(handle.read())


def test_memory_mapped_inside_the_block_is_found_and_keeps_its_content():
    size = 8 * HUGE_PAGE_BYTES
    expected = np.arange(size, dtype=np.uint64).astype(np.uint8)
    before = _maps()
    with huge_pages_for_new_memory(min_bytes=2 * HUGE_PAGE_BYTES) as outcome:
        region = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
        view = np.frombuffer(region, np.uint8)
        view[:] = expected
        found = new_ranges(_maps(), before)
    start = view.ctypes.data
    assert any(a <= start and start + size <= b for a, b in found)
    # the content is the same whatever page size it now has
    assert np.array_equal(view, expected)
    assert 0 <= outcome["bytes"] <= size + 2 * HUGE_PAGE_BYTES
    del view
    region.close()


def test_an_index_in_huge_pages_gives_the_same_neighbours():
    rng = np.random.default_rng(3)
    # 80k rows: FLANN's float32 copy (41 MB) is over the collapse's 32 MB minimum
    descriptors = [rng.integers(0, 120, (400, 128)).astype(np.uint8) for _ in range(200)]
    query = rng.integers(0, 120, (50, 128)).astype(np.float32)
    small = _Segment(range(200), descriptors, FLANN_LINEAR, 4, huge_pages_rows=0)
    huge = _Segment(range(200), descriptors, FLANN_LINEAR, 4, huge_pages_rows=1)
    assert small.huge_page_bytes == 0
    for a, b in zip(small.search(query, 8, 32), huge.search(query, 8, 32)):
        np.testing.assert_array_equal(a, b)


def test_huge_pages_rows_must_not_be_negative():
    with pytest.raises(ValueError):
        MatcherSettings(huge_pages_rows=-1)
