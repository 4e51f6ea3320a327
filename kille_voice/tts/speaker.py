"""The Speaker protocol and the speakers that need no audio hardware.

Every speaker is a context manager with ``say(text)``; ``say`` returns once the reply is
queued or written, never after the whole reply has been played, so the agent can go back
to listening while it talks.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable, Protocol, TextIO, runtime_checkable

from kille_voice.errors import AudioError


@runtime_checkable
class Speaker(Protocol):
    name: str

    def say(self, text: str) -> None: ...

    def wait(self) -> None: ...

    def close(self) -> None: ...

    def __enter__(self) -> "Speaker": ...

    def __exit__(self, *exc) -> None: ...


class _SpeakerBase:
    name = "speaker"

    def wait(self) -> None:
        """Block until every queued reply has been spoken (tests, shutdown)."""

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class PrintSpeaker(_SpeakerBase):
    """Writes each reply as a line of text: the fallback when there is nothing to play on."""

    name = "print"

    def __init__(self, stream: TextIO | None = None, prefix: str = "kille: "):
        self._stream = stream
        self.prefix = prefix
        self.spoken: list[str] = []

    def say(self, text: str) -> None:
        self.spoken.append(text)
        stream = self._stream if self._stream is not None else sys.stdout
        print(f"{self.prefix}{text}", file=stream, flush=True)


class SilentSpeaker(_SpeakerBase):
    """Keeps the replies and says nothing (``--speak none``)."""

    name = "none"

    def __init__(self) -> None:
        self.spoken: list[str] = []

    def say(self, text: str) -> None:
        self.spoken.append(text)


def open_speaker(spec: str = "auto", notice: Callable[[str], None] | None = None) -> Speaker:
    """A speaker from a spec: "auto" | "pyttsx3" (or "speakers") | "print" | "none" | "wav:DIR".

    "auto" tries pyttsx3 and falls back to printing, telling ``notice`` why, because a
    machine without speakers must still be usable.
    """
    if spec == "print":
        return PrintSpeaker()
    if spec == "none":
        return SilentSpeaker()
    if spec.startswith("wav:"):
        from kille_voice.tts.wav_sink import WavFileSink

        return WavFileSink(Path(spec[4:]))
    if spec == "speakers":               # run --speak speakers: the loudspeakers or an error
        spec = "pyttsx3"
    if spec in ("auto", "pyttsx3"):
        from kille_voice.tts.pyttsx3_speaker import Pyttsx3Speaker

        try:
            return Pyttsx3Speaker()
        except AudioError as exc:
            if spec == "pyttsx3":
                raise
            if notice is not None:
                notice(f"{exc} Replies are printed instead.")
            return PrintSpeaker()
    raise AudioError(f"Unknown speaker {spec!r}; use auto, speakers, print, none or wav:DIR.")
