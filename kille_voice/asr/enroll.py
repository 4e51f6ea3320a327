"""Recording the tutor reading the enrollment sentences, for ``models adapt --record``.

Each sentence is shown, then the first utterance the voice-activity endpointer closes is
kept as that sentence's take. Any ``AudioInput`` works: the microphone for a person, a
``WavPlayback`` of recorded speech in tests.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable

from kille_voice.asr.adapt import (PROMPTS_FILE, EnrollmentTake, prompt_listing,
                                   take_file_name)
from kille_voice.audio.capture import EndpointerSettings, VoiceActivityEndpointer
from kille_voice.audio.wavio import TARGET_RATE, write_wav
from kille_voice.errors import AudioError, ErrorCode

WAIT_SECONDS = 20.0    # silence this long after a sentence is shown ends the recording


def record_enrollment(prompts: list[str], source, rate: int, out_dir: str | Path,
                      show: Callable[[str], None] = print,
                      settings: EndpointerSettings = EndpointerSettings()
                      ) -> list[EnrollmentTake]:
    """Record one take of each prompt from ``source`` into ``out_dir`` (NN.wav plus
    prompts.tsv). The takes gather in a scratch folder beside it that replaces ``out_dir``
    only when every sentence is recorded: a session broken off leaves nothing behind."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not (out_dir / PROMPTS_FILE).is_file():
        raise AudioError(code=ErrorCode.AUDIO_FOLDER_TAKEN, folder=out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    try:
        endpointer = VoiceActivityEndpointer(rate, settings)
        for i, prompt in enumerate(prompts):
            show(f"[{i + 1}/{len(prompts)}] Please read: {prompt}")
            segment = _next_utterance(source, endpointer)
            if segment is None:
                raise AudioError(code=ErrorCode.AUDIO_HEARD_NOTHING, number=i + 1,
                                 prompt=prompt)
            write_wav(scratch / take_file_name(i), segment.pcm16k().astype("float64") / 32768,
                      TARGET_RATE, bits=16)
        (scratch / PROMPTS_FILE).write_text(prompt_listing(prompts), encoding="utf-8")
        if out_dir.exists():
            shutil.rmtree(out_dir)
        os.replace(scratch, out_dir)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return [EnrollmentTake(out_dir / take_file_name(i), p) for i, p in enumerate(prompts)]


def _next_utterance(source, endpointer: VoiceActivityEndpointer):
    started = time.monotonic()
    heard_at = 0.0          # seconds of audio consumed, the clock for a WavPlayback too
    while True:
        block = source.read(timeout=0.1)
        if block is None:
            if getattr(source, "finished", False):
                found = endpointer.flush()
                return found[0] if found else None
            if time.monotonic() - started > WAIT_SECONDS:
                return None
            continue
        heard_at += len(block) / endpointer.rate
        found = endpointer.feed(block)
        if found:
            return found[0]
        if heard_at > WAIT_SECONDS and not endpointer.in_speech:
            return None
