"""`kille-voice chat --script tests/scripts/show_the_back.txt`: the agent asks once for the
back of a book shown from the front only, and stores the back when it is shown (issue 14.1).

Runs through the real command (``cli.main``) like test_chat_scripts, on frames of a book
turned by the synthetic renderer, with a real SQLite store checked afterwards.
"""

from __future__ import annotations

import itertools
import json

import pytest

from kille_voice.frames import write_frame
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.perception.views import side_coverage
from kille_voice.sources.synthetic import SceneObject, render_scene
from test_chat_scripts import chat_json, check

SCRIPT = "show_the_back.txt"
YAWS = {"m15": -15.0, "0": 0.0, "p15": 15.0, "165": 165.0, "180": 180.0, "195": 195.0}


@pytest.fixture(scope="module")
def turns_stage(tmp_path_factory):
    root = tmp_path_factory.mktemp("turns")
    (root / "turns").mkdir()
    for i, (label, yaw) in enumerate(YAWS.items()):
        frame = render_scene([SceneObject("book", (0.0, 0.0, 850.0), yaw_deg=yaw)], seed=40 + i)
        write_frame(frame, root / "turns" / f"book_{label}")
    return root


def test_the_back_is_asked_for_once_and_stored_under_the_name(turns_stage, capsys,
                                                               monkeypatch, tmp_path):
    db = tmp_path / "k.sqlite3"
    turns = chat_json(turns_stage, capsys, monkeypatch, SCRIPT, db)
    check(turns, SCRIPT)
    system = [t for t in turns if t["speaker"] == "system"]
    asked = [t for t in system if t["reply"] == "ask_other_side"]
    assert len(asked) == 1 and asked[0] is system[1]
    assert all("back" not in t["text"] for t in system[2:])
    with KnowledgeStore(db) as store:
        samples = store.samples("book")
        assert [o.name for o in store.objects()] == ["book"]
        # One lesson's views share their view record (learn_many): front, back, front.
        lessons = [list(group) for _, group in
                   itertools.groupby(samples, key=lambda s: json.dumps(s.view, sort_keys=True))]
        assert len(lessons) == 3
        front, back, _ = lessons
        assert side_coverage([s.features for s in front]).needs_other_side
        assert not side_coverage([s.features for s in front + back]).needs_other_side
