"""Kinds of objects from depth: size, shape and colour, and the matcher's "looks like"."""

from __future__ import annotations

import numpy as np
import pytest

from kille_voice.perception.describe import (Description, DescribeSettings, closest, combine,
                                             describe_points, describe_region, distance)
from kille_voice.perception.match import MatcherSettings, ObjectMatcher
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import CATALOG, SceneObject, render_scene


def seen(obj, seed=0):
    view = Perceiver().perceive(render_scene([obj], seed=seed))
    return view, view.focus_features()


@pytest.mark.parametrize("name", ["book", "shoebox", "bottle", "paint can"])
def test_size_and_shape_of_rendered_objects(name):
    view, features = seen(SceneObject(name, (0, 0, 850), 0.0), seed=3)
    entry = CATALOG[name]
    described = describe_points(features.points_mm)
    assert described.shape == entry.shape
    # keypoints stay inside the outline: the sizes are at most the object's, and not far below
    assert 0.6 * entry.size_mm[1] < described.height_mm < 1.05 * entry.size_mm[1]
    assert 0.5 * entry.size_mm[0] < described.width_mm < 1.05 * entry.size_mm[0]
    with_colour = describe_region(view.frame, view.regions[view.focus()])
    assert with_colour.colour is not None and len(with_colour.colour) == 3
    assert with_colour.shape == entry.shape


def test_turned_box_is_still_a_box():
    _, features = seen(SceneObject("shoebox", (0, 0, 900), 35.0), seed=4)
    assert describe_points(features.points_mm).shape == "box"


def test_distance_closest_and_combine():
    cup = Description(85, 100, 20, "cylinder")
    bottle = Description(75, 250, 20, "cylinder")
    box = Description(85, 100, 5, "box")
    assert distance(cup, cup) == 0
    assert distance(cup, box) == pytest.approx(DescribeSettings().shape_penalty)
    assert closest(Description(90, 110, 20, "cylinder"), {"cup": cup, "bottle": bottle}) == "cup"
    assert closest(Description(400, 600, 20, "other"), {"cup": cup, "bottle": bottle}) is None
    assert closest(cup, {}) is None and closest(None, {"cup": cup}) is None
    both = combine([cup, Description(95, 110, 30, "cylinder"), box, None])
    assert both.shape == "cylinder" and both.height_mm == 100
    assert combine([None]) is None
    assert describe_points(np.full((30, 3), np.nan)) is None
    with pytest.raises(ValueError):
        DescribeSettings(min_points=2)


def test_an_unknown_member_of_a_known_kind_looks_like_it_and_instances_win():
    taught = [(n, seen(SceneObject(n, (0, 0, 850), 0.0), seed=i)[1])
              for i, n in enumerate(["cup", "book", "bottle", "shoebox"])]
    matcher = ObjectMatcher(MatcherSettings(background_rebuild=False)).fit(taught)
    # another cup: its own surface (another name seeds another texture), 10% larger
    other = SceneObject("mug 7", (30, 0, 860), 0.0, shape="cylinder",
                        size_mm=tuple(s * 1.1 for s in CATALOG["cup"].size_mm))
    result = matcher.predict(seen(other, seed=9)[1])
    assert result.verdict == "unknown" and result.looks_like == "cup"
    again = matcher.predict(seen(SceneObject("book", (40, 0, 830), 10.0), seed=11)[1])
    assert again.name == "book" and again.looks_like is None
    frames = matcher.predict_frames([seen(other, seed=s)[1] for s in (9, 10)])
    assert frames.verdict == "unknown" and frames.looks_like == "cup"
    assert set(matcher.kinds()) == {"cup", "book", "bottle", "shoebox"}
    matcher.remove_name("cup")
    assert matcher.predict(seen(other, seed=9)[1]).looks_like != "cup"
