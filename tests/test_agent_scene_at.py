"""A spoken turn is about the scene in view when the tutor spoke, not the one the camera
shows once the utterance has been endpointed and decoded (rule 1: "this is a book" said
with the book in hand, then the book put down and a cup picked up while the endpointer
waited out its closing silence, stored the cup as the book).

Real rendered scenes, perception, matcher and SQLite store; the times are the camera's
(``Agent.set_view(view, at=...)``) and the voice's end (``spoken_at``).
"""

from __future__ import annotations

import pytest

from kille_voice.agent import Agent
from kille_voice.audio.capture import EndpointerSettings, SpeechSegment
from kille_voice.dialogue.scene import StoreRecognizer
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.live.inputs import waited_after_voice
from kille_voice.messages import DialogueAct as Act, Utterance, Word
from kille_voice.perception.pipeline import Perceiver
from test_dialogue_scenes import scene_frame


def spoken(text: str) -> Utterance:
    return Utterance(text=text, words=tuple(Word(w, 0.95) for w in text.split()),
                     confidence=0.95, engine="sphinx", in_grammar=True)


@pytest.fixture(scope="module")
def views():
    perceiver = Perceiver()
    return {name: perceiver.perceive(scene_frame(name)) for name in ("book", "book2", "kettle")}


@pytest.fixture
def agent(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, Agent(store, engine_kind=None) as a:
        yield a


def recognised(agent, view) -> str | None:
    return StoreRecognizer(agent.store).predict(view.features[0]).name


def test_a_lesson_said_before_the_object_changed_teaches_the_object_then_in_view(agent, views):
    agent.set_view(views["book"], at=100.0)
    agent.set_view(views["book2"], at=100.2)
    agent.set_view(views["kettle"], at=100.9)        # put down, another picked up
    [turn] = agent.handle_utterance(spoken("this is a book"), spoken_at=100.3).replies
    assert turn.act is Act.LEARNED
    assert [o.name for o in agent.store.objects()] == ["book"]
    assert recognised(agent, views["book"]) == "book"
    assert recognised(agent, views["kettle"]) is None     # the kettle was not stored as book


def test_without_a_time_or_with_the_same_object_still_in_view_the_current_scene_counts(
        agent, views):
    agent.set_view(views["kettle"], at=50.0)
    agent.set_view(views["book"], at=100.0)
    agent.handle_utterance(spoken("this is a book"))            # no time: the current view
    assert recognised(agent, views["book"]) == "book"
    # said while nothing was in view yet (the kettle still being brought in): what is in
    # view now, once it is there
    agent.set_view(None, at=110.0)
    agent.set_view(views["kettle"], at=110.5)
    [turn] = agent.handle_utterance(spoken("this is a kettle"), spoken_at=110.2).replies
    assert turn.act is Act.LEARNED
    assert recognised(agent, views["kettle"]) == "kettle"


def test_the_voice_ends_the_waited_closing_silence_before_the_hand_over():
    settings = EndpointerSettings()
    segment = SpeechSegment(samples=None, rate=16000, start_s=0.0, end_s=1.0)
    early = SpeechSegment(samples=None, rate=16000, start_s=0.0, end_s=1.0, ended_early=True)
    assert waited_after_voice("vad", settings, segment) == settings.end_silence_ms / 1000
    assert waited_after_voice("vad", settings, early) == settings.settle_silence_ms / 1000
    assert waited_after_voice("ptt", settings, segment) == 0.0
