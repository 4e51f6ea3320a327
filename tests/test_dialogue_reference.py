"""Which object is meant (dialogue.reference) on real perceived regions of rendered scenes."""

from __future__ import annotations

import pytest

from kille_voice.agent import Agent
from kille_voice.dialogue import reference
from kille_voice.messages import DialogueAct as Act
from kille_voice.perception.pipeline import Perceiver
from test_dialogue_scenes import scene_frame


@pytest.fixture(scope="module")
def views():
    perceiver = Perceiver()
    return {name: perceiver.perceive(scene_frame(name))
            for name in ("cup_book", "cup_book_bottle", "book_bottle")}


def test_position_words_pick_regions_left_to_right(views):
    view = views["cup_book_bottle"]          # cup, book, bottle from left to right
    xs = [r.centroid_mm[0] for r in view.regions]
    everything = range(len(view.regions))
    left, middle, right = sorted(everything, key=lambda i: xs[i])
    assert reference.resolve("left", view.regions, everything, None) == left
    assert reference.resolve("middle", view.regions, everything, None) == middle
    assert reference.resolve("right", view.regions, everything, None) == right
    # The book's face is far larger than the cup's or the bottle's.
    assert reference.resolve("bigger", view.regions, everything, None) == middle
    two = views["cup_book"]
    assert reference.resolve("middle", two.regions, range(2), None) is None
    # "the other one": the one not named last; without a naming there is no "other".
    assert reference.resolve("other", two.regions, range(2), 0) == 1
    assert reference.resolve("other", two.regions, range(2), None) is None
    assert reference.resolve("sideways", two.regions, range(2), None) is None


def test_the_question_names_the_candidates_by_position(views):
    assert reference.choice_question(views["cup_book"].regions, (0, 1)) == \
        "Which one do you mean \u2014 the left one or the right one?"
    assert reference.choice_question(views["cup_book_bottle"].regions, (0, 1, 2)) == \
        "Which one do you mean \u2014 the left one, the middle one or the right one?"


def test_a_different_object_in_the_same_place_is_not_the_named_one(views):
    names = reference.SceneNames()
    first, later = views["cup_book"], views["book_bottle"]
    names.follow(first)
    names.remember(first.regions[0].centroid_mm, first.features[0], "cup")
    assert names.name_of(first.regions[0], first.features[0]) == "cup"
    names.follow(later)                      # same number of regions: the same scene
    # The book now stands where the cup stood (within a few mm): not called "cup".
    assert abs(later.regions[0].centroid_mm[0] - first.regions[0].centroid_mm[0]) < 60
    assert names.name_of(later.regions[0], later.features[0]) is None


def test_after_new_objects_are_put_down_the_only_unknown_one_is_named(tmp_path):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as agent:
        agent.show(scene_frame("cup_book"))
        agent.handle_text("this is a cup")
        agent.handle_text("the left one")
        agent.handle_text("this is a book")
        agent.show(scene_frame("book_bottle"))
        (turn,) = agent.handle_text("this is a bottle")
        assert (turn.act, turn.text) == (Act.LEARNED, "Ok, I learned bottle.")
        (bottle,) = agent.store.samples("bottle")
        assert bottle.view["centroid_mm"][0] > 0
        assert [(o.name, o.samples) for o in agent.store.objects()] == \
            [("book", 1), ("bottle", 1), ("cup", 1)]


def test_choose_without_a_question_is_answered_honestly(tmp_path):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as agent:
        agent.show(scene_frame("cup_book"))
        (turn,) = agent.handle_text("the left one")
        assert turn.act is Act.ERROR and "wasn't asking" in turn.text
        assert agent.store.objects() == []


def test_the_other_one_is_the_one_beside_the_object_already_known(tmp_path):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as agent:
        agent.show(scene_frame("cup"))
        agent.handle_text("this is a cup")
        agent.show(scene_frame("cup_book"))     # a new scene: nothing named in it yet
        (turn,) = agent.handle_text("the other one is a book")
        assert (turn.act, turn.text) == (Act.LEARNED, "Ok, I learned book.")
        (book,) = agent.store.samples("book")
        assert book.view["centroid_mm"][0] > 0
