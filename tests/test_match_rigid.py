"""The 3-D check after the affine one: matches count only if one rigid motion (with a
bounded scale) carries the sample's keypoints onto the perceived ones."""

from __future__ import annotations

import numpy as np
import pytest

from kille_voice.messages import Features
from kille_voice.perception.match import MatcherSettings, ObjectMatcher, rigid_inliers
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import SceneObject, render_scene


def turned(points: np.ndarray, degrees: float, shift=(15.0, -10.0, 30.0)) -> np.ndarray:
    a = np.radians(degrees)
    rotation = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return points @ rotation.T + np.asarray(shift)


def test_counts_the_points_one_rigid_motion_carries():
    rng = np.random.default_rng(3)
    model = rng.normal(0, 40, (30, 3)) + [0, 0, 850]
    seen = turned(model, 25)
    seen[20:] = rng.normal(0, 40, (10, 3)) + [0, 0, 850]          # ten chance matches
    assert rigid_inliers(model, seen, 8.0, (0.75, 1.33), fallback=-1) == 20
    # the same layout at another scale (a webcam's nominal depth) within the range...
    assert rigid_inliers(model * 1.2, seen, 8.0, (0.75, 1.33), fallback=-1) == 20
    # ...but not outside it
    assert rigid_inliers(model * 2.0, seen, 8.0, (0.75, 1.33), fallback=-1) == 0
    # matches scattered at random agree on no motion
    scattered = rng.normal(0, 40, (30, 3)) + [0, 0, 850]
    assert rigid_inliers(model, scattered, 8.0, (0.75, 1.33), fallback=-1) < 6


def test_without_depth_the_affine_count_stands():
    model = np.full((12, 3), np.nan)
    seen = np.random.default_rng(0).normal(0, 40, (12, 3))
    assert rigid_inliers(model, seen, 8.0, (0.75, 1.33), fallback=11) == 11
    # half or more with depth on both sides: the 3-D count decides
    model[:6] = seen[:6] + 100 * np.arange(6)[:, None]
    assert rigid_inliers(model, seen, 8.0, (0.75, 1.33), fallback=11) != 11


@pytest.fixture(scope="module")
def taught_and_shown():
    perceiver = Perceiver()
    names = ("book", "shoebox", "paint can")
    taught = [(n, perceiver.perceive(render_scene([SceneObject(n, (0, 0, 850))], seed=i))
               .focus_features()) for i, n in enumerate(names)]
    shown = perceiver.perceive(render_scene([SceneObject("book", (40, 10, 830), 20)],
                                            seed=40)).focus_features()
    return taught, shown


def scrambled_depth(features: Features, seed: int) -> Features:
    """The same pixels and descriptors with the keypoints' camera positions shuffled."""
    order = np.random.default_rng(seed).permutation(len(features))
    return Features(features.points, features.points_mm[order], features.descriptors)


def test_matcher_counts_only_what_the_3d_layout_confirms(taught_and_shown):
    taught, shown = taught_and_shown
    checked = ObjectMatcher().fit(taught)
    result = checked.predict(shown)
    assert result.name == "book" and result.matches >= MatcherSettings().min_inliers
    # Shuffled depth: the pixels still fit an affine map, the 3-D positions fit nothing.
    broken = [(n, scrambled_depth(f, i)) for i, (n, f) in enumerate(taught)]
    assert ObjectMatcher().fit(broken).predict(shown).name is None
    assert ObjectMatcher(MatcherSettings(rigid_mm=0)).fit(broken).predict(shown).name == "book"


def test_settings_of_the_3d_check_are_validated():
    with pytest.raises(ValueError, match="rigid_mm"):
        MatcherSettings(rigid_mm=-1)
    with pytest.raises(ValueError, match="rigid_scale"):
        MatcherSettings(rigid_scale=(1.2, 1.5))
