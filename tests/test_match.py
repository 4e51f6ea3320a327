"""Learning and recognising rendered objects with both matchers; view selection."""

from __future__ import annotations

import numpy as np
import pytest

from kille_voice.errors import ErrorCode, PerceptionError
from kille_voice.messages import Features
from kille_voice.perception.features import extract_features
from kille_voice.perception.match import (MatcherSettings, ObjectMatcher, ThesisMatcher,
                                          harmonic_score)
from kille_voice.perception.pipeline import MIN_KEYPOINTS, Perceiver
from kille_voice.perception.views import select_view_indices, similarity
from kille_voice.sources.synthetic import SceneObject, render_scene

TAUGHT = ("book", "bottle", "shoe", "paint can", "car")
NEVER_TAUGHT = ("teapot", "stapler", "globe")


def focus_features(scene, seed):
    return Perceiver().perceive(render_scene(scene, seed=seed)).focus_features()


@pytest.fixture(scope="module")
def taught():
    return [(name, focus_features([SceneObject(name, (0, 0, 850))], seed=i))
            for i, name in enumerate(TAUGHT)]


@pytest.fixture(scope="module")
def shown_again():
    # moved, slightly turned, new noise: "shown almost exactly as taught" (thesis 5.1.3)
    return [(name, focus_features([SceneObject(name, (60 - 30 * i, 25, 810 + 15 * i), 12 - 6 * i)],
                                  seed=100 + i)) for i, name in enumerate(TAUGHT)]


def test_features_carry_pixels_and_camera_points(taught):
    features = taught[0][1]
    assert len(features) >= MIN_KEYPOINTS and features.descriptors.shape[1] == 128
    z = features.points_mm[:, 2]
    assert np.nanmedian(z) == pytest.approx(832, abs=10)          # the book's front face
    x_px = features.points[:, 0]
    assert ((x_px > 250) & (x_px < 390)).all()                      # only on the book


@pytest.mark.parametrize("matcher_type", [ObjectMatcher, ThesisMatcher])
def test_five_objects_learned_and_recognised(taught, shown_again, matcher_type):
    matcher = matcher_type().fit(taught)
    for name, features in shown_again:
        result = matcher.predict(features)
        assert result.verdict == "known" and result.name == name, (name, result.ranked[:2])
        assert result.margin > 0 and result.matches > 0
        assert [s.name for s in result.ranked][0] == name and len(result.ranked) == len(TAUGHT)


def test_object_never_taught_is_unknown(taught):
    matcher = ObjectMatcher().fit(taught)
    for i, name in enumerate(NEVER_TAUGHT):
        result = matcher.predict(focus_features([SceneObject(name, (0, 0, 850))], seed=50 + i))
        assert result.verdict == "unknown" and result.name is None, result.ranked[:2]


def test_project_scores_separate_better_than_the_thesis(taught, shown_again):
    project, thesis = ObjectMatcher().fit(taught), ThesisMatcher().fit(taught)
    unknown = focus_features([SceneObject("teapot", (0, 0, 850))], seed=77)
    # the best wrong score relative to the right one: RANSAC leaves chance matches out
    project_rest = max(s.score for s in project.predict(unknown).ranked)
    thesis_rest = max(s.score for s in thesis.predict(unknown).ranked)
    assert project_rest < thesis_rest


def test_thesis_algorithm_1_arithmetic():
    assert harmonic_score(0, 10, 10) == 0.0
    assert harmonic_score(5, 10, 20) == pytest.approx(2 * 0.5 * 0.25 / 0.75)
    rng = np.random.default_rng(0)
    desc = rng.random((40, 128)).astype(np.float32) * 100

    def feats(d):
        return Features(np.zeros((len(d), 2), np.float32), np.zeros((len(d), 3), np.float32), d)
    other = rng.random((40, 128)).astype(np.float32) * 100
    matcher = ThesisMatcher().fit([("a", feats(desc)), ("a", feats(other)), ("b", feats(other))])
    result = matcher.predict(feats(desc))
    scores = {s.name: s.score for s in result.ranked}
    # "a" averages a perfect sample (1.0) with an unrelated one (about 0)
    assert 0.45 < scores["a"] < 0.6 and scores["b"] < 0.1 and result.name == "a"


def test_multi_frame_recognition_averages_frames(taught, shown_again):
    matcher = ObjectMatcher().fit(taught)
    frames = [features for name, features in shown_again if name == "shoe"]
    frames.append(focus_features([SceneObject("shoe", (-40, 0, 870), -10)], seed=300))
    single = [matcher.predict(f).ranked[0].score for f in frames]
    combined = matcher.predict_frames(frames)
    assert combined.name == "shoe"
    assert combined.ranked[0].score == pytest.approx(np.mean(single))
    with pytest.raises(ValueError):
        matcher.predict_frames([])


def test_empty_knowledge_and_empty_features():
    result = ObjectMatcher().fit([]).predict(Features.empty())
    assert result.verdict == "unknown" and result.ranked == ()
    assert ThesisMatcher().fit([]).predict(Features.empty()).verdict == "unknown"


def test_settings_are_validated():
    with pytest.raises(ValueError):
        MatcherSettings(ratio=1.5)
    with pytest.raises(ValueError):
        MatcherSettings(min_inliers=2)
    with pytest.raises(ValueError):
        ThesisMatcher(ratio=0)


def test_too_little_detail_is_a_clear_error():
    frame = render_scene([SceneObject("book", (0, 0, 850))], seed=1)
    blank = frame.rgb.copy()
    blank[:, :] = (120, 120, 120)                      # an untextured object
    view = Perceiver().perceive(type(frame)(blank, frame.depth, frame.intrinsics))
    assert len(view.regions) == 1 and len(view.features[0]) < MIN_KEYPOINTS
    with pytest.raises(PerceptionError, match="I can't see enough detail") as little:
        view.focus_features()
    assert little.value.code is ErrorCode.PERCEPTION_TOO_LITTLE_DETAIL
    assert little.value.fields == {"keypoints": len(view.features[0]), "needed": MIN_KEYPOINTS}
    empty = Perceiver().perceive(render_scene([SceneObject("book", (0, 0, 1300))], seed=1))
    assert empty.regions == [] and empty.features == [] and empty.focus() is None
    with pytest.raises(PerceptionError, match="I don't see anything in front of me") as none:
        empty.focus_features()
    assert none.value.code is ErrorCode.PERCEPTION_NOTHING_IN_FRONT


def test_focus_is_the_object_in_the_middle():
    view = Perceiver().perceive(render_scene([SceneObject("shoebox", (-200, 0, 850)),
                                              SceneObject("cup", (10, 0, 850))], seed=2))
    assert len(view.regions) == 2 and view.focus() == 1


def test_views_chosen_from_a_turn_cover_both_sides():
    perceiver = Perceiver()
    yaws = list(range(-60, 61, 15))
    frames = [perceiver.perceive(render_scene([SceneObject("box", (0, 0, 850), y)], seed=y + 60))
              for y in yaws]
    features = [v.focus_features() for v in frames]
    chosen = select_view_indices(features)
    chosen_yaws = [yaws[i] for i in chosen]
    assert 0 in chosen_yaws and min(chosen_yaws) <= -45 and max(chosen_yaws) >= 45
    assert len(chosen) < len(yaws)                            # neighbours are redundant
    # neighbouring frames are alike, opposite ends are not
    assert similarity(features[4], features[5]) > similarity(features[0], features[-1])
    # a still object (no turn) gives one view
    still = [extract_features(v.frame, v.regions[0].mask) for v in frames[4:5]] * 4
    assert len(select_view_indices(still)) == 1


def test_views_of_a_turn_recognise_sides_the_front_alone_misses():
    names = ("box", "shoe", "car", "bear", "book", "gnome")
    front_only, presented = [], []
    for i, name in enumerate(names):
        frames = [focus_features([SceneObject(name, (0, 0, 850), y)], seed=10 * i + k)
                  for k, y in enumerate(range(-60, 61, 15))]
        front_only.append((name, frames[4]))
        presented += [(name, frames[j]) for j in select_view_indices(frames)]
    front = ObjectMatcher().fit(front_only)
    views = ObjectMatcher().fit(presented)
    for yaw in (70, -70):    # further round than any frame of the presentation
        turned = {n: focus_features([SceneObject(n, (30, 10, 830), yaw)], seed=9) for n in names}
        front_right = sum(front.predict(f).name == n for n, f in turned.items())
        views_right = sum(views.predict(f).name == n for n, f in turned.items())
        assert views_right >= 5 and views_right > front_right + 2, (yaw, front_right, views_right)


def test_side_coverage_asks_for_the_back_only_when_every_view_is_one_side():
    from kille_voice.perception.views import SideSettings, relative_turn, side_coverage
    perceiver = Perceiver()
    views = {y: perceiver.perceive(render_scene([SceneObject("book", (0, 0, 850), y)],
                                                seed=y + 200)).focus_features()
             for y in (-50, 0, 30, 60, 180)}
    assert relative_turn(views[0], views[30]) == pytest.approx(30, abs=6)
    assert relative_turn(views[0], views[-50]) == pytest.approx(-50, abs=6)
    assert relative_turn(views[0], views[180]) is None          # the back shares nothing
    front = side_coverage([views[-50], views[0], views[30], views[60]])
    assert front.needs_other_side and front.unrelated == 0
    assert front.span_degrees == pytest.approx(110, abs=12)
    with_back = side_coverage([views[0], views[30], views[180]])
    assert not with_back.needs_other_side and with_back.unrelated == 1
    assert not side_coverage([]).needs_other_side
    with pytest.raises(ValueError):
        SideSettings(min_matches=2)
