"""Recorded frames as a camera: one frame, or a directory of frames played in name order."""

from __future__ import annotations

from pathlib import Path

from kille_voice.frames import Frame, frame_prefixes, read_frame

# An hour at 30 fps; the list of names costs ~100 bytes a frame (~11 MB), the frames nothing.
MAX_RECORDING_FRAMES = 108_000


class RecordedSource:
    """Plays recorded frames; ``loop`` starts again after the last (a camera never ends).

    With ``loop=False`` ``read`` returns None once every frame was played. The frame files
    are listed on enter and each one is read when it is played, so a long recording does
    not sit in memory; a bad file raises FrameError naming it.
    """

    def __init__(self, path: str | Path, loop: bool = True):
        self.path = Path(path)
        self.loop = loop
        self.name = f"recorded:{self.path}"
        self._prefixes: list[Path] = []
        self._next = 0

    def __enter__(self) -> "RecordedSource":
        # A recording is played one frame at a time, so it may be far longer than one
        # presentation (frames.MAX_FRAMES); only its list of names is held.
        self._prefixes = frame_prefixes(self.path, most=MAX_RECORDING_FRAMES)
        self._next = 0
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._prefixes = []

    def __len__(self) -> int:
        return len(self._prefixes)

    def read(self) -> Frame | None:
        if not self._prefixes:
            return None
        if self._next >= len(self._prefixes):
            if not self.loop:
                return None
            self._next = 0
        frame = read_frame(self._prefixes[self._next])
        self._next += 1
        return frame
