"""Wordings of writers AO-AS (issue 13.1, ninth round; tuned on them): a capitalised word
opening an answer or a change ("Aniyo, it is not", "Haibo, that's not what I said!") is read
without it and asked about, where it used to refuse the sentence as said to someone else; a
noun the small model grades as a comparative though it has no stem to grade ("a caliper",
JJR, lemma "calip") is read as the noun and asked about; "ain't" and the other negatives
are spelled out. The store is checked: an opened change waits for the tutor's yes.
Real sklearn training, real spaCy where installed, the real agent and SQLite store.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from kille_voice.agent import Agent
from kille_voice.language.names import normalize_words
from kille_voice.messages import DialogueAct as Act
from kille_voice.nlu.doubt import graded_form_of_a_word
from test_dialogue_scenes import scene_frame
from test_nlu_writers_uy import CONFIRM_BELOW, parser, reading  # noqa: F401  (a fixture)


@pytest.mark.parametrize("text, expected", [
    ("Aniyo, it is not.", ("deny", {})),
    ("Matta, it is right answer.", ("correct", {})),
    ("Haibo, that's not what I said!", ("wrong", {})),
    ("Aniyo, I said the rice cooker.", ("relabel", {"object": "rice cooker"})),
    ("Sho, the bottle is close to the apple now",
     ("relation", {"target": "bottle", "relation": "close to", "landmark": "apple"})),
])
def test_an_answer_or_a_change_after_an_unknown_opener_is_read_and_asked_about(parser, text,
                                                                               expected):
    intent = parser.parse(text)
    assert reading(intent) == expected
    if parser.backend != "rules":
        # the opener may be a person's name (spaCy's proper noun): never acted on unasked
        assert intent.confidence < CONFIRM_BELOW


def test_a_family_word_before_a_change_is_still_someone_spoken_to(parser):
    assert parser.parse("Daddy, this is a spoon") is None


def test_a_question_after_an_opener_is_still_answered_at_once(parser):
    intent = parser.parse("Konnichiwa, what is this?")
    assert reading(intent) == ("recognize", {})


@pytest.mark.parametrize("text, expected", [
    ("This is a caliper.", ("learn", {"object": "caliper"})),
    ("No, I said caliper.", ("relabel", {"object": "caliper"})),
    ("When I said caliber, I meant the caliper.",
     ("merge", {"source": "caliber", "target": "caliper"})),
])
def test_a_noun_graded_by_the_tagger_is_read_and_asked_about(parser, text, expected):
    intent = parser.parse(text)
    assert reading(intent) == expected
    assert intent.confidence < CONFIRM_BELOW


@pytest.mark.parametrize("text", ["this is a happier", "no i said bigger",
                                  "no i said happier"])
def test_a_real_comparative_is_still_no_name(parser, text):
    intent = parser.parse(text)
    assert intent is None or intent.confidence < CONFIRM_BELOW


def test_graded_forms_are_told_by_their_stem():
    assert graded_form_of_a_word("happier") and graded_form_of_a_word("bigger")
    assert graded_form_of_a_word("nicest") and graded_form_of_a_word("sweeter")
    assert not graded_form_of_a_word("caliper")
    assert graded_form_of_a_word("kettle")        # no graded ending: the tag decides


def test_aint_is_a_negative(parser):
    assert normalize_words("Naw, that ain't right.") == ["naw", "that", "is", "not", "right"]
    assert reading(parser.parse("Naw, that ain't right.")) == ("deny", {})
    assert reading(parser.parse("no sir it ain't")) == ("deny", {})


@pytest.fixture
def agent(tmp_path: Path):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as a:
        yield a


def acts(agent, text):
    return [(o.act, o.text) for o in agent.handle_text(text)]


def stored(agent):
    return [(o.name, o.samples) for o in agent.store.objects()]


def test_an_opened_relabel_changes_the_store_only_after_yes(agent):
    agent.show(scene_frame("book"))
    assert acts(agent, "this is a book")[0][0] == Act.LEARNED
    (act, text), = acts(agent, "Aniyo, I said the rice cooker.")
    assert act == Act.CLARIFY and "rice cooker" in text
    assert stored(agent) == [("book", 1)]
    acts(agent, "no")
    assert stored(agent) == [("book", 1)]
    (act, _), = acts(agent, "Aniyo, I said the rice cooker.")
    assert act == Act.CLARIFY
    acts(agent, "yes")
    assert stored(agent) == [("rice cooker", 1)]


def test_an_opened_that_is_not_what_i_said_undoes_only_after_yes(agent):
    agent.show(scene_frame("book"))
    acts(agent, "this is a book")
    (act, _), = acts(agent, "Haibo, that's not what I said!")
    assert act == Act.CLARIFY
    assert stored(agent) == [("book", 1)]
    (act, _), = acts(agent, "yes")
    assert act == Act.UNLEARNED
    assert stored(agent) == []
