"""Bad input of issue 4: each answered honestly in one sentence, nothing stored."""

from __future__ import annotations

import pytest

from kille_voice.agent import typed_utterance
from kille_voice.dialogue.policy import DialoguePolicy
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import DialogueAct as Act, Intent
from kille_voice.perception.pipeline import Perceiver
from test_dialogue_scenes import scene_frame


@pytest.fixture(scope="module")
def views():
    perceiver = Perceiver()
    return {name: perceiver.perceive(scene_frame(name))
            for name in ("book", "box", "cup_book", "book_box", "empty")}


@pytest.fixture
def taught(tmp_path, views):
    """A store that knows book and box, and a policy on it."""
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        policy = DialoguePolicy(store)
        for name in ("book", "box"):
            policy.respond(Intent("learn", {"object": name}), typed_utterance(f"this is a {name}"),
                           views[name])
        # A turn that stores nothing, so a "no" now has nothing to take back.
        policy.respond(Intent("knowledge"), typed_utterance("what do you know"), None)
        yield policy, store


def unchanged(store, before):
    return (store.revision, [(o.name, o.samples) for o in store.objects()],
            len(store.relation_samples())) == before


def snapshot(store):
    return (store.revision, [(o.name, o.samples) for o in store.objects()],
            len(store.relation_samples()))


CASES = [
    # (intent, slots, scene, act, words in the answer)
    (None, {}, "book", Act.NOT_UNDERSTOOD, "didn't understand"),
    ("learn", {"object": "cup"}, None, Act.ERROR, "don't see anything"),
    ("learn", {"object": "cup"}, "empty", Act.ERROR, "don't see anything"),
    ("correct", {}, "book", Act.ERROR, "nothing to confirm"),
    ("deny", {}, "book", Act.ERROR, "nothing to say no to"),
    ("forget", {"object": "gnome"}, None, Act.ERROR, "don't know anything called gnome"),
    ("merge", {"source": "box", "target": "box"}, None, Act.ERROR, "same name"),
    ("merge", {"source": "boss", "target": "box"}, None, Act.ERROR, "called boss"),
    ("rename", {"source": "boss", "target": "crate"}, None, Act.ERROR, "called boss"),
    ("relation", {"target": "book", "relation": "near", "landmark": "box"}, "book",
     Act.ERROR, "only see one object"),
    ("relation", {"target": "cup", "relation": "near", "landmark": "book"}, "cup_book",
     Act.ASK_NAME, "don't know the other one"),
    ("relation", {"target": "bottle", "relation": "near", "landmark": "book"}, "book_box",
     Act.ERROR, "don't see a bottle"),
    ("where_these", {}, "book", Act.ERROR, "only see one object"),
    ("where_is", {"object": "bottle"}, "book_box", Act.ERROR, "don't see a bottle"),
    ("recognize", {}, None, Act.ERROR, "don't see anything"),
]


@pytest.mark.parametrize("name,slots,scene,act,words", CASES,
                         ids=[f"{c[0]}-{c[2]}-{i}" for i, c in enumerate(CASES)])
def test_bad_input_is_answered_honestly_and_nothing_is_stored(taught, views, name, slots,
                                                              scene, act, words):
    policy, store = taught
    before = snapshot(store)
    intent = Intent(name, slots) if name else None
    turn = policy.respond(intent, typed_utterance("tell me a story"), views.get(scene))
    assert turn.act is act
    assert words in turn.text
    assert turn.text.count(".") <= 2          # short: a sentence or two, no dump
    assert unchanged(store, before)


def test_silence_is_not_heard_and_changes_nothing(taught):
    policy, store = taught
    before = snapshot(store)
    turn = policy.respond(None, typed_utterance(""), None)
    assert (turn.act, turn.text) == (Act.NOT_UNDERSTOOD, "I didn't hear anything.")
    assert unchanged(store, before)


def test_nothing_to_unlearn_or_relabel_in_an_empty_store(tmp_path):
    with KnowledgeStore(tmp_path / "empty.sqlite3") as store:
        policy = DialoguePolicy(store)
        assert policy.respond(Intent("wrong"), typed_utterance("that is not what I said"),
                              None).act is Act.ERROR
        assert policy.respond(Intent("relabel", {"object": "box"}), typed_utterance("I said a box"),
                              None).act is Act.ERROR
        assert store.objects() == [] and store.samples() == []


def test_a_region_with_too_little_detail_is_not_learned(tmp_path):
    import numpy as np

    from kille_voice.frames import Frame, Intrinsics

    # A flat grey card in the band: a region, but no texture for SIFT.
    rgb = np.full((480, 640, 3), 128, np.uint8)
    depth = np.full((480, 640), 1500, np.uint16)
    depth[180:300, 260:380] = 850
    view = Perceiver().perceive(Frame(rgb=rgb, depth=depth, intrinsics=Intrinsics()))
    assert len(view.regions) == 1
    with KnowledgeStore(tmp_path / "k.sqlite3") as store:
        policy = DialoguePolicy(store)
        turn = policy.respond(Intent("learn", {"object": "card"}),
                              typed_utterance("this is a card"), view)
        assert turn.act is Act.ERROR and "enough detail" in turn.text
        assert store.objects() == []


def test_a_store_that_fails_gives_its_own_sentence_not_a_traceback(tmp_path, views):
    from kille_voice.events import EventRecorder

    events = EventRecorder()
    store = KnowledgeStore(tmp_path / "k.sqlite3")
    policy = DialoguePolicy(store, events=events)
    store.close()
    turn = policy.respond(Intent("learn", {"object": "book"}), typed_utterance("this is a book"),
                          views["book"])
    assert turn.act is Act.ERROR and "is closed" in turn.text
    assert events.kinds()[-1] == ("dialogue", "end")
    with KnowledgeStore(tmp_path / "k.sqlite3") as reopened:
        assert reopened.objects() == []
