"""One interface in front of both recognisers, and the choice between them.

A ``SpeechEngine`` takes 16 kHz mono int16 audio, whole (``transcribe``) or in chunks
(``start`` / ``feed`` / ``finish``), and returns an ``Utterance``. With a grammar, the text
is either a sentence of the grammar or "" (rejected): neither engine may hand the parser a
command the tutor did not say. ``last_rejection`` says why the last text was "".
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from kille_voice import config
from kille_voice.asr.display import as_shown
from kille_voice.audio.wavio import TARGET_RATE, is_silent, periodic_seconds
from kille_voice.errors import AudioError, ModelError
from kille_voice.messages import Utterance

ENGINES = ("auto", "vosk", "sphinx")

# Why a text came back empty (``SpeechEngine.last_rejection``).
SILENCE = "silence"                  # nothing loud enough: "I didn't hear anything"
NOT_IN_GRAMMAR = "not_in_grammar"    # heard words, but not a sentence of the grammar
LOW_CONFIDENCE = "low_confidence"    # a sentence, but the engine was too unsure of it
NOTHING_RECOGNISED = "nothing"       # the engine returned no words
NO_SPEECH = "no_speech"              # loud, but no voiced (pitched) frames: noise, a cough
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


# --- choosing an engine -----------------------------------------------------------------

def vosk_cache_dir() -> Path:
    return Path.home() / ".cache" / "vosk"


def looks_like_vosk_model(path: Path) -> bool:
    return (path / "am" / "final.mdl").is_file() and (path / "conf").is_dir()


def find_vosk_model(explicit: str | Path | None = None, lang: str = "en") -> Path | None:
    """An installed Vosk model: --vosk-model, KILLE_VOSK_MODEL, models/, Vosk's cache.

    An explicit path (flag or environment) must be a model, else ModelError; the searched
    directories only offer models whose name says they are for ``lang`` (vosk-model-*-en-*).
    """
    for given, origin in ((explicit, "--vosk-model"),
                          (os.environ.get("KILLE_VOSK_MODEL"), "KILLE_VOSK_MODEL")):
        if given:
            path = Path(given)
            if not path.is_dir():
                raise ModelError(f"The Vosk model {path} (from {origin}) does not exist; "
                                 "run `kille-voice models download` or fix the path.")
            if not looks_like_vosk_model(path):
                raise ModelError(f"{path} (from {origin}) is not a Vosk model: am/final.mdl "
                                 "or conf/ is missing; `kille-voice models verify` says more.")
            return path
    for root in (config.models_dir(), vosk_cache_dir()):
        if not root.is_dir():
            continue
        for candidate in sorted(root.iterdir()):
            parts = candidate.name.lower().split("-")
            if lang in parts and candidate.is_dir() and looks_like_vosk_model(candidate):
                return candidate
    return None


BUNDLED = "bundled"     # --acoustic-model value: the model that ships with pocketsphinx


def find_acoustic_model(explicit: str | Path | None = None) -> Path | None:
    """PocketSphinx's acoustic model: --acoustic-model, KILLE_SPHINX_MODEL, else the adapted
    model `kille-voice models adapt` leaves in models/sphinx-adapted; None: the bundled one.

    An explicit path must exist (``SphinxEngine`` then checks its files); "bundled" asks for
    the model that ships with pocketsphinx even when an adapted one is installed.
    """
    from kille_voice.asr.adapt import default_model_dir, read_adaptation

    for given, origin in ((explicit, "--acoustic-model"),
                          (os.environ.get("KILLE_SPHINX_MODEL"), "KILLE_SPHINX_MODEL")):
        if given:
            if str(given) == BUNDLED:
                return None
            path = Path(given)
            if not path.is_dir():
                raise ModelError(f"The acoustic model {path} (from {origin}) does not exist; "
                                 "make one with `kille-voice models adapt` or fix the path.")
            return path
    adapted = default_model_dir()
    return adapted if read_adaptation(adapted) is not None else None


def open_engine(kind: str = "auto", grammar=None, vosk_model: str | Path | None = None,
                acoustic_model: str | Path | None = None, **settings) -> EngineBase:
    """A ready engine: "vosk", "sphinx", or "auto" (Vosk if an English model is installed,
    else PocketSphinx: with the tutor's adapted model when there is one, else the
    US-English model that ships with pocketsphinx)."""
    if kind not in ENGINES:
        raise ModelError(f"Unknown speech engine {kind!r}; use one of {', '.join(ENGINES)}.")
    if kind == "auto":
        model = find_vosk_model(vosk_model)
        kind = "vosk" if model is not None else "sphinx"
        vosk_model = model
    if kind == "vosk":
        from kille_voice.asr.vosk_engine import VoskEngine

        model = find_vosk_model(vosk_model)
        if model is None:
            raise ModelError("No English Vosk model is installed; run `kille-voice models "
                             "download`, or pass --vosk-model DIR, or use --engine sphinx.")
        return VoskEngine(model, grammar=grammar, **settings)
    from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings

    model = find_acoustic_model(acoustic_model)
    if model is not None and "settings" not in settings:
        settings["settings"] = SphinxSettings(acoustic_model=str(model))
    return SphinxEngine(grammar=grammar, **settings)
