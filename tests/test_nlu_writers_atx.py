"""Wordings of writers AT-AX (issue 13.1, tenth round; tuned on them, with every earlier
writer): WordNet judges a new name's head (a feeling, a person, a time is asked about; a last
word WordNet knows as no noun is asked about), a relation between things of no shown kind is
asked about, a relation's name of two words cut to one is put back, a forget or a rename
with a reason about the thing after it is read and asked about, a laugh after a bare answer
is dropped, someone else's "that's not what I said" reported is asked about. The dialogue
asks about a loosely read relation before storing it: tests/test_dialogue_lessons.py.
Real sklearn training, real spaCy where installed, real WordNet (wordnet-base).
"""

from __future__ import annotations

import pytest

from kille_voice.language import wordnet
from kille_voice.nlu.doubt import unshown_head
from test_nlu_writers_uy import CONFIRM_BELOW, parser, reading  # noqa: F401  (a fixture)


@pytest.fixture(autouse=True)
def _wordnet():
    if not wordnet.installed():
        pytest.fail("WordNet's data.noun is missing: apt-get install wordnet-base "
                    "(the README's set-up command installs it)")


def test_wordnet_files_nouns_under_their_kinds():
    assert 6 in wordnet.files_of("kettle")                      # noun.artifact
    assert wordnet.files_of("headphones") == wordnet.files_of("headphone")
    assert wordnet.files_of("mice") == wordnet.files_of("mouse")
    assert wordnet.files_of("vibe") == frozenset({7})           # noun.attribute only
    assert wordnet.files_of("cara") is None
    assert wordnet.files_of("bunsen burner") is not None        # a compound


@pytest.mark.parametrize("name, asked", [
    ("kettle", False), ("lava lamp", False), ("textbook", False), ("postcard", False),
    ("scrunchie", False),        # unknown to WordNet, one word: a new name as typed
    ("vibe", True), ("lie tyler", True), ("controller cara", True), ("mousepad né", True),
])
def test_a_new_name_of_no_shown_kind_is_asked_about(name, asked):
    assert (unshown_head(name) is not None) == asked


@pytest.mark.parametrize("text, expected", [
    ("this is a vibe ngl", ("learn", {"object": "vibe"})),
    ("here's my controller cara", ("learn", {"object": "controller cara"})),
    ("I meant a mousepad né", ("relabel", {"object": "mousepad né"})),
    ("the haddock are behind the rocks this time of year",
     ("relation", {"target": "haddock", "relation": "behind", "landmark": "time"})),
    ("lol my girlfriend says that's not what i said yesterday", ("wrong", {})),
    ("forget the heparin vial, its expired", ("forget", {"object": "heparin vial"})),
    ("call the bear a teddy lol its cuter", ("rename", {"source": "bear", "target": "teddy"})),
])
def test_readings_that_may_not_be_meant_are_asked_about(parser, text, expected):
    intent = parser.parse(text)
    assert reading(intent) == expected
    assert intent.confidence < CONFIRM_BELOW


def test_a_plain_lesson_and_a_plain_not_what_i_said_are_acted_on(parser):
    lesson = parser.parse("this is a kettle")
    assert reading(lesson) == ("learn", {"object": "kettle"})
    assert lesson.confidence >= CONFIRM_BELOW
    for text in ("that is not what i said", "i never said that"):
        wrong = parser.parse(text)
        assert wrong.name == "wrong" and wrong.confidence >= CONFIRM_BELOW, text


@pytest.mark.parametrize("text", ["no lol", "no haha"])
def test_a_laugh_after_a_bare_answer_is_dropped(parser, text):
    assert reading(parser.parse(text)) == ("deny", {})


@pytest.mark.parametrize("text, expected", [
    ("the network switch is behind the monitor",
     {"target": "network switch", "relation": "behind", "landmark": "monitor"}),
    ("bp cuff's behind the drip stand",
     {"target": "bp cuff", "relation": "behind", "landmark": "drip stand"}),
    ("diaper cream in front of shoebox",
     {"target": "diaper cream", "relation": "in front of", "landmark": "shoebox"}),
    ("airpods r in front of the lava lamp",
     {"target": "airpods", "relation": "in front of", "landmark": "lava lamp"}),
])
def test_a_relations_name_of_two_words_is_kept_whole(parser, text, expected):
    assert reading(parser.parse(text)) == ("relation", expected)
