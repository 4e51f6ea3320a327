"""Hesitations and restarts in typed or transcribed text (issue 13.1): "this is uh this is a
sieve" is a lesson about a sieve, and the words a restart repeats are read once."""

from __future__ import annotations

import pytest

from kille_voice.nlu.parse import IntentParser


@pytest.fixture(scope="module")
def parser():
    return IntentParser(nlp="rules")


@pytest.mark.parametrize("text, intent, slots", [
    ("this is uh this is a sieve", "learn", {"object": "sieve"}),
    ("um this is a um a ladle", "learn", {"object": "ladle"}),
    ("er i said a ladle", "relabel", {"object": "ladle"}),
    ("please uh forget the um the sieve", "forget", {"object": "sieve"}),
    ("um call the box a crate i think", "rename", {"source": "box", "target": "crate"}),
    ("the the cup is near the book", "relation",
     {"target": "cup", "relation": "near", "landmark": "book"}),
])
def test_hesitations_and_restarts_are_read_through(parser, text, intent, slots):
    got = parser.parse(text)
    assert got is not None and (got.name, dict(got.slots)) == (intent, slots)


def test_a_question_ending_in_you_know_keeps_it(parser):
    # "you know" is a hedge after a sentence, but here it is the question itself.
    got = parser.parse("um what do you know then")
    assert got is not None and got.name == "knowledge"


def test_a_name_of_a_repeated_word_is_not_a_restart(parser):
    got = parser.parse("this is a tom tom")
    assert got is not None and got.slots == {"object": "tom tom"}


def test_hesitations_alone_are_not_a_request(parser):
    assert parser.parse("um er uh") is None


def test_you_know_as_the_object_of_a_request_is_not_a_hedge(parser):
    got = parser.parse("could you tell me everything you know")
    assert got is not None and got.name == "knowledge"


@pytest.mark.parametrize("text,intent,slots", [
    # Scots and chat spellings (parse.CHAT_SPELLINGS, writer L's kind, in other words)
    ("ma mug is tae the left o the book", "relation",
     {"target": "mug", "relation": "to the left of", "landmark": "book"}),
    ("forget aboot the gnome", "forget", {"object": "gnome"}),
    ("wheres ma cup", "where_is", {"object": "cup"}),
    # letters typed three times or more for stress are read once
    ("nooo", "deny", {}),
    ("byeeee", "bye", {}),
    # "back side of" is "behind" (writer K's kind)
    ("the cup is back side of the box", "relation",
     {"target": "cup", "relation": "behind", "landmark": "box"}),
])
def test_dialect_and_chat_spellings_are_read_as_the_words_they_spell(parser, text, intent,
                                                                     slots):
    got = parser.parse(text)
    assert got is not None and (got.name, dict(got.slots)) == (intent, slots)


@pytest.mark.parametrize("text,intent,slots", [
    # a name beside a relation ends there: terse relations with no "is" (writer M's kind)
    ("the mug near the cup", "relation",
     {"target": "mug", "relation": "near", "landmark": "cup"}),
    ("spoon left of bowl", "relation",
     {"target": "spoon", "relation": "to the left of", "landmark": "bowl"}),
    # a new name that ends with the old one is the new name, not the old one again
    ("please rename the box to tool box", "rename", {"source": "box", "target": "tool box"}),
    ("call the cup a tea cup", "rename", {"source": "cup", "target": "tea cup"}),
])
def test_terse_relations_and_longer_new_names_are_read(parser, text, intent, slots):
    got = parser.parse(text)
    assert got is not None and (got.name, dict(got.slots)) == (intent, slots)


@pytest.mark.parametrize("text,intent", [("thats no right", "deny"),
                                         ("naw thats no whit i said", "wrong")])
def test_scots_no_after_is_not(parser, text, intent):
    got = parser.parse(text)
    assert got is not None and got.name == intent


@pytest.mark.parametrize("text,intent,slots", [
    # openers of Indian English and Scots are fillers, not a person addressed
    ("Arre, that is not what I said!", "wrong", {}),
    ("Chalo, bye bye.", "bye", {}),
    ("Do the needful and forget the box.", "forget", {"object": "box"}),
    # "from now onwards" after a new name says when it holds
    ("call the bear a teddy from now onwards", "rename", {"source": "bear", "target": "teddy"}),
])
def test_openers_and_when_a_name_holds_are_read_through(parser, text, intent, slots):
    got = parser.parse(text)
    assert got is not None and (got.name, dict(got.slots)) == (intent, slots)


@pytest.mark.parametrize("text,intent,slots", [
    # Indian English "told" for "said", emphasis "only" after a name (writer K's kind)
    ("I told ladle, not spoon.", "relabel", {"object": "ladle"}),
    ("What I said was thimble only.", "relabel", {"object": "thimble"}),
])
def test_told_for_said_and_emphasis_after_a_name(parser, text, intent, slots):
    got = parser.parse(text)
    assert got is not None and (got.name, dict(got.slots)) == (intent, slots)


@pytest.mark.parametrize("text", ["I told the plumber we need the taps by Monday itself.",
                                  "i told him the cup was broken"])
def test_told_to_someone_is_no_relabel(parser, text):
    got = parser.parse(text)
    assert got is None or got.name not in ("learn", "relabel", "forget", "merge", "rename") \
        or got.confidence < 0.8
