"""What the faster recognition path must keep: the same neighbours with the search split over
threads, the same 3-D counts with the checks of several samples batched, the same ranking
with the zero-score tail taken from the index state, and the same regions when the
segmentation skips its fill-in for a single region."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from kille_voice.messages import Features
from kille_voice.perception.match import (MatcherSettings, ObjectMatcher, _ranked, rigid_inliers,
                                          rigid_inliers_many)
from kille_voice.perception.pipeline import Perceiver
from kille_voice.perception.segment import _fill_by_distance, _nearest_kept, segment
from kille_voice.sources.synthetic import SceneObject, render_scene

TAUGHT = ("book", "bottle", "shoe", "paint can", "car", "box")


def _view(name, place, yaw, seed):
    return Perceiver().perceive(render_scene([SceneObject(name, place, yaw)],
                                             seed=seed)).focus_features()


@pytest.fixture(scope="module")
def taught():
    return [(name, _view(name, (0, 0, 850), yaw, seed=10 * i + k))
            for i, name in enumerate(TAUGHT) for k, yaw in enumerate((-30, 0, 30))]


@pytest.fixture(scope="module")
def shown():
    return [(name, _view(name, (40 - 20 * i, 15, 820 + 10 * i), 15 - 8 * i, seed=500 + i))
            for i, name in enumerate(TAUGHT)]


def _answer(result):
    return ([(s.name, s.score) for s in result.ranked], result.verdict, result.margin,
            result.matches, result.looks_like)


def test_search_split_over_threads_gives_the_same_recognitions(taught, shown):
    # exact=False: kd-trees, the path that is split; each view has well over 2 x 32 rows
    assert all(len(f) >= 64 for _, f in shown)
    # One matcher (two fits would build different random kd-trees), its search first in
    # the calling thread only, then split over three threads.
    matcher = ObjectMatcher(MatcherSettings(search_threads=1, background_rebuild=False))
    matcher.fit(taught)
    for _, features in shown:
        query = np.ascontiguousarray(features.descriptors, np.float32)
        whole = matcher._state.main.search(query, 8, 32, threads=1)
        split = matcher._state.main.search(query, 8, 32, threads=3)
        for a, b in zip(whole, split):
            np.testing.assert_array_equal(a, b)
    # whole recognitions, with a learned-later (exact) segment searched beside the kd-trees
    matcher.add([(name, _view(name, (0, 0, 850), 45, seed=900 + i))
                 for i, name in enumerate(TAUGHT)])
    assert matcher._state.main is not None and matcher._state.recent is not None
    alone = [_answer(matcher.predict(f)) for _, f in shown]
    matcher.settings = replace(matcher.settings, search_threads=3)
    assert [_answer(matcher.predict(f)) for _, f in shown] == alone
    assert [a[0][0][0] for a in alone] == list(TAUGHT)


def test_ranking_lists_every_name_scores_falling_then_by_name(taught, shown):
    matcher = ObjectMatcher(MatcherSettings(background_rebuild=False)).fit(taught)
    for _, features in shown:
        result = matcher.predict(features)
        scores = {s.name: s.score for s in result.ranked}
        assert sorted(scores) == sorted(TAUGHT) and len(result.ranked) == len(TAUGHT)
        assert result.ranked == _ranked(scores)
        assert sum(s.score > 0 for s in result.ranked) >= 1
    # nothing in view: every name at 0, in name order
    empty = matcher.predict(Features.empty())
    assert [s.name for s in empty.ranked] == sorted(TAUGHT)
    assert all(s.score == 0 for s in empty.ranked) and empty.verdict == "unknown"
    # a forgotten name leaves the ranking at once, a renamed one moves to its new place
    matcher.remove_name("car")
    matcher.rename("book", "zebra book")
    names = [s.name for s in matcher.predict(shown[3][1]).ranked]
    assert "car" not in names and "book" not in names and "zebra book" in names


def test_batched_3d_checks_count_as_one_at_a_time():
    rng = np.random.default_rng(7)
    pairs, fallbacks = [], []
    for n in (30, 12, 2, 64, 9):
        model = rng.normal(0, 40, (n, 3)) + [0, 0, 850]
        a = np.radians(rng.uniform(-40, 40))
        rotation = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        seen = model @ rotation.T * rng.uniform(0.8, 1.2) + rng.normal(0, 20, 3)
        seen[n // 2:] = rng.normal(0, 40, (n - n // 2, 3)) + [0, 0, 850]   # chance matches
        pairs.append((model.astype(np.float32), seen.astype(np.float32)))
        fallbacks.append(100 + n)
    no_depth = np.full((10, 3), np.nan, np.float32)
    pairs.append((no_depth, rng.normal(0, 40, (10, 3)).astype(np.float32)))   # -> fallback
    fallbacks.append(7)
    alone = [rigid_inliers(model, seen, 8.0, (0.75, 1.33), fallback=f)
             for (model, seen), f in zip(pairs, fallbacks)]
    together = rigid_inliers_many(pairs, 8.0, (0.75, 1.33), fallbacks)
    assert together == alone
    assert alone[2] == 0 and alone[-1] == 7 and alone[3] >= 32       # too few; no depth; real
    assert rigid_inliers_many([], 8.0, (0.75, 1.33), []) == []


def test_one_kept_region_is_filled_as_the_distance_transform_fills_it():
    # a blob cut by a depth edge into a big part and a crumb, plus pixels on the cut line
    mask = np.zeros((60, 80), bool)
    mask[10:50, 10:70] = True
    cut = mask.copy()
    cut[:, 55] = False                      # the cut line
    count, labels = cv2.connectedComponents(cut.astype(np.uint8), connectivity=4)
    assert count == 3                       # background, the big part, the crumb
    areas = np.bincount(labels.ravel())
    big = int(np.argmax(areas[1:])) + 1
    fast = _nearest_kept(mask, labels, [big])
    np.testing.assert_array_equal(fast, _fill_by_distance(mask, labels, [big]))
    assert (fast == 1).sum() == mask.sum()  # the crumb and the cut line joined the big part
    # two kept: the distance transform decides, as before
    both = _nearest_kept(mask, labels, [1, 2])
    np.testing.assert_array_equal(both, _fill_by_distance(mask, labels, [1, 2]))
    assert set(np.unique(both[mask])) == {1, 2}


@pytest.mark.parametrize("scene, seed", [
    ([SceneObject("book", (-100, 40, 850), 15)], 4),
    ([SceneObject("apple", (0, 0, 800))], 9),
    ([SceneObject("shoebox", (-40, 0, 930)), SceneObject("book", (80, -10, 760))], 5),
])
def test_region_masks_do_not_overlap_and_count_their_pixels(scene, seed):
    regions = segment(render_scene(scene, seed=seed))
    assert len(regions) == len(scene)
    union = np.zeros_like(regions[0].mask)
    for region in regions:
        assert not (union & region.mask).any()
        union |= region.mask
        assert region.area == int(region.mask.sum()) >= 600
