"""Learning without a refit: ObjectMatcher.add/remove/rename give what a full refit gives."""

from __future__ import annotations

import numpy as np
import pytest

from kille_voice.messages import Features
from kille_voice.perception.match import MatcherSettings, ObjectMatcher, sample_problem
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import SceneObject, render_scene

EXACT = MatcherSettings(exact=True, background_rebuild=False)
OBJECTS = ("book", "bottle", "shoe", "paint can", "car", "cup")


def view(name, yaw, seed, x=0.0):
    return Perceiver().perceive(render_scene([SceneObject(name, (x, 0, 850), yaw)],
                                             seed=seed)).focus_features()


@pytest.fixture(scope="module")
def data():
    taught = [(name, view(name, yaw, seed=10 * i + j))
              for i, name in enumerate(OBJECTS) for j, yaw in enumerate((-30, 0, 30))]
    probes = [view(name, yaw, seed=500 + i, x=40.0)
              for i, (name, yaw) in enumerate([("book", 15), ("cup", -15), ("car", 40),
                                               ("shoe", -40), ("teapot", 0)])]
    return taught, probes


def answers(matcher, probes):
    return [(r.ranked, r.matches, r.verdict) for r in map(matcher.predict, probes)]


def test_add_then_predict_is_a_full_refit(data):
    taught, probes = data
    keys = list(range(len(taught)))
    full = ObjectMatcher(EXACT).fit(taught, keys)
    split = 7
    incremental = ObjectMatcher(EXACT).fit(taught[:split], keys[:split])
    for key, sample in zip(keys[split:], taught[split:]):      # one view per lesson
        incremental.add([sample], [key])
    incremental.recalibrate()
    assert incremental.threshold_ == full.threshold_
    assert answers(incremental, probes) == answers(full, probes)
    assert incremental.keys() == keys
    # and it found things: four probes are taught objects seen anew
    assert [r.name for r in map(full.predict, probes[:4])] == ["book", "cup", "car", "shoe"]


def test_remove_and_rename_are_a_full_refit(data):
    taught, probes = data
    keys = list(range(len(taught)))
    matcher = ObjectMatcher(EXACT).fit(taught, keys)
    assert matcher.remove_name("cup") == 3
    rest = [(k, s) for k, s in zip(keys, taught) if s[0] != "cup"]
    refit = ObjectMatcher(EXACT).fit([s for _, s in rest], [k for k, _ in rest])
    assert answers(matcher, probes) == answers(refit, probes)
    assert "cup" not in matcher.names_
    # a merge ("when I said car I meant shoe") only relabels
    assert matcher.rename("car", "shoe") == 3
    merged = [(("shoe" if n == "car" else n), f) for n, f in (s for _, s in rest)]
    refit = ObjectMatcher(EXACT).fit(merged, [k for k, _ in rest])
    matcher.recalibrate()
    assert answers(matcher, probes) == answers(refit, probes)
    assert matcher.predict(probes[2]).name == "shoe"          # the car's view


def test_a_new_view_is_recognised_before_any_rebuild(data):
    taught, probes = data
    matcher = ObjectMatcher(MatcherSettings()).fit([s for s in taught if s[0] != "car"])
    main = matcher._state.main
    assert matcher.predict(probes[2]).name != "car"
    matcher.add([s for s in taught if s[0] == "car"][:1])
    assert matcher._state.main is main                         # the kd-trees were not refitted
    assert matcher.predict(probes[2]).name == "car"


def test_background_rebuild_swaps_in_and_hides_removed_samples_at_once(data):
    taught, probes = data
    matcher = ObjectMatcher(MatcherSettings(recent_rows=50)).fit(taught[:3])
    matcher.add(taught[3:])                                    # over recent_rows: rebuilds
    matcher.wait_for_rebuild()
    assert matcher._state.recent is None and matcher._state.main.rows == sum(
        len(f) for _, f in taught)
    assert matcher.remove(matcher.keys()[:3]) == 3            # the book's first views
    assert all(s.name != "book" for s in matcher.predict(probes[0]).ranked)
    matcher.wait_for_rebuild()
    assert matcher._state.removed_rows == 0 and "book" not in matcher.names_
    assert matcher._state.main.rows == sum(len(f) for _, f in taught[3:])


def test_sync_reads_only_what_is_new(data):
    taught, _ = data
    matcher = ObjectMatcher(EXACT)
    listing = [(i, n) for i, (n, _) in enumerate(taught[:4])]
    loaded = []

    def load(keys):
        loaded.extend(keys)
        return [taught[k] for k in keys]
    assert matcher.sync(listing, load) == {"added": 4, "removed": 0, "relabelled": 0}
    listing = listing[1:] + [(4, taught[4][0])]
    listing[0] = (1, "renamed")
    assert matcher.sync(listing, load) == {"added": 1, "removed": 1, "relabelled": 1}
    assert loaded == [0, 1, 2, 3, 4] and matcher.keys() == [1, 2, 3, 4]
    assert "renamed" in matcher.names_


def test_a_sample_the_matcher_cannot_use_is_skipped_and_reported(data):
    taught, probes = data
    good = taught[:3]
    narrow = Features(np.zeros((30, 2), np.float32), np.zeros((30, 3), np.float32),
                      np.ones((30, 64), np.float32))
    nan = taught[3][1].descriptors.copy()
    nan[0, 0] = np.nan
    poisoned = Features(taught[3][1].points, taught[3][1].points_mm, nan)
    text = Features(np.zeros((30, 2), np.float32), np.zeros((30, 3), np.float32),
                    np.full((30, 128), "x", dtype="<U1"))
    bad = [("narrow", narrow), ("nan", poisoned), ("text", text)]
    matcher = ObjectMatcher(EXACT).fit(good + bad, ["a", "b", "c", "n", "x", "t"])
    assert [(k, n) for k, n, _ in matcher.skipped_] == [("n", "narrow"), ("x", "nan"), ("t", "text")]
    assert "64 wide" in matcher.skipped_[0][2] and "not finite" in matcher.skipped_[1][2]
    reference = ObjectMatcher(EXACT).fit(good, ["a", "b", "c"])
    assert answers(matcher, probes) == answers(reference, probes)
    matcher.add([("narrow", narrow)], ["n2"])                  # later lessons too
    assert matcher.predict(probes[0]).ranked  # still answering
    assert matcher.keys() == ["a", "b", "c"] and len(matcher.skipped_) == 4
    assert sample_problem(taught[0][1]) is None
    # a perceived view the matcher cannot use is "unknown", not a crash
    assert matcher.predict(narrow).verdict == "unknown"


def test_settings_of_the_index_are_validated():
    with pytest.raises(ValueError):
        MatcherSettings(recent_rows=0)
    matcher = ObjectMatcher(EXACT).fit([])
    with pytest.raises(ValueError):
        matcher.add([("a", Features.empty())], keys=[1, 2])
