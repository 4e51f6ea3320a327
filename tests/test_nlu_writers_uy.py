"""Wordings of writers U-Y (issue 13.1, sixth round; tuned on them): openers and tag
particles of French and Japanese English, the French past "I have said" and "I wanted to
say", French prepositions of relations, formal requests wrapped in a wish, goodbyes of other
languages, phonetic spellings of small words, and the changes that must be asked about, not
acted on: a change beside a remark in another sentence, beside another command, or read
from a text spelled by ear. Real sklearn training, and real spaCy where installed.
"""

from __future__ import annotations

import pytest

from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.language.grammar import Grammar
from kille_voice.nlu.parse import IntentParser

CONFIRM_BELOW = DialogueSettings().confirm_changes_below


@pytest.fixture(scope="module")
def parser() -> IntentParser:
    return IntentParser(Grammar.load(), nlp="auto")


def reading(intent):
    return None if intent is None else (intent.name, dict(intent.slots))


@pytest.mark.parametrize("text, expected", [
    # openers of French and Japanese English, and a capitalised one is no person
    ("Sumimasen, where is my hanko stamp?", ("where_is", {"object": "hanko stamp"})),
    ("Eto, which objects do you know?", ("knowledge", {})),
    ("Hai, that is correct desu.", ("correct", {})),
    ("Oui, voilà, it is correct.", ("correct", {})),
    # goodbyes of other languages
    ("Bon, au revoir, goodbye.", ("bye", {})),
    ("Ok bye, à demain.", ("bye", {})),
    ("ta ra love", ("bye", {})),
    # Japanese tag particles after a name are no part of it
    ("The scissors is behind of the shoebox, desu.",
     ("relation", {"target": "scissors", "relation": "behind", "landmark": "shoebox"})),
    ("Please remember, the apple is close to the box ne.",
     ("relation", {"target": "apple", "relation": "close to", "landmark": "box"})),
    # French prepositions of relations
    ("The apple is close of the ladle.",
     ("relation", {"target": "apple", "relation": "close to", "landmark": "ladle"})),
    ("the cup is near of the box",
     ("relation", {"target": "cup", "relation": "near", "landmark": "box"})),
    # the French past and "I wanted to say" for "I meant"
    ("No no, what I wanted to say is the mandoline.", ("relabel", {"object": "mandoline"})),
    ("When I said ladder, I wanted to say ladle.",
     ("merge", {"source": "ladder", "target": "ladle"})),
    ("I have said colander, not cup.", ("relabel", {"object": "colander"})),
    ("Non, that is not what I have said !", ("wrong", {})),
    # phonetic spellings of small words
    ("fergit the gnome", ("forget", {"object": "gnome"})),
    ("bib is rigth of the bear",
     ("relation", {"target": "bib", "relation": "to the right of", "landmark": "bear"})),
    ("the marker pen is in frunt of the cup",
     ("relation", {"target": "marker pen", "relation": "in front of", "landmark": "cup"})),
    ("the apple is close too the box",
     ("relation", {"target": "apple", "relation": "close to", "landmark": "box"})),
    # formal requests wrapped in a wish, and a statement handed over to be kept
    ("Kindly record that this is a quill pen.", ("learn", {"object": "quill pen"})),
    ("Pray record that the quill pen is behind the bottle.",
     ("relation", {"target": "quill pen", "relation": "behind", "landmark": "bottle"})),
    ("I should be obliged if you would note that the astrolabe is to the left of the box.",
     ("relation", {"target": "astrolabe", "relation": "to the left of", "landmark": "box"})),
    # a word for a small child before a thing noun says whom the thing is for
    ("this is a baby monitor", ("learn", {"object": "baby monitor"})),
    # a name typed again after a full stop, for stress
    ("Non, I said a ladle. LADLE.", ("relabel", {"object": "ladle"})),
    # a bare noun in "-ier" is no comparative
    ("no i said pacifier", ("relabel", {"object": "pacifier"})),
    # how far, said of the command without "-ly"
    ("forget the gnome altogether", ("forget", {"object": "gnome"})),
    ("I ought to explain that when I said 'pen' I meant the quill pen throughout.",
     ("merge", {"source": "pen", "target": "quill pen"})),
    # a formal hedge between commas
    ("This, I dare say, is an astrolabe.", ("learn", {"object": "astrolabe"})),
    ("What I in fact said, if you will permit me, was 'letter opener'.",
     ("relabel", {"object": "letter opener"})),
    # the thing asked for set apart from its question
    ("Where it is, the ladle ?", ("where_is", {"object": "ladle"})),
    ("the cup, where is it?", ("where_is", {"object": "cup"})),
    # a reason or politeness after a rename's new name
    ("call the pacifier a binky thats what we say",
     ("rename", {"source": "pacifier", "target": "binky"})),
    ("I should like you to rename the cup to inkstand, if you would be so good.",
     ("rename", {"source": "cup", "target": "inkstand"})),
    # French "tout sur"
    ("Forget everything on the sauteuse.", ("forget", {"object": "sauteuse"})),
    # a time hedge after the name is said of the command
    ("forget about the quaich for the present", ("forget", {"object": "quaich"})),
    # goodbyes, thanks and no of German and Spanish
    ("Tschüss!", ("bye", {})),
    ("adiós robotito!! good bye", ("bye", {})),
    ("Nein, that is wrong.", ("deny", {})),
    ("Non, it is false.", ("deny", {})),
    # a typo of a known name, where a known thing is meant
    ("where is the botle", ("where_is", {"object": "bottle"})),
    ("the apple is close too the nome",
     ("relation", {"target": "apple", "relation": "close to", "landmark": "gnome"})),
])
def test_writer_u_to_y_wordings_are_read(parser, text, expected):
    assert reading(parser.parse(text)) == expected


@pytest.mark.parametrize("text", ["no i said happier", "i said bigger"])
def test_a_bare_comparative_is_still_no_name(parser, text):
    assert parser.parse(text) is None


@pytest.mark.parametrize("text", ["this is a baby", "this is my baby"])
def test_a_child_is_still_no_thing_to_be_taught(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.name != "learn"


@pytest.mark.parametrize("text", [
    # a change beside a remark in another sentence (shouted at a cook)
    "I said a julienne, not a chiffonade ! Are you deaf ??",
    # a relation, then words to the child read as a relabel: two commands in one text
    "teether near the box. no mia thats the robots",
])
def test_a_change_beside_another_sentence_is_asked_about(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text", [
    "no i said the blue one mia. not the red",      # "the blue one" names no thing
    "Forgive me, but I said nothing of the kind.",  # "nothing" is no name
])
def test_words_that_point_or_name_nothing_are_no_new_name(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.name != "relabel" or intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text, expected", [
    ("i ment the box cuter", ("relabel", {"object": "box cuter"})),
    ("i meant teh bib. bib", ("relabel", {"object": "bib"})),
])
def test_a_new_name_from_a_text_spelled_by_ear_is_asked_about(parser, text, expected):
    intent = parser.parse(text)
    assert reading(intent) == expected
    assert intent.confidence < CONFIRM_BELOW
    # a name the agent knows needs no question
    known = parser.parse(text, known_objects=[expected[1]["object"]])
    assert reading(known) == expected and known.confidence >= CONFIRM_BELOW


def test_forms_of_said_and_meant_in_the_merge_with_a_comma(parser):
    assert reading(parser.parse("wen i sed cap, i ment the cup")) == \
        ("merge", {"source": "cap", "target": "cup"})


@pytest.mark.parametrize("text", ["where it is", "everything on the table"])
def test_a_verb_or_a_bare_phrase_names_nothing(parser, text):
    intent = parser.parse(text)
    assert intent is None or (intent.name != "forget" and "is" not in intent.slots.values())


def test_a_change_to_a_typo_of_a_known_name_is_asked_about(parser):
    intent = parser.parse("rename the botle to flask")
    assert reading(intent) == ("rename", {"source": "bottle", "target": "flask"})
    assert intent.confidence < CONFIRM_BELOW
    # a short name is no typo of another: "cap" stays the cap, not the cup
    assert reading(parser.parse("forget the cap")) == ("forget", {"object": "cap"})


@pytest.mark.parametrize("text", ["bueno, forget the quiz, I study mañana", "i study mañana"])
def test_a_relabel_needs_a_word_of_saying_or_being(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.name != "relabel"


def test_a_x_of_a_y_is_asked_about(parser):
    intent = parser.parse("this is a cracker of an arvo")
    assert intent is None or intent.confidence < CONFIRM_BELOW
    # a container and what is in it is no judgement: "a cup of tea" is the cup
    tea = parser.parse("this is a cup of tea")
    assert reading(tea) == ("learn", {"object": "cup"}) and tea.confidence >= CONFIRM_BELOW


def test_a_new_name_without_the_describing_word_said_before_it_is_asked_about(parser):
    # (writer N's "hard hat" is read whole since WordNet has it as a thing of its own:
    # tests/test_nlu_writers_bdh.py; a pair it has not is asked about)
    intent = parser.parse("ok this one is a hard cover")
    assert intent is not None and intent.name == "learn"
    assert intent.confidence < CONFIRM_BELOW
    # a colour or a size before the name is no part of it, and needs no question
    ball = parser.parse("this is a big ball")
    assert reading(ball) == ("learn", {"object": "ball"}) and ball.confidence >= CONFIRM_BELOW


def test_a_known_name_said_again_is_the_name(parser):
    assert reading(parser.parse("i said cap um cap")) == ("relabel", {"object": "cap"})


def test_a_thing_set_apart_before_call_it_is_renamed_not_taught(parser):
    intent = parser.parse("the car, call it a box")
    assert reading(intent) == ("rename", {"source": "car", "target": "box"})
    # typed so, it is no grammar sentence: never as sure as one
    assert intent.confidence < 1.0



def test_an_unknown_capitalised_opener_of_a_question_is_no_person(parser):
    assert reading(parser.parse("Konnichiwa, what is this?")) == ("recognize", {})
    # before a change or an answer it may still be said to someone else: asked about
    # (tests/test_nlu_writers_aos.py has the store's side)
    for text in ("Mia, this is a cup.", "Oga, that is not what I said on the phone."):
        intent = parser.parse(text)
        assert intent is None or intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text", [
    "That is not what I said to the supplier, I said twelve kilos !",
    "thats not wot i sed to the driver, hes making it up",
])
def test_what_was_said_to_someone_else_undoes_nothing(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.name != "wrong"


def test_what_was_said_to_the_agent_is_still_wrong(parser):
    assert reading(parser.parse("that is not what i said to you")) == ("wrong", {})


def test_a_place_adverb_ends_the_name_for_the_word_lists():
    rules = IntentParser(Grammar.load(), nlp="rules")
    intent = rules.parse("this is a disaster cheerios everywhere")
    assert intent is None or intent.name != "learn" or intent.confidence < CONFIRM_BELOW
