"""Fuzz every command-line entry point that takes a file or a name (issue 16, item 3).

Hypothesis draws the shapes that ended in tracebacks: huge integers, deep nesting, lone
surrogates (what a non-UTF-8 argument becomes), control, bidi and zero-width characters,
megabyte lines and paths, wrong JSON types and random bytes. Each example runs the real
``cli.main`` in a scratch folder, and must end with status 0 or 2, never an exception or a
traceback; a refusal (2) must leave no new file behind, nor change the database.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import tempfile
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kille_voice.cli import main
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.messages import Features

FUZZ = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])

HOSTILE_CHARS = ["\x00", "\x07", "\x1b", "\x1c", "\x7f", "\x85", "\x9b", "\u200b", "\u200d",
                 "\u202e", "\u2066", "\ufeff", "\ud800", "\udcff", "\udce9", "\n", "\t"]

names = st.one_of(
    st.text(alphabet=st.one_of(st.sampled_from(HOSTILE_CHARS), st.characters()), max_size=30),
    st.builds(lambda w, c, x: w + c + x, st.sampled_from(["book", "cup", "bo", ""]),
              st.sampled_from(HOSTILE_CHARS), st.sampled_from(["ok", "", " can"])),
    st.just("x" * 5000), st.just("caf\udce9"), st.just("\udcff"), st.just("\x1b[31mred"))


def _deep(n: int, opener: str = "[") -> str:
    closer = {"[": "]", "{": "}"}[opener]
    return opener * n + (closer * n if opener == "[" else "")


json_texts = st.one_of(
    st.builds(_deep, st.sampled_from([50, 5000, 200_000]), st.sampled_from(["[", "{"])),
    st.builds(lambda k, d: json.dumps({k: 0}).replace("0", "9" * d),
              st.sampled_from(["fx", "fy", "cx", "timestamp", "created", "exported"]),
              st.sampled_from([20, 400, 5000])),
    st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=10),
                 lambda inner: st.lists(inner, max_size=4)
                 | st.dictionaries(st.text(max_size=8), inner, max_size=4),
                 max_leaves=20).map(lambda v: json.dumps(v)),
    st.text(max_size=200))


def _png(width: int, height: int) -> bytes:
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + \
            struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2,
                                                               0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b""))


image_bytes = st.one_of(st.binary(max_size=300),
                        st.builds(_png, st.sampled_from([0, 1, 640, 20000, 2**31 - 1]),
                                  st.sampled_from([0, 1, 480, 20000, 2**31 - 1])))


def _features(seed: int, n: int = 12) -> Features:
    rng = np.random.default_rng(seed)
    return Features(rng.uniform(0, 640, (n, 2)).astype(np.float32),
                    rng.normal(0, 100, (n, 3)).astype(np.float32),
                    rng.uniform(0, 255, (n, 128)).astype(np.float32))


@pytest.fixture(scope="module")
def known_db(tmp_path_factory):
    path = tmp_path_factory.mktemp("known") / "known.sqlite3"
    with KnowledgeStore(path) as store:
        for i, name in enumerate(["book", "cup", "paint can"]):
            store.learn(name, _features(i))
        store.add_relation_sample("left of", "cup", "book", (-200.0, 0.0, 0.0))
    return path


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _run(capsys, folder: Path, argv: list[str]) -> int:
    """Run main in ``folder``; a refusal must change nothing there. Returns the status."""
    capsys.readouterr()
    before = _listing(folder)
    old_cwd = os.getcwd()
    os.chdir(folder)
    try:
        code = main(argv)
    finally:
        os.chdir(old_cwd)
    _, err = capsys.readouterr()
    if os.environ.get("KILLE_FUZZ_TALLY"):      # for the README's count of hostile inputs
        with open(os.environ["KILLE_FUZZ_TALLY"], "a", encoding="utf-8") as tally:
            command = argv[0] if argv[0] != "knowledge" else f"knowledge {argv[1]}"
            tally.write(f"{command}\t{code}\n")
    assert code in (0, 2), (argv[:3], code, err[-300:])
    assert "Traceback" not in err
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("kille-voice: "), err[-300:]
        after = _listing(folder)
        assert set(after) == set(before), sorted(set(after) ^ set(before))
        for name in before:
            if not name.endswith(("-wal", "-shm")):
                assert after[name] == before[name], name
    return code


def _scratch(known_db: Path | None = None) -> tempfile.TemporaryDirectory:
    scratch = tempfile.TemporaryDirectory(prefix="kille-fuzz-")
    if known_db is not None:
        shutil.copy(known_db, Path(scratch.name) / "k.sqlite3")
    return scratch


@pytest.fixture(scope="module")
def book_frame(tmp_path_factory):
    from kille_voice.frames import write_frame
    from kille_voice.sources.synthetic import SceneObject, render_scene
    folder = tmp_path_factory.mktemp("frame")
    write_frame(render_scene([SceneObject("book", (0.0, 0.0, 850.0), 0.0)], seed=0),
                folder / "f")
    return folder


@FUZZ
@given(name=names)
def test_learn_takes_any_name(capsys, book_frame, name):
    from kille_voice.language.names import NameProblem, clean_name
    with _scratch() as tmp:
        folder = Path(tmp)
        for part in ("f.rgb.png", "f.depth.png"):
            shutil.copy(book_frame / part, folder / part)
        code = _run(capsys, folder, ["learn", name, "f", "--db", "k.sqlite3"])
        try:
            expected = clean_name(name)
        except NameProblem:
            expected = None
        if expected is None:
            assert code == 2 and not (folder / "k.sqlite3").exists()
        else:
            assert code == 0
            with KnowledgeStore(folder / "k.sqlite3") as store:
                assert [o.name for o in store.objects()] == [expected]
                assert expected.isprintable()


@FUZZ
@given(rgb=image_bytes, depth=image_bytes, meta=st.one_of(st.none(), json_texts),
       command=st.sampled_from(["learn", "recognize"]))
def test_learn_and_recognize_take_any_frame_files(capsys, known_db, rgb, depth, meta, command):
    with _scratch(known_db) as tmp:
        folder = Path(tmp)
        (folder / "f.rgb.png").write_bytes(rgb)
        (folder / "f.depth.png").write_bytes(depth)
        if meta is not None:
            (folder / "f.json").write_text(meta, encoding="utf-8", errors="surrogatepass")
        argv = ["learn", "book", "f"] if command == "learn" else ["recognize", "f"]
        assert _run(capsys, folder, argv + ["--db", "k.sqlite3"]) == 2   # none is a frame


@FUZZ
@given(action=st.sampled_from(["forget", "rename", "merge"]), first=names,
       second=st.one_of(names, st.sampled_from(["book", "cup", "paint can"])))
def test_knowledge_edits_take_any_names(capsys, known_db, action, first, second):
    with _scratch(known_db) as tmp:
        folder = Path(tmp)
        argv = ["knowledge", action, first] + ([] if action == "forget" else [second])
        _run(capsys, folder, argv + ["--db", "k.sqlite3"])
        with KnowledgeStore(folder / "k.sqlite3") as store:
            assert store.integrity_check() == "ok"
            for stored in store.objects():
                assert stored.name.isprintable()      # nothing hostile was ever stored


def _bundle_text(draw_value, where: str) -> str:
    document = {"format": "kille-voice-knowledge", "version": 1, "exported": 1.0,
                "objects": [{"name": "book", "samples": []}], "relation_samples": []}
    if where == "exported":
        document["exported"] = draw_value
    elif where == "name":
        document["objects"][0]["name"] = draw_value
    elif where == "samples":
        document["objects"][0]["samples"] = [draw_value]
    elif where == "vector":
        document["objects"].append({"name": "cup", "samples": []})
        document["relation_samples"] = [{"relation": "left of", "target": "book",
                                         "landmark": "cup", "vector": [draw_value, 0, 0]}]
    return json.dumps(document)


bundle_values = st.one_of(
    st.integers(min_value=-10**400, max_value=10**400), st.floats(), st.text(max_size=20),
    names, st.none(), st.lists(st.integers(), max_size=3),
    st.fixed_dictionaries({"keypoints": st.integers(-5, 10**6), "width": st.sampled_from(
        [0, 64, 128, 10**6]), "points": st.text(max_size=20), "points_mm": st.just(""),
        "descriptors": st.text(max_size=20)}))


@FUZZ
@given(content=st.one_of(
    st.builds(_bundle_text, bundle_values,
              st.sampled_from(["exported", "name", "samples", "vector"])),
    json_texts, st.binary(max_size=200).map(lambda b: b.decode("latin-1"))),
       gzipped=st.booleans(), fresh=st.booleans())
def test_knowledge_import_takes_any_file(capsys, known_db, content, gzipped, fresh):
    import gzip
    with _scratch(None if fresh else known_db) as tmp:
        folder = Path(tmp)
        data = content.encode("utf-8", "surrogatepass")
        (folder / "b.kvk").write_bytes(gzip.compress(data) if gzipped else data)
        code = _run(capsys, folder, ["knowledge", "import", "b.kvk", "--db", "k.sqlite3"])
        if code == 0 and (folder / "k.sqlite3").exists():
            with KnowledgeStore(folder / "k.sqlite3") as store:
                assert all(o.name.isprintable() for o in store.objects())


@FUZZ
@given(target=st.one_of(names, st.sampled_from(["no/such/folder/x.kvk", "k.sqlite3", ".",
                                                "a" * 5000, "exists.kvk"])))
def test_knowledge_export_takes_any_path(capsys, known_db, target):
    with _scratch(known_db) as tmp:
        folder = Path(tmp)
        (folder / "exists.kvk").write_bytes(b"keep me")
        _run(capsys, folder, ["knowledge", "export", target, "--db", "k.sqlite3"])
        assert (folder / "exists.kvk").read_bytes() == b"keep me"


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(line=st.one_of(
    st.builds(lambda c, a: f"{c} {a}", st.sampled_from(["say", "show", "hear"]),
              st.one_of(names, st.just("a" * (1 << 20)), st.just("x/" * 3000))),
    st.builds(lambda n: "say this is a " + n, names)))
def test_chat_scripts_take_any_line(capsys, line):
    with _scratch() as tmp:
        folder = Path(tmp)
        (folder / "s.txt").write_text(line + "\n", encoding="utf-8", errors="surrogatepass")
        code = _run(capsys, folder, ["chat", "--script", "s.txt", "--db", "k.sqlite3"])
        if code == 0 and (folder / "k.sqlite3").exists():
            with KnowledgeStore(folder / "k.sqlite3") as store:
                assert all(o.name.isprintable() for o in store.objects())
