"""Asking before storing (issues 12 A, 13, 14, 15), checked on the store afterwards.

The speech engine's side of issue 12 A (setting ``Utterance.new_names`` for a spoken name
the grammar does not hold) is H4-asr's; until it lands these turns are built by hand as
that engine will deliver them: the in-grammar stand-in in ``text`` ("this is a cap"), the
free-vocabulary guess in ``new_names``. Everything else is real: the agent's parser, the
rendered scenes, segmentation, SIFT, the matcher, the SQLite store, the relation model.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from kille_voice.agent import Agent
from kille_voice.dialogue.scene import StoreRecognizer
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act, Intent, Utterance, Word
from test_dialogue_scenes import scene_frame


def spoken(text: str, new_names=None, unsure: bool = False, confidence: float = 0.9):
    """A turn as the speech engine returns it (grammar sentence, per-word confidences)."""
    return Utterance(text=text, words=tuple(Word(w, confidence) for w in text.split()),
                     confidence=confidence, engine="sphinx", in_grammar=True,
                     new_names=new_names or {}, unsure=unsure)


@pytest.fixture
def agent(tmp_path):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as a:
        yield a


def reply(agent, turn) -> tuple[Act, str]:
    (out,) = (agent.handle_text(turn) if isinstance(turn, str)
              else agent.handle_utterance(turn))
    return out.act, out.text


def names(agent):
    return [(o.name, o.samples) for o in agent.store.objects()]


def recognised_alone(agent, scene: str) -> str | None:
    view = agent._get_perceiver().perceive(scene_frame(scene))
    return StoreRecognizer(agent.store).predict(view.features[0]).name


# ------------------------------------------------------------------ new names (12 A)

def test_a_new_spoken_name_is_confirmed_and_never_stored_as_the_grammar_stand_in(agent):
    agent.show(scene_frame("kettle"))
    said = spoken("this is a cap", new_names={"object": "kettle"})
    assert reply(agent, said) == (Act.CLARIFY, "Is it called a kettle?")
    assert names(agent) == []
    assert reply(agent, spoken("yes")) == (Act.LEARNED, "Ok, I learned kettle.")
    assert names(agent) == [("kettle", 1)]
    assert "cap" not in agent.store
    assert "kettle" in agent.grammar().objects         # heard as a grammar word from now on
    assert recognised_alone(agent, "kettle") == "kettle"


def test_no_twice_asks_for_typing_and_the_typed_name_is_stored(agent):
    agent.show(scene_frame("kettle"))
    assert reply(agent, spoken("this is a cap", {"object": "cattle"}))[1] == \
        "Is it called a cattle?"
    assert reply(agent, spoken("no")) == \
        (Act.ASK_NAME, "Sorry. What is it called? You can also type or spell it.")
    assert reply(agent, spoken("it is called a cap", {"object": "kettles"}))[1] == \
        "Is it called a kettles?"
    assert reply(agent, spoken("no")) == (Act.ASK_NAME, "Please type the name, or spell it.")
    assert names(agent) == []
    assert reply(agent, "kettle") == (Act.LEARNED, "Ok, I learned kettle.")
    assert names(agent) == [("kettle", 1)]


@pytest.mark.parametrize("correction", ["no, a kettle", "it is called a kettle"])
def test_a_typed_correction_answers_the_question(agent, correction):
    agent.show(scene_frame("kettle"))
    reply(agent, spoken("this is a cap", {"object": "kettles"}))
    assert reply(agent, correction) == (Act.LEARNED, "Ok, I learned kettle.")
    assert names(agent) == [("kettle", 1)]


def test_no_guess_at_all_asks_for_typing_at_once(agent):
    agent.show(scene_frame("kettle"))
    assert reply(agent, spoken("this is a cap", {"object": ""})) == \
        (Act.ASK_NAME, "Please type the name, or spell it.")
    assert names(agent) == []


def test_a_new_name_in_a_request_about_known_things_changes_nothing(agent):
    agent.show(scene_frame("cup"))
    agent.handle_text("this is a cup")
    # "forget kettle", heard as "forget cup": the cup must not be forgotten.
    assert reply(agent, spoken("forget cup", {"object": "kettle"})) == \
        (Act.ERROR, "I don't know anything called kettle.")
    assert names(agent) == [("cup", 1)]


# ------------------------------------------------------------------ unsure decodes (13)

def test_an_unsure_decode_is_asked_about_yes_acts_no_drops_it(agent):
    agent.show(scene_frame("book"))
    assert reply(agent, spoken("this is a book", unsure=True)) == \
        (Act.CLARIFY, "Did you say 'this is a book'?")
    assert names(agent) == []
    # No to a naming request asks for the name (said again, typed or spelled).
    assert reply(agent, "no") == \
        (Act.ASK_NAME, "Sorry. What is it called? You can also type or spell it.")
    assert names(agent) == []
    reply(agent, spoken("this is a book", unsure=True))
    assert reply(agent, "yes") == (Act.LEARNED, "Ok, I learned book.")
    assert names(agent) == [("book", 1)]


def test_yes_to_the_whole_sentence_confirms_its_name_too(agent):
    """One question per lesson: a name heard with a low word confidence inside an unsure
    sentence is asked about once, as the sentence ("Did you say 'this is a book'?"), not a
    second time as the name ("Did you say book?") after the tutor said yes."""
    agent.show(scene_frame("book"))
    unsure_name = Utterance(text="this is a book",
                            words=(Word("this", 0.9), Word("is", 0.9), Word("a", 0.9),
                                   Word("book", 0.4)),
                            confidence=0.7, engine="sphinx", in_grammar=True, unsure=True)
    assert reply(agent, unsure_name) == (Act.CLARIFY, "Did you say 'this is a book'?")
    assert reply(agent, spoken("yes")) == (Act.LEARNED, "Ok, I learned book.")
    assert names(agent) == [("book", 1)]
    # A sure sentence with the same unsure name still has its name checked.
    agent.show(scene_frame("box"))
    assert reply(agent, replace(unsure_name, text="this is a box", unsure=False,
                                words=unsure_name.words[:3] + (Word("box", 0.4),))) == \
        (Act.CLARIFY, "Did you say box?")
    assert names(agent) == [("book", 1)]


@pytest.mark.parametrize("answer", ["no, a kettle", "kettle"])
def test_a_typed_name_answers_did_you_say_about_a_naming(agent, answer):
    agent.show(scene_frame("kettle"))
    assert reply(agent, spoken("this is a cap", unsure=True)) == \
        (Act.CLARIFY, "Did you say 'this is a cap'?")
    assert reply(agent, answer) == (Act.LEARNED, "Ok, I learned kettle.")
    assert names(agent) == [("kettle", 1)]


def test_an_unsure_question_is_answered_at_once_and_stores_nothing(tmp_path):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None) as agent:
        agent.show(scene_frame("book"))
        assert reply(agent, spoken("what is this", unsure=True)) == \
            (Act.UNKNOWN, "I don't know what this is.")
    settings = DialogueSettings(confirm_unsure_questions=True)
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None, settings=settings) as agent:
        agent.show(scene_frame("book"))
        assert reply(agent, spoken("what is this", unsure=True)) == \
            (Act.CLARIFY, "Did you say 'what is this'?")
        assert agent.store.objects() == []


# ------------------------------------------------------------------ typos and readings (13, 15)

def test_a_typo_sentence_gets_did_you_mean_and_yes_acts_on_the_suggestion(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        from kille_voice.dialogue.policy import DialoguePolicy
        from kille_voice.perception.pipeline import Perceiver

        policy = DialoguePolicy(store)
        view = Perceiver().perceive(scene_frame("book"))
        typed = Utterance("thsi is a bok", words=(), engine="typed")
        suggestion = ("this is a book", Intent("learn", {"object": "book"}))
        turn = policy.respond(None, typed, view, suggestion=suggestion)
        assert (turn.act, turn.text) == (Act.CLARIFY, "Did you mean 'this is a book'?")
        assert store.objects() == []
        turn = policy.respond(Intent("correct"), Utterance("yes"), view)
        assert (turn.act, turn.text) == (Act.LEARNED, "Ok, I learned book.")
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 1)]


@pytest.mark.parametrize("typed,meant,act", [
    ("thsi is a bok", "this is a book", Act.LEARNED),
    ("what do you knwo", "what do you know", Act.KNOWLEDGE)])
def test_a_typed_typo_is_offered_the_sentence_it_was_meant_to_be(agent, typed, meant, act):
    # Through the agent's real parser and nlu.suggest: the loose reading ("learn bok") is
    # not acted on, and the store changes only after the yes.
    agent.show(scene_frame("book"))
    assert reply(agent, typed) == (Act.CLARIFY, f"Did you mean '{meant}'?")
    assert names(agent) == []
    assert reply(agent, "yes")[0] is act
    assert "bok" not in agent.store
    if act is Act.LEARNED:
        assert names(agent) == [("book", 1)]


def test_a_new_name_in_a_well_typed_sentence_is_no_typo(agent):
    agent.show(scene_frame("kettle"))
    assert reply(agent, "this is a kettle") == (Act.LEARNED, "Ok, I learned kettle.")
    # "it is called a X" names a word as often as the thing in view ("it's called a
    # monorepo, look it up"): the lesson is asked about once, never as a typo of a known
    # name, and stored on yes.
    agent.show(scene_frame("book"))
    assert reply(agent, "it is called a teapot") == \
        (Act.CLARIFY, "Did you mean 'this is a teapot'?")
    assert names(agent) == [("kettle", 1)]
    assert reply(agent, "yes") == (Act.LEARNED, "Ok, I learned teapot.")
    assert names(agent) == [("kettle", 1), ("teapot", 1)]


def test_an_unsure_reading_that_changes_knowledge_is_confirmed(agent):
    agent.show(scene_frame("book"))
    agent.handle_text("this is a book")
    loose = Intent("forget", {"object": "book"}, confidence=0.5, text="would you drop book")
    turn = agent.policy.respond(loose, Utterance("would you drop book"), agent.view)
    assert (turn.act, turn.text) == (Act.CLARIFY, "Did you mean 'forget the book'?")
    assert names(agent) == [("book", 1)]
    assert reply(agent, "no") == (Act.ERROR, "Ok, I leave everything as it was.")
    assert names(agent) == [("book", 1)]
    agent.policy.respond(loose, Utterance("would you drop book"), agent.view)
    assert reply(agent, "yes")[0] is Act.FORGOT
    assert names(agent) == []


def test_confirm_changes_below_is_validated():
    with pytest.raises(ValueError):
        DialogueSettings(confirm_changes_below=1.5)
    with pytest.raises(ValueError):
        DialogueSettings(relation_yes_above=0.2, relation_no_below=0.4)


# ------------------------------------------------------------------ help, relations (15)

def test_help_offers_sentences_for_what_is_in_view(agent):
    assert reply(agent, "help")[1].startswith("Show me an object and say")
    agent.show(scene_frame("book"))
    agent.handle_text("this is a book")
    agent.show(scene_frame("bottle"))
    agent.handle_text("this is a bottle")
    agent.show(scene_frame("bottle_book"))
    act, text = reply(agent, "what can I say")
    assert text.startswith("You can say for example 'what is this'")
    assert "'the bottle is to the left of the book'" in text


def test_yes_no_relation_questions_use_the_relation_model(agent):
    for scene, name in (("book", "book"), ("bottle", "bottle")):
        agent.show(scene_frame(scene))
        agent.handle_text(f"this is a {name}")
    agent.show(scene_frame("bottle_book"))
    agent.handle_text("the bottle is to the left of the book")
    act, text = reply(agent, "is the bottle to the left of the book?")
    assert act is Act.RELATION_DESCRIBED and text.startswith(
        "Yes, the bottle is to the left of the book (")
    act, text = reply(agent, "is the book to the left of the bottle?")
    assert text.startswith("No, I don't think the book is to the left of the bottle (")
    # Swapped placement: now the other way round.
    agent.show(scene_frame("book_bottle"))
    assert reply(agent, "is the book to the left of the bottle")[1].startswith("Yes")
    assert len(agent.store.relation_samples()) == 1       # asking stores nothing


# ------------------------------------------------------------------ looks like (14)

class _KindMatcher:
    """The real ObjectMatcher, with the coarse kind perception adds for unknown views
    (H7-perception's ``Recognition.looks_like``) filled in as it will be."""

    def __init__(self):
        from kille_voice.perception.match import ObjectMatcher

        self._matcher = ObjectMatcher()

    def fit(self, samples):
        self._matcher.fit(samples)
        return self

    def predict(self, features):
        from dataclasses import replace

        found = self._matcher.predict(features)
        return found if found.name else replace(found, looks_like="cup")

    def predict_frames(self, frames):
        return self.predict(frames[-1])


def test_an_unknown_view_with_a_kind_gets_the_hedged_answer(tmp_path):
    with Agent.open(tmp_path / "k.sqlite3", engine_kind=None, matcher=_KindMatcher) as agent:
        agent.show(scene_frame("book"))
        agent.handle_text("this is a book")
        agent.show(scene_frame("cup"))
        assert reply(agent, "what is this") == (Act.UNKNOWN,
                                                "I don't know this one; it looks like a cup.")
        agent.show(scene_frame("book2"))
        assert reply(agent, "what is this")[1].startswith("The object is thought to be a book")
        agent.show(scene_frame("cup_book"))
        assert reply(agent, "what is this")[1] == (
            "The left one is new to me but looks like a cup and the right one is a book.")


def test_an_unsure_yes_answers_the_open_question(agent):
    agent.show(scene_frame("book"))
    reply(agent, spoken("this is a book", unsure=True))
    assert reply(agent, spoken("yes", unsure=True)) == (Act.LEARNED, "Ok, I learned book.")
    assert names(agent) == [("book", 1)]


# ------------------------------------------------------------------ loose yes, no, "not what I said"

def loosely(name: str, text: str) -> Intent:
    """A free-text reading below the floor for changes (0.8), as the parser gives them for
    asides like "brb" (read as yes) or "git push failed again" (read as no)."""
    return Intent(name, {}, confidence=0.5, text=text)


def test_a_loose_yes_to_a_recognition_is_asked_about_before_it_reinforces(agent):
    agent.show(scene_frame("book"))
    agent.handle_text("this is a book")
    agent.show(scene_frame("book2"))
    # one view of the book so far: recognised, and more views asked for
    assert reply(agent, "what is this")[0] is Act.ASK_MORE_SAMPLES
    turn = agent.policy.respond(loosely("correct", "brb"), Utterance("brb"), agent.view)
    assert (turn.act, turn.text) == (Act.CLARIFY, "Did you mean 'yes'?")
    assert names(agent) == [("book", 1)]                  # no view stored on a guess
    assert reply(agent, "yes")[0] is Act.REINFORCED
    assert names(agent) == [("book", 2)]


def test_a_loose_not_what_i_said_is_asked_about_before_it_unlearns(agent):
    agent.show(scene_frame("book"))
    agent.handle_text("this is a book")
    turn = agent.policy.respond(loosely("wrong", "not this i said"),
                                Utterance("not this i said"), agent.view)
    assert (turn.act, turn.text) == (Act.CLARIFY, "Did you mean 'that is not what I said'?")
    assert names(agent) == [("book", 1)]
    assert reply(agent, "no") == (Act.ERROR, "Ok, I leave everything as it was.")
    assert names(agent) == [("book", 1)]


def test_a_loose_no_after_a_lesson_is_asked_about_but_a_loose_no_to_nothing_is_not(agent):
    aside = loosely("deny", "git push failed again")
    agent.show(scene_frame("book"))
    agent.handle_text("this is a book")
    turn = agent.policy.respond(aside, Utterance(aside.text), agent.view)
    assert (turn.act, turn.text) == (Act.CLARIFY, "Did you mean 'no'?")
    assert names(agent) == [("book", 1)]
    assert reply(agent, "yes")[0] is Act.UNLEARNED
    assert names(agent) == []
    # With nothing a no could take back, it is answered as it is (nothing changes).
    turn = agent.policy.respond(aside, Utterance(aside.text), agent.view)
    assert turn.act is not Act.CLARIFY


def test_a_loose_yes_to_an_open_question_keeps_the_question_open(agent):
    agent.show(scene_frame("kettle"))
    said = spoken("this is a cap", new_names={"object": "kettle"})
    assert reply(agent, said) == (Act.CLARIFY, "Is it called a kettle?")
    turn = agent.policy.respond(loosely("correct", "brb"), Utterance("brb"), agent.view)
    assert (turn.act, turn.text) == (Act.CLARIFY, "Sorry, is that a yes or a no?")
    assert names(agent) == []
    assert reply(agent, "yes") == (Act.LEARNED, "Ok, I learned kettle.")
    assert names(agent) == [("kettle", 1)]
