"""Any sequence of intents and scenes gets an answer: never an exception, always one act."""

from __future__ import annotations

import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings, strategies as st

from kille_voice.agent import typed_utterance
from kille_voice.dialogue.policy import DialoguePolicy
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import INTENTS, DialogueAct, Intent
from kille_voice.perception.pipeline import Perceiver
from test_dialogue_scenes import scene_frame

NAMES = ("book", "box", "boss", "gnome", "", "paint can")
RELATIONS = ("to the left of", "near", "")
SCENES = (None, "book", "box", "box_gnome", "book_box", "empty")
_VIEWS: dict = {}


def view(name):
    if name is None:
        return None
    if name not in _VIEWS:
        _VIEWS[name] = Perceiver().perceive(scene_frame(name))
    return _VIEWS[name]


slots = st.fixed_dictionaries({}, optional={
    "object": st.sampled_from(NAMES), "source": st.sampled_from(NAMES),
    "target": st.sampled_from(NAMES), "landmark": st.sampled_from(NAMES),
    "relation": st.sampled_from(RELATIONS)})
turns = st.lists(st.tuples(st.none() | st.sampled_from(INTENTS), slots,
                           st.sampled_from(SCENES), st.floats(0.0, 1.0)),
                 min_size=1, max_size=12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(turns)
def test_every_turn_is_answered_with_one_act(sequence):
    with tempfile.TemporaryDirectory() as scratch:
        with KnowledgeStore(Path(scratch) / "k.sqlite3") as store:
            policy = DialoguePolicy(store)
            for name, slot_values, scene, confidence in sequence:
                intent = Intent(name, slot_values) if name else None
                heard = typed_utterance("this is a " + slot_values.get("object", "thing"))
                heard = type(heard)(heard.text, tuple(type(w)(w.text, confidence)
                                                      for w in heard.words), confidence)
                turn = policy.respond(intent, heard, view(scene))
                assert isinstance(turn.act, DialogueAct) and turn.text
            assert store.integrity_check() == "ok"
            assert all(o.samples > 0 for o in store.objects())
