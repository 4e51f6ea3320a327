"""Audio devices failing mid-session: the agent says so once and keeps going."""

from __future__ import annotations

import io
import queue
import threading

import numpy as np

from kille_voice.errors import AudioError
from kille_voice.live.inputs import listen
from kille_voice.live.session import LiveSession, RunSettings
from kille_voice.tts.speaker import _SpeakerBase


class UnpluggedMicrophone:
    """Delivers a few blocks of room noise, then fails the way PortAudio does."""

    rate = 48000

    def __init__(self, blocks: int = 5):
        self.blocks = blocks

    def read(self, timeout: float = 0.1):
        if self.blocks == 0:
            raise OSError("Stream is stopped [PaErrorCode -9983]")
        self.blocks -= 1
        return (np.random.default_rng(self.blocks).standard_normal(1440) * 1e-3).astype(np.float32)


def test_a_microphone_that_fails_mid_session_ends_listening_with_a_notice():
    notices: list[str] = []
    inputs: queue.Queue = queue.Queue()
    listen(UnpluggedMicrophone(), inputs, threading.Event(), notice=notices.append)
    assert len(notices) == 1
    assert notices[0].startswith("The microphone stopped working (Stream is stopped")
    assert notices[0].endswith("type your sentences instead.")
    assert inputs.empty()                 # room noise was not taken for speech


class BrokenSpeaker(_SpeakerBase):
    name = "pyttsx3"

    def __init__(self):
        self.calls = 0

    def say(self, text: str) -> None:
        self.calls += 1
        raise AudioError("The audio device disappeared.")


def test_a_speaker_that_fails_drops_to_printed_replies_and_the_dialogue_goes_on(tmp_path):
    out = io.StringIO()
    speaker = BrokenSpeaker()
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3", web=False,
                                      demo="never"),
                          speaker=speaker, stdin=io.StringIO("this is a book\nwhat do you know\n"),
                          out=out)
    assert session.run() == 0
    text = out.getvalue()
    assert speaker.calls == 1                                   # tried once, then printed
    assert text.count("I cannot speak any more (The audio device disappeared)") == 1
    assert "kille: I know book" in text or "kille: I know" in text


def test_with_a_microphone_an_empty_stdin_is_no_demo_and_speech_is_still_heard(tmp_path,
                                                                             monkeypatch):
    from kille_voice.audio.capture import WavPlayback

    monkeypatch.setenv("KILLE_MODELS", str(tmp_path / "models"))   # no adapted model here
    from kille_voice.tts.wav_sink import render_speech

    wav = render_speech("what do you know", tmp_path / "q.wav", words_per_minute=150)
    out = io.StringIO()
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3", web=False,
                                      demo="auto", speech=False, listen="vad"),
                          audio_input=WavPlayback(wav), stdin=io.StringIO(""), out=out)
    assert session.run() == 0                  # ends when typing and the audio are both done
    text = out.getvalue()
    assert "short demo" not in text
    assert "you (microphone): what do you know" in text
    assert "kille: I don't know anything yet" in text
    assert "Listening with PocketSphinx (US-English model bundled" in text
    assert "`kille-voice models adapt --record` fits the recogniser to your voice" in text
