"""Issue 12 A end to end: a spoken name the grammar does not hold is never stored as a wrong
known name. Real WAVs from audio_fixtures/voices/new_names/ (flite and festival voices, clean
and noisy), through the agent's real PocketSphinx engine, parser, dialogue and SQLite store.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kille_voice.agent import Agent
from kille_voice.messages import DialogueAct as Act
from test_dialogue_scenes import scene_frame

VOICES = Path(__file__).resolve().parent.parent / "audio_fixtures" / "voices"
CLIPS = ["new_names/000-flite-kal16-none-this_is_a_kettle.wav",
         "new_names/004-festival-ked_diphone-white-this_is_a_kettle.wav",
         "new_names/010-festival-kal_diphone-none-here_is_a_stapler.wav",
         "new_names/023-flite-slt-babble-this_is_called_a_lamp.wav"]


def name_of(clip: str) -> str:
    entries = {e["file"]: e for e in json.loads((VOICES / "manifest.json").read_text())}
    return entries[clip]["slots"]["object"]


@pytest.mark.parametrize("clip", CLIPS)
def test_a_spoken_new_name_is_asked_about_and_only_the_tutors_name_is_stored(tmp_path, clip):
    name = name_of(clip)
    with Agent.open(tmp_path / "k.sqlite3", engine_kind="sphinx") as agent:
        agent.show(scene_frame("kettle"))
        (turn,) = agent.handle_wav(VOICES / clip)
        # Asked (the guess, or to type it), or not heard at all: never "Ok, I learned cap."
        assert turn.act in (Act.CLARIFY, Act.ASK_NAME, Act.NOT_UNDERSTOOD), turn.text
        assert agent.store.objects() == [], turn.text
        if turn.act is Act.NOT_UNDERSTOOD:
            return
        (turn,) = agent.handle_text(name)       # the typed answer to either question
        assert (turn.act, turn.text) == (Act.LEARNED, f"Ok, I learned {name}.")
        assert [(o.name, o.samples) for o in agent.store.objects()] == [(name, 1)]
        assert name in agent.grammar().objects
