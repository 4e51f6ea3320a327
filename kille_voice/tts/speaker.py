"""The Speaker protocol and the speakers that need no audio hardware.

Every speaker is a context manager with ``say(text)``; ``say`` returns once the reply is
queued or written, never after the whole reply has been played, so the agent can go back
to listening while it talks.
"""

from __future__ import annotations

import sys
from typing import Protocol, TextIO, runtime_checkable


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
