"""A change read from one comma part beside a remark it does not cover (issue 13.1, rule 1;
``IntentParser._remark_beside``, documented in ``nlu/clauses.py``): the reading is kept but
under the dialogue's confirm threshold, so the agent asks once and stores nothing before a
yes; filler, politeness, address, the thing named again and a description of it are no
remark. Real sklearn training and real spaCy where installed, and the rules backend.
"""

from __future__ import annotations

import pytest

from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.language.grammar import Grammar
from kille_voice.messages import DialogueAct as Act
from kille_voice.nlu.parse import REMARK_BESIDE, IntentParser, ParserSettings
# The agent with a book learned, and what its store holds: the doubt tests' own.
from test_dialogue_scenes import scene_frame
from test_nlu_doubt import agent, snapshot  # noqa: F401 (agent is a fixture)

CONFIRM_BELOW = DialogueSettings().confirm_changes_below


@pytest.fixture(scope="module", params=["auto", "rules"])
def parser(request) -> IntentParser:
    return IntentParser(Grammar.load(), nlp=request.param)


def reading(intent):
    return None if intent is None else (intent.name, dict(intent.slots))


@pytest.mark.parametrize("text, expected", [
    ("this is a monorepo, look it up", ("learn", {"object": "monorepo"})),
    ("this is a kettle, and it's hot", ("learn", {"object": "kettle"})),
    ("call the box a crate, the boss wants it",
     ("rename", {"source": "box", "target": "crate"})),
    # writer G (tuned on): a right lesson beside a remark is asked about too, the cost
    ("Here's the toy train, hang on, let me hold it still.", ("learn", {"object": "toy train"})),
])
def test_a_change_beside_a_remark_is_asked_not_acted_on(parser, text, expected):
    explained = parser.explain(text)
    assert reading(explained.intent) == expected
    assert explained.intent.confidence < CONFIRM_BELOW
    assert explained.intent.confidence == parser.settings.arguable_confidence
    assert explained.asked == REMARK_BESIDE


@pytest.mark.parametrize("text, expected", [
    # politeness and hesitation
    ("Um, could you forget the, er, the banana, please?", ("forget", {"object": "banana"})),
    ("this is a stapler, thanks", ("learn", {"object": "stapler"})),
    # the thing named again
    ("No, er, I said radio, a radio.", ("relabel", {"object": "radio"})),
    # a description of the thing (a relative clause)
    ("Please rename the car to motor carriage, which is the term our catalogue uses.",
     ("rename", {"source": "car", "target": "motor carriage"})),
    # a remark before the command is an opener, not covered by this rule
    ("For the record, this is a snuff box", ("learn", {"object": "snuff box"})),
])
def test_a_change_beside_no_remark_keeps_its_confidence(parser, text, expected):
    explained = parser.explain(text)
    assert reading(explained.intent) == expected
    assert explained.asked != REMARK_BESIDE
    assert explained.intent.confidence >= CONFIRM_BELOW


def test_a_participle_describing_the_thing_is_no_remark_with_spacy():
    spacy_parser = IntentParser(Grammar.load(), nlp="auto")
    if spacy_parser.backend == "rules":
        pytest.skip("spaCy is not installed: the participle's tag is spaCy's")
    explained = spacy_parser.explain(
        "This object (accession number 1921.44) is a daguerreotype, mounted in its original case.")
    assert reading(explained.intent) == ("learn", {"object": "daguerreotype"})
    assert explained.asked != REMARK_BESIDE


def test_the_cap_is_the_settings_arguable_confidence():
    lower = IntentParser(Grammar.load(), nlp="rules",
                         settings=ParserSettings(arguable_confidence=0.7))
    intent = lower.parse("this is a monorepo, look it up")
    assert reading(intent) == ("learn", {"object": "monorepo"})
    assert intent.confidence == 0.7


def test_the_agent_asks_and_stores_nothing_before_yes(agent):
    # Another object than the book the fixture named: a second name for the book's view in
    # the same scene would be asked about first ("I just learned it as a book. ...").
    agent.show(scene_frame("bottle"))
    before = snapshot(agent)
    outs = agent.handle_text("this is a monorepo, look it up")
    assert outs[-1].act == Act.CLARIFY
    assert snapshot(agent) == before
    agent.handle_text("no")
    assert snapshot(agent) == before
    # Asked again and confirmed, the lesson is stored.
    agent.handle_text("this is a monorepo, look it up")
    outs = agent.handle_text("yes")
    assert outs[-1].act == Act.LEARNED
    assert "monorepo" in [o.name for o in agent.store.objects()]
