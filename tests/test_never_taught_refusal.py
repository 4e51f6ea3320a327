"""Never-taught views refused (issue 14: "unknown objects still refused").

An instance match on few verified inliers can be a stranger: a mug turned 90 degrees that
the matcher, taught a soup can and a jar, names as the soup can on 8 inliers. Its colours
share little with any stored view of the soup can, so the matcher refuses a match on fewer
than ``MatcherSettings.colour_check_below`` inliers whose name is in the appearance's
``Agreement.unlike`` (``describe.BackGuesser.agreeing``). The weak-geometry rule asks the
sizes to agree more closely than the back guess does (``agreeing_max_distance``), so that
another member of a taught kind is not named as it.

Colours far from every stored view of the name (``BackGuessSettings.very_unlike_overlap``)
refuse a match on more inliers too, up to ``MatcherSettings.very_unlike_check_below``: a
soup can at 135 degrees, shown to a matcher taught only the mug, named the mug on 17.

Frames: the studio renderer's seed 2 (tests/test_rotation_weak_geometry.py's fixture: a
mug, a soup can and a jar, presentations -60..+60 degrees, sides at 90 and 270), and its
seed 12's mug and soup can as its rotation dataset renders them (``write_dataset``, the
views ``eval objects --protocol rotation`` scores), through the real perception; the
matcher searches exactly.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kille_voice.perception.describe import (HUE_BINS, SATURATION_BINS, Agreement,
                                             Appearance, BackGuesser, BackGuessSettings,
                                             Description)
from kille_voice.eval.dataset import TEST_ANGLES, ObjectDataset
from kille_voice.eval.objects import observe
from kille_voice.perception.match import MatcherSettings
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources import studio
from test_rotation_weak_geometry import NAMES, SETTINGS, recognise, seen, taught  # noqa: F401

OFF = replace(SETTINGS, colour_check_below=0)
FAR_OFF = replace(SETTINGS, very_unlike_check_below=0)
PAIR = ("mug", "soup can")


@pytest.fixture(scope="module")
def seed12(tmp_path_factory):
    """{name: (presentation observations, {test angle: observation})} of the studio rotation
    dataset of seed 12, its mug and soup can (the frames do not depend on which other
    objects are rendered: each object and view draws from its own seeded stream)."""
    out = tmp_path_factory.mktemp("studio12")
    studio.write_dataset(out, "rotation", seed=12,
                         settings=studio.StudioSettings(seed=12, objects=PAIR))
    dataset = ObjectDataset.open(out)
    perceiver = Perceiver()
    return {name: ([observe(dataset.frame(name, v), perceiver)
                    for v in dataset.series(name, "turn")],
                   {a: observe(dataset.frame(name, f"yaw{a:03d}"), perceiver)
                    for a in TEST_ANGLES})
            for name in PAIR}


def test_a_marginal_match_whose_colours_are_unlike_its_names_is_refused(seen):
    taught_names = [n for n in NAMES if n != "mug"]
    stranger = seen["mug"][1][90]
    matcher, guesser = taught(seen, taught_names, OFF)
    # without the check: named the soup can on a few inliers, colours unlike the soup can's
    named = recognise(matcher, guesser, stranger)
    assert named.name == "soup can"
    assert SETTINGS.min_inliers <= named.matches < SETTINGS.colour_check_below
    assert "soup can" in guesser.agreeing(stranger.appearance).unlike
    # with it: refused, and hedged by kind as any unknown view is
    matcher, guesser = taught(seen, taught_names)
    refused = recognise(matcher, guesser, stranger)
    assert refused.name is None and refused.verdict == "unknown"
    assert refused.looks_like is not None
    # a view whose appearance is not known keeps the match: nothing speaks against it
    assert recognise(matcher, guesser, stranger, agreeing=Agreement(())).name == "soup can"


def test_the_check_takes_no_name_from_the_objects_taught(seen):
    on, guesser = taught(seen, NAMES)
    off, _ = taught(seen, NAMES, OFF)
    answers = []
    for name in NAMES:
        for observation in list(seen[name][1].values()) + [seen[name][0][6]]:
            with_check = recognise(on, guesser, observation).name
            assert with_check == recognise(off, guesser, observation).name
            answers.append(with_check == name)
    assert sum(answers) >= 5          # most of them named: the check had something to keep


def test_a_match_whose_colours_are_far_from_its_names_is_refused_on_more_inliers(seed12):
    stranger = seed12["soup can"][1][135]
    matcher, guesser = taught(seed12, ["mug"], FAR_OFF)
    # without the check: the mug, on more inliers than the marginal check looks at
    named = recognise(matcher, guesser, stranger)
    assert named.name == "mug"
    assert SETTINGS.colour_check_below <= named.matches < SETTINGS.very_unlike_check_below
    assert guesser.agreeing(stranger.appearance).very_unlike == ("mug",)
    matcher, guesser = taught(seed12, ["mug"])
    refused = recognise(matcher, guesser, stranger)
    assert refused.name is None and refused.verdict == "unknown"
    # unlike but not far from the mug (overlap 0.2-0.3): left to the marginal check
    assert recognise(matcher, guesser, stranger, agreeing=Agreement((), unlike=("mug",))
                     ).name == "mug"


def test_the_far_colour_check_takes_no_name_from_the_objects_taught(seed12):
    on, guesser = taught(seed12, PAIR)
    off, _ = taught(seed12, PAIR, FAR_OFF)
    answers = []
    for name in PAIR:
        for angle, observation in seed12[name][1].items():
            with_check = recognise(on, guesser, observation).name
            assert with_check == recognise(off, guesser, observation).name, (name, angle)
            answers.append(with_check == name)
    assert sum(answers) >= 6          # most of them named: the check had something to keep


def _painted(width: float, height: float, hue_bin: int) -> Appearance:
    counts = np.zeros(HUE_BINS * SATURATION_BINS, np.int64)
    counts[hue_bin * SATURATION_BINS + 3] = 1000
    return Appearance(Description(width, height, 30.0, "box"), counts)


def test_weak_agreement_asks_closer_sizes_than_the_guess_and_unlike_names_colours():
    guesser = BackGuesser([("book", _painted(150, 220, 0)), ("tin", _painted(80, 100, 6))])
    # 15% wider: near enough for the guess (0.25), too far for the weak rule (0.1)
    wider = _painted(172.5, 220, 0)
    assert guesser.guess(wider) == "book"
    assert guesser.agreeing(wider) == () and guesser.agreeing(wider).unlike == ("tin",)
    close = _painted(155, 220, 0)
    assert guesser.agreeing(close) == ("book",)
    loose = BackGuesser([("book", _painted(150, 220, 0))],
                        BackGuessSettings(agreeing_max_distance=0.25))
    assert loose.agreeing(wider) == ("book",)
    assert guesser.agreeing(close).very_unlike == ("tin",)
    # unlike (overlap below 0.3) but not far (not below 0.2): not very unlike
    half = Appearance(Description(80, 100, 30.0, "box"),
                      _painted(80, 100, 0).hue_saturation * 3
                      + _painted(80, 100, 6).hue_saturation)
    assert guesser.agreeing(half).unlike == ("tin",) and guesser.agreeing(half).very_unlike == ()
    # no appearance of the view, or none stored for a name: nothing said against any name
    assert guesser.agreeing(None) == () and guesser.agreeing(None).unlike == ()
    assert guesser.agreeing(None).very_unlike == ()
    assert BackGuesser([]).agreeing(close).unlike == ()


def test_bad_settings_are_refused():
    assert MatcherSettings(colour_check_below=0).colour_check_below == 0
    for bad in (-1, 3, 7):
        with pytest.raises(ValueError, match="colour_check_below"):
            MatcherSettings(colour_check_below=bad)
    assert MatcherSettings(very_unlike_check_below=0).very_unlike_check_below == 0
    for bad in (-1, 3, 7):
        with pytest.raises(ValueError, match="very_unlike_check_below"):
            MatcherSettings(very_unlike_check_below=bad)
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match="very_unlike_overlap"):
            BackGuessSettings(very_unlike_overlap=bad)
    for bad in ({"agreeing_max_distance": 0}, {"agreeing_min_dominant_share": 1.5},
                {"agreeing_min_dominant_share": -0.1}):
        with pytest.raises(ValueError, match="agreeing"):
            BackGuessSettings(**bad)
