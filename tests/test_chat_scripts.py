"""`kille-voice chat --script` on the thesis dialogues and the repair scenarios.

Each script in tests/scripts/ states what the agent must answer: a ``# expect: ACT | TEXT``
line per system turn (its dialogue act, and a piece of its text). The scripts run through
the real command (``cli.main``) on rendered scenes, with the real parser, matcher, store
and relation model; persistence runs two real processes on one database.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from kille_voice.cli import main
from test_dialogue_scenes import write_scenes

SCRIPTS = Path(__file__).parent / "scripts"


def expectations(script: Path) -> list[tuple[str, str]]:
    """(act, text piece) for every ``# expect:`` line of a script, in order."""
    out = []
    for line in script.read_text().splitlines():
        line = line.strip()
        if line.startswith("# expect:"):
            act, _, text = line[len("# expect:"):].partition("|")
            out.append((act.strip(), text.strip()))
    return out


@pytest.fixture(scope="module")
def stage(tmp_path_factory):
    """A working directory with scenes/ rendered, as the scripts expect."""
    root = tmp_path_factory.mktemp("chat")
    write_scenes(root)
    return root


def chat_json(stage: Path, capsys, monkeypatch, script: str, db: Path) -> list[dict]:
    monkeypatch.chdir(stage)
    assert main(["chat", "--db", str(db), "--script", str(SCRIPTS / script), "--json"]) == 0
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def check(turns: list[dict], script: str) -> None:
    system = [t for t in turns if t["speaker"] == "system"]
    expected = expectations(SCRIPTS / script)
    assert [t["act"] for t in system] == [act for act, _ in expected], \
        "\n".join(f"{t['act']}: {t['text']}" for t in system)
    for turn, (_, piece) in zip(system, expected):
        assert piece in turn["text"], (turn["text"], piece)


@pytest.mark.parametrize("script", ["table1.txt", "section33.txt", "repair_merge.txt",
                                    "repair_rename.txt", "bad_input.txt"])
def test_thesis_dialogues_and_repairs(stage, capsys, monkeypatch, tmp_path, script):
    turns = chat_json(stage, capsys, monkeypatch, script, tmp_path / "k.sqlite3")
    check(turns, script)
    users = [t for t in turns if t["speaker"] == "user"]
    assert users and all({"text", "intent", "slots"} <= set(t) for t in users)


def test_json_turns_carry_intent_slots_objects_and_relation(stage, capsys, monkeypatch, tmp_path):
    turns = chat_json(stage, capsys, monkeypatch, "table1.txt", tmp_path / "k.sqlite3")
    learn = next(t for t in turns if t["speaker"] == "user" and t["text"] == "this is a bottle")
    assert (learn["intent"], learn["slots"]) == ("learn", {"object": "bottle"})
    relation_user = next(t for t in turns if t.get("intent") == "relation")
    assert relation_user["slots"] == {"target": "bottle", "relation": "to the left of",
                                      "landmark": "book"}
    learned = next(t for t in turns if t.get("act") == "relation_learned")
    assert learned["relation"] == "to the left of"
    assert [o["name"] for o in learned["objects"]] == ["bottle", "book"]
    assert all(isinstance(o["score"], float) for o in learned["objects"])


def test_plain_output_is_u_and_s_lines(stage, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(stage)
    assert main(["chat", "--db", str(tmp_path / "k.sqlite3"),
                 "--script", str(SCRIPTS / "teach_book.txt")]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "S: Hello, I want to learn some objects!", "U: this is a book", "S: Ok, I learned book."]


def test_what_was_taught_persists_across_two_chat_processes(stage, tmp_path):
    """teach_book.txt in one process, Appendix A in the next, on the same --db."""
    db = tmp_path / "shared.sqlite3"
    outputs = []
    for script in ("teach_book.txt", "appendix_a.txt"):
        done = subprocess.run(
            [sys.executable, "-m", "kille_voice", "chat", "--db", str(db),
             "--script", str(SCRIPTS / script), "--json"],
            cwd=stage, capture_output=True, text=True, timeout=300,
            env={**os.environ, "KILLE_DB": str(tmp_path / "not-this.sqlite3")})
        assert done.returncode == 0, done.stderr
        outputs.append([json.loads(line) for line in done.stdout.splitlines()])
    check(outputs[0], "teach_book.txt")
    check(outputs[1], "appendix_a.txt")
    assert not (tmp_path / "not-this.sqlite3").exists()


@pytest.mark.parametrize("bad_line", ["show scenes/no-such-scene", "hear no-such-turn.wav"])
def test_a_script_with_a_missing_file_runs_no_line_at_all(stage, capsys, monkeypatch,
                                                          tmp_path, bad_line):
    # Issue 12 C: every show/hear file is checked before the first line runs, so lines
    # 1-2 are not stored when line 3 names a file that is not there.
    from kille_voice.knowledge.store import KnowledgeStore

    db = tmp_path / "k.sqlite3"
    with KnowledgeStore(db):
        pass
    script = tmp_path / "broken.txt"
    script.write_text(f"show scenes/book\nsay this is a book\n{bad_line}\nsay what is this\n")
    monkeypatch.chdir(stage)
    assert main(["chat", "--db", str(db), "--script", str(script)]) == 2
    out, err = capsys.readouterr()
    assert err.startswith(f"kille-voice: {script}:3: ")
    assert len(err.strip().splitlines()) == 1
    assert out == ""
    with KnowledgeStore(db) as store:
        assert store.objects() == [] and store.sample_ids() == []


def test_a_script_saved_with_a_byte_order_mark_runs(stage, capsys, monkeypatch, tmp_path):
    # Issue 16: Windows editors start UTF-8 files with U+FEFF.
    script = tmp_path / "bom.txt"
    script.write_bytes("\ufeffshow scenes/book\nsay this is a book\n".encode("utf-8"))
    db = tmp_path / "k.sqlite3"
    monkeypatch.chdir(stage)
    assert main(["chat", "--db", str(db), "--script", str(script)]) == 0
    assert "S: Ok, I learned book." in capsys.readouterr().out
    from kille_voice.knowledge.store import KnowledgeStore

    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 1)]


def test_interactive_chat_reads_typed_lines_from_stdin(stage, tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "kille_voice", "chat", "--db", str(tmp_path / "k.sqlite3")],
        input="show scenes/book\nthis is a book\nwhat do you know\nshow scenes/missing\n"
              "goodbye\nwhat is this\n",
        cwd=stage, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        "S: Hello, I want to learn some objects!",
        "U: this is a book", "S: Ok, I learned book.",
        "U: what do you know", "S: I know book (1 view).",
        "U: goodbye", "S: Goodbye! I will remember what you taught me."]
    # A bad line in an interactive session is reported and the session goes on.
    assert "kille-voice: <stdin>:4: " in done.stderr


def test_hearing_a_missing_wav_stops_the_script_at_its_line(stage, capsys, monkeypatch, tmp_path):
    script = tmp_path / "ears.txt"
    script.write_text("# spoken turns\nhear no-such-file.wav\n")
    monkeypatch.chdir(stage)
    assert main(["chat", "--db", str(tmp_path / "k.sqlite3"), "--script", str(script)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"kille-voice: {script}:2: ") and "no-such-file.wav" in err


def test_show_a_directory_of_frames_is_one_presentation(tmp_path, capsys, monkeypatch):
    from kille_voice.frames import write_frame
    from kille_voice.sources.synthetic import SceneObject, render_scene

    turning = tmp_path / "scenes" / "turning-book"
    turning.mkdir(parents=True)
    for i, yaw in enumerate((-60, -30, 0, 30, 60)):
        write_frame(render_scene([SceneObject("book", yaw_deg=yaw)], seed=i), turning / f"{i:02d}")
    script = tmp_path / "turn.txt"
    script.write_text("show scenes/turning-book\nsay this is a book\nsay what do you know\n")
    monkeypatch.chdir(tmp_path)
    assert main(["chat", "--db", str(tmp_path / "k.sqlite3"), "--script", str(script),
                 "--json"]) == 0
    turns = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert turns[2]["act"] == "learned"
    knowledge = turns[-1]
    assert knowledge["act"] == "knowledge"
    [(name, views)] = [(o["name"], o["score"]) for o in knowledge["objects"]]
    assert name == "book" and 2 <= views <= 4


def test_a_script_with_an_unusable_frame_leaves_no_database_behind(stage, capsys, monkeypatch,
                                                                    tmp_path):
    # Issue 16: the frames of every show line are read before the database is opened, so a
    # refused frame (here a .json nested far too deep) creates no k.sqlite3.
    import shutil

    bad = tmp_path / "bad"
    for suffix in (".rgb.png", ".depth.png"):
        shutil.copy(stage / "scenes" / f"book{suffix}", tmp_path / f"bad{suffix}")
    (tmp_path / "bad.json").write_text("[" * 100_000 + "]" * 100_000)
    script = tmp_path / "s.txt"
    script.write_text(f"say what do you know\nshow {bad}\nsay this is a book\n")
    db = tmp_path / "k.sqlite3"
    monkeypatch.chdir(stage)
    assert main(["chat", "--db", str(db), "--script", str(script)]) == 2
    out, err = capsys.readouterr()
    assert err.startswith(f"kille-voice: {script}:2: ") and len(err.strip().splitlines()) == 1
    assert out == "" and not db.exists()


def test_the_transcript_escapes_control_characters(stage, capsys, monkeypatch, tmp_path):
    script = tmp_path / "s.txt"
    script.write_text("say what is \x1b[31mthis\n")
    monkeypatch.chdir(stage)
    assert main(["chat", "--db", str(tmp_path / "k.sqlite3"), "--script", str(script)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\\x1b[31m" in out
