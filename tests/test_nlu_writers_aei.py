"""Wordings of writers AE-AI (issue 13.1, eighth round; tuned on them): a name never runs
over a comma ("where is the backpack, querido?"), a drawn-out "Nooo" is no person spoken
to, a lone name after "a" that the small model tags as an adjective ("a thimble") is read
and asked about, West African English's closing particles ("jare", "sha", "o"), and what
must stay unread: "when I said I'd ..., I meant ..." (a sentence meant, no name misheard)
and "a whole ..." (emphasis). Real sklearn training, and real spaCy where installed.
"""

from __future__ import annotations

import pytest

from test_nlu_writers_uy import CONFIRM_BELOW, parser, reading  # noqa: F401  (a fixture)


@pytest.mark.parametrize("text, expected", [
    # a word after the name's comma is no part of the name
    ("Where is the kettle, querido?", ("where_is", {"object": "kettle"})),
    ("Here is the lunch box, querido, look how shiny!", ("learn", {"object": "lunch box"})),
    ("Rename the bottle to tea cup, biko.", ("rename", {"source": "bottle", "target": "tea cup"})),
    ("no, I said a molcajete, mol-ca-je-te", ("relabel", {"object": "molcajete"})),
    # drawn out, an interjection is no name of someone else
    ("Nooo, that's not correct!", ("deny", {})),
    # West African English's closing particles
    ("forget about the box jare", ("forget", {"object": "box"})),
])
def test_writer_ae_to_ai_wordings_are_read(parser, text, expected):
    assert reading(parser.parse(text)) == expected


@pytest.mark.parametrize("text, name", [
    ("this is a thimble", "thimble"),
    ("No, I said a thimble, not a cup, goodness me.", "thimble"),
])
def test_a_lone_noun_tagged_as_an_adjective_is_read_and_asked_about(parser, text, name):
    intent = parser.parse(text)
    assert reading(intent)[1] == {"object": name}
    if parser.backend != "rules":
        # the small model tags "thimble" JJ (like "humble"): the name is asked about
        assert intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text", ["this is a stapled", "this is a lovely"])
def test_a_describing_word_after_a_is_still_no_name(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text", [
    "when i said i'd fix it, i meant the printer, not the whole office",
    "When I said we were late, I meant the bus, not you.",
])
def test_what_a_sentence_meant_relabels_nothing(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.name not in ("relabel", "merge")


def test_a_merge_after_said_is_still_read(parser):
    assert reading(parser.parse("when i said cap, i meant cup")) == \
        ("merge", {"source": "cap", "target": "cup"})


def test_a_whole_mess_is_no_lesson(parser):
    intent = parser.parse("this is a whole wahala o")
    assert intent is None or intent.name != "learn"


def test_a_name_over_a_comma_is_not_guessed_at(parser):
    # "cap, querido, I meant cup": read whole the merge's name would be "cap querido";
    # nothing is better than that guess
    intent = parser.parse("When I said cap, querido, I meant cup.")
    assert intent is None or intent.slots.get("source") != "cap querido"
