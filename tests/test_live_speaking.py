"""Replies are spoken in one place (issue 17.1): the live session speaks each reply of a
typed and of a spoken turn exactly once, and the Agent it drives speaks nothing itself."""

from __future__ import annotations

import io
import json

from kille_voice.audio.capture import WavPlayback
from kille_voice.live.session import LiveSession, RunSettings
from kille_voice.tts.speaker import SilentSpeaker
from kille_voice.tts.wav_sink import render_speech
from kille_voice.web.hub import LiveHub


def test_a_typed_and_a_spoken_turn_speak_each_reply_exactly_once(tmp_path, monkeypatch):
    monkeypatch.setenv("KILLE_MODELS", str(tmp_path / "models"))   # no adapted model here
    wav = render_speech("what do you know", tmp_path / "q.wav", words_per_minute=150)
    out = io.StringIO()
    speaker = SilentSpeaker()            # records what it is asked to say
    hub = LiveHub()
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3", web=False,
                                      demo="never", listen="vad"),
                          audio_input=WavPlayback(wav), speaker=speaker,
                          stdin=io.StringIO("this is a book\n"), out=out, hub=hub)
    assert session.run() == 0
    lines = out.getvalue().splitlines()
    assert "you (microphone): what do you know" in lines             # the spoken turn
    printed = [line[len("kille: "):] for line in lines if line.startswith("kille: ")]
    # The greeting, the typed turn's reply and the spoken turn's reply: each printed once
    # and spoken once, in the order printed.
    assert len(printed) == 3 and printed[0].startswith("Hello")
    assert speaker.spoken == printed
    # One tts stage per reply on the stream: nothing else spoke them a second time.
    events = [json.loads(data) for _, data in hub.events_since(0)]
    starts = [e for e in events if e["stage"] == "tts" and e["type"] == "start"]
    assert [e["payload"]["text"] for e in starts] == printed
    # Each spoken reply carries the tutor turn it answers (the greeting answers none).
    assert [e["turn"] for e in starts] == [0, 1, 2]
    replies = [e for e in events if e["stage"] == "dialogue" and e["type"] == "reply"]
    assert [e["turn"] for e in replies] == [0, 1, 2]
