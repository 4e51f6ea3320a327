"""Wordings of writers Z-AD (issue 13.1, seventh round; tuned on them): gamer and streamer
chat (emoticons, "ts", "nah", "ur right", "mb", "bruh"), Scots spellings, German English
("ja", "I have not said that"), words split or swapped for homophones in dictation ("for
get", "the write of", "good by", "things you no"), a tester's item label before a colon,
and what must be asked about, not acted on: a new name of one letter, a "no" that names
something else, "not what I ordered". Real sklearn training, and real spaCy where installed.
"""

from __future__ import annotations

import pytest

from test_nlu_writers_uy import CONFIRM_BELOW, parser, reading  # noqa: F401  (a fixture)


@pytest.mark.parametrize("text, expected", [
    # gamer chat: "ts" is "this", "nah" is "no", "ur" before an answer word is "you are",
    # emoticons are no words and their capital no person
    ("ts is a mousepad lol", ("learn", {"object": "mousepad"})),
    ("nah i said mousepad", ("relabel", {"object": "mousepad"})),
    ("ur right :D", ("correct", {})),
    # chat shorthand after the sentence ("my bad", "bruh", "don't worry")
    ("when i said cup i meant mug mb", ("merge", {"source": "cup", "target": "mug"})),
    ("no i meant the keyboard bruh", ("relabel", {"object": "keyboard"})),
    # Scots spellings
    ("the bunnet is ahint the box",
     ("relation", {"target": "bunnet", "relation": "behind", "landmark": "box"})),
    ("whaurs ma cup", ("where_is", {"object": "cup"})),
    # German "ja" and "I have not said that"
    ("Ja, that is correct.", ("correct", {})),
    # dictation's split words and homophones
    ("for get the cup please", ("forget", {"object": "cup"})),
    ("the box is to the write of the book",
     ("relation", {"target": "box", "relation": "to the right of", "landmark": "book"})),
    ("good by then", ("bye", {})),
    # a tester's item label before a colon is no person spoken to
    ("TC_01: This is a stapler.", ("learn", {"object": "stapler"})),
])
def test_writer_z_to_ad_wordings_are_read(parser, text, expected):
    assert reading(parser.parse(text)) == expected


@pytest.mark.parametrize("text, expected", [
    ("I have not said that.", ("wrong", {})),
    ("tell me everything you no", ("knowledge", {})),
])
def test_german_past_and_dictated_know_are_read_surely(parser, text, expected):
    intent = parser.parse(text)
    assert reading(intent) == expected and intent.confidence >= CONFIRM_BELOW


@pytest.mark.parametrize("text", ["do you no what this is", "i said no"])
def test_no_after_you_is_know_only_at_the_end(parser, text):
    # "do you no" was read before this round; "i said no" keeps its "no"
    intent = parser.parse(text)
    assert intent is None or intent.name != "knowledge"


def test_ur_before_a_noun_is_still_your(parser):
    intent = parser.parse("forget ur cup")
    assert intent is None or intent.confidence < CONFIRM_BELOW or intent.name != "forget"


@pytest.mark.parametrize("text", ["thats a W ngl", "that's an L"])
def test_a_new_name_of_one_letter_is_asked_about(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text", ["That is not a bug, that is a feature, haha.",
                                  "that is not a hat, that is a bowl"])
def test_a_no_that_names_something_else_is_asked_about(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.name != "deny" or intent.confidence < CONFIRM_BELOW
    # the bare answer is still acted on
    assert reading(parser.parse("no, that is wrong")) == ("deny", {})


@pytest.mark.parametrize("text", ["nah thats not what i ordered mate",
                                  "thats not what i asked for"])
def test_not_what_i_did_other_than_say_is_asked_about(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.name != "wrong" or intent.confidence < CONFIRM_BELOW
    # what was said or meant is still "wrong" at once
    said = parser.parse("thats not what we said")
    assert reading(said) == ("wrong", {}) and said.confidence >= CONFIRM_BELOW


@pytest.mark.parametrize("text, expected", [
    ("where is the cub", ("where_is", {"object": "cup"})),
    ("the bare is behind the box",
     ("relation", {"target": "bear", "relation": "behind", "landmark": "box"})),
])
def test_a_dictated_sound_alike_of_a_known_name_is_that_name(parser, text, expected):
    assert reading(parser.parse(text)) == expected


def test_a_change_to_a_sound_alike_of_a_known_name_is_asked_about(parser):
    intent = parser.parse("forget the cub")
    assert reading(intent) == ("forget", {"object": "cup"})
    assert intent.confidence < CONFIRM_BELOW
    # a word the agent knows is that word, and a new name is never respelled
    assert reading(parser.parse("where is the cub", known_objects=["cub"])) == \
        ("where_is", {"object": "cub"})
    assert reading(parser.parse("this is a cub")) == ("learn", {"object": "cub"})


@pytest.mark.parametrize("text, expected", [
    ("tiffin box is behind the bottle",
     ("relation", {"target": "tiffin box", "relation": "behind", "landmark": "bottle"})),
    ("steel tumbler is in front of the bottle",
     ("relation", {"target": "steel tumbler", "relation": "in front of", "landmark": "bottle"})),
    ("energy drink's close to the cup",
     ("relation", {"target": "energy drink", "relation": "close to", "landmark": "cup"})),
    ("Kindly note, tiffin box is behind the bottle.",
     ("relation", {"target": "tiffin box", "relation": "behind", "landmark": "bottle"})),
])
def test_a_relation_whose_name_opens_without_its_article(parser, text, expected):
    assert reading(parser.parse(text)) == expected


def test_a_form_of_address_before_a_bare_name_is_no_part_of_it(parser):
    intent = parser.parse("Sir, burette is behind the box.")
    assert intent is None or "sir" not in intent.slots.get("target", "")


@pytest.mark.parametrize("text, expected", [
    # German "das Ding mit dem Namen X"
    ("This is the thing with the name oscilloscope.", ("learn", {"object": "oscilloscope"})),
    ("Where is the object with the name oscilloscope?",
     ("where_is", {"object": "oscilloscope"})),
    # the thing set apart before "forget it" / German "make it away" (wegmachen)
    ("The power supply, please make it away from your memory.",
     ("forget", {"object": "power supply"})),
    ("the cup, forget it", ("forget", {"object": "cup"})),
    # how a thing is put where it is
    ("Where is the steel tumbler kept?", ("where_is", {"object": "steel tumbler"})),
    ("where is the cup located", ("where_is", {"object": "cup"})),
    # the command to learn before the lesson
    ("Kindly learn this object, it is a tiffin box.", ("learn", {"object": "tiffin box"})),
])
def test_german_and_indian_english_constructions(parser, text, expected):
    assert reading(parser.parse(text)) == expected


def test_a_thing_set_apart_before_forget_it_is_no_grammar_sentence(parser):
    # rewritten, the text is as sure as a free reading at most
    assert parser.parse("the cup, forget it").confidence < 1.0


def test_a_no_naming_a_thing_never_taught_is_asked_about(parser):
    intent = parser.parse("thats not a toy mia. thats daddys phone")
    assert intent is None or intent.name != "deny" or intent.confidence < CONFIRM_BELOW
    # of a name the agent knows (it asks "is this a X?" of such names) it is the answer
    known = parser.parse("no it is not a sieve", known_objects=["sieve"])
    assert reading(known) == ("deny", {}) and known.confidence >= CONFIRM_BELOW
    unknown = parser.parse("no it is not a sieve")
    assert reading(unknown) == ("deny", {}) and unknown.confidence < CONFIRM_BELOW


def test_a_form_of_address_before_a_new_clause_ends_the_command(parser):
    intent = parser.parse("That is a hearing aid dear it goes in my ear when I remember")
    assert reading(intent) == ("learn", {"object": "hearing aid"})
    # the rest is a remark beside the lesson: asked about, not acted on
    assert intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text", ["Can you tell where is the ID card?",
                                  "can you tell me where is the id card"])
def test_a_question_kept_in_its_order_after_can_you_tell(parser, text):
    assert reading(parser.parse(text)) == ("where_is", {"object": "id card"})


@pytest.mark.parametrize("text, expected", [
    ("It is a cup itself, not a mug.", ("learn", {"object": "cup"})),
    ("this is a strainer, not a sieve", ("learn", {"object": "strainer"})),
])
def test_a_name_set_against_another_after_it_is_the_lesson(parser, text, expected):
    assert reading(parser.parse(text)) == expected


def test_a_no_set_against_another_name_is_still_a_no(parser):
    assert reading(parser.parse("that is not a cup, not a mug")) == ("deny", {})


@pytest.mark.parametrize("text", ["they call the box a crate",
                                  "people usually call the cup a mug"])
def test_what_others_call_a_thing_is_asked_about(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.confidence < CONFIRM_BELOW
    # the tutor's own "call" is a rename acted on
    own = parser.parse("please call the cup a mug")
    assert reading(own) == ("rename", {"source": "cup", "target": "mug"})
    assert own.confidence >= CONFIRM_BELOW


@pytest.mark.parametrize("text, expected", [
    ("wheres the hard hat gone", ("where_is", {"object": "hard hat"})),
    ("the soft toy is close to the box",
     ("relation", {"target": "soft toy", "relation": "close to", "landmark": "box"})),
])
def test_a_taught_thing_keeps_the_describing_word_that_starts_its_name(parser, text,
                                                                         expected):
    assert reading(parser.parse(text)) == expected
    # a name the agent knows without it still wins
    known = parser.parse("wheres the hard hat gone", known_objects=["hat"])
    assert reading(known) == ("where_is", {"object": "hat"})


def test_gone_to_after_a_where_question_is_no_part_of_the_name(parser):
    assert reading(parser.parse("Where's the paint can gone to, sorry?")) == \
        ("where_is", {"object": "paint can"})


@pytest.mark.parametrize("text, expected", [
    ("Genau, that is right.", ("correct", {})),
    ("Doch, I said shoebox, not shoe!", ("relabel", {"object": "shoebox"})),
])
def test_german_openers_of_an_answer_or_a_correction(parser, text, expected):
    assert reading(parser.parse(text)) == expected
