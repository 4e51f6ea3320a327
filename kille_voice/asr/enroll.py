"""Recording the tutor reading the enrollment sentences, for ``models adapt --record``.

Each sentence is shown, then the first utterance the voice-activity endpointer closes is
kept as that sentence's take. Any ``AudioInput`` works: the microphone for a person, a
``WavPlayback`` of recorded speech in tests.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

from kille_voice.asr.adapt import PROMPTS_FILE, EnrollmentTake
from kille_voice.audio.capture import EndpointerSettings, VoiceActivityEndpointer
from kille_voice.audio.wavio import TARGET_RATE, write_wav
from kille_voice.errors import AudioError

WAIT_SECONDS = 20.0    # silence this long after a sentence is shown ends the recording


def record_enrollment(prompts: list[str], source, rate: int, out_dir: str | Path,
                      show: Callable[[str], None] = print,
                      settings: EndpointerSettings = EndpointerSettings()
                      ) -> list[EnrollmentTake]:
    """Record one take of each prompt from ``source`` into ``out_dir`` (NN.wav plus
    prompts.tsv, written last so a half-finished session leaves no listing)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    endpointer = VoiceActivityEndpointer(rate, settings)
    takes = []
    for i, prompt in enumerate(prompts):
        show(f"[{i + 1}/{len(prompts)}] Please read: {prompt}")
        segment = _next_utterance(source, endpointer)
        if segment is None:
            raise AudioError(f"I heard nothing for sentence {i + 1} ({prompt!r}); "
                             "the recording stopped there.")
        wav = out_dir / f"{i:02d}.wav"
        write_wav(wav, segment.pcm16k().astype("float64") / 32768, TARGET_RATE, bits=16)
        takes.append(EnrollmentTake(wav, prompt))
    lines = ["file\ttext"] + [f"{t.wav.name}\t{t.text}" for t in takes]
    (out_dir / PROMPTS_FILE).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return takes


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
