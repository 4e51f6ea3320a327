"""Wordings of writers BD-BH (issue 13.1, eleventh round, second part; tuned on them after
their two blind scores): closing particles of Singapore English and Tagalog and radio's
"over" end no name, a word said again by its syllables is said once, a noun in "-er" at the
end of a name is no comparative, a "that is not what I said" beside a remark or on the
telephone and a "forget it" with more after it are asked about (they take the last lesson
back), a noun the reading left out before the name is asked about, a Tagalog article and a
hyphened word before a name, "hard hat" and the other compounds WordNet has of a describing
word and a thing. Real sklearn training, real spaCy where installed, real
WordNet (wordnet-base).
"""

from __future__ import annotations

import pytest

from test_nlu_writers_atx import _wordnet  # noqa: F401  (an autouse fixture)
from test_nlu_writers_uy import CONFIRM_BELOW, parser, reading  # noqa: F401  (a fixture)


@pytest.mark.parametrize("text, known, expected", [
    ("this one is my wok lah", [], ("learn", {"object": "wok"})),
    ("this is my stethoscope po", [], ("learn", {"object": "stethoscope"})),
    ("i said wok lah, not walk", [], ("relabel", {"object": "wok"})),
    ("forget the thermometer na lang", ["thermometer"], ("forget", {"object": "thermometer"})),
    ("the challenge coin is in front of the brass lighter. over", [],
     ("relation", {"target": "challenge coin", "relation": "in front of",
                   "landmark": "brass lighter"})),
])
def test_a_closing_particle_is_no_part_of_the_name(parser, text, known, expected):
    assert reading(parser.parse(text, known)) == expected


@pytest.mark.parametrize("text, expected", [
    ("i said TOURNIQUET, tour-ni-quet", ("relabel", {"object": "tourniquet"})),
    ("this is my brass lighter", ("learn", {"object": "brass lighter"})),
    ("ang pen torch is behind the cup",
     ("relation", {"target": "pen torch", "relation": "behind", "landmark": "cup"})),
    ("the hi-vis vest is behind of the box",
     ("relation", {"target": "hi-vis vest", "relation": "behind", "landmark": "box"})),
    ("this is a t-shirt", ("learn", {"object": "t-shirt"})),
    # a describing word and a noun that WordNet has as one thing (writer N)
    ("ok this one is a hard hat", ("learn", {"object": "hard hat"})),
])
def test_the_name_is_read_whole(parser, text, expected):
    assert reading(parser.parse(text)) == expected


@pytest.mark.parametrize("text", [
    "hello? no no that is not what i said, i order 10 kilo chicken wing",
    "Pronto? No Carla, that is not what I said, you understand always wrong",
    "forget it, not important",
    "forget it lah, dont care",
])
def test_taking_the_last_lesson_back_beside_a_remark_is_asked_about(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text", ["no, that is not what i said", "that is not what i said",
                                  "forget it"])
def test_a_plain_not_what_i_said_is_still_acted_on(parser, text):
    intent = parser.parse(text)
    assert intent.name == "wrong" and intent.confidence >= CONFIRM_BELOW


def test_a_noun_left_out_before_the_name_is_asked_about(parser):
    tomato = parser.parse("this is called pincushion, the little tomato for the needles")
    assert tomato is None or tomato.confidence < CONFIRM_BELOW
    # a noun that points ("this yoke") is no name left out
    opener = parser.parse("Now this yoke here is called a bottle opener")
    assert reading(opener) == ("learn", {"object": "bottle opener"})
