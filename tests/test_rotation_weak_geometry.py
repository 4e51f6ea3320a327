"""Weak geometry plus matching appearance at the sides (issue 14.1, 45/90/270/315 degrees).

A view turned 30 degrees past the last one shown often has a few geometrically verified
matches, too few to be accepted (``MatcherSettings.min_inliers``). ``ObjectMatcher.predict``
names it when its best weakly supported name is the only taught name whose stored views its
size, shape and colours agree with (``describe.BackGuesser.agreeing``).

Frames come from the studio renderer (sources/studio.py): a mug, a soup can and a jar of its
seed 2, each turned -60..+60 degrees as a presentation, and seen at 90 and 270 degrees; they
go through the real perception (depth segmentation, SIFT). The matcher searches exactly
(``exact=True``) so that its neighbours do not depend on FLANN's random kd-trees.
"""

from __future__ import annotations

import math

import cv2
import pytest

from kille_voice.eval.objects import observe
from kille_voice.perception.describe import BackGuesser
from kille_voice.perception.match import MatcherSettings, ObjectMatcher
from kille_voice.perception.pipeline import Perceiver
from kille_voice.perception.views import select_view_indices
from kille_voice.sources import studio

SEED = 2
NAMES = ("mug", "soup can", "jar")
TURN_YAWS = tuple(-60 + 10 * i for i in range(13))     # as the studio rotation protocol's
SIDES = (90, 270)
SETTINGS = MatcherSettings(exact=True, background_rebuild=False)


@pytest.fixture(scope="module")
def seen():
    """{name: (presentation observations, {side angle: observation})}."""
    room = studio.Room.build(SEED)
    perceiver = Perceiver()
    out = {}
    for name in NAMES:
        obj = studio.make_object(name, SEED)
        turn = [observe(studio.render_scene(
                    [studio.place(obj, yaw, dx_mm=10 * math.sin(math.pi * i / 12))], room, seed=i),
                    perceiver)
                for i, yaw in enumerate(TURN_YAWS)]
        sides = {a: observe(studio.render_scene([studio.place(obj, a)], room, seed=100 + a),
                            perceiver) for a in SIDES}
        out[name] = (turn, sides)
    return out


def taught(seen, names, settings=SETTINGS):
    """A matcher and the stored views' appearances for ``names``, views chosen as the agent
    chooses them from each presentation."""
    samples, appearances = [], []
    for name in names:
        turn = seen[name][0]
        for i in select_view_indices(turn):
            samples.append((name, turn[i].features))
            appearances.append((name, turn[i].appearance))
    cv2.setRNGSeed(0)
    return ObjectMatcher(settings).fit(samples), BackGuesser(appearances)


def recognise(matcher, guesser, observation, agreeing=None):
    cv2.setRNGSeed(0)       # RANSAC's draws: the same for the plain and the weak answer
    if agreeing is None:
        return matcher.predict(observation.features,
                               agreeing=lambda: guesser.agreeing(observation.appearance))
    return matcher.predict(observation.features, agreeing=lambda: agreeing)


def test_a_side_short_of_acceptance_is_named_when_its_appearance_agrees_with_it_alone(seen):
    matcher, guesser = taught(seen, NAMES)
    mug_side = seen["mug"][1][90]
    cv2.setRNGSeed(0)
    plain = matcher.predict(mug_side.features)
    assert plain.name is None and plain.looks_like is not None      # unknown, hedged by kind
    assert guesser.agreeing(mug_side.appearance) == ("mug",)
    named = recognise(matcher, guesser, mug_side)
    assert named.name == "mug" and named.verdict == "known"
    # weak geometry: verified inliers, but fewer than an instance match needs
    assert SETTINGS.weak_min_inliers <= named.matches < SETTINGS.min_inliers
    assert named.ranked[0].name == "mug" and named.ranked[0].score > 0
    assert named.looks_like is None and named.back_guess is None
    # every side view it names is the object shown
    for name in NAMES:
        for angle, observation in seen[name][1].items():
            answer = recognise(matcher, guesser, observation).name
            assert answer in (None, name), (name, angle, answer)


def test_appearance_agreeing_with_another_name_too_or_instead_leaves_it_unknown(seen):
    matcher, guesser = taught(seen, NAMES)
    mug_side = seen["mug"][1][90]
    assert recognise(matcher, guesser, mug_side, agreeing=("jar", "mug")).name is None
    assert recognise(matcher, guesser, mug_side, agreeing=("jar",)).name is None
    assert recognise(matcher, guesser, mug_side, agreeing=()).name is None


def test_weak_geometry_names_no_object_it_was_never_taught(seen):
    for left in NAMES:
        matcher, guesser = taught(seen, [n for n in NAMES if n != left])
        for angle, observation in seen[left][1].items():
            cv2.setRNGSeed(0)
            plain = matcher.predict(observation.features)
            weak = recognise(matcher, guesser, observation)
            # the rule adds no name (the colour check may take one away: a marginal match
            # whose colours are unlike its name's, tests/test_never_taught_refusal.py)
            assert weak.name in (None, plain.name), (left, angle, plain.name, weak.name)


def test_appearance_is_asked_only_for_a_view_the_matcher_would_refuse(seen):
    matcher, guesser = taught(seen, NAMES)
    asked = []

    def agreeing(observation):
        def ask():
            asked.append(observation)
            return guesser.agreeing(observation.appearance)
        return ask
    front = seen["jar"][0][6]                  # the presentation's middle frame: an instance
    cv2.setRNGSeed(0)
    assert matcher.predict(front.features, agreeing=agreeing(front)).name == "jar"
    assert asked == []
    side = seen["mug"][1][90]
    cv2.setRNGSeed(0)
    assert matcher.predict(side.features, agreeing=agreeing(side)).name == "mug"
    assert asked == [side]


def test_weak_minimum_zero_turns_the_rule_off_and_bad_values_are_refused(seen):
    off = MatcherSettings(exact=True, background_rebuild=False, weak_min_inliers=0)
    matcher, guesser = taught(seen, NAMES, off)
    assert recognise(matcher, guesser, seen["mug"][1][90]).name is None
    for bad in (3, 8, -1):
        with pytest.raises(ValueError, match="weak_min_inliers"):
            MatcherSettings(weak_min_inliers=bad)
