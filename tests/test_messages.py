"""Every stage message survives a trip through JSON unchanged."""

import json

import numpy as np
import pytest

from kille_voice.errors import ErrorCode, PerceptionError
from kille_voice.events import EventRecorder, stage_events
from kille_voice.messages import (DialogueAct, Event, Features, Intent, ObjectScore,
                                  EventType, Recognition, Stage, SystemTurn, Utterance, Word)

MESSAGES = [
    Word("box", 0.42),
    Utterance("this is a box", (Word("this", 0.9), Word("is", 0.8), Word("a", 0.7),
                                Word("box", 0.42)), 0.6, "sphinx", True, 1.5),
    Intent("relation", {"target": "bottle", "relation": "to the left of", "landmark": "book"},
           0.9, "the bottle is to the left of the book"),
    ObjectScore("book", 0.25),
    Recognition((ObjectScore("book", 0.3), ObjectScore("box", 0.1)), "known", 0.2, 41),
    SystemTurn(DialogueAct.RECOGNIZED, "The object is thought to be a book.",
               (ObjectScore("book", 0.3),), None),
    SystemTurn(DialogueAct.RELATION_DESCRIBED, "The book is to the left of the box.",
               (ObjectScore("book", 0.3), ObjectScore("box", 0.2)), "to the left of",
               "relation_described"),
    Event(Stage.ASR, "end", {"text": "what is this", "n": 3}, 12.5),
    Event(Stage.DIALOGUE, EventType.REPLY, {"text": "Hello"}, 3.0, turn=7),
]


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: type(m).__name__)
def test_round_trip_through_json(message):
    text = json.dumps(message.to_dict())
    assert type(message).from_dict(json.loads(text)) == message


def test_an_unknown_intent_is_refused():
    with pytest.raises(ValueError):
        Intent("dance")


def test_recognition_names_only_a_known_verdict():
    ranked = (ObjectScore("book", 0.05),)
    assert Recognition(ranked, "known").name == "book"
    assert Recognition(ranked, "unknown").name is None
    assert Recognition((), "known").name is None


def test_features_must_describe_the_same_keypoints():
    ok = Features(np.zeros((3, 2), np.float32), np.zeros((3, 3), np.float32),
                  np.zeros((3, 128), np.float32))
    assert len(ok) == 3 and len(Features.empty()) == 0
    with pytest.raises(ValueError):
        Features(np.zeros((2, 2), np.float32), np.zeros((3, 3), np.float32),
                 np.zeros((3, 128), np.float32))


def test_stage_events_report_start_end_and_error_through_one_callback():
    recorder = EventRecorder()
    with stage_events(recorder, Stage.NLU, text="hi") as result:
        result["intent"] = "recognize"
    with pytest.raises(RuntimeError):
        with stage_events(recorder, Stage.PERCEPTION):
            raise RuntimeError("camera fell over")
    assert recorder.kinds() == [("nlu", "start"), ("nlu", "end"),
                                ("perception", "start"), ("perception", "error")]
    assert recorder.events[1].payload == {"intent": "recognize"}
    # A bug is no KilleError: its code is "" so a listener can tell it from a refusal.
    assert recorder.events[3].payload == {"message": "camera fell over", "code": ""}


def test_an_error_event_carries_the_errors_code():
    recorder = EventRecorder()
    with pytest.raises(PerceptionError):
        with stage_events(recorder, Stage.PERCEPTION):
            raise PerceptionError(code=ErrorCode.PERCEPTION_NO_DEPTH)
    assert recorder.events[-1].payload == {
        "message": "I can't tell how far away that object is.", "code": "perception.no_depth"}


def test_event_types_are_an_enum_with_the_plain_strings_in_json():
    event = Event(Stage.ASR, "start")
    assert event.type is EventType.START
    assert json.loads(json.dumps(event.to_dict()))["type"] == "start"
    with pytest.raises(ValueError):
        Event(Stage.ASR, "exploded")


def test_a_system_turn_from_older_json_has_no_reply_key():
    data = {"act": "learned", "text": "Ok, I learned box.", "objects": [], "relation": None}
    assert SystemTurn.from_dict(data).reply == ""
