"""KnowledgeStore on real SQLite files: learning, editing, persistence and bad databases."""

from __future__ import annotations

import sqlite3
import subprocess
import sys

import numpy as np
import pytest

from kille_voice.errors import StoreError
from kille_voice.knowledge.schema import SCHEMA_VERSION
from kille_voice.knowledge.store import KnowledgeStore, normalize_name
from kille_voice.messages import Features


def make_features(n: int = 20, seed: int = 0, width: int = 128) -> Features:
    rng = np.random.default_rng(seed)
    points_mm = rng.normal(0, 100, (n, 3)).astype(np.float32)
    if n:
        points_mm[0] = np.nan  # a keypoint without a depth reading must survive the trip
    return Features(rng.uniform(0, 640, (n, 2)).astype(np.float32), points_mm,
                    rng.uniform(0, 255, (n, width)).astype(np.float32))


def same_features(a: Features, b: Features) -> bool:
    return (np.array_equal(a.points, b.points)
            and np.array_equal(a.points_mm, b.points_mm, equal_nan=True)
            and np.array_equal(a.descriptors, b.descriptors)
            and a.descriptors.dtype == np.float32)


@pytest.fixture
def store(tmp_path):
    with KnowledgeStore(tmp_path / "k.sqlite3") as s:
        yield s


def test_learn_round_trips_features_view_and_name(store):
    feats = make_features(33, seed=1)
    sid = store.learn("  The   Book ", feats, view={"bbox": (1, 2, 3, 4), "z": np.float32(812.5)})
    [sample] = store.samples()
    assert sample.id == sid and sample.name == "the book"
    assert same_features(sample.features, feats)
    assert sample.view == {"bbox": [1, 2, 3, 4], "z": 812.5}
    assert sample.created > 0
    assert [(o.name, o.samples) for o in store.objects()] == [("the book", 1)]


def test_objects_sorted_with_counts_and_samples_by_name(store):
    for i, name in enumerate(["cup", "book", "cup", "apple", "cup"]):
        store.learn(name, make_features(5, seed=i))
    assert [(o.name, o.samples) for o in store.objects()] == [("apple", 1), ("book", 1), ("cup", 3)]
    assert [s.name for s in store.samples("CUP")] == ["cup"] * 3
    with pytest.raises(StoreError, match="don't know"):
        store.samples("teapot")


def test_empty_features_and_other_widths(store):
    store.learn("blank", Features.empty())
    store.learn("narrow", make_features(4, width=32))
    by_name = {s.name: s for s in store.samples()}
    assert len(by_name["blank"].features) == 0
    assert by_name["narrow"].features.descriptors.shape == (4, 32)


def test_unlearn_last_removes_only_the_newest_sample(store):
    assert store.unlearn_last() is None
    store.learn("cup", make_features(seed=1))
    store.learn("book", make_features(seed=2))
    assert store.unlearn_last() == "book"
    assert [o.name for o in store.objects()] == ["cup"]  # an object with nothing left goes
    assert store.unlearn_last() == "cup"
    assert store.objects() == [] and store.unlearn_last() is None


def test_relabel_last_moves_the_sample(store):
    assert store.relabel_last("box") is None
    store.learn("box", make_features(seed=1))
    sid = store.learn("boss", make_features(seed=2))
    assert store.relabel_last("Box") == "boss"
    assert [(o.name, o.samples) for o in store.objects()] == [("box", 2)]
    assert {s.id for s in store.samples("box")} >= {sid}


def test_forget_removes_samples_and_relation_samples(store):
    for name in ("cup", "cup", "book", "box"):
        store.learn(name, make_features())
    store.add_relation_sample("left of", "cup", "book", (-200, 0, 5))
    store.add_relation_sample("near", "box", "book", (100, 0, 0))
    store.add_relation_sample("near", "box", "cup", (100, 0, 0))
    assert store.forget("Cup") == 2
    assert [o.name for o in store.objects()] == ["book", "box"]
    assert [(r.relation, r.target, r.landmark) for r in store.relation_samples()] == [
        ("near", "box", "book")]
    assert store.relations() == [("near", 1)]


def test_rename_and_merge_carry_relation_samples(store):
    for name in ("bottle", "botle", "book"):
        store.learn(name, make_features())
    store.add_relation_sample("left of", "botle", "book", (-300.0, 1.5, 2.0))
    store.add_relation_sample("right of", "book", "botle", (300.0, -1.5, -2.0))
    store.merge("botle", "bottle")
    assert [(o.name, o.samples) for o in store.objects()] == [("book", 1), ("bottle", 2)]
    pairs = [(r.relation, r.target, r.landmark, r.vector) for r in store.relation_samples()]
    assert pairs == [("left of", "bottle", "book", (-300.0, 1.5, 2.0)),
                     ("right of", "book", "bottle", (300.0, -1.5, -2.0))]
    store.rename("book", "novel")
    assert {(r.target, r.landmark) for r in store.relation_samples()} == {
        ("bottle", "novel"), ("novel", "bottle")}
    assert store.relations() == [("left of", 1), ("right of", 1)]


def _snapshot(store):
    return (store.revision, [(o.name, o.samples) for o in store.objects()],
            [(r.relation, r.target, r.landmark) for r in store.relation_samples()])


@pytest.mark.parametrize("action, message", [
    (lambda s: s.forget("teapot"), "don't know"),
    (lambda s: s.rename("teapot", "pot"), "don't know"),
    (lambda s: s.rename("cup", "book"), "already know"),
    (lambda s: s.merge("cup", "CUP "), "into itself"),
    (lambda s: s.merge("teapot", "cup"), "don't know"),
    (lambda s: s.merge("cup", "teapot"), "don't know"),
    (lambda s: s.add_relation_sample("near", "cup", "teapot", (1, 2, 3)), "don't know"),
    (lambda s: s.add_relation_sample("near", "cup", "book", (1, float("nan"), 3)), "finite"),
    (lambda s: s.add_relation_sample("near", "cup", "book", (1, 2)), "three numbers"),
    (lambda s: s.learn("   ", make_features()), "empty"),
    (lambda s: s.learn("x" * 500, make_features()), "at most"),
    (lambda s: s.learn(42, make_features()), "text"),
    (lambda s: s.learn("cup", "not features"), "Features"),
    (lambda s: s.learn("cup", make_features(), view={"bad": object()}), "JSON"),
])
def test_bad_requests_raise_one_sentence_and_change_nothing(store, action, message):
    store.learn("cup", make_features())
    store.learn("book", make_features())
    store.add_relation_sample("near", "cup", "book", (10, 0, 0))
    before = _snapshot(store)
    with pytest.raises(StoreError, match=message) as info:
        action(store)
    text = str(info.value)
    assert "\n" not in text and text.endswith(".")
    assert _snapshot(store) == before


def test_revision_moves_on_every_change_only(store):
    r0 = store.revision
    store.learn("cup", make_features())
    r1 = store.revision
    store.log_event("turn", {"text": "hello"})
    store.set_meta("relation_model", {"classes": ["near"]})
    assert r1 > r0 and store.revision == r1  # history and meta do not force refits
    store.learn("cup", make_features())
    store.add_relation_sample("near", "cup", "cup", (1, 2, 3))
    store.unlearn_last()
    assert store.revision == r1 + 3


def test_history_meta_and_knowledge_survive_a_restart(tmp_path):
    path = tmp_path / "deep" / "folder" / "k.sqlite3"
    feats = make_features(12, seed=7)
    with KnowledgeStore(path) as s:
        s.learn("gnome", feats)
        s.log_event("turn", {"said": "this is a gnome"})
        s.set_meta("threshold", 0.25)
        revision = s.revision
    with KnowledgeStore(path) as s:
        assert s.revision == revision
        assert same_features(s.samples("gnome")[0].features, feats)
        assert s.get_meta("threshold") == 0.25 and s.get_meta("missing", "d") == "d"
        kinds = [e["kind"] for e in s.history()]
        assert kinds == ["learned", "turn"]
        assert s.history(limit=1)[0]["payload"] == {"said": "this is a gnome"}


def test_another_process_sees_the_knowledge_and_revision(tmp_path):
    path = tmp_path / "k.sqlite3"
    with KnowledgeStore(path) as s:
        s.learn("car", make_features())
        before = s.revision
        code = ("import sys, numpy as np; from kille_voice.knowledge.store import KnowledgeStore;"
                "from kille_voice.messages import Features;"
                "s = KnowledgeStore(sys.argv[1]);"
                "print(','.join(o.name for o in s.objects()));"
                "s.learn('shoe', Features.empty()); s.close()")
        out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                             text=True, check=True).stdout.strip()
        assert out == "car"
        assert s.revision > before and "shoe" in s


def test_wal_and_schema_version_are_set(tmp_path):
    path = tmp_path / "k.sqlite3"
    KnowledgeStore(path).close()
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    db.close()


def test_corrupt_file_is_refused_and_left_alone(tmp_path):
    path = tmp_path / "k.sqlite3"
    path.write_bytes(b"this is a shopping list, not a database\n" * 50)
    before = path.read_bytes()
    with pytest.raises(StoreError, match="is not a kille-voice database"):
        KnowledgeStore(path)
    assert path.read_bytes() == before


def test_damaged_sqlite_file_is_refused(tmp_path):
    path = tmp_path / "k.sqlite3"
    with KnowledgeStore(path) as s:
        s.learn("cup", make_features())
    data = bytearray(path.read_bytes())
    data[100:4096] = b"\xff" * (4096 - 100)  # wreck the schema page after the header
    path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="is not a kille-voice database"):
        KnowledgeStore(path)


def test_foreign_sqlite_database_is_refused(tmp_path):
    path = tmp_path / "other.sqlite3"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE recipes (name TEXT)")
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="is not a kille-voice database"):
        KnowledgeStore(path)
    db = sqlite3.connect(path)
    assert [r[0] for r in db.execute("SELECT name FROM sqlite_master")] == ["recipes"]
    db.close()


def test_newer_schema_is_refused_unchanged(tmp_path):
    path = tmp_path / "k.sqlite3"
    with KnowledgeStore(path) as s:
        s.learn("cup", make_features())
    db = sqlite3.connect(path)
    db.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    db.close()
    with pytest.raises(StoreError, match="newer kille-voice"):
        KnowledgeStore(path)
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION + 1
    assert db.execute("SELECT COUNT(*) FROM samples").fetchone()[0] == 1
    db.close()


def test_a_folder_is_not_a_database(tmp_path):
    with pytest.raises(StoreError, match="folder"):
        KnowledgeStore(tmp_path)


def test_closed_store_says_so(tmp_path):
    s = KnowledgeStore(tmp_path / "k.sqlite3")
    s.close()
    with pytest.raises(StoreError, match="closed"):
        s.objects()
    with pytest.raises(StoreError, match="closed"):
        s.learn("cup", make_features())


def test_arrays_are_stored_as_float32_blobs_not_pickles(tmp_path):
    path = tmp_path / "k.sqlite3"
    feats = make_features(3)
    with KnowledgeStore(path) as s:
        s.learn("cup", feats)
    db = sqlite3.connect(path)
    n, width, desc = db.execute("SELECT keypoints, width, descriptors FROM samples").fetchone()
    db.close()
    assert (n, width) == (3, 128)
    assert desc == feats.descriptors.astype("<f4").tobytes()


@pytest.mark.parametrize("raw, clean", [("Paint  Can", "paint can"), ("\tcup\n", "cup"),
                                        ("SHOEBOX", "shoebox")])
def test_normalize_name(raw, clean):
    assert normalize_name(raw) == clean


def test_unlearn_by_id_removes_exactly_that_sample(store):
    mine = store.learn("cup", make_features(seed=1))
    store.learn("book", make_features(seed=2))   # somebody else learned after us
    assert store.unlearn(mine) == "cup"
    assert [o.name for o in store.objects()] == ["book"]
    before = _snapshot(store)
    with pytest.raises(StoreError, match="no sample"):
        store.unlearn(mine)
    assert _snapshot(store) == before


def test_samples_since_an_id(store):
    first = store.learn("cup", make_features(seed=1))
    second = store.learn("cup", make_features(seed=2))
    assert [s.id for s in store.samples(since=first)] == [second]
    assert store.sample_ids() == [first, second]


def test_an_older_database_is_migrated_keeping_its_knowledge(tmp_path, monkeypatch):
    import kille_voice.knowledge.store as store_module

    path = tmp_path / "k.sqlite3"
    feats = make_features(4, seed=3)
    with KnowledgeStore(path) as s:
        s.learn("cup", feats)
    # A future schema 2 that adds a column: opening the version-1 file upgrades it in place.
    v2 = store_module.MIGRATIONS + ("ALTER TABLE objects ADD COLUMN colour TEXT;",)
    monkeypatch.setattr(store_module, "MIGRATIONS", v2)
    monkeypatch.setattr(store_module, "SCHEMA_VERSION", len(v2))
    with KnowledgeStore(path) as s:
        assert same_features(s.samples("cup")[0].features, feats)
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA user_version").fetchone()[0] == 2
    assert "colour" in [r[1] for r in db.execute("PRAGMA table_info(objects)")]
    db.close()


def test_a_failing_migration_changes_nothing(tmp_path, monkeypatch):
    import kille_voice.knowledge.store as store_module

    path = tmp_path / "k.sqlite3"
    with KnowledgeStore(path) as s:
        s.learn("cup", make_features())
    broken = store_module.MIGRATIONS + ("ALTER TABLE objects ADD COLUMN colour TEXT;"
                                        "ALTER TABLE no_such_table ADD COLUMN x TEXT;",)
    monkeypatch.setattr(store_module, "MIGRATIONS", broken)
    monkeypatch.setattr(store_module, "SCHEMA_VERSION", len(broken))
    with pytest.raises(StoreError):
        KnowledgeStore(path)
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA user_version").fetchone()[0] == 1
    assert "colour" not in [r[1] for r in db.execute("PRAGMA table_info(objects)")]
    db.close()


def test_learn_many_is_one_change(store):
    before = store.revision
    ids = store.learn_many("cup", [make_features(seed=1), make_features(seed=2)],
                           [{"view": 1}, {"view": 2}])
    assert store.revision == before + 1
    assert [s.id for s in store.samples("cup")] == ids
    assert [s.view for s in store.samples("cup")] == [{"view": 1}, {"view": 2}]
    with pytest.raises(StoreError, match="Features"):
        store.learn_many("cup", [make_features(), "bad"])
    assert len(store.samples("cup")) == 2 and store.revision == before + 1


def test_a_name_with_no_views_left_is_not_listed_but_its_relations_stay(store, tmp_path):
    # Issue 12 C: after "that is not what I said" took a name's last view, the name must
    # leave knowledge list, "what do you know", the live view and the grammar (they all
    # read objects()), while the relation samples that mention it are kept.
    from kille_voice.knowledge.bundle import export_bundle, import_bundle

    store.learn("book", make_features(seed=1))
    kettle = store.learn("kettle", make_features(seed=2))
    store.add_relation_sample("to the left of", "kettle", "book", (-300.0, 0.0, 0.0))
    assert [o.name for o in store.objects()] == ["book", "kettle"]
    store.unlearn(kettle)
    assert [(o.name, o.samples) for o in store.objects()] == [("book", 1)]
    assert [(o.name, o.samples) for o in store.objects(include_empty=True)] == \
        [("book", 1), ("kettle", 0)]
    assert "kettle" in store and len(store.relation_samples()) == 1
    # A bundle keeps such a name, so its relation samples import again.
    export_bundle(store, tmp_path / "k.kille")
    with KnowledgeStore(tmp_path / "other.sqlite3") as other:
        import_bundle(other, tmp_path / "k.kille")
        assert [o.name for o in other.objects()] == ["book"]
        assert len(other.relation_samples()) == 1
    # Teaching it again lists it again; forgetting it removes the relation samples too.
    store.learn("kettle", make_features(seed=3))
    assert [o.name for o in store.objects()] == ["book", "kettle"]
    store.forget("kettle")
    assert store.relation_samples() == [] and "kettle" not in store
