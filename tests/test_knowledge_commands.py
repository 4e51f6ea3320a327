"""``kille-voice knowledge ...`` through the real command line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from kille_voice.cli import main
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import Features


def make_features(n: int = 6, seed: int = 0) -> Features:
    rng = np.random.default_rng(seed)
    return Features(rng.uniform(0, 640, (n, 2)).astype(np.float32),
                    rng.normal(0, 100, (n, 3)).astype(np.float32),
                    rng.uniform(0, 255, (n, 128)).astype(np.float32))


@pytest.fixture
def db(tmp_path):
    path = tmp_path / "k.sqlite3"
    with KnowledgeStore(path) as store:
        for i, name in enumerate(["cup", "cup", "book", "paint can", "boss"]):
            store.learn(name, make_features(seed=i))
        store.add_relation_sample("left of", "cup", "book", (-200, 0, 0))
        store.add_relation_sample("near", "boss", "book", (90, 0, 0))
        store.add_relation_sample("near", "cup", "paint can", (80, 0, 0))
    return path


def listing(capsys, db) -> dict:
    assert main(["knowledge", "list", "--json", "--db", str(db)]) == 0
    return json.loads(capsys.readouterr().out)


def test_list_json_has_objects_and_relations_with_counts(capsys, db):
    data = listing(capsys, db)
    heard = {"heard_by_voice": True}
    assert data["objects"] == [{"name": "book", "samples": 1, **heard},
                               {"name": "boss", "samples": 1, **heard},
                               {"name": "cup", "samples": 2, **heard},
                               {"name": "paint can", "samples": 1, **heard}]
    assert data["relations"] == [{"relation": "left of", "samples": 1},
                                 {"relation": "near", "samples": 2}]


def test_list_text(capsys, db):
    assert main(["knowledge", "list", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert "cup: 2 samples" in out and "near: 2 samples" in out


def test_list_of_a_missing_database_creates_nothing(capsys, tmp_path):
    path = tmp_path / "none.sqlite3"
    assert main(["knowledge", "list", "--db", str(path)]) == 0
    assert "don't know any objects" in capsys.readouterr().out
    assert not path.exists()


def test_forget_multi_word_name_takes_its_relations(capsys, db):
    assert main(["knowledge", "forget", "--db", str(db), "paint", "can"]) == 0
    assert "Forgot paint can (1 sample)" in capsys.readouterr().out
    data = listing(capsys, db)
    assert "paint can" not in [o["name"] for o in data["objects"]]
    assert data["relations"] == [{"relation": "left of", "samples": 1},
                                 {"relation": "near", "samples": 1}]


def test_merge_and_rename(capsys, db):
    assert main(["knowledge", "merge", "--db", str(db), "boss", "cup"]) == 0
    assert main(["knowledge", "rename", "--db", str(db), "cup", "mug"]) == 0
    assert capsys.readouterr().out == "Merged boss into cup.\nRenamed cup to mug.\n"
    data = listing(capsys, db)
    assert {"name": "mug", "samples": 3, "heard_by_voice": True} in data["objects"]
    assert [o["name"] for o in data["objects"]] == ["book", "mug", "paint can"]
    with KnowledgeStore(db) as store:
        assert {(r.target, r.landmark) for r in store.relation_samples()} == {
            ("mug", "book"), ("mug", "paint can")}


@pytest.mark.parametrize("argv, message", [
    (["forget", "teapot"], "don't know anything called 'teapot'"),
    (["rename", "cup", "book"], "already know"),
    (["merge", "cup", "cup"], "into itself"),
    (["merge", "ghost", "cup"], "don't know"),
])
def test_bad_edits_print_one_line_and_change_nothing(capsys, db, argv, message):
    before = listing(capsys, db)
    assert main(["knowledge", *argv, "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("kille-voice: ")
    assert listing(capsys, db) == before


def test_edit_of_a_missing_database_creates_nothing(capsys, tmp_path):
    path = tmp_path / "none.sqlite3"
    assert main(["knowledge", "forget", "cup", "--db", str(path)]) == 2
    assert "no knowledge database" in capsys.readouterr().err
    assert not path.exists()


def test_export_import_round_trip(capsys, db, tmp_path):
    export = tmp_path / "k.kvk"
    assert main(["knowledge", "export", str(export), "--db", str(db), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["samples"] == 5
    other = tmp_path / "other.sqlite3"
    assert main(["knowledge", "import", str(export), "--db", str(other)]) == 0
    assert "Imported 5 samples of 4 objects and 3 relation samples" in capsys.readouterr().out
    assert listing(capsys, other)["objects"] == listing(capsys, db)["objects"]


def test_import_of_a_bad_file_creates_no_database(capsys, tmp_path):
    bad = tmp_path / "bad.kvk"
    bad.write_text("{not json")
    other = tmp_path / "other.sqlite3"
    assert main(["knowledge", "import", str(bad), "--db", str(other)]) == 2
    assert "not a kille-voice export" in capsys.readouterr().err
    assert not other.exists()


def test_corrupt_database_gives_one_line_in_a_real_process(tmp_path):
    path = tmp_path / "k.sqlite3"
    path.write_bytes(b"\x00garbage" * 100)
    proc = subprocess.run([sys.executable, "-m", "kille_voice", "knowledge", "list",
                           "--db", str(path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith("is not a kille-voice database (it is not an SQLite file).")
    assert "Traceback" not in proc.stderr


def test_kille_db_environment_variable(tmp_path, db, monkeypatch, capsys):
    monkeypatch.setenv("KILLE_DB", str(db))
    assert main(["knowledge", "list", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["db"] == str(db)


def test_export_keeps_an_existing_file_without_force(capsys, db, tmp_path):
    export = tmp_path / "k.kvk"
    export.write_bytes(b"somebody's file")
    assert main(["knowledge", "export", str(export), "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert "already exists; give --force to replace it" in err and err.count("\n") == 1
    assert export.read_bytes() == b"somebody's file"
    assert main(["knowledge", "export", str(export), "--db", str(db), "--force"]) == 0
    assert export.read_bytes()[:2] == b"\x1f\x8b"
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_export_does_not_create_missing_folders(capsys, db, tmp_path):
    export = tmp_path / "no" / "such" / "k.kvk"
    assert main(["knowledge", "export", str(export), "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert "There is no folder" in err and err.count("\n") == 1
    assert not (tmp_path / "no").exists()


def test_importing_an_empty_bundle_writes_no_history_row(capsys, db, tmp_path):
    empty = tmp_path / "empty.kvk"
    empty.write_text(json.dumps({"format": "kille-voice-knowledge", "version": 1,
                                 "objects": []}))
    with KnowledgeStore(db) as store:
        before = store.counts()
    assert main(["knowledge", "import", str(empty), "--db", str(db)]) == 0
    with KnowledgeStore(db) as store:
        assert store.counts() == before
    fresh = tmp_path / "fresh.sqlite3"
    assert main(["knowledge", "import", str(empty), "--db", str(fresh)]) == 0
    assert not fresh.exists()


@pytest.mark.parametrize("argv", [["forget", "bo\x07ok"], ["rename", "cup", "c\u202eup"],
                                  ["merge", "cup", "bo\u200bok"], ["rename", "cup", "\x1b[31m"]])
def test_names_with_controls_or_invisible_characters_are_refused(capsys, db, argv):
    with KnowledgeStore(db) as store:
        before = store.counts()
    assert main(["knowledge", *argv, "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "\x1b" not in err and "\u202e" not in err
    with KnowledgeStore(db) as store:
        assert store.counts() == before


def test_list_escapes_names_an_older_version_stored_raw(capsys, db):
    import sqlite3
    with sqlite3.connect(db) as raw:      # written behind the store's back, as an old version could
        raw.execute("UPDATE objects SET name = ? WHERE name = 'boss'", ("bo\x1b[31mss\u202e",))
    assert main(["knowledge", "list", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\u202e" not in out
    assert "bo\\x1b[31mss\\u202e: 1 sample" in out
