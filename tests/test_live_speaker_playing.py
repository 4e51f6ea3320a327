"""The live session mutes the microphone while a reply plays, by the speaker's own account.

The speaker counts a reply as playing until pyttsx3 says it has been played
("finished-utterance"), not until ``runAndWait`` returns: pyttsx3 2.99's espeak driver
returns from the first ``runAndWait`` of a session before that reply has started to play
(issue 18). Here a stand-in pyttsx3 engine does the same, under the test's control.
"""

from __future__ import annotations

import sys
import threading
import time
import types
from types import SimpleNamespace

import pytest

from kille_voice.live.session import ECHO_AFTER_PLAYING_S, LiveSession, RunSettings
from kille_voice.messages import DialogueAct, SystemTurn
from kille_voice.tts.pyttsx3_speaker import Pyttsx3Speaker


class LateEngine:
    """A pyttsx3 engine whose runAndWait returns before the reply plays, as espeak's first."""

    def __init__(self, returned: threading.Event, play: threading.Event):
        self.callbacks: dict[str, list] = {}
        self.returned, self.play = returned, play

    def connect(self, topic, callback):
        self.callbacks.setdefault(topic, []).append(callback)

    def setProperty(self, name, value):
        pass

    def say(self, text):
        self.text = text

    def runAndWait(self):
        def playing():                      # espeak's own thread plays it, later
            self.play.wait()
            for callback in self.callbacks.get("finished-utterance", []):
                callback(name=None, completed=True)
        threading.Thread(target=playing, daemon=True).start()
        self.returned.set()


@pytest.fixture
def late_pyttsx3(monkeypatch):
    returned, play = threading.Event(), threading.Event()
    fake = types.ModuleType("pyttsx3")
    fake.init = lambda: LateEngine(returned, play)
    monkeypatch.setitem(sys.modules, "pyttsx3", fake)
    return returned, play


def test_a_reply_is_playing_until_pyttsx3_says_it_was_played_not_when_run_and_wait_returns(
        late_pyttsx3):
    returned, play = late_pyttsx3
    with Pyttsx3Speaker(check_output=False) as speaker:
        speaker.say("Hello! Show me things and name them.")
        assert returned.wait(timeout=10)
        time.sleep(0.05)    # a moment in which a worker trusting runAndWait would finish
        assert speaker.busy and speaker.spoken == []
        before = time.monotonic()
        play.set()
        speaker.wait()
        assert not speaker.busy
        assert speaker.spoken == ["Hello! Show me things and name them."]
        assert speaker.finished_at >= before and speaker.errors == []


class ReportingSpeaker:
    """A loudspeaker that says whether it is playing (as Pyttsx3Speaker does)."""

    name = "pyttsx3"

    def __init__(self):
        self.busy = False
        self.finished_at = 0.0
        self.spoken: list[str] = []

    def say(self, text):
        self.spoken.append(text)
        self.busy = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass


class SilentAboutPlaying:
    """A loudspeaker that cannot say when it has finished."""

    name = "pyttsx3"

    def __init__(self):
        self.spoken: list[str] = []

    def say(self, text):
        self.spoken.append(text)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass


def _session(speaker) -> LiveSession:
    session = LiveSession(RunSettings(web=False, demo="never"), speaker=speaker)
    # reply() only reads the store's revision to decide whether to publish the knowledge.
    session.agent = SimpleNamespace(store=SimpleNamespace(revision=None), turn_id=0)
    return session


LONG = "I know a book, a cup, a shoebox and a banana, and the cup is left of the book. " * 2


def test_the_microphone_is_muted_while_the_speaker_plays_and_not_after():
    speaker = ReportingSpeaker()
    session = _session(speaker)
    session.reply([SystemTurn(DialogueAct.RECOGNIZED, LONG)])
    assert speaker.spoken == [LONG]
    assert session._hearing_itself()            # playing
    speaker.busy = False
    speaker.finished_at = time.monotonic()
    assert session._hearing_itself()            # its echo is still in the room
    # Played and its echo gone: the tutor is heard again at once, however long the reply's
    # text (the length estimate used to keep the microphone muted on top of this).
    speaker.finished_at = time.monotonic() - ECHO_AFTER_PLAYING_S
    assert not session._hearing_itself()


def test_a_speaker_that_cannot_say_when_it_finished_mutes_by_the_replys_length():
    session = _session(SilentAboutPlaying())
    assert not session._hearing_itself()
    session.reply([SystemTurn(DialogueAct.RECOGNIZED, LONG)])
    assert session._hearing_itself()
