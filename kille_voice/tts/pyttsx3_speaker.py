"""Spoken replies through pyttsx3 (espeak-ng on Linux), on a thread of their own.

The engine lives on one worker thread fed by a queue, so ``say`` returns at once and the
agent keeps listening. pyttsx3 engines are not thread-safe, which is why the engine is
created on that thread too.

A reply counts as playing (``busy``) until pyttsx3 reports "finished-utterance", which its
drivers send once the sound has been played to its end (espeak: after ``aplay`` returned).
``runAndWait`` returning is not that: pyttsx3 2.99's espeak driver returns from the first
``runAndWait`` of a session at once and plays that reply on espeak's own thread, started
1.2-1.4 s later on a loaded machine. The live session mutes the microphone while ``busy``,
so with ``runAndWait`` alone the greeting's tail was heard as the tutor's speech
("(nothing understood)", issue 18; tests/test_live_speaker_playing.py).
"""

from __future__ import annotations

import platform
import queue
import shutil
import threading
import time

from kille_voice.errors import AudioError
from kille_voice.tts.speaker import _SpeakerBase

_STOP = object()


def check_audio_output() -> None:
    """Raise AudioError with one sentence when nothing could play the reply."""
    try:
        import sounddevice  # lazy: heavy (PortAudio, loaded only to play replies)

        sounddevice.query_devices(kind="output")
    except Exception:   # PortAudioError, or PortAudio itself missing
        raise AudioError("No audio output device was found.") from None
    # pyttsx3's espeak driver plays its synthesised WAV through ALSA's aplay on Linux.
    if platform.system() == "Linux" and shutil.which("aplay") is None:
        raise AudioError("aplay (alsa-utils) is not installed, so pyttsx3 cannot play speech.")


def _longest_playing_s(text: str) -> float:
    """How long a reply may take to start and play before it is taken as lost: a slow
    start of several seconds and 5 characters a second (espeak speaks ~18)."""
    return 10.0 + len(text) / 5.0


class Pyttsx3Speaker(_SpeakerBase):
    """Speaks replies with pyttsx3; ``say`` queues, a worker thread talks."""

    name = "pyttsx3"

    def __init__(self, rate: int | None = None, voice: str | None = None,
                 check_output: bool = True):
        if check_output:
            check_audio_output()
        try:
            import pyttsx3  # noqa: F401  # lazy: heavy (fail here, not on the worker thread)
        except ImportError:
            raise AudioError("pyttsx3 is not installed; pip install pyttsx3.") from None
        self.rate = rate
        self.voice = voice
        self.spoken: list[str] = []
        self.errors: list[str] = []
        self._queue: queue.Queue = queue.Queue()
        # When the last reply finished playing (monotonic seconds): the live agent keeps the
        # microphone muted while a reply plays and a moment after, so it does not take its
        # own voice for the tutor's.
        self.finished_at = 0.0
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, name="kille-tts", daemon=True)
        self._thread.start()
        self._ready.wait(timeout=10.0)
        if self.errors:
            raise AudioError(f"pyttsx3 could not start: {self.errors[0]}")

    def _run(self) -> None:
        import pyttsx3  # lazy: heavy (its drivers load espeak-ng)

        try:
            engine = pyttsx3.init()
            if self.rate is not None:
                engine.setProperty("rate", self.rate)
            if self.voice is not None:
                engine.setProperty("voice", self.voice)
        except Exception as exc:   # pyttsx3 raises bare errors from its drivers
            self.errors.append(str(exc) or type(exc).__name__)
            self._ready.set()
            return
        played = threading.Event()
        engine.connect("finished-utterance", lambda **_: played.set())
        self._ready.set()
        while True:
            text = self._queue.get()
            try:
                if text is _STOP:
                    return
                played.clear()
                engine.say(text)
                engine.runAndWait()
                if not played.wait(timeout=_longest_playing_s(text)):
                    self.errors.append("pyttsx3 did not say when the reply had been played")
                self.spoken.append(text)
            except Exception as exc:
                self.errors.append(str(exc) or type(exc).__name__)
            finally:
                self.finished_at = time.monotonic()
                self._queue.task_done()

    @property
    def busy(self) -> bool:
        """A reply is queued, being synthesised or playing."""
        return self._queue.unfinished_tasks > 0

    def say(self, text: str) -> None:
        if not self._thread.is_alive():
            raise AudioError("The speech output has stopped.")
        self._queue.put(text)

    def wait(self) -> None:
        if self._thread.is_alive():
            self._queue.join()

    def close(self) -> None:
        if self._thread.is_alive():
            self._queue.put(_STOP)
            self._thread.join(timeout=30.0)
