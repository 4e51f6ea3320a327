"""Hostile imports: whatever a stranger hands in is rejected whole with StoreError, or imported.

Hypothesis makes random bytes, random JSON, and valid exports with one field replaced by
something of the wrong type or size; the store must never change on a rejection and never
raise anything but the project's own error.
"""

from __future__ import annotations

import gzip
import json
import random

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from kille_voice.errors import StoreError
from kille_voice.knowledge.bundle import ImportLimits, export_bundle, import_bundle
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import Features

FUZZ = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])
SMALL = ImportLimits(max_file_bytes=2_000_000, max_json_bytes=4_000_000, max_samples=50,
                     max_keypoints=500, max_objects=20, max_relation_samples=50)


@pytest.fixture(scope="module")
def valid_document(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export")
    rng = np.random.default_rng(0)
    with KnowledgeStore(folder / "a.sqlite3") as store:
        for name in ("book", "cup"):
            n = 6
            store.learn(name, Features(rng.random((n, 2), np.float32),
                                       rng.random((n, 3), np.float32),
                                       rng.random((n, 128), np.float32)), view={"z": 800})
        store.add_relation_sample("left of", "book", "cup", (-200, 0, 0))
        export_bundle(store, folder / "k.kvk")
    return json.loads(gzip.decompress((folder / "k.kvk").read_bytes()))


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    folder = tmp_path_factory.mktemp("target")
    with KnowledgeStore(folder / "b.sqlite3") as store:
        store.learn("shoe", Features.empty())
        yield store, folder


def _state(store):
    return (store.revision, [(o.name, o.samples) for o in store.objects()],
            store.relations(), len(store.history(limit=10**6)))


def _import(target, data: bytes):
    """Import ``data``; on rejection check the store is unchanged. Returns True if imported."""
    store, folder = target
    path = folder / "in.kvk"
    path.write_bytes(data)
    before = _state(store)
    try:
        import_bundle(store, path, SMALL)
    except StoreError as exc:
        text = str(exc)
        assert text and "\n" not in text
        assert _state(store) == before
        return False
    return True


@FUZZ
@given(st.binary(max_size=2000))
def test_random_bytes(target, data):
    assert not _import(target, data)


@FUZZ
@given(st.binary(max_size=500))
def test_random_gzip_payloads(target, data):
    assert not _import(target, gzip.compress(data))


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=10),
                                                                      children, max_size=5),
    max_leaves=30)


@FUZZ
@given(json_values)
def test_random_json_documents(target, value):
    assert not _import(target, json.dumps(value).encode())


def _paths(value, prefix=()):
    """Every place in a JSON document, as a key path."""
    yield prefix
    if isinstance(value, dict):
        for key, child in value.items():
            yield from _paths(child, prefix + (key,))
    elif isinstance(value, list):
        for index, child in enumerate(value):
            yield from _paths(child, prefix + (index,))


def _replace(document, path, new):
    doc = json.loads(json.dumps(document))
    if not path:
        return new
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = new
    return doc


@FUZZ
@given(st.data())
def test_valid_export_with_one_field_type_confused(target, valid_document, data):
    paths = [p for p in _paths(valid_document) if p]
    path = data.draw(st.sampled_from(paths))
    new = data.draw(json_values)
    doc = _replace(valid_document, path, new)
    imported = _import(target, gzip.compress(json.dumps(doc).encode()))
    if imported:
        # Only harmless substitutions get through: a view's contents, a time, an export time,
        # a relation name, or a vector / name of the right kind.
        store, _ = target
        assert store.integrity_check() == "ok"
        allowed = {"view", "created", "exported", "relation", "name", "vector",
                   "target", "landmark"}
        # An empty list where a list belongs is no confusion: an object kept only for its
        # relation samples has no samples, and an export may carry no relation samples.
        emptied_list = new == [] and path[-1] in {"samples", "relation_samples"}
        assert emptied_list or set(str(k) for k in path) & allowed, path


@FUZZ
@given(st.integers(min_value=1, max_value=5000))
def test_truncated_exports(target, valid_document, cut):
    data = gzip.compress(json.dumps(valid_document).encode())
    assert not _import(target, data[: max(0, len(data) - cut)])


def test_oversized_arrays_are_refused_before_decoding(target, valid_document):
    doc = json.loads(json.dumps(valid_document))
    sample = doc["objects"][0]["samples"][0]
    sample["keypoints"] = 100_000          # above SMALL.max_keypoints
    assert not _import(target, json.dumps(doc).encode())
    too_many = json.loads(json.dumps(valid_document))
    too_many["objects"][0]["samples"] *= 60  # above SMALL.max_samples
    assert not _import(target, json.dumps(too_many).encode())


def test_the_valid_document_itself_imports(target, valid_document):
    store, _ = target
    assert _import(target, json.dumps(valid_document).encode())
    assert {"book", "cup"} <= {o.name for o in store.objects()}


def test_random_single_byte_flips_in_a_gzip_export(target, valid_document):
    data = bytearray(gzip.compress(json.dumps(valid_document).encode()))
    rng = random.Random(3)
    for _ in range(30):
        flipped = bytearray(data)
        flipped[rng.randrange(10, len(flipped))] ^= 1 << rng.randrange(8)
        _import(target, bytes(flipped))   # rejected (gzip CRC) or, at most, imported whole
    store, _ = target
    assert store.integrity_check() == "ok"
