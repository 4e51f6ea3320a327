"""Wordings of writers AY-BC (issue 13.1, eleventh round; tuned on them, with every earlier
writer): a taught name with the person spoken to or a Pidgin "dey" after it in a question or
a relation, a relation beside a remark asked about, more wordings of the merge ("every time
I said", "when I talk", a time after the name), a bare compound after "i meant", a noun the
fit took for the template's article put back, openers said for the record or to be clear,
what other people call a thing asked about, a change asked for ("can u rename ..."), a
command run on into a remark with no comma read and asked about.
Real sklearn training, real spaCy where installed, real WordNet (wordnet-base).
"""

from __future__ import annotations

import pytest

from test_nlu_writers_atx import _wordnet  # noqa: F401  (an autouse fixture)
from test_nlu_writers_uy import CONFIRM_BELOW, parser, reading  # noqa: F401  (a fixture)


@pytest.mark.parametrize("text, known, expected", [
    ("where the power bank dey?", ["power bank"], ("where_is", {"object": "power bank"})),
    ("abeg where my screwdriver dey now", ["screwdriver"],
     ("where_is", {"object": "screwdriver"})),
    ("the glitter pen is near the cup dad dont move it", [],
     ("relation", {"target": "glitter pen", "relation": "near", "landmark": "cup"})),
    # words after a taught name that may be part of another name keep it whole
    ("where is the cup holder", [], ("where_is", {"object": "cup holder"})),
])
def test_a_taught_name_before_words_that_name_nothing(parser, text, known, expected):
    assert reading(parser.parse(text, known)) == expected


def test_a_change_never_cuts_a_name_back_to_a_taught_one(parser):
    # "cuter" is no noun, but a box cutter mistyped: forgetting the box would be a guess
    assert reading(parser.parse("forget the box cuter")) != ("forget", {"object": "box"})


def test_a_relation_beside_a_remark_is_asked_about(parser):
    remark = parser.parse("My lab is to the left of the elevator, please come visit.")
    assert reading(remark) == ("relation", {"target": "lab", "relation": "to the left of",
                                            "landmark": "elevator"})
    assert remark.confidence < CONFIRM_BELOW
    plain = parser.parse("the cup is to the left of the box")
    assert plain.confidence >= CONFIRM_BELOW


@pytest.mark.parametrize("text, known, expected", [
    ("Just to clarify, every time I said hold punch I meant hole punch.", ["hold punch"],
     {"source": "hold punch", "target": "hole punch"}),
    ("C'mere, when I said kettle there a while ago I meant keg, you heard me wrong, boy.",
     ["kettle"], {"source": "kettle", "target": "keg"}),
    ("when i said drip i meant drip stand", ["drip"], {"source": "drip", "target": "drip stand"}),
])
def test_more_wordings_of_the_merge(parser, text, known, expected):
    assert reading(parser.parse(text, known)) == ("merge", expected)


def test_an_order_after_i_said_is_no_new_name(parser):
    intent = parser.parse("I said wear goggles, why are you not wearing?")
    assert intent is None or intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text, expected", [
    ("beer mat is in front of the cup",
     {"target": "beer mat", "relation": "in front of", "landmark": "cup"}),
    ("Excuse me, eraser is in front of pencil case.",
     {"target": "eraser", "relation": "in front of", "landmark": "pencil case"}),
    ("Noting for the record that the mouse pad is in front of the monitor.",
     {"target": "mouse pad", "relation": "in front of", "landmark": "monitor"}),
])
def test_a_relation_without_its_articles_keeps_its_names_whole(parser, text, expected):
    assert reading(parser.parse(text)) == ("relation", expected)


def test_what_other_people_call_a_thing_is_not_acted_on(parser):
    customers = parser.parse("My customers call the crown a winder, but this is wrong",
                             ["crown"])
    assert customers is None or customers.confidence < CONFIRM_BELOW
    boys = parser.parse("the boys call the foreman a dinosaur lol", ["foreman"])
    assert boys is None or boys.confidence < CONFIRM_BELOW
    mine = parser.parse("call the bear a teddy thats wat i call him", ["bear"])
    assert reading(mine) == ("rename", {"source": "bear", "target": "teddy"})
    assert mine.confidence >= CONFIRM_BELOW


@pytest.mark.parametrize("text, known, expected", [
    ("can u rename the slime to mr gloopy plz", ["slime"],
     ("rename", {"source": "slime", "target": "mr gloopy"})),
    ("Let's rename the notepad to legal pad", ["notepad"],
     ("rename", {"source": "notepad", "target": "legal pad"})),
    ("go ahead and forget the pager", ["pager"], ("forget", {"object": "pager"})),
    # the asking dropped only before a change: the question keeps its reading
    ("can you name this thing for me", [], ("recognize", {})),
])
def test_a_change_asked_for(parser, text, known, expected):
    assert reading(parser.parse(text, known)) == expected


@pytest.mark.parametrize("text, known, expected", [
    ("forget the slime plz its gone in the bin", ["slime"], ("forget", {"object": "slime"})),
    ("this 1 is a unicorn plushie i got it for my birthday", [],
     ("learn", {"object": "unicorn plushie"})),
    ("heres my lunchbox its got frozen on it elsa is the best", [],
     ("learn", {"object": "lunchbox"})),
])
def test_a_command_run_on_into_a_remark_is_read_and_asked_about(parser, text, known,
                                                                  expected):
    intent = parser.parse(text, known)
    assert reading(intent) == expected
    assert intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text, known, never", [
    # the correction goes on after "i said": no remark to cut off
    ("fan i said creek i meant creel.", ["creek"], ("relabel", {"object": "creek"})),
    ("forget forget the gnome no i mean forget the bear", [], ("forget", {"object": "gnome"})),
    ("this is a great day i love it", [], ("learn", {"object": "great day"})),
])
def test_a_run_on_cut_reads_no_change_that_was_not_meant(parser, text, known, never):
    assert reading(parser.parse(text, known)) != never
