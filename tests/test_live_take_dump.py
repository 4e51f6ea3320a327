"""``KILLE_DUMP_TAKES``: the listening loop writes each take it queues, as the recogniser gets it.

The device tests (tests/test_audio_devices.py) compare those takes with the played file; a
folder that is not there, or one that goes away, is one notice and listening goes on.
"""

from __future__ import annotations

import queue
import shutil
import threading
from pathlib import Path

import numpy as np

from kille_voice.audio.capture import WavPlayback
from kille_voice.audio.wavio import read_wav_native
from kille_voice.live.inputs import DUMP_TAKES_ENV, listen

FIXTURES = Path(__file__).resolve().parents[1] / "audio_fixtures"


def two_sentences() -> np.ndarray:
    """Two fixture sentences at 16 kHz with a second of silence between them (float32)."""
    first = read_wav_native(FIXTURES / "in-02a-this_is_a_book.wav")[0].mean(axis=1)
    second = read_wav_native(FIXTURES / "in-34a-what_do_you_know.wav")[0].mean(axis=1)
    return np.concatenate([first, np.zeros(16000, np.float32), second]).astype(np.float32)


def queued_takes(playback, notices: list[str]) -> list[np.ndarray]:
    inputs: queue.Queue = queue.Queue()
    listen(playback, inputs, threading.Event(), notice=notices.append)
    takes = []
    while not inputs.empty():
        item = inputs.get()
        if item.kind == "audio":
            takes.append(item.pcm16k)
    return takes


def read_take(path: Path) -> np.ndarray:
    return np.round(read_wav_native(path)[0].mean(axis=1) * 32768).astype(np.int16)


def test_every_queued_take_is_written_as_the_recogniser_gets_it(tmp_path, monkeypatch):
    monkeypatch.setenv(DUMP_TAKES_ENV, str(tmp_path))
    notices: list[str] = []
    takes = queued_takes(WavPlayback(two_sentences(), rate=16000), notices)
    assert len(takes) == 2 and notices == []
    written = sorted(tmp_path.glob("take-*.wav"))
    assert [p.name for p in written] == ["take-01.wav", "take-02.wav"]
    for path, take in zip(written, takes):
        assert np.array_equal(read_take(path), take)


def test_a_dump_folder_that_is_not_there_is_one_notice_and_the_takes_still_come(tmp_path,
                                                                                monkeypatch):
    missing = tmp_path / "no-such-folder"
    monkeypatch.setenv(DUMP_TAKES_ENV, str(missing))
    notices: list[str] = []
    takes = queued_takes(WavPlayback(two_sentences(), rate=16000), notices)
    assert len(takes) == 2
    assert notices == [f"{DUMP_TAKES_ENV}={missing} is not a folder, so no takes are written."]
    assert not missing.exists()


class FolderGoesAway(WavPlayback):
    """A playback that removes the dump folder once the first sentence has been delivered."""

    def __init__(self, samples: np.ndarray, folder: Path, after_s: float):
        super().__init__(samples, rate=16000)
        self.folder = folder
        self.after = int(after_s * 16000)

    def read(self, timeout: float = 0.1):
        if self._pos >= self.after and self.folder.exists():
            shutil.rmtree(self.folder)
        return super().read(timeout)


def test_a_dump_folder_that_goes_away_is_said_once_and_listening_goes_on(tmp_path, monkeypatch):
    folder = tmp_path / "takes"
    folder.mkdir()
    monkeypatch.setenv(DUMP_TAKES_ENV, str(folder))
    samples = two_sentences()
    # gone in the silence between the sentences, after the first take was written
    first_seconds = len(read_wav_native(FIXTURES / "in-02a-this_is_a_book.wav")[0]) / 16000
    notices: list[str] = []
    takes = queued_takes(FolderGoesAway(samples, folder, first_seconds + 0.9), notices)
    assert len(takes) == 2
    assert len(notices) == 1
    assert notices[0].startswith(f"Takes cannot be written to {folder} any more (")
    assert notices[0].endswith("); listening goes on.")
