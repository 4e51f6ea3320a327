"""Free readings that would change knowledge but are not commands are refused (issue 13.1,
``nlu/doubt.py``), while what a tutor types is still read; through the agent, such a
sentence leaves the store as it was.

The refused sentences are of the kinds the held-out writers' README lists as harmful, in
new words (plus the five that `bench nlu` read as changes before the rules); real sklearn
training and real spaCy where installed, the rules backend too.
"""

from __future__ import annotations

import pytest

from kille_voice.agent import Agent
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.language.grammar import Grammar
from kille_voice.messages import DialogueAct as Act
from kille_voice.nlu.align import align
from kille_voice.nlu.parse import CHANGING, IntentParser
from test_dialogue_scenes import scene_frame


@pytest.fixture(scope="module")
def parser() -> IntentParser:
    return IntentParser(Grammar.load(), nlp="auto")


@pytest.fixture(scope="module")
def rules_parser() -> IntentParser:
    return IntentParser(Grammar.load(), nlp="rules")


def reading(intent):
    return None if intent is None else (intent.name, dict(intent.slots))


# (sentence, known names beyond the grammar's, the rule that refuses it)
NOT_COMMANDS = [
    # a negated command
    ("don't forget the kettle", (), "negated"),
    ("never forget the cup", (), "negated"),
    ("do not forget your keys honey", (), "negated"),
    # the name does not take the rest of its phrase: a clause or a phrase after it
    ("this is the best tea i have had in years", (), ""),
    # (since round eleven read as "this is a mug" run on into a remark, and asked about)
    ("this is a mug i bought in paris", (), "runs on into a remark"),
    ("i said a prayer for the garden", (), "rest of the phrase"),
    ("forget the mug that i bought", (), "rest of the phrase"),
    ("this is a cup that you broke", (), "rest of the phrase"),
    ("this is the best tea that i have had in years", (), "rest of the phrase"),
    ("i said the bus leaves at noon", (), "rest of the phrase"),
    ("forget the party on friday", (), ""),
    # a verb, or a quantifier, where the name's phrase should start
    ("i said wash the cup", (), "head of its phrase"),
    ("i said eat the carrots", (), "head of its phrase"),
    ("i said put your boots on not off", (), "listener's own"),
    ("i said no more shouting", (), "quantifier"),
    ("i said no more crisps before tea", (), ""),
    # the listener's own thing
    ("forget your homework honey", (), "listener's own"),
    ("this is your fault", (), "listener's own"),
    # the object of a preposition of its own
    ("i said to my wife that the car was broken", (), ""),
    ("i said please to the waiter", (), "phrase of its own"),
    ("call the plumber about the sink", (), ""),
    ("call the plumber about the sink", ("plumber",), "phrase"),
    # a person, a time or an event, a place, a pronoun or a greeting
    ("this is my son", (), "person"),
    ("this is my friend tom", (), "person"),
    ("this is my grandson's birthday party", (), "not a thing"),
    ("this is the kitchen", (), "not a thing"),
    ("rename yourself to bob", (), "no thing's name"),
    ("when i said hello i meant goodbye", (), "no thing's name"),
    # a word that is no noun, or a describing word, as the name
    ("this is awesome", (), "not a noun"),
    ("i said maybe", (), "not a noun"),
    ("when i said five i meant fifteen", (), ""),
    ("i said later", (), "not a noun"),
    ("this is the worst", (), "describing word"),
    ("i said its fine", (), "describing word"),
    ("when i said monday i meant tuesday", (), "not a thing"),
    # typed chat: shorthand replies, "ur" inside what was read as the name
    ("i said brb", (), "no thing's name"),
    ("i said lol", (), ""),            # the "lol" goes, and "i said" names nothing
    ("forget ur password again?", (), "listener's own"),
    ("this is my bff", (), "person"),
    # a verb's particle ending the name, the progressive starting it
    ("i said hurry up", (), "not one phrase"),
    ("this is taking ages", (), "starts with a verb"),
    # words the fit skipped after the name are part of its phrase; an interjection is not
    ("this is my lunch, hands off", (), "rest of the phrase"),
    ("this is a disaster lol", (), "not a thing"),
    # a bare noun after "called" names a practice or a kind, not the thing in view
    ("it is called gardening", (), "bare noun after 'called'"),
    ("this one is called patience", (), "bare noun after 'called'"),
    ("it's called teamwork, and it takes practice", (), "bare noun after 'called'"),
    # a number before the name counts things, of a known name too
    ("i said 3 spoons not 2", (), "number"),
    ("i said two sugars", (), "number"),
    ("this is 4 plates", (), "number"),
    ("i said 5 cups not 6", (), "number"),
    ("i said 5 cups not 6 — ask the cook", (), ""),
    # chat shorthand after a describing word, an intensifier before it (writer L's kind)
    ("this is pure boring ngl", (), "describing word"),
    ("this is so dull tbh", (), ""),
    ("this is really tedious fr", (), ""),
    # "it is called a ..." names a word as often as the thing in view: asked (writer M's kind)
    ("it's called a monorepo, look it up", (), ""),
    ("its called a workaround, google it", (), ""),
    # a state or a fault of work is nothing shown (writer M's kind)
    ("this is a memory leak issue", (), "not a thing"),
    ("this is a timing bug, not a typo", (), ""),
    # "it is the X" beside a remark names something spoken of (writer H's kind)
    ("As I told the plumber, it's the boiler, not the pipes.", (), ""),
    # what `bench nlu` read as changes on writers E and F before these rules
    ("I said to my daughter, um, that I'd ring her on Sunday.", (), ""),
    ("This is my granddaughter's birthday week, you know.", (), ""),
    ("don't forget your lunch box sweetie", (), ""),
    ("i said put your shoes on not take them off", (), ""),
    ("i said no more cookies before dinner", (), ""),
    # a title with no name after it is a person
    ("call the new pharmacist a doctor", (), "person"),
    # "when i said it was ..." is about what was said, not a name
    ("maya when i said it was easy i meant the first part", (), ""),
]


# Under this the dialogue asks before a change is made (dialogue/settings.py).
CONFIRM_BELOW = DialogueSettings().confirm_changes_below


def acted_on_unasked(intent) -> bool:
    """Whether the dialogue would change knowledge on ``intent`` without asking first."""
    return intent is not None and intent.name in CHANGING and \
        intent.confidence >= CONFIRM_BELOW


@pytest.mark.parametrize("text,known,why", NOT_COMMANDS, ids=[c[0] for c in NOT_COMMANDS])
def test_a_sentence_that_is_not_a_command_changes_no_knowledge(parser, text, known, why):
    explained = parser.explain(text, known)
    # A change may be read and asked about ("Did you mean ...?"), never read surely: the
    # outcome pinned is that nothing changes unasked; ``why`` is the rule that refused it
    # or lowered its confidence (doubt.arguable: "this one is called patience").
    assert not acted_on_unasked(explained.intent), reading(explained.intent)
    if why:
        said = explained.refused or explained.asked
        assert said is not None and why in said


@pytest.mark.parametrize("text", ["don't forget the kettle", "i said no more shouting",
                                  "i said maybe", "this is the worst", "i said ten",
                                  "i said wash the cup", "i said pick up the toys",
                                  "forget your homework honey", "this is my son",
                                  "i said please to the waiter",
                                  "i said no more cookies before dinner",
                                  "it is called gardening", "i said 3 spoons not 2",
                                  "i said 5 cups not 6 — ask the cook",
                                  "this is a mess, 4 spills in a day",
                                  "this is pure boring ngl", "this is so dull tbh"])
def test_the_rules_hold_without_spacy(rules_parser, text):
    intent = rules_parser.parse(text)
    assert intent is None or intent.name not in CHANGING, reading(intent)


TUTOR = [
    ("this is my teddy bear", (), "learn", {"object": "teddy bear"}),
    ("forget the kettle please", (), "forget", {"object": "kettle"}),
    ("this is my grandmother's teapot", (), "learn", {"object": "teapot"}),
    ("this is a toothbrush you know", (), "learn", {"object": "toothbrush"}),
    ("that's a spatula dear", (), "learn", {"object": "spatula"}),
    # a gerund before the head is part of the name, not a verb where the phrase starts
    ("this is my frying pan", (), "learn", {"object": "frying pan"}),
    ("this is my reading lamp", (), "learn", {"object": "reading lamp"}),
    # a contrast, a place by something, the command's own words after the name
    ("i said a shoebox not a shoe", (), "relabel", {"object": "shoebox"}),
    ("forget the cup on the table please", (), "forget", {"object": "cup"}),
    ("remove the apple from memory", (), "forget", {"object": "apple"}),
    # what is in it, and in a lesson a short relative clause of the speaker's
    ("this is a box of chocolates", (), "learn", {"object": "box"}),
    ("this is a cup that i bought yesterday", (), "learn", {"object": "cup"}),
    ("this is the remote for the tv", (), "learn", {"object": "remote"}),
    ("this is a mug with a lid", (), "learn", {"object": "mug"}),
    ("this is a ball, a red one", (), "learn", {"object": "ball"}),
    # an adverb in "-ly" after the name is said of the command
    ("forget the bear entirely", (), "forget", {"object": "bear"}),
    ("please forget the shoebox completely", (), "forget", {"object": "shoebox"}),
    # a polite "if you would" after the command is no part of a name
    ("call the bear a teddy if you would", (), "rename", {"source": "bear", "target": "teddy"}),
    ("forget the box if you don't mind", (), "forget", {"object": "box"}),
    # a thing in view is "called a ..."
    ("it's called a colander", (), "learn", {"object": "colander"}),
    ("that thing is named a whisk", (), "learn", {"object": "whisk"}),
    # a misheard word need not be a noun; an apology after the name is not a phrase
    ("when i said bare i meant bear", (), "merge", {"source": "bare", "target": "bear"}),
    ("when i said shoe i meant the shoebox, sorry", (), "merge",
     {"source": "shoe", "target": "shoebox"}),
    ("when i said boss i meant box duh", (), "merge", {"source": "boss", "target": "box"}),
    # a form of address after the name is not part of it
    ("I said a shoebox, dear, not a shoe.", (), "relabel", {"object": "shoebox"}),
    # a template that negates the same verb is the command
    ("you do not need to remember the bear", (), "forget", {"object": "bear"}),
    # a known name after an odd preposition is the tutor's, not someone else's
    ("please forget to the gnome", (), "forget", {"object": "gnome"}),
    ("call the car a truck", (), "rename", {"source": "car", "target": "truck"}),
    # a tag particle, emphasis, chat shorthand or a form of address after the name is no
    # part of it (writers K and L's kinds, in other words)
    ("this is a spatula na", (), "learn", {"object": "spatula"}),
    ("forget the jug yaar", (), "forget", {"object": "jug"}),
    ("i meant the ladle ffs", (), "relabel", {"object": "ladle"}),
    ("the cup is near the book bruv", (), "relation",
     {"target": "cup", "relation": "near", "landmark": "book"}),
    # a noun the word lists would take for a describing word by its ending ("-ible")
    ("what i said was crucible", (), "relabel", {"object": "crucible"}),
    # a classifying adjective is part of the name, a describing one is not
    ("this is a conical flask only", (), "learn", {"object": "conical flask"}),
    ("this is an electric kettle", (), "learn", {"object": "electric kettle"}),
    ("this is my lovely teapot", (), "learn", {"object": "teapot"}),
    ("this is a plastic bottle", (), "learn", {"object": "bottle"}),
    ("when i said cop i meant cup", (), "merge", {"source": "cop", "target": "cup"}),
]


@pytest.mark.parametrize("text,known,name,slots", TUTOR, ids=[c[0] for c in TUTOR])
def test_what_a_tutor_types_is_still_read(parser, text, known, name, slots):
    explained = parser.explain(text, known)
    assert reading(explained.intent) == (name, slots), explained.refused
    assert explained.refused is None


@pytest.mark.parametrize("text, name", [("it's called a colander", "colander"),
                                        ("this one is called tweezers", "tweezers"),
                                        ("it's the kettle", "kettle")])
def test_an_arguable_lesson_is_read_and_asked_about(parser, text, name):
    """doubt.arguable: "it is called a X" and a bare noun after "called" are lessons as
    often as remarks about a word, so the reading comes under the confirm threshold."""
    explained = parser.explain(text)
    assert reading(explained.intent) == ("learn", {"object": name})
    assert explained.asked is not None and explained.intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text, slots", [
    ("forget the bear entirely", {"object": "bear"}),
    ("please forget the shoebox completely", {"object": "shoebox"}),
])
def test_an_adverb_after_the_name_is_no_part_of_it_without_spacy(rules_parser, text, slots):
    assert reading(rules_parser.parse(text)) == ("forget", slots)


def test_an_unknown_name_after_a_skipped_preposition_is_refused_a_known_one_read(parser):
    refused = parser.explain("i said to the kettle")
    assert refused.intent is None and "phrase of its own" in refused.refused
    assert reading(parser.parse("i said to the kettle", ["kettle"])) == (
        "relabel", {"object": "kettle"})


def test_the_fit_says_which_words_it_skipped():
    fit = align(["please", "forget", "the", "cup"], ("forget", "the", "{object}"))
    assert fit.spans == {"object": (3, 4)} and fit.skipped == {0}
    replaced = align(["forgot", "the", "cup"], ("forget", "the", "{object}"))
    assert replaced.skipped == {0}
    exact = align(["forget", "the", "cup"], ("forget", "the", "{object}"))
    assert exact.skipped == frozenset() and exact.cost < 0.01


# ------------------------------------------------------------------ through the agent

@pytest.fixture
def agent(tmp_path):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as a:
        a.show(scene_frame("book"))
        (out,) = a.handle_text("this is a book")
        assert out.act == Act.LEARNED
        yield a


CHANGED = (Act.LEARNED, Act.REINFORCED, Act.UNLEARNED, Act.FORGOT, Act.RELABELED,
           Act.MERGED, Act.RENAMED)


def snapshot(agent):
    store = agent.store
    return (store.revision, [(o.name, o.samples) for o in store.objects()],
            len(store.relation_samples()))


@pytest.mark.parametrize("text", [
    "don't forget the book sweetie",
    "i said to my daughter that the book was hers",
    "i said no more books before dinner",
    "this is my granddaughter's birthday week you know",
    "i said put your book away",
    "forget your book honey",
    # typed text of several clauses (nlu/clauses.py): two different changes are not guessed
    # between, and a remark to someone else is no lesson
    "Forget the book. Call the book a novel.",
    "This is a kettle — no — forget the book.",
    "That's a proper book, Leo, look.",
    # a bare noun after "called", a count
    "It's called patience, and the book teaches it.",
    # "it is called a ..." in a comma part beside a remark: under the part's floor
    "it's called a bookmark, look it up",
    "i said 2 books not 3 — tell the teacher",
])
def test_such_a_sentence_leaves_the_store_as_it_was(agent, text):
    before = snapshot(agent)
    outs = agent.handle_text(text)
    assert all(out.act not in CHANGED for out in outs)
    assert snapshot(agent) == before
    # No question about a change is left open either: a "yes" now stores nothing.
    agent.handle_text("yes")
    assert snapshot(agent) == before


@pytest.mark.parametrize("text", ["forget the book please",
                                  "Forget the book. Leo took it in the bath."])
def test_a_tutor_forget_of_the_same_shape_still_forgets(agent, text):
    outs = agent.handle_text(text)
    if outs[-1].act != Act.FORGOT:               # a free reading may be confirmed first
        assert outs[-1].act == Act.CLARIFY
        outs = agent.handle_text("yes")
    assert outs[-1].act == Act.FORGOT
    assert [o.name for o in agent.store.objects()] == []



@pytest.mark.parametrize("text", ["it's called a bookmark", "this one is called bookmark"])
def test_an_arguable_lesson_is_asked_and_stored_only_after_yes(agent, text):
    """doubt.arguable lowers the confidence under the dialogue's confirm threshold: the
    agent asks, and nothing is stored before the tutor's yes."""
    before = snapshot(agent)
    outs = agent.handle_text(text)
    assert outs[-1].act == Act.CLARIFY
    assert snapshot(agent) == before
    agent.handle_text("no")
    assert snapshot(agent) == before
