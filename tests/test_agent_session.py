"""The Agent end to end on typed turns: the stages it wires and the events they report."""

from __future__ import annotations

import pytest

from kille_voice.agent import Agent, UserTurn, typed_utterance
from kille_voice.events import EventRecorder
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act, Event, Intent, SystemTurn, TurnResult
from test_dialogue_scenes import scene_frame


@pytest.fixture
def agent(tmp_path):
    events = EventRecorder()
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        with Agent(store, events=events) as a:
            yield a, events


def test_a_scripted_session_reports_the_expected_event_stream(agent):
    a, events = agent
    a.greet()
    a.show(scene_frame("book"))
    a.handle_text("this is a book")
    a.handle_text("what is this")
    dialogue = lambda *inner: [("dialogue", "start"), *inner, ("dialogue", "end")]
    # No tts events: the agent speaks nothing; the live session speaks its replies.
    assert events.kinds() == [
        *dialogue(),
        ("camera", "start"), ("camera", "end"), ("perception", "start"), ("perception", "end"),
        ("nlu", "start"), ("nlu", "end"),
        *dialogue(("knowledge", "start"), ("knowledge", "end")),
        ("nlu", "start"), ("nlu", "end"),
        *dialogue(("perception", "start"), ("perception", "end")),
    ]
    ends = {}
    for e in events.events:
        if e.type == "end":
            ends.setdefault(e.stage.value, []).append(dict(e.payload))
    assert ends["perception"][0] == {"regions": 1}                 # segmenting the shown frame
    assert ends["nlu"][0] == {"intent": "learn", "slots": {"object": "book"}}
    assert ends["knowledge"] == [{"sample": a.store.samples()[0].id}]
    assert [d["act"] for d in ends["dialogue"]] == ["greet", "learned", "ask_more_samples"]
    assert ends["perception"][1] == {"names": ["book"]}            # recognising it
    # Every event survives the JSON round trip the live stream uses.
    assert [Event.from_dict(e.to_dict()) for e in events.events] == events.events
    assert [t.text for t in a.history if isinstance(t, SystemTurn)] == [
        "Hello, I want to learn some objects!", "Ok, I learned book.",
        "The object is thought to be a book. Could you show me more of book?"]
    # Each event carries the tutor turn it belongs to: 0 for the greeting and the first
    # scene, then 1 and 2 for the two typed turns (six events each).
    assert [e.turn for e in events.events] == [0] * 6 + [1] * 6 + [2] * 6
    # Each system turn names the reply it said; the dialogue's end event repeats it.
    replies = [t.reply for t in a.history if isinstance(t, SystemTurn)]
    assert replies == ["greet", "learned", "ask_more"]
    assert [d["reply"] for d in ends["dialogue"]] == ["greet", "learned", "ask_more"]


def test_history_keeps_user_and_system_turns_in_order(agent):
    a, _ = agent
    a.greet()
    a.show(scene_frame("book"))
    a.handle_text("this is a book")
    a.show_nothing()
    result = a.handle_text("what is this")
    assert [type(t) for t in a.history] == [SystemTurn, UserTurn, SystemTurn, UserTurn, SystemTurn]
    assert result.replies == (a.history[-1],) and result[0].act is Act.ERROR
    user = a.history[1].to_dict()
    assert user == {"speaker": "user", "text": "this is a book", "intent": "learn",
                    "slots": {"object": "book"}, "engine": "typed", "confidence": 1.0}


def test_showing_two_known_objects_prompts_a_question(agent):
    a, _ = agent
    for scene, name in (("bottle", "bottle"), ("book", "book")):
        a.show(scene_frame(scene))
        a.handle_text(f"this is a {name}")
    [question] = a.show(scene_frame("bottle_book"))
    assert question.act is Act.ASK_RELATION
    assert a.show(scene_frame("bottle_book")) == []          # the same scene: asked already
    assert a.handle_text("the bottle is to the left of the book")[0].act is Act.RELATION_LEARNED


def test_goodbye_finishes_and_spoken_turns_need_an_engine(agent):
    from kille_voice.errors import AudioError
    import numpy as np

    a, _ = agent
    assert not a.finished
    a.handle_text("goodbye")
    assert a.finished
    bare = Agent(a.store)
    with pytest.raises(AudioError, match="only take typed turns"):
        bare.handle_audio(np.zeros(1600, np.int16))


def test_agent_open_owns_its_store_and_camera(tmp_path):
    with Agent.open(tmp_path / "own.sqlite3", camera="synthetic") as a:
        [greeting] = a.greet()
        assert greeting.act is Act.GREET
        a.look()
        assert a.view is not None and len(a.view.regions) >= 1
        assert a.handle_text("this is a book")[0].act is Act.LEARNED
    with KnowledgeStore(tmp_path / "own.sqlite3") as store:
        assert [o.name for o in store.objects()] == ["book"]


def test_a_camera_loop_asks_once_and_does_not_recognise_every_frame(agent):
    from kille_voice.perception.pipeline import Perceiver

    a, events = agent
    for scene, name in (("bottle", "bottle"), ("book", "book")):
        a.show(scene_frame(scene))
        a.handle_text(f"this is a {name}")
    pair = Perceiver().perceive(scene_frame("bottle_book"))
    before = len(events.events)
    asked = [turn for _ in range(30) for turn in a.set_view(pair)]
    assert [t.act for t in asked] == [Act.ASK_RELATION]
    recognitions = [e for e in events.events[before:]
                    if e.stage.value == "perception" and e.type == "start"]
    assert 1 <= len(recognitions) <= 30 // Agent.NOTICE_EVERY_FRAMES + 1


def test_recognize_presented_is_what_what_is_this_answers(agent):
    # The live page labels with recognize_presented (issue 15): it must give the name the
    # spoken answer gives, averaged over the presentation's frames, without dialogue events.
    agent, events = agent
    agent.show([scene_frame("book"), scene_frame("book2")])
    agent.handle_text("this is a book")
    agent.show([scene_frame("book2"), scene_frame("book")])
    assert len(agent.presentation.views) >= 2
    before = (len(agent.history), len(events.events))
    (label,) = agent.recognize_presented(agent.view)
    assert (len(agent.history), len(events.events)) == before
    (answer,) = agent.handle_text("what is this")
    assert label.name == "book" and answer.objects[0].name == label.name
    agent.show(scene_frame("cup_book"))
    labels = agent.recognize_presented(agent.view)
    assert len(labels) == 2 and labels[1].name == "book" and labels[0].name is None


def test_a_turn_result_carries_the_utterance_the_parsed_intent_and_the_replies(agent):
    a, _ = agent
    a.show(scene_frame("book"))
    result = a.handle_text("this  is a   book")
    assert isinstance(result, TurnResult)
    assert result.utterance.text == "this is a book" and result.utterance.engine == "typed"
    assert result.intent.name == "learn" and result.intent.slots == {"object": "book"}
    assert [t.act for t in result.replies] == [Act.LEARNED]
    # The transcript holds the same values the result hands back.
    assert a.history[-2].utterance == result.utterance and a.history[-2].intent == result.intent
    assert a.history[-1] is result.replies[0]
    # Read as its replies: unpacked, indexed, counted, true when there is one.
    [reply] = result
    assert reply is result[0] is result[-1] and len(result) == 1 and result
    # Not understood: no intent, and the reply says so.
    unread = a.handle_text("purple monkey dishwasher")
    assert unread.intent is None and unread.utterance.text == "purple monkey dishwasher"
    assert [t.act for t in unread] == [Act.NOT_UNDERSTOOD]


def test_a_turn_result_survives_the_json_round_trip():
    reply = SystemTurn(Act.LEARNED, "Ok, I learned book.", reply="learned")
    heard = TurnResult(typed_utterance("this is a book"),
                       Intent("learn", {"object": "book"}, text="this is a book"), (reply,))
    assert TurnResult.from_dict(heard.to_dict()) == heard
    unread = TurnResult(typed_utterance("hm"), None, ())
    assert TurnResult.from_dict(unread.to_dict()) == unread and not unread
