"""A spoken chat session: audio_fixtures/ WAVs through the real PocketSphinx engine.

The script (tests/scripts/spoken_session.txt) is the thesis's kind of session with every
tutor turn spoken: the agent must hear the intent the fixture manifest says was spoken,
and answer with the expected dialogue act.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from kille_voice.cli import main
from test_chat_scripts import SCRIPTS, check
from test_dialogue_scenes import write_scenes

FIXTURES = Path(__file__).resolve().parent.parent / "audio_fixtures"
SCRIPT = "spoken_session.txt"


def manifest() -> dict[str, dict]:
    return {entry["file"]: entry for entry in json.loads((FIXTURES / "manifest.json").read_text())}


def resolve(name: str, entries: dict[str, dict]) -> str:
    """The fixture file of the manifest that ``name`` means: the same file, or the one with
    the same sentence-and-variant prefix ("in-25b-") if the fixture script renamed it."""
    if name in entries:
        return name
    prefix = name.split("-")[0] + "-" + name.split("-")[1] + "-"
    [match] = [f for f in entries if f.startswith(prefix)]
    return match


def heard_files() -> list[str]:
    entries = manifest()
    names = re.findall(r"^hear \$FIXTURES/(\S+)$", (SCRIPTS / SCRIPT).read_text(), re.M)
    return [resolve(name, entries) for name in names]


def test_the_script_only_uses_fixtures_of_the_manifest():
    entries = manifest()
    files = heard_files()
    assert len(files) >= 10
    for name in files:
        assert name in entries and (FIXTURES / name).is_file(), name


def test_a_spoken_session_is_heard_understood_and_answered(tmp_path, capsys, monkeypatch):
    write_scenes(tmp_path, ["book", "book2", "bottle", "bottle_book", "box"])
    script = tmp_path / SCRIPT
    entries = manifest()
    script.write_text(re.sub(r"^hear \$FIXTURES/(\S+)$",
                             lambda m: f"hear {FIXTURES / resolve(m.group(1), entries)}",
                             (SCRIPTS / SCRIPT).read_text(), flags=re.M))
    monkeypatch.chdir(tmp_path)
    assert main(["chat", "--db", str(tmp_path / "k.sqlite3"), "--engine", "sphinx",
                 "--script", str(script), "--json"]) == 0
    turns = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    check(turns, SCRIPT)
    users = [t for t in turns if t["speaker"] == "user"]
    spoken = [entries[name] for name in heard_files()]
    assert len(users) == len(spoken)
    for user, said in zip(users, spoken):
        assert user["engine"] == "sphinx"
        assert (user["intent"], user["slots"]) == (said["intent"], said["slots"]), user["text"]
        assert 0.0 < user["confidence"] <= 1.0


def test_noise_and_silence_are_not_heard_and_change_nothing(tmp_path, capsys, monkeypatch):
    from kille_voice.knowledge.store import KnowledgeStore

    write_scenes(tmp_path, ["book"])
    script = tmp_path / "noise.txt"
    book = FIXTURES / resolve("in-02b-this_is_a_book.wav", manifest())
    yes = FIXTURES / resolve("in-36a-yes.wav", manifest())
    script.write_text(f"show scenes/book\nhear {book}\nhear {yes}\n"
                      f"hear {FIXTURES}/noise-silence.wav\nhear {FIXTURES}/noise-cough-1.wav\n")
    monkeypatch.chdir(tmp_path)
    db = tmp_path / "k.sqlite3"
    assert main(["chat", "--db", str(db), "--engine", "sphinx", "--script", str(script)]) == 0
    lines = capsys.readouterr().out.splitlines()
    # A sentence that stores a name is confirmed first by the engine's stricter threshold.
    assert lines[1:] == ["U: this is a book", "S: Did you say 'this is a book'?",
                         "U: yes", "S: Ok, I learned book.",
                         "U: (nothing heard)", "S: I didn't hear anything.",
                         "U: (nothing heard)",
                         "S: Sorry, I didn't catch that. Could you say it again?"]
    with KnowledgeStore(db) as store:
        assert [(o.name, o.samples) for o in store.objects()] == [("book", 1)]


def test_a_spoken_turn_reports_audio_asr_nlu_and_dialogue_events(tmp_path):
    from kille_voice.agent import Agent
    from kille_voice.events import EventRecorder
    from kille_voice.knowledge.store import KnowledgeStore

    events = EventRecorder()
    wav = FIXTURES / resolve("in-34b-what_do_you_know.wav", manifest())
    with KnowledgeStore(tmp_path / "k.sqlite3") as store, \
            Agent(store, engine_kind="sphinx", events=events) as agent:
        [turn] = agent.handle_wav(wav)
        assert agent.open_engine().name == "sphinx"
    assert turn.text.startswith("I don't know anything yet")
    assert events.kinds() == [("audio", "start"), ("audio", "end"), ("asr", "start"),
                              ("asr", "end"), ("nlu", "start"), ("nlu", "end"),
                              ("dialogue", "start"), ("dialogue", "end")]
    asr_end = events.events[3].payload
    assert asr_end["text"] == "what do you know" and asr_end["rejection"] is None
