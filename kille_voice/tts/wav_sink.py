"""Replies written as WAV files: for tests and for machines without speakers.

espeak-ng (the engine pyttsx3 drives on Linux) renders each reply straight to a file with
``-w``; a child process per reply keeps a slow synthesis from holding up the caller's
thread for longer than it takes to write the file.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from kille_voice.errors import AudioError
from kille_voice.tts.speaker import _SpeakerBase


def espeak_binary() -> str:
    for name in ("espeak-ng", "espeak"):
        found = shutil.which(name)
        if found:
            return found
    raise AudioError("espeak-ng is not installed; install it (apt-get install espeak-ng).")


def render_speech(text: str, path: Path, voice: str = "en-us", words_per_minute: int = 175,
                  timeout: float = 30.0) -> Path:
    """Render ``text`` with espeak-ng into a 22.05 kHz mono 16-bit WAV at ``path``."""
    if not text.strip():
        raise AudioError("There is no text to speak.")
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    cmd = [espeak_binary(), "-v", voice, "-s", str(words_per_minute), "-w", str(tmp), "--", text]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        tmp.unlink(missing_ok=True)
        raise AudioError("espeak-ng took too long to render the reply.") from None
    if done.returncode != 0 or not tmp.exists():
        tmp.unlink(missing_ok=True)
        reason = (done.stderr or "").strip().splitlines()
        raise AudioError(f"espeak-ng could not render speech ({reason[0] if reason else 'no output'}).")
    tmp.replace(path)
    return path


class WavFileSink(_SpeakerBase):
    """Each reply becomes ``NNNN-first-words.wav`` in ``directory``; ``files`` lists them."""

    name = "wav"

    def __init__(self, directory: str | Path, voice: str = "en-us", words_per_minute: int = 175):
        self.directory = Path(directory)
        self.voice = voice
        self.words_per_minute = words_per_minute
        self.files: list[Path] = []
        self.spoken: list[str] = []
        espeak_binary()   # fail now with one sentence, not at the first reply
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise AudioError(f"{self.directory} cannot be created ({exc.strerror}).") from None
        self._counter = len(list(self.directory.glob("*.wav")))

    def say(self, text: str) -> None:
        self._counter += 1
        slug = "-".join(re.findall(r"[a-z0-9]+", text.lower())[:5]) or "reply"
        path = self.directory / f"{self._counter:04d}-{slug}.wav"
        render_speech(text, path, voice=self.voice, words_per_minute=self.words_per_minute)
        self.files.append(path)
        self.spoken.append(text)
