"""The bound on object names (issue 16.5): every taught name is one more alternative the
recogniser searches, so the store holds at most ``max_names`` of them. A lesson or an import
past it stores nothing and is answered with one sentence; the store is checked afterwards.

The bound is set low with the store's ``max_names`` parameter (real SQLite, real perception
of rendered scenes); the shipped value and its measurement are in language/grammar.py.
"""

from __future__ import annotations

import gzip
import json

import pytest

from kille_voice.agent import typed_utterance
from kille_voice.cli import main
from kille_voice.dialogue.policy import DialoguePolicy
from kille_voice.dialogue.replies import phrase
from kille_voice.errors import ErrorCode, StoreError
from kille_voice.knowledge.bundle import export_bundle, import_bundle
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.language.grammar import MAX_TAUGHT_NAMES
from kille_voice.messages import DialogueAct as Act, Intent
from kille_voice.perception.pipeline import Perceiver
from test_dialogue_scenes import scene_frame


@pytest.fixture(scope="module")
def views():
    perceiver = Perceiver()
    cache = {}

    def view(name):
        if name not in cache:
            cache[name] = perceiver.perceive(scene_frame(name))
        return cache[name]

    return view


def snapshot(store: KnowledgeStore) -> tuple:
    """Everything a refused change must leave as it was."""
    return ([(o.name, o.samples) for o in store.objects(include_empty=True)],
            store.sample_ids(), store.relation_samples(), store.counts(), store.revision)


def teach(policy, views, scene, name):
    return policy.respond(Intent("learn", {"object": name}), typed_utterance(f"this is a {name}"),
                          views(scene))


def test_a_lesson_past_the_bound_stores_nothing_and_says_so(tmp_path, views):
    with KnowledgeStore(tmp_path / "k.sqlite3", max_names=2) as store:
        policy = DialoguePolicy(store)
        assert teach(policy, views, "book", "book").act is Act.LEARNED
        assert teach(policy, views, "cup", "cup").act is Act.LEARNED
        before = snapshot(store)
        turn = teach(policy, views, "gnome", "gnome")
        assert turn.act is Act.ERROR
        assert turn.text == phrase("knowledge_full", most=2)
        assert turn.text == ("I already know the most names I can listen for (2), so I didn't "
                             "learn that; please make me forget one first.")
        assert snapshot(store) == before
        assert "gnome" not in store
        # Another view of a name it knows adds no name: still learned.
        assert teach(policy, views, "book2", "book").act is Act.LEARNED
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 2), ("cup", 1)]


def test_forgetting_one_makes_room_and_a_relabel_adds_no_name(tmp_path, views):
    with KnowledgeStore(tmp_path / "k.sqlite3", max_names=2) as store:
        store.learn("book", views("book").features[0])
        store.learn("cup", views("cup").features[0])
        # The last sample is cup's only one: moved to "mug", cup goes, the count stays 2.
        assert store.relabel_last("mug") == "cup"
        assert [o.name for o in store.objects()] == ["book", "mug"]
        with pytest.raises(StoreError) as refused:
            store.learn("gnome", views("gnome").features[0])
        assert refused.value.code is ErrorCode.KNOWLEDGE_FULL
        assert str(refused.value) == ("That would make 3 object names, more than the 2 the "
                                      "speech recogniser can listen for in real time, so "
                                      "nothing was stored; forget some first.")
        store.forget("mug")
        store.learn("gnome", views("gnome").features[0])
        assert [o.name for o in store.objects()] == ["book", "gnome"]


def test_a_store_already_past_the_bound_keeps_working_but_takes_no_new_name(tmp_path, views):
    db = tmp_path / "k.sqlite3"
    with KnowledgeStore(db) as store:
        for name in ("book", "cup", "gnome"):
            store.learn(name, views(name).features[0])
    with KnowledgeStore(db, max_names=2) as store:
        store.learn("book", views("book2").features[0])
        before = snapshot(store)
        with pytest.raises(StoreError, match="That would make 4 object names"):
            store.learn("box", views("box").features[0])
        assert snapshot(store) == before
        store.forget("cup")
        assert [o.name for o in store.objects()] == ["book", "gnome"]


def test_an_import_past_the_bound_changes_nothing(tmp_path, views):
    bundle = tmp_path / "three.kvk"
    with KnowledgeStore(tmp_path / "source.sqlite3") as source:
        for name in ("book", "cup", "gnome"):
            source.learn(name, views(name).features[0])
        export_bundle(source, bundle)
    with KnowledgeStore(tmp_path / "k.sqlite3", max_names=3) as store:
        store.learn("box", views("box").features[0])
        before = snapshot(store)
        with pytest.raises(StoreError) as refused:
            import_bundle(store, bundle)
        assert refused.value.code is ErrorCode.KNOWLEDGE_FULL
        assert "That would make 4 object names, more than the 3" in str(refused.value)
        assert snapshot(store) == before
        assert not [e for e in store.history() if e["kind"] == "imported"]
        store.forget("box")
        assert import_bundle(store, bundle)["samples"] == 3
        assert [o.name for o in store.objects()] == ["book", "cup", "gnome"]


def names_bundle(path, count: int):
    """A valid bundle of ``count`` objects without samples (names only)."""
    document = {"format": "kille-voice-knowledge", "version": 1,
                "objects": [{"name": f"thing {i}", "samples": []} for i in range(count)]}
    path.write_bytes(gzip.compress(json.dumps(document).encode()))
    return path


def test_a_bundle_with_more_names_than_the_recogniser_can_take_is_refused_before_the_db(
        tmp_path, capsys):
    db = tmp_path / "fresh.sqlite3"
    too_many = names_bundle(tmp_path / "too_many.kvk", MAX_TAUGHT_NAMES + 1)
    assert main(["knowledge", "import", str(too_many), "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert err == (f"kille-voice: That would make {MAX_TAUGHT_NAMES + 1} object names, more "
                   f"than the {MAX_TAUGHT_NAMES} the speech recogniser can listen for in real "
                   "time, so nothing was stored; forget some first.\n")
    assert not db.exists()
    at_bound = names_bundle(tmp_path / "at_bound.kvk", MAX_TAUGHT_NAMES)
    assert main(["knowledge", "import", str(at_bound), "--db", str(db)]) == 0
    with KnowledgeStore(db) as store:
        assert len(store.objects(include_empty=True)) == MAX_TAUGHT_NAMES


def test_max_names_is_validated(tmp_path):
    for bad in (0, -1, 2.5, True, "3"):
        with pytest.raises(ValueError, match="max_names"):
            KnowledgeStore(tmp_path / "k.sqlite3", max_names=bad)
    assert not (tmp_path / "k.sqlite3").exists()
