"""Typed text in clauses (issue 13.1, ``nlu/clauses.py``): the command is one clause and the
rest a remark to someone else; the command clause is read, an aside never becomes part of a
name, and two different changes in one text are not guessed between. Through the agent (the
store after a two-command text, after a command with an aside): tests/test_nlu_doubt.py.

Real sklearn training and real spaCy where installed (the rules backend for the parts that
do not need it).
"""

from __future__ import annotations

import pytest

from kille_voice.language.grammar import Grammar
from kille_voice.messages import Intent
from kille_voice.nlu.clauses import agrees, combine, split_clauses, split_commas
from kille_voice.nlu.parse import CHANGING, IntentParser, ParserSettings


@pytest.fixture(scope="module")
def parser() -> IntentParser:
    return IntentParser(Grammar.load(), nlp="auto")


def reading(intent):
    return None if intent is None else (intent.name, dict(intent.slots))


# ------------------------------------------------------------------ splitting

def test_clauses_split_at_sentence_punctuation_dashes_and_brackets():
    assert split_clauses("Forget the car. Leo took it in the bath.") == [
        "Forget the car", "Leo took it in the bath"]
    assert split_clauses("This is a — Leo, sit DOWN — this is a juice box.") == [
        "This is a", "Leo, sit DOWN", "this is a juice box"]
    assert split_clauses("Where is it -- hang on -- where is it?") == [
        "Where is it", "hang on", "where is it"]
    assert split_clauses("this is a cup (the blue one)") == ["this is a cup", "the blue one"]
    # a bracketed aside inside a clause: the words around it stay one clause
    assert split_clauses("The jug (a tall one) is near the sink.") == [
        "The jug   is near the sink", "a tall one"]
    assert split_clauses("1) this is a cup") == ["1", "this is a cup"]
    assert split_clauses("Hang on, hang on... okay, this one's a rattle.") == [
        "Hang on, hang on", "okay, this one's a rattle"]


def test_a_hyphen_in_a_word_and_a_decimal_point_split_nothing():
    assert split_clauses("Say bye-bye to Daddy, wave!") == ["Say bye-bye to Daddy, wave"]
    assert split_clauses("this is a 3.5 inch disk") == ["this is a 3.5 inch disk"]
    assert split_clauses("...!?") == []


def test_commas_stay_inside_a_clause_until_split_on_purpose():
    (clause,) = split_clauses("When I said train, I meant toy train.")
    assert split_commas(clause) == ["When I said train", "I meant toy train"]


# ------------------------------------------------------------------ combining

def test_the_same_change_said_twice_agrees_and_an_echo_of_a_name_agrees():
    bottle = Intent("relabel", {"object": "bottle"}, 0.9)
    assert combine([bottle, None, Intent("relabel", {"object": "bottle"}, 1.0)],
                   CHANGING) == (Intent("relabel", {"object": "bottle"}, 1.0), None)
    rename = Intent("rename", {"source": "rattle", "target": "shaker"}, 0.7)
    echo = Intent("relabel", {"object": "shaker"}, 0.94)
    assert agrees(echo, rename) and not agrees(rename, echo)
    assert combine([rename, echo], CHANGING) == (rename, None)


def test_two_different_changes_are_refused_not_guessed():
    intent, why = combine([Intent("learn", {"object": "kettle"}, 1.0),
                           Intent("forget", {"object": "cup"}, 1.0)], CHANGING)
    assert intent is None and "differently" in why


def test_a_doubtful_change_beside_a_sure_one_is_a_remark():
    sure = Intent("merge", {"source": "cap", "target": "cup"}, 1.0)
    doubtful = Intent("relabel", {"object": "crying"}, 0.79)
    assert combine([sure, doubtful], CHANGING, sure=0.8) == (sure, None)
    assert combine([sure, doubtful], CHANGING)[0] is None        # both count as sure


def test_a_change_wins_over_a_bare_reply_and_a_named_command_over_a_bare_one():
    learn = Intent("learn", {"object": "banana"}, 0.6)
    assert combine([learn, Intent("deny", {}, 0.9)], CHANGING) == (learn, None)
    where = Intent("where_is", {"object": "cup"}, 0.6)
    assert combine([Intent("correct", {}, 1.0), where], CHANGING) == (where, None)
    assert combine([None, None], CHANGING) == (None, None)


# ------------------------------------------------------------------ through the parser

COMMAND_AND_ASIDE = [
    ("Forget the car. Leo took it in the bath.", ("forget", {"object": "car"})),
    ("It's called a hairbrush — Mia, stop pulling her hair!",
     ("learn", {"object": "hairbrush"})),
    ("When I said cap I meant cup — sorry, the baby was crying.",
     ("merge", {"source": "cap", "target": "cup"})),
    ("This is a — Leo, sit DOWN — this is a juice box.", ("learn", {"object": "juice box"})),
    ("Right, this is a spirit level. Lovely bit of kit, that.",
     ("learn", {"object": "spirit level"})),
    ("I said bottle — Leo, give me that — I said bottle.", ("relabel", {"object": "bottle"})),
    ("Where is the juice box — hang on — where's the juice box?",
     ("where_is", {"object": "juice box"})),
    ("The rattle is near the paint can, don't worry, the lid's on.",
     ("relation", {"target": "rattle", "relation": "near", "landmark": "paint can"})),
    ("Hang on, hang on... okay, this one's a rattle.", ("learn", {"object": "rattle"})),
    ("Ah — when I said cup I meant teacup. My mistake.",
     ("merge", {"source": "cup", "target": "teacup"})),
    ("Now then, this is a kettle.", ("learn", {"object": "kettle"})),
    ("Whereabouts is the paint can?", ("where_is", {"object": "paint can"})),
    ("What I actually said was teacup.", ("relabel", {"object": "teacup"})),
    # a comma inside the command is kept; the parts are read where the whole is not
    ("When I said train, I meant toy train.",
     ("merge", {"source": "train", "target": "toy train"})),
    ("I meant the rattle, sorry, she threw it.", ("relabel", {"object": "rattle"})),
    ("Here's the toy train, hang on, let me hold it still.",
     ("learn", {"object": "toy train"})),
    ("Can you call the rattle a shaker? Hang on, yeah, a shaker.",
     ("rename", {"source": "rattle", "target": "shaker"})),
    ("You recorded something I did not say; please delete it.", ("wrong", {})),
    # a bracketed aside inside the command is left out of it
    ("The kettle (an old copper one, sadly dented) is behind the teapot.",
     ("relation", {"target": "kettle", "relation": "behind", "landmark": "teapot"})),
    ("the cup (blue, plastic) is near the box",
     ("relation", {"target": "cup", "relation": "near", "landmark": "box"})),
]


@pytest.mark.parametrize("text, expected", COMMAND_AND_ASIDE)
def test_the_command_clause_is_read(parser, text, expected):
    assert reading(parser.parse(text)) == expected


# Remarks to someone else, with a command's words in a clause: no change of knowledge.
NOT_FOR_THE_AGENT = [
    "That's not a hat, sweetie, that's a bowl.",
    "This is a proper cup of tea, cheers, love.",
    "Where is your coat? Where did you put it?",
    "It's called sharing, Mia, we've talked about this.",
    "I said one biscuit, Leo. One.",
    "Forget the manual, I could have that boiler apart in ten minutes.",
    "It's called retirement, apparently: all the tea you can drink.",
    "Don't call your brother a baby, that's not nice.",
    "The baby was crying. Sorry, the baby was crying.",
    "Okay, this is a mess, Leo, look at it.",
]


@pytest.mark.parametrize("text", NOT_FOR_THE_AGENT)
def test_a_remark_to_someone_else_changes_no_knowledge(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.name not in CHANGING, intent


@pytest.mark.parametrize("text", [
    "This is a kettle. Forget the cup.",
    "Call the box a crate. No, call the box a bin.",
    "I said bottle. I said cup.",
])
def test_two_different_commands_in_one_text_are_not_guessed(parser, text):
    explained = parser.explain(text)
    assert explained.intent is None
    assert explained.refused == "two clauses change knowledge differently"


def test_a_sentence_of_the_grammar_is_still_read_first(parser):
    explained = parser.explain("this is a book")
    assert explained.how == "grammar" and reading(explained.intent) == (
        "learn", {"object": "book"})


def test_a_comma_part_that_changes_knowledge_must_be_sure(parser):
    # "forget" of a name nobody taught is less sure (x 0.75) and under the part floor;
    # once the name is known, the same text forgets it.
    assert parser.parse("Forget the torch, would you?") is None
    assert reading(parser.parse("Forget the torch, would you?", known_objects=["torch"])) == (
        "forget", {"object": "torch"})


def test_a_person_addressed_by_name_makes_the_clause_a_remark(parser):
    # a capitalised word before the command may be a person's name or an opener of another
    # language ("Aniyo, ..."): the command is asked about, never acted on
    leo = parser.explain("Leo, this is a spoon")
    assert leo.asked == "it opens with a word that may name someone else"
    assert leo.intent.confidence < 0.8
    # a family word is a person spoken to: refused
    assert parser.explain("Mummy, this is a spoon").refused == "said to someone else"
    # a name the agent knows is a thing, not a person
    assert reading(parser.parse("Bob, this is a spoon", known_objects=["bob"])) == (
        "learn", {"object": "spoon"})


def test_the_part_floor_is_validated():
    with pytest.raises(ValueError, match="part_changing_floor"):
        ParserSettings(part_changing_floor=0.4)
    with pytest.raises(ValueError, match="part_changing_floor"):
        ParserSettings(part_changing_floor=1.5)


def test_without_spacy_the_clause_step_reads_the_same_commands():
    rules = IntentParser(Grammar.load(), nlp="rules")
    assert reading(rules.parse("Forget the car. Leo took it in the bath.")) == (
        "forget", {"object": "car"})
    assert rules.explain("This is a spoon, Mia, look").refused == "said to someone else"
    # at the start any word is capitalised: without spaCy it is no name there
    assert reading(rules.parse("Earlier, when I said cop, I meant cup.")) == (
        "merge", {"source": "cop", "target": "cup"})
    intent = rules.parse("This is a kettle. Forget the cup.")
    assert intent is None


def test_a_text_of_many_clauses_or_parts_is_read_whole(parser, monkeypatch):
    from kille_voice.nlu import parse as parse_module
    read = []
    original = IntentParser._free_text

    def counting(self, words, objects, relations):
        read.append(tuple(words))
        return original(self, words, objects, relations)

    monkeypatch.setattr(IntentParser, "_free_text", counting)
    many_parts = ", ".join(f"cup {name}" for name in "abcdefghijklmnopqrst")
    parser.explain(many_parts)
    # the whole text, with and without its fillers at most: no part is read on its own
    assert all(len(words) > 30 for words in read) and 1 <= len(read) <= 2
    read.clear()
    many_clauses = ". ".join(["forget the cup"] + ["leo took it"] * parse_module.MAX_CLAUSES)
    parser.explain(many_clauses)
    assert read and ("forget", "the", "cup") not in read and ("leo", "took", "it") not in read
    read.clear()
    few_clauses = ". ".join(["forget the cup"] + ["leo took it"] * 2)
    parser.explain(few_clauses)
    assert ("leo", "took", "it") in read        # below the bound, each clause is read


@pytest.mark.parametrize("nlp", ["auto", "rules"])
@pytest.mark.parametrize("text, why", [
    # the clause on its own is read, so these asides must not become names either
    ("i meant i was a bit sleepy", "the name is in a clause about someone"),
    ("sorry the baby was crying", None),
    ("this is a proper cup of tea", "the sentence judges the thing, it does not name it"),
    ("this is all very confusing", None),
    ("It's called retirement, apparently", None),
])
def test_an_aside_read_alone_is_no_lesson(nlp, text, why):
    explained = IntentParser(Grammar.load(), nlp=nlp).explain(text)
    assert explained.intent is None or explained.intent.name not in CHANGING
    if why is not None:
        assert explained.refused == why


@pytest.mark.parametrize("nlp", ["auto", "rules"])
def test_the_same_shapes_with_a_name_still_teach(nlp):
    rules = IntentParser(Grammar.load(), nlp=nlp)
    assert reading(rules.parse("what i meant was the cup")) == ("relabel", {"object": "cup"})
    assert reading(rules.parse("this is a very big ball")) == ("learn", {"object": "ball"})
    assert reading(rules.parse("this is a cup of tea")) == ("learn", {"object": "cup"})


def test_a_nouns_s_before_a_preposition_is_is_and_a_possessive_stays(parser):
    assert reading(parser.parse("Okay, the apple's in front of the shoebox — no, Mia, "
                                "don't touch.")) == (
        "relation", {"target": "apple", "relation": "in front of", "landmark": "shoebox"})
    intent = parser.parse("this is my granddaughter's birthday week")
    assert intent is None or intent.name not in CHANGING


def test_an_s_before_called_is_is_and_a_chat_please_is_please(parser):
    lesson = parser.parse("this thing's named a ladle")
    assert reading(lesson) == ("learn", {"object": "ladle"})
    assert lesson.text == "this thing is named a ladle"
    assert reading(parser.parse("forget the cup plz")) == ("forget", {"object": "cup"})
    assert reading(parser.parse("rename the box to crate pls")) == (
        "rename", {"source": "box", "target": "crate"})


@pytest.mark.parametrize("text, relation", [
    ("the cup is on the left-hand side of the box", "to the left of"),
    ("the ball is to the right hand side of the bottle", "to the right of"),
])
def test_a_side_of_something_is_the_relation_to_it(parser, text, relation):
    assert reading(parser.parse(text))[1]["relation"] == relation


def test_a_new_name_in_a_clause_that_echoes_a_fuller_change_read_whole_is_that_change(parser):
    """"when i said pods... i meant airpods" (writer L's kind): the second clause alone is
    a relabel, the text read whole the merge it echoes."""
    assert reading(parser.parse("when i said cop... i meant cup")) == (
        "merge", {"source": "cop", "target": "cup"})
