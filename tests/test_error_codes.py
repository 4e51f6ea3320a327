"""Stage errors carry a code; the dialogue says its own sentence for it (issue 17.3).

The errors here are raised by the real stages (a real SQLite store, the real relation
models), not built by hand, so a raise site that loses its code fails a test.
"""

from __future__ import annotations

import string
from collections import defaultdict

import numpy as np
import pytest

from kille_voice.dialogue.policy import DialoguePolicy
from kille_voice.dialogue.replies import ERROR_REPLIES, REPLIES, error_reply
from kille_voice.errors import (DETAILS, ErrorCode, GrammarError, KilleError,
                                PerceptionError, StoreError)
from kille_voice.events import EventRecorder
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct, EventType, Features, Intent, Utterance
from kille_voice.perception import relations


def _fields(template: str) -> set[str]:
    return {name for _, name, _, _ in string.Formatter().parse(template) if name}


def _features(n: int = 40, seed: int = 0) -> Features:
    rng = np.random.default_rng(seed)
    return Features(rng.uniform(0, 640, (n, 2)).astype(np.float32),
                    rng.uniform(500, 900, (n, 3)).astype(np.float32),
                    rng.uniform(0, 255, (n, 128)).astype(np.float32))


def test_no_two_reply_keys_share_a_template():
    keys_by_template = defaultdict(list)
    for key, template in REPLIES.items():
        keys_by_template[" ".join(template.split())].append(key)
    shared = {t: keys for t, keys in keys_by_template.items() if len(keys) > 1}
    assert shared == {}


def test_every_code_has_a_sentence_and_every_mapped_reply_uses_only_its_fields():
    assert set(DETAILS) == set(ErrorCode)
    for code, key in ERROR_REPLIES.items():
        assert key in REPLIES, code
        # The dialogue's sentence may only ask for fields the raise provides.
        assert _fields(REPLIES[key]) <= _fields(DETAILS[code]), code


def test_a_plain_message_still_works_and_subclasses_keep_their_shape():
    error = StoreError("The knowledge database x is closed.")
    assert str(error) == "The knowledge database x is closed."
    assert error.code is ErrorCode.UNSPECIFIED and error_reply(error) is None
    grammar = GrammarError("unexpected ';'", "kille.jsgf", 3)
    assert str(grammar) == "kille.jsgf:3: unexpected ';'" and grammar.line == 3
    assert isinstance(grammar, KilleError) and grammar.code is ErrorCode.UNSPECIFIED


@pytest.mark.parametrize("ask", [
    lambda: relations.model_from_samples([]),
    lambda: relations.RelationModel().predict_proba(np.zeros((1, 3))),
    lambda: relations.ThesisRelationModel().predict_proba(np.zeros((1, 3))),
], ids=["no samples", "unfitted model", "unfitted thesis model"])
def test_untaught_relations_raise_one_code_with_the_old_sentence(ask):
    with pytest.raises(relations.UntrainedRelationsError) as caught:
        ask()
    assert caught.value.code is ErrorCode.RELATIONS_NONE_KNOWN
    assert str(caught.value) == "I don't know any spatial relations yet."
    assert error_reply(caught.value) == "I don't know any spatial relations yet."
    assert error_reply(caught.value).key == "relations_none_known"


def test_describing_a_scene_that_cannot_be_described_gives_codes_and_fields():
    model = relations.RelationModel().fit(np.array([[-300.0, 0, 0], [300.0, 0, 0]] * 5),
                                          ["to the left of", "to the right of"] * 5)
    with pytest.raises(KilleError) as one:
        relations.describe([("book", (0, 0, 800))], model)
    assert one.value.code is ErrorCode.PERCEPTION_ONE_OBJECT
    with pytest.raises(KilleError) as same:
        relations.describe([("book", (0, 0, 800)), ("book", (200, 0, 800))], model)
    assert same.value.code is ErrorCode.PERCEPTION_SAME_NAME
    with pytest.raises(KilleError) as missing:
        relations.describe([("book", (0, 0, 800)), ("box", (200, 0, 800))], model,
                           focus="cup")
    assert missing.value.code is ErrorCode.PERCEPTION_NOT_IN_VIEW
    assert missing.value.fields == {"name": "cup"}
    assert str(missing.value) == "I don't see the cup."
    assert error_reply(missing.value) == "I don't see the cup."


def test_a_store_error_keeps_its_command_line_sentence_and_nothing_changes(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        store.learn("box", _features())
        with pytest.raises(StoreError) as unknown:
            store.rename("gnome", "cup")
        assert unknown.value.code is ErrorCode.KNOWLEDGE_UNKNOWN_NAME
        assert str(unknown.value) == "I don't know anything called 'gnome'."
        assert error_reply(unknown.value) == "I don't know anything called gnome."
        store.learn("cup", _features(seed=1))
        with pytest.raises(StoreError) as taken:
            store.rename("box", "cup")
        assert taken.value.code is ErrorCode.KNOWLEDGE_NAME_TAKEN
        assert str(taken.value) == ("I already know something called 'cup'; "
                                    "merge 'box' into it instead.")
        assert [o.name for o in store.objects()] == ["box", "cup"]


def test_the_dialogue_answers_a_coded_store_error_with_its_reply(tmp_path):
    # "cup" is only a relation sample's landmark after its last view was taken back: not a
    # name the agent knows, so "call the box a cup" is a rename, and the store refuses it.
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        store.learn("box", _features())
        cup = store.learn("cup", _features(seed=1))
        store.add_relation_sample("to the left of", "box", "cup", (-250.0, 0.0, 0.0))
        store.unlearn(cup)
        events = EventRecorder()
        policy = DialoguePolicy(store, events=events)
        intent = Intent("rename", {"source": "box", "target": "cup"}, 1.0, "call the box a cup")
        turn = policy.respond(intent, Utterance("call the box a cup"))
        assert turn.act is DialogueAct.ERROR and turn.reply == "name_taken"
        assert turn.text == REPLIES["name_taken"].format(old="box", new="cup")
        errors = [e for e in events.events if e.type is EventType.ERROR]
        assert [(e.stage.value, e.payload["code"]) for e in errors] == [
            ("knowledge", "knowledge.name_taken")]
        assert events.events[-1].payload["code"] == "knowledge.name_taken"
        assert [o.name for o in store.objects()] == ["box"]          # nothing was renamed
        assert len(store.samples("box")) == 1


@pytest.mark.parametrize("code, fields, key", [
    (ErrorCode.PERCEPTION_NOTHING_IN_FRONT, {}, "nothing_in_view"),
    (ErrorCode.PERCEPTION_NOTHING_IN_BAND, {"near_cm": 70, "far_cm": 100}, "nothing_in_view"),
    (ErrorCode.PERCEPTION_TOO_LITTLE_DETAIL, {"keypoints": 3, "needed": 10},
     "too_little_detail"),
])
def test_perception_refusals_are_answered_in_the_dialogues_words(code, fields, key):
    error = PerceptionError(code=code, **fields)
    # The command line says the error's own sentence (with the numbers); the tutor hears
    # what to do about it.
    assert str(error) == DETAILS[code].format(**fields)
    assert error_reply(error) == REPLIES[key]
