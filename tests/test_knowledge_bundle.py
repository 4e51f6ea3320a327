"""Export/import: a faithful round trip, and a stranger's bad file changes nothing."""

from __future__ import annotations

import base64
import gzip
import json

import numpy as np
import pytest

from kille_voice.errors import StoreError
from kille_voice.knowledge.bundle import (FORMAT_VERSION, ImportLimits, export_bundle,
                                          import_bundle, read_bundle)
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import Features


def make_features(n: int = 8, seed: int = 0) -> Features:
    rng = np.random.default_rng(seed)
    points_mm = rng.normal(0, 100, (n, 3)).astype(np.float32)
    points_mm[0] = np.nan
    return Features(rng.uniform(0, 640, (n, 2)).astype(np.float32), points_mm,
                    rng.uniform(0, 255, (n, 128)).astype(np.float32))


def teach(store: KnowledgeStore) -> None:
    store.learn("book", make_features(8, 1), view={"bbox": [1, 2, 3, 4]})
    store.learn("book", make_features(5, 2))
    store.learn("paint can", make_features(9, 3))
    store.add_relation_sample("left of", "book", "paint can", (-250.0, 3.0, 10.0))


def contents(store: KnowledgeStore):
    samples = sorted((s.name, s.features.descriptors.tobytes(), s.features.points.tobytes(),
                      np.nan_to_num(s.features.points_mm, nan=-1).tobytes(),
                      json.dumps(s.view, sort_keys=True)) for s in store.samples())
    relations = sorted((r.relation, r.target, r.landmark, r.vector)
                       for r in store.relation_samples())
    return [(o.name, o.samples) for o in store.objects()], samples, relations


@pytest.fixture
def exported(tmp_path):
    with KnowledgeStore(tmp_path / "a.sqlite3") as store:
        teach(store)
        export_bundle(store, tmp_path / "k.kvk")
        yield tmp_path / "k.kvk", contents(store)


def test_round_trip_is_exact_and_idempotent(tmp_path, exported):
    path, original = exported
    with KnowledgeStore(tmp_path / "b.sqlite3") as store:
        result = import_bundle(store, path)
        assert result["samples"] == 3 and result["relation_samples"] == 1
        assert contents(store) == original
        again = import_bundle(store, path)
        assert again["samples"] == 0 and again["skipped_samples"] == 3
        assert contents(store) == original


def test_import_adds_to_what_is_known(tmp_path, exported):
    path, _ = exported
    with KnowledgeStore(tmp_path / "b.sqlite3") as store:
        store.learn("book", make_features(4, 99))
        import_bundle(store, path)
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 3), ("paint can", 1)]


def test_export_is_gzip_json_without_pickle(exported):
    path, _ = exported
    doc = json.loads(gzip.decompress(path.read_bytes()))
    assert doc["format"] == "kille-voice-knowledge" and doc["version"] == FORMAT_VERSION
    sample = doc["objects"][0]["samples"][0]
    raw = base64.b64decode(sample["descriptors"])
    assert len(raw) == sample["keypoints"] * sample["width"] * 4


def test_plain_json_is_accepted(tmp_path, exported):
    path, original = exported
    plain = tmp_path / "plain.json"
    plain.write_bytes(gzip.decompress(path.read_bytes()))
    with KnowledgeStore(tmp_path / "b.sqlite3") as store:
        import_bundle(store, plain)
        assert contents(store) == original


def _document(path):
    return json.loads(gzip.decompress(path.read_bytes()))


def _mutations():
    """(label, function editing the document in place, expected words of the message)."""
    def sample(doc):
        return doc["objects"][0]["samples"][0]

    return [
        ("newer version", lambda d: d.update(version=FORMAT_VERSION + 1), "newer kille-voice"),
        ("wrong format", lambda d: d.update(format="recipes"), "format"),
        ("version is text", lambda d: d.update(version="1"), "whole number"),
        ("objects not a list", lambda d: d.update(objects={"a": 1}), "must be a list"),
        ("bool as count", lambda d: sample(d).update(keypoints=True), "whole number"),
        ("negative count", lambda d: sample(d).update(keypoints=-1), "between"),
        ("count mismatch", lambda d: sample(d).update(keypoints=sample(d)["keypoints"] + 1),
         "float32"),
        ("bad base64", lambda d: sample(d).update(
            descriptors="!" * len(sample(d)["descriptors"])), "base64"),
        ("array as list", lambda d: sample(d).update(points=[[1, 2]]), "base64 text"),
        ("extra key", lambda d: sample(d).update(code="__import__('os')"), "unexpected"),
        ("missing key", lambda d: sample(d).pop("descriptors"), "lacks"),
        ("name not text", lambda d: d["objects"][0].update(name=["book"]), "text"),
        ("empty name", lambda d: d["objects"][0].update(name="   "), "empty"),
        ("long name", lambda d: d["objects"][0].update(name="x" * 5000), "longer"),
        ("duplicate object", lambda d: d["objects"].append(dict(d["objects"][0])), "twice"),
        ("view not object", lambda d: sample(d).update(view="{}"), "view"),
        ("huge view", lambda d: sample(d).update(view={"x": "y" * 100_000}), "view"),
        ("unknown landmark", lambda d: d["relation_samples"][0].update(landmark="ghost"),
         "not among"),
        ("short vector", lambda d: d["relation_samples"][0].update(vector=[1, 2]), "three"),
        ("vector of text", lambda d: d["relation_samples"][0].update(vector=["1", 2, 3]),
         "number"),
        ("absurd vector", lambda d: d["relation_samples"][0].update(vector=[1e300, 0, 0]),
         "impossible"),
        ("infinite descriptor", lambda d: sample(d).update(descriptors=base64.b64encode(
            np.full((sample(d)["keypoints"], 128), np.inf, "<f4").tobytes()).decode()),
         "impossible"),
        ("missing objects", lambda d: d.pop("objects"), "lacks objects"),
        # Issue 16: a 64-wide bundle passed and then broke recognition for good.
        ("64-wide descriptors", lambda d: _narrow(sample(d), 64), "64 wide.*128 wide"),
        ("descriptor out of SIFT range", lambda d: sample(d).update(descriptors=base64.b64encode(
            np.full((sample(d)["keypoints"], 128), -3.0, "<f4").tobytes()).decode()),
         "outside SIFT's range"),
        ("no keypoints", lambda d: sample(d).update(keypoints=0, points="", points_mm="",
                                                    descriptors=""), "between 1 and"),
        ("huge integer created", lambda d: sample(d).update(created=int("9" * 400)),
         "time holds an impossible number"),
        ("huge integer vector", lambda d: d["relation_samples"][0].update(
            vector=[int("9" * 400), 0, 0]), "vector holds an impossible number"),
        ("vector beyond the camera's reach", lambda d: d["relation_samples"][0].update(
            vector=[25_000.0, 0, 0]), "between -20000 and 20000"),
        ("exported is text", lambda d: d.update(exported="x" * 10_000), "export time must be"),
        ("huge integer exported", lambda d: d.update(exported=int("9" * 400)), "export time"),
        ("bell in a name", lambda d: d["objects"][0].update(name="bo\x07ok"),
         "control characters"),
        ("bidi override in a name", lambda d: d["objects"][0].update(name="b\u202eook"),
         "direction-changing"),
        ("zero-width in a relation", lambda d: d["relation_samples"][0].update(
            relation="left\u200bof"), "invisible"),
        ("format is a list", lambda d: d.update(format=["x"] * 100), "format is 'a list'"),
    ]


def _narrow(sample: dict, width: int) -> None:
    n = sample["keypoints"]
    sample.update(width=width, descriptors=base64.b64encode(
        np.full((n, width), 10.0, "<f4").tobytes()).decode())


@pytest.mark.parametrize("label, mutate, message", _mutations(), ids=[m[0] for m in _mutations()])
def test_bad_documents_are_rejected_whole(tmp_path, exported, label, mutate, message):
    path, _ = exported
    doc = _document(path)
    mutate(doc)
    bad = tmp_path / "bad.kvk"
    bad.write_bytes(gzip.compress(json.dumps(doc).encode()))
    with KnowledgeStore(tmp_path / "b.sqlite3") as store:
        store.learn("cup", make_features(3, 5))
        before, revision = contents(store), store.revision
        with pytest.raises(StoreError, match=message) as info:
            import_bundle(store, bad)
        assert "\n" not in str(info.value)
        assert contents(store) == before and store.revision == revision


def _assert_rejected(tmp_path, data: bytes, message: str, limits=ImportLimits()):
    bad = tmp_path / "bad.kvk"
    bad.write_bytes(data)
    with KnowledgeStore(tmp_path / "b.sqlite3") as store:
        with pytest.raises(StoreError, match=message):
            import_bundle(store, bad, limits)
        assert store.objects() == [] and store.history() == []


def test_truncated_gzip_is_rejected(tmp_path, exported):
    path, _ = exported
    data = path.read_bytes()
    _assert_rejected(tmp_path, data[: len(data) // 2], "truncated|cannot be read")


def test_truncated_json_is_rejected(tmp_path, exported):
    path, _ = exported
    text = gzip.decompress(path.read_bytes())
    _assert_rejected(tmp_path, text[: len(text) - 40], "not valid JSON")


def test_pickle_file_is_rejected_without_being_unpickled(tmp_path):
    # A pickle that would create a marker file if anything unpickled it.
    marker = tmp_path / "pwned"
    payload = (b"cos\nsystem\n(S'touch " + str(marker).encode() + b"'\ntR.")
    _assert_rejected(tmp_path, payload, "not valid JSON")
    assert not marker.exists()


def test_nan_tokens_and_duplicate_keys_are_rejected(tmp_path):
    _assert_rejected(tmp_path, b'{"format": NaN}', "NaN")
    _assert_rejected(tmp_path, b'{"format": 1, "format": 2}', "twice")
    _assert_rejected(tmp_path, b'[1, 2]', "must be a JSON object")


def test_deep_nesting_is_rejected(tmp_path):
    _assert_rejected(tmp_path, b"[" * 200_000 + b"]" * 200_000, "not valid JSON")


def test_zip_bomb_is_refused_while_decompressing(tmp_path):
    bomb = gzip.compress(b" " * (8 * 1024 * 1024))
    _assert_rejected(tmp_path, bomb, "too large",
                     ImportLimits(max_json_bytes=1024 * 1024))


def test_a_compression_bomb_is_refused_by_its_inflation_ratio(tmp_path):
    """Past 50x its size (and the 16 MiB floor) a gzip file is refused while inflating."""
    bomb = gzip.compress(b" " * (40 * 1024 * 1024), 9)          # ~40 KB -> 40 MiB
    _assert_rejected(tmp_path, bomb, "more than 50 times its size")
    # Under the floor the ratio is not held against a file: only the document is checked.
    small = gzip.compress(b" " * (8 * 1024 * 1024) + b"[]", 9)
    _assert_rejected(tmp_path, small, "must be a JSON object")


def test_sample_count_limit(tmp_path, exported):
    path, _ = exported
    bad = tmp_path / "many.kvk"
    bad.write_bytes(path.read_bytes())
    with KnowledgeStore(tmp_path / "b.sqlite3") as store:
        with pytest.raises(StoreError, match="more than 2"):
            import_bundle(store, bad, ImportLimits(max_samples=2))
        assert store.objects() == []


def test_oversized_file_is_refused_before_reading(tmp_path, exported):
    path, _ = exported
    _assert_rejected(tmp_path, path.read_bytes(), "too large", ImportLimits(max_file_bytes=100))


def test_missing_file_and_folder(tmp_path):
    with KnowledgeStore(tmp_path / "b.sqlite3") as store:
        with pytest.raises(StoreError, match="no export file"):
            import_bundle(store, tmp_path / "nothing.kvk")
        with pytest.raises(StoreError, match="folder"):
            import_bundle(store, tmp_path)


def test_limits_are_validated():
    with pytest.raises(ValueError):
        ImportLimits(max_samples=0)


def test_export_replaces_the_file_atomically(tmp_path, exported):
    path, original = exported
    with KnowledgeStore(tmp_path / "a.sqlite3") as store:
        store.learn("cup", make_features(3, 4))
        with pytest.raises(StoreError, match="already exists; give --force"):
            export_bundle(store, path)
        assert set(read_bundle(path).names) == {n for n, _ in original[0]}  # file kept
        export_bundle(store, path, overwrite=True)
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []
    with KnowledgeStore(tmp_path / "c.sqlite3") as store:
        import_bundle(store, path)
        assert "cup" in store


def test_a_zero_bomb_is_refused_at_its_first_megabyte(tmp_path):
    bomb = gzip.compress(bytes(64 * 1024 * 1024), 9)
    _assert_rejected(tmp_path, bomb, "NUL bytes, so it is not JSON")
    _assert_rejected(tmp_path, b'{"format": "\x00"}', "NUL bytes")
