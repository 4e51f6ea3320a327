"""``scene render``, ``learn`` and ``recognize`` end to end, through real files and SQLite."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from kille_voice.cli import main
from kille_voice.dialogue.replies import REPLIES, error_reply
from kille_voice.errors import ErrorCode
from kille_voice.frames import read_frame, read_frames, write_frame
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.perception.commands import _nothing_seen
from kille_voice.perception.pipeline import Perceiver

TAUGHT = {"book": "0,0,850", "bottle": "0,0,820", "shoe": "0,20,860", "paint can": "0,0,850",
          "car": "0,0,840"}


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """Rendered frames through the CLI: one per taught object, new views, a presentation."""
    root = tmp_path_factory.mktemp("frames")
    for i, (name, where) in enumerate(TAUGHT.items()):
        assert main(["scene", "render", "--out", str(root / "teach" / name.replace(" ", "_")),
                     "--object", f"{name}@{where}", "--seed", str(i)]) == 0
        assert main(["scene", "render", "--out", str(root / "again" / name.replace(" ", "_")),
                     "--object", f"{name}@40,10,800,10", "--seed", str(50 + i)]) == 0
    assert main(["scene", "render", "--out", str(root / "teapot"), "--object", "teapot@0,0,850"]) == 0
    assert main(["scene", "render", "--out", str(root / "turn"), "--object", "gnome@0,0,850",
                 "--turn=-60:60:9"]) == 0
    assert main(["scene", "render", "--out", str(root / "far"), "--object", "book@0,0,1400"]) == 0
    assert main(["scene", "render", "--out", str(root / "pair"), "--object", "car@-150,0,850",
                 "--object", "cup@150,0,800,20"]) == 0
    return root


def test_scene_render_writes_the_frame_format(frames, capsys):
    frame = read_frame(frames / "teach" / "book")
    assert frame.rgb.shape == (480, 640, 3) and frame.depth.dtype == np.uint16
    meta = json.loads((frames / "teach" / "book.json").read_text())
    assert meta["scene"][0]["name"] == "book" and meta["scene"][0]["position_mm"] == [0, 0, 850]
    turn = read_frames(frames / "turn")
    assert len(turn) == 9
    yaws = [json.loads(p.read_text())["scene"][0]["yaw_deg"] for p in sorted((frames / "turn").glob("*.json"))]
    assert yaws[0] == -60 and yaws[4] == 0 and yaws[-1] == 60


def test_learn_then_recognize_round_trip(frames, tmp_path, capsys):
    db = tmp_path / "k.sqlite3"
    for name in TAUGHT:
        code, out, _ = run(capsys, "learn", name, frames / "teach" / name.replace(" ", "_"), "--db", db)
        assert code == 0 and out.startswith(f"Learned {name}: 1 new sample")
    code, out, _ = run(capsys, "learn", "gnome", frames / "turn", "--db", db, "--json")
    presentation = json.loads(out)
    assert code == 0 and 2 <= presentation["learned"] <= 5      # views chosen, not all 9
    with KnowledgeStore(db) as store:
        assert {o.name: o.samples for o in store.objects()} == {
            **{n: 1 for n in TAUGHT}, "gnome": presentation["learned"]}
    again = sorted((frames / "again").glob("*.rgb.png"))
    code, out, _ = run(capsys, "recognize", *[str(p)[: -len(".rgb.png")] for p in again],
                       frames / "teapot", "--db", db, "--json")
    assert code == 0
    results = json.loads(out)["results"]
    seen = {r["frame"].rsplit("/", 1)[-1]: r["recognition"] for r in results}
    for name in TAUGHT:
        rec = seen[name.replace(" ", "_")]
        assert rec["verdict"] == "known" and rec["ranked"][0]["name"] == name
    assert seen["teapot"]["verdict"] == "unknown"
    # plain text, the thesis matcher, and a directory recognised as several frames
    code, out, _ = run(capsys, "recognize", frames / "again" / "car", "--db", db)
    assert code == 0 and ": car (score" in out
    code, out, _ = run(capsys, "recognize", frames / "again" / "car", "--db", db, "--matcher", "thesis")
    assert code == 0 and ": car (score" in out
    code, out, _ = run(capsys, "recognize", frames / "turn", "--db", db)
    assert code == 0 and "(9 frames)" in out and ": gnome (score" in out


def test_knowledge_persists_across_processes(frames, tmp_path):
    db = tmp_path / "k.sqlite3"
    cmd = [sys.executable, "-m", "kille_voice"]
    learned = subprocess.run(cmd + ["learn", "car", str(frames / "teach" / "car"), "--db", str(db)],
                             capture_output=True, text=True, timeout=120)
    assert learned.returncode == 0, learned.stderr
    seen = subprocess.run(cmd + ["recognize", str(frames / "pair"), "--db", str(db), "--json"],
                          capture_output=True, text=True, timeout=120)
    assert seen.returncode == 0, seen.stderr
    results = json.loads(seen.stdout)["results"]
    assert len(results) == 2                                   # car and cup, left to right
    assert results[0]["recognition"]["ranked"][0]["name"] == "car"
    assert results[0]["recognition"]["verdict"] == "known"
    assert results[1]["recognition"]["verdict"] == "unknown"


def _blank_object_frame(frames, tmp_path):
    frame = read_frame(frames / "teach" / "book")
    rgb = frame.rgb.copy()
    rgb[:] = 128                                                # no texture at all
    write_frame(type(frame)(rgb, frame.depth, frame.intrinsics), tmp_path / "plain")
    return tmp_path / "plain"


def test_bad_input_one_sentence_and_nothing_changed(frames, tmp_path, capsys):
    db = tmp_path / "k.sqlite3"
    assert run(capsys, "learn", "book", frames / "teach" / "book", "--db", db)[0] == 0
    with KnowledgeStore(db) as store:
        before = (store.revision, len(store.samples()))
    broken = tmp_path / "broken"
    (tmp_path / "broken.rgb.png").write_bytes(b"junk")
    (tmp_path / "broken.depth.png").write_bytes(b"junk")
    cases = [
        (("learn", "cup", tmp_path / "missing"), "there is no frame at"),
        (("learn", "cup", frames / "teach" / "car", broken), "not a readable image"),
        (("learn", "cup", frames / "far"), "I don't see anything between 70 and 100 cm"),
        (("learn", "cup", _blank_object_frame(frames, tmp_path)), "I can't see enough detail"),
        (("learn", "  ", frames / "teach" / "car"), "cannot be empty"),
        (("recognize", frames / "far"), "I don't see anything"),
        (("learn", "cup", frames / "teach" / "car", "--near", "900", "--far", "800"), "--near/--far"),
    ]
    for argv, message in cases:
        code, out, err = run(capsys, *argv, "--db", db)
        assert code == 2 and message in err and err.count("\n") == 1, (argv, err)
        assert err.startswith("kille-voice: ") and "Traceback" not in err
    with KnowledgeStore(db) as store:
        assert (store.revision, len(store.samples())) == before
    code, _, err = run(capsys, "recognize", frames / "teach" / "car", "--db", tmp_path / "none.db")
    assert code == 2 and "no knowledge database" in err and not (tmp_path / "none.db").exists()


def test_scene_render_bad_specs(tmp_path, capsys):
    for spec in ("book", "book@1,2", "book@a,b,c", "@0,0,850", "book@0,0,-10", "book@0,0,nan"):
        code, _, err = run(capsys, "scene", "render", "--out", tmp_path / "x", "--object", spec)
        assert code == 2 and "--object" in err, spec
    code, _, err = run(capsys, "scene", "render", "--out", tmp_path / "x", "--object",
                       "book@0,0,850", "--turn", "1:2")
    assert code == 2 and "--turn expects FROM:TO:N" in err
    assert not list(tmp_path.iterdir())


def test_scene_catalog(capsys):
    code, out, _ = run(capsys, "scene", "catalog", "--json")
    names = {row["name"] for row in json.loads(out)}
    assert code == 0 and {"paint can", "shoebox", "gnome"} <= names


def test_the_learn_commands_refusals_carry_their_codes():
    # The command line's sentence names the frame; the code and the band travel with it,
    # so the dialogue (or any other caller) can answer in its own words.
    error = _nothing_seen("frames/far", Perceiver())
    assert error.code is ErrorCode.PERCEPTION_NOTHING_IN_BAND
    assert error.fields == {"near_cm": 70, "far_cm": 100}
    assert str(error) == "I don't see anything between 70 and 100 cm in frames/far."
    assert error_reply(error) == REPLIES["nothing_in_view"]


def test_recognize_gives_a_turned_objects_back_guess_as_a_guess(tmp_path, capsys):
    # The book taught from the front and shown from the back: no stored view matches it,
    # so the command says what the dialogue says, a guess said as one; a never-taught
    # teapot gets none, and the store is unchanged by recognising.
    for name, spec, seed in (("front", "book@0,0,850", 1), ("back", "book@0,0,850,180", 2),
                             ("teapot", "teapot@0,0,850", 3)):
        assert main(["scene", "render", "--out", str(tmp_path / name), "--object", spec,
                     "--seed", str(seed)]) == 0
    db = tmp_path / "k.db"
    assert run(capsys, "learn", "book", tmp_path / "front", "--db", db)[0] == 0
    code, out, _ = run(capsys, "recognize", tmp_path / "back", tmp_path / "teapot", "--db", db,
                       "--json")
    assert code == 0
    back, teapot = json.loads(out)["results"]
    assert back["recognition"]["verdict"] == "unknown"
    assert back["recognition"]["back_guess"] == "book"
    assert teapot["recognition"]["back_guess"] is None
    code, out, _ = run(capsys, "recognize", tmp_path / "back", "--db", db)
    assert code == 0 and REPLIES["back_guess"].format(name="book") in out
    with KnowledgeStore(db, create=False) as store:
        assert [s.name for s in store.samples()] == ["book"]
