"""The input threads: typed lines, terminal keys (push-to-talk) and the microphone.

Each puts ``Heard`` items on the dialogue thread's queue. ``listen`` is only a queue feeder
over ``audio.capture.utterances``, the loop the device tests and ``bench live`` run too, so
the code that listens in a session is the code that is tested.

``KILLE_DUMP_TAKES=DIR`` (a diagnostic, off unless set) makes ``listen`` write every take
it queues to ``DIR/take-01.wav``, ``take-02.wav``, ...: 16 kHz int16, exactly the samples the
recogniser is given, so a take heard differently from its file can be compared with the file
(``kille-voice transcribe``, cross-correlation). The device tests check the takes with it.
"""

from __future__ import annotations

import os
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, TextIO

from kille_voice.audio.capture import EndpointerSettings, PushToTalk, utterances
from kille_voice.audio.wavio import write_wav

DUMP_TAKES_ENV = "KILLE_DUMP_TAKES"


@dataclass(frozen=True)
class Heard:
    """One item on the dialogue thread's input queue."""

    kind: str                        # "text", "audio", "eof"
    text: str = ""
    pcm16k: Any = None
    source: str = "typed"            # "typed", "web", "microphone", "demo"
    end_of_speech: float = 0.0       # time.monotonic() when the tutor stopped talking
    ended_early: bool = False        # the endpointer did not wait out its closing silence
    # time.monotonic() of the voice's end, the closing silence the endpointer waited for
    # taken off: the scene the turn is about (Agent.handle_heard's spoken_at); 0: unknown
    spoken_at: float = 0.0



def read_lines(stream: TextIO, inputs: queue.Queue, stop: threading.Event) -> None:
    """Typed lines onto the queue; an "eof" item when the stream ends."""
    while not stop.is_set():
        try:
            line = stream.readline()
        except (OSError, ValueError, AttributeError):   # closed, or no stdin at all (None)
            line = ""
        if not line:
            inputs.put(Heard("eof"))
            return
        text = line.strip()
        if text:
            inputs.put(Heard("text", text=text, source="typed"))


def waited_after_voice(mode: str, endpointer: EndpointerSettings, segment) -> float:
    """Seconds between the voice's end and the utterance's hand-over: with voice activity
    the closing silence waited out (the settling silence when it ended early); with
    push-to-talk none is counted (the key goes up when the tutor is done)."""
    if mode == "ptt":
        return 0.0
    waited = endpointer.settle_silence_ms if segment.ended_early else endpointer.end_silence_ms
    return waited / 1000.0


def listen(audio_input, inputs: queue.Queue, stop: threading.Event, mode: str = "vad",
           ptt=None, muted: Callable[[], bool] = lambda: False,
           notice: Callable[[str], None] = lambda text: None,
           on_listening: Callable[[bool], None] = lambda active: None,
           endpointer: EndpointerSettings = EndpointerSettings(),
           on_settled: Callable[[Any], None] = lambda segment: None,
           ends_early: Callable[[Any], bool] = lambda segment: False) -> None:
    """Microphone blocks -> utterances (voice activity, or push-to-talk) onto the queue.

    The loop itself is ``capture.utterances``, the one the device tests and ``bench live``
    run too; this only queues what it yields. A device that fails mid-session ends
    listening with a notice; typing goes on. ``on_listening`` hears when an utterance
    starts and ends (the page shows it); ``on_settled`` gets an utterance's audio as soon as
    it is settled, before the endpointer has waited out its closing silence (the session
    starts decoding it then: ``live.prehear``); ``ends_early`` says when such an utterance
    can end before its closing silence is over (``capture.utterances``).
    """
    if mode == "ptt" and ptt is None:
        ptt = PushToTalk()
    dump = TakeDump.from_environment(notice)
    try:
        for segment in utterances(audio_input, endpointer, stop=stop.is_set,
                                  ptt=ptt if mode == "ptt" else None, muted=muted,
                                  on_listening=on_listening, on_settled=on_settled,
                                  ends_early=ends_early):
            pcm16k = segment.pcm16k()
            if dump is not None:
                dump = dump.write(pcm16k)
            now = time.monotonic()
            inputs.put(Heard("audio", pcm16k=pcm16k, source="microphone",
                             end_of_speech=now, ended_early=segment.ended_early,
                             spoken_at=now - waited_after_voice(mode, endpointer, segment)))
    except Exception as exc:          # PortAudio's own errors, an unplugged headset
        notice(f"The microphone stopped working ({str(exc).rstrip('.') or type(exc).__name__}); "
               "type your sentences instead.")


class TakeDump:
    """``KILLE_DUMP_TAKES``: each take written as the next ``take-NN.wav`` in a folder."""

    def __init__(self, folder: Path, notice: Callable[[str], None]):
        self.folder = folder
        self.notice = notice
        self.written = 0

    @classmethod
    def from_environment(cls, notice: Callable[[str], None]) -> "TakeDump | None":
        value = os.environ.get(DUMP_TAKES_ENV, "").strip()
        if not value:
            return None
        folder = Path(value)
        if not folder.is_dir():
            notice(f"{DUMP_TAKES_ENV}={value} is not a folder, so no takes are written.")
            return None
        return cls(folder, notice)

    def write(self, pcm16k) -> "TakeDump | None":
        """Write one take; itself, or None once writing failed (said once; listening goes on)."""
        try:
            write_wav(self.folder / f"take-{self.written + 1:02d}.wav", pcm16k)
        except OSError as exc:
            self.notice(f"Takes cannot be written to {self.folder} any more "
                        f"({exc.strerror or exc}); listening goes on.")
            return None
        self.written += 1
        return self


class TerminalKeys:
    """A terminal in cbreak mode: space on an empty line is push-to-talk, the rest is typing.

    Terminals report presses (and auto-repeat), not releases; ``PushToTalk`` makes "hold"
    and "tap to toggle" out of them. Restores the terminal on exit.
    """

    def __init__(self, stream: TextIO, inputs: queue.Queue, ptt, echo: TextIO):
        self.stream = stream
        self.inputs = inputs
        self.ptt = ptt
        self.echo = echo
        self.buffer = ""
        self._saved = None

    def __enter__(self) -> "TerminalKeys":
        import termios
        import tty

        fd = self.stream.fileno()
        self._saved = termios.tcgetattr(fd)
        tty.setcbreak(fd)
        return self

    def __exit__(self, *exc) -> None:
        import termios

        if self._saved is not None:
            termios.tcsetattr(self.stream.fileno(), termios.TCSADRAIN, self._saved)

    def key(self, char: str, t: float) -> None:
        """One key press (the unit tests feed these directly)."""
        if char == " " and not self.buffer:
            was = self.ptt.talking
            self.ptt.press(t)
            if self.ptt.talking != was:
                self.echo.write("[listening…]\n" if self.ptt.talking else "[done]\n")
                self.echo.flush()
        elif char in ("\r", "\n"):
            text, self.buffer = self.buffer.strip(), ""
            self.echo.write("\n")
            if text:
                self.inputs.put(Heard("text", text=text, source="typed"))
        elif char in ("\x7f", "\b"):
            if self.buffer:
                self.buffer = self.buffer[:-1]
                self.echo.write("\b \b")
        elif char == "\x04":                       # Ctrl-D on an empty line: end
            if not self.buffer:
                self.inputs.put(Heard("eof"))
        elif char.isprintable():
            self.buffer += char
            self.echo.write(char)
        self.echo.flush()

    def run(self, stop: threading.Event) -> None:
        import select

        fd = self.stream.fileno()
        while not stop.is_set():
            ready, _, _ = select.select([fd], [], [], 0.1)
            if not ready:
                continue
            data = os.read(fd, 64).decode("utf-8", "replace")
            if not data:
                self.inputs.put(Heard("eof"))
                return
            for char in data:
                self.key(char, time.monotonic())

