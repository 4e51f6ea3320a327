"""One interface in front of both recognisers (the choice between them is ``factory``).

A ``SpeechEngine`` takes 16 kHz mono int16 audio, whole (``transcribe``) or in chunks
(``start`` / ``feed`` / ``finish``), and returns an ``Utterance``. With a grammar, the text
is either a sentence of the grammar or "" (rejected): neither engine may hand the parser a
command the tutor did not say. ``last_rejection`` says why the last text was "".
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from kille_voice.asr.display import as_shown
from kille_voice.audio.wavio import TARGET_RATE, is_silent, periodic_seconds
from kille_voice.errors import AudioError
# Why a text came back empty (``SpeechEngine.last_rejection``): the codes are messages'.
from kille_voice.messages import (LOW_CONFIDENCE, NO_SPEECH, NOT_IN_GRAMMAR,  # noqa: F401
                                  NOTHING_RECOGNISED, SILENCE, Utterance)

MIN_VOICED_SECONDS = 0.1             # the shortest fixture word has 0.16 s of voicing


@runtime_checkable
class SpeechEngine(Protocol):
    name: str                        # "vosk" or "sphinx"
    grammar_name: str                # grammar name, or "free" without a grammar
    last_rejection: str | None

    def describe(self) -> str: ...

    def transcribe(self, pcm16k: np.ndarray) -> Utterance: ...

    def start(self) -> None: ...

    def feed(self, chunk: np.ndarray) -> str: ...

    def finish(self) -> Utterance: ...

    def set_grammar(self, grammar) -> list[str]: ...

    def close(self) -> None: ...

    def __enter__(self) -> "SpeechEngine": ...

    def __exit__(self, *exc) -> None: ...


def as_pcm16(chunk: np.ndarray) -> np.ndarray:
    """Check that audio is what the engines take: a 1-D int16 array."""
    a = np.asarray(chunk)
    if a.ndim != 1 or a.dtype != np.int16:
        raise AudioError(f"audio must be 16 kHz mono int16 samples, not {a.dtype} of shape "
                         f"{a.shape}.")
    return a


class EngineBase:
    """What both engines share: grammar bookkeeping, streaming buffer, context manager."""

    name = "engine"

    def __init__(self, grammar=None) -> None:
        self.grammar = grammar
        self.last_rejection: str | None = None
        # The whole sentence the last decode judged, accepted or refused ("" when none), and
        # the scores it was judged on: what `transcribe --json` shows of a refusal.
        self.last_candidate = ""
        self.last_scores: dict = {}
        self.unusable_words: list[str] = []   # grammar words this engine cannot hear
        self.voicing_gate = True                 # reject unvoiced sound before decoding
        self._buffer: list[np.ndarray] = []
        self._streaming = False

    @property
    def grammar_name(self) -> str:
        if self.grammar is None:
            return "free"
        path = getattr(self.grammar, "path", None)
        return Path(path).name if path else getattr(self.grammar, "name", "grammar")

    def describe(self) -> str:
        """One sentence for the start of a session: which engine, which grammar."""
        if self.grammar is None:
            what = "free vocabulary (no grammar)"
        else:
            what = (f"the grammar {self.grammar_name} ({len(self.grammar.objects)} objects, "
                    f"{len(self.grammar.relations)} relations)")
        missing = ""
        if self.unusable_words:
            missing = (f"; it cannot hear {len(self.unusable_words)} grammar words: "
                       + ", ".join(self.unusable_words[:8]))
        return f"Listening with {self.describe_engine()} and {what}{missing}."

    def describe_engine(self) -> str:
        return self.name

    def match(self, text: str):
        """The grammar's parse of ``text`` (None without grammar or when not a sentence);
        for a grammar without {intent=...} tags, the sentence itself (Grammar.heard)."""
        if self.grammar is None or not text:
            return None
        return self.grammar.heard(text)

    def silent_utterance(self, seconds: float) -> Utterance:
        self.last_rejection = SILENCE
        return Utterance(text="", confidence=0.0, engine=self.name, seconds=seconds)

    # streaming: the engines override _stream_* and keep the audio for their final pass
    def start(self) -> None:
        self._buffer = []
        self._streaming = True
        self._stream_start()

    def feed(self, chunk: np.ndarray) -> str:
        if not self._streaming:
            raise AudioError("feed() was called before start().")
        pcm = as_pcm16(chunk)
        self._buffer.append(pcm)
        return self._stream_feed(pcm)

    def finish(self) -> Utterance:
        if not self._streaming:
            raise AudioError("finish() was called before start().")
        self._streaming = False
        pcm = np.concatenate(self._buffer) if self._buffer else np.zeros(0, np.int16)
        self._buffer = []
        return as_shown(self._stream_finish(pcm))

    def transcribe(self, pcm16k: np.ndarray) -> Utterance:
        pcm = as_pcm16(pcm16k)
        self.last_candidate, self.last_scores = "", {}
        gated = self.gate(pcm)
        # Shown and logged with the article the next word needs; the raw hypothesis is
        # kept in raw_text (asr/display.py).
        return gated if gated is not None else as_shown(self._decode(pcm))

    def gate(self, pcm: np.ndarray) -> Utterance | None:
        """The rejection of audio with nothing to recognise, before any decoding: silence,
        and (with a grammar) sound without voicing, which a grammar would force onto a
        command. None when the audio should be decoded."""
        seconds = len(pcm) / TARGET_RATE
        if is_silent(pcm):
            return self.silent_utterance(seconds)
        if (self.voicing_gate and self.grammar is not None
                and periodic_seconds(pcm) < MIN_VOICED_SECONDS):
            self.last_rejection = NO_SPEECH
            return Utterance(text="", confidence=0.0, engine=self.name, seconds=seconds)
        return None

    def set_grammar(self, grammar) -> list[str]:
        """Switch to a new grammar (e.g. one grown by a taught name); returns unusable words."""
        self.grammar = grammar
        return []

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # for the engines
    def _stream_start(self) -> None:
        pass

    def _stream_feed(self, pcm: np.ndarray) -> str:
        return ""

    def _stream_finish(self, pcm: np.ndarray) -> Utterance:
        return self.transcribe(pcm)

    def _decode(self, pcm: np.ndarray) -> Utterance:
        raise NotImplementedError
