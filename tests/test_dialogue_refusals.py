"""Spoken turns the recogniser refused, counted by the policy alone (DialoguePolicy's
``take_refusal`` and ``respond``): a naming sentence refused twice in a row as too unsure
turns into a question for the name, any other refusal twice into the offer to spell, and
neither stores anything. Real SQLite store and real perception of rendered scenes; the
refused decodes are given as the engine reports them (empty text, a rejection code, and
the refused sentence with its grammar reading)."""

from __future__ import annotations

import pytest

from kille_voice.agent import typed_utterance
from kille_voice.dialogue.policy import DialoguePolicy
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import (LOW_CONFIDENCE, NO_SPEECH, NOT_IN_GRAMMAR, DialogueAct as Act,
                                  Intent, Utterance)
from kille_voice.perception.pipeline import Perceiver
from test_dialogue_scenes import scene_frame

NOT_CAUGHT = "Sorry, I didn't catch that. Could you say it again?"
TYPE_NAME = "Please type the name, or spell it."
OFFER = "Sorry, I didn't catch that. If it is a new name, you can type it or spell it."
# What the engine refused: "this is a kettle" forced onto the grammar's nearest sentence.
FORCED = ("this is a cup", Intent("learn", {"object": "cup"}, 1.0, "this is a cup"))


@pytest.fixture(scope="module")
def book_view():
    return Perceiver().perceive(scene_frame("book"))


@pytest.fixture
def store(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as s:
        yield s


def refused() -> Utterance:
    return Utterance(text="", words=(), confidence=0.0, engine="sphinx")


def heard(policy, view, rejection, candidate=None) -> tuple[Act, str]:
    """One spoken turn through the policy as Agent.handle_heard hands it over."""
    utterance, rejection = policy.take_refusal(refused(), rejection, candidate)
    intent = FORCED[1] if utterance.text else None
    turn = policy.respond(intent, utterance, view, rejection=rejection)
    return turn.act, turn.text


def typed(policy, view, text, intent) -> tuple[Act, str]:
    turn = policy.respond(intent, typed_utterance(text), view)
    return turn.act, turn.text


def test_a_naming_sentence_refused_twice_asks_for_the_name_and_stores_it_only_when_given(
        store, book_view):
    policy = DialoguePolicy(store)
    assert heard(policy, book_view, LOW_CONFIDENCE, FORCED) == (Act.NOT_UNDERSTOOD, NOT_CAUGHT)
    assert heard(policy, book_view, LOW_CONFIDENCE, FORCED) == (Act.ASK_NAME, TYPE_NAME)
    # The forced stand-in ("cup") was never stored, and the agent waits for the name.
    assert store.objects() == [] and policy.awaits_name()
    # A typed name is what the tutor meant, letter for letter: it is stored at once.
    assert typed(policy, book_view, "kettle", None) == (Act.LEARNED, "Ok, I learned kettle.")
    assert [(o.name, o.samples) for o in store.objects()] == [("kettle", 1)]


def test_any_other_turn_between_two_refusals_starts_the_count_again(store, book_view):
    policy = DialoguePolicy(store)
    assert heard(policy, book_view, LOW_CONFIDENCE, FORCED) == (Act.NOT_UNDERSTOOD, NOT_CAUGHT)
    typed(policy, book_view, "what do you know", Intent("knowledge"))
    assert heard(policy, book_view, LOW_CONFIDENCE, FORCED) == (Act.NOT_UNDERSTOOD, NOT_CAUGHT)
    # Noise between them is no speech: it neither counts nor is a naming refusal.
    heard(policy, book_view, NO_SPEECH)
    assert heard(policy, book_view, LOW_CONFIDENCE, FORCED) == (Act.NOT_UNDERSTOOD, NOT_CAUGHT)
    assert store.objects() == [] and not policy.awaits_name()


def test_two_refusals_that_are_not_both_naming_sentences_offer_spelling_once(store, book_view):
    policy = DialoguePolicy(store)
    assert heard(policy, book_view, NOT_IN_GRAMMAR) == (Act.NOT_UNDERSTOOD, NOT_CAUGHT)
    assert heard(policy, book_view, LOW_CONFIDENCE, FORCED) == (Act.ASK_NAME, OFFER)
    assert store.objects() == [] and policy.awaits_name()


def test_a_refused_question_or_relation_never_becomes_a_name_question(store, book_view):
    policy = DialoguePolicy(store)
    where = ("where is the cup", Intent("where_is", {"object": "cup"}, 1.0, "where is the cup"))
    for _ in range(3):
        utterance, rejection = policy.take_refusal(refused(), LOW_CONFIDENCE, where)
        assert (utterance.text, rejection) == ("", LOW_CONFIDENCE)
    assert store.objects() == []
