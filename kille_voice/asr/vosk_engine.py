"""Vosk (Kaldi) behind the project's engine interface: the primary recogniser.

With a grammar, the recogniser gets the grammar's sentences as Vosk's phrase list, plus
"[unk]" when the model has that word, so speech outside the grammar comes back as [unk]
instead of a forced command. Vosk builds a word graph from the phrases, so it can still
splice words of two phrases into a non-sentence ("what is the book"): every result is checked
with ``Grammar.match`` and a non-sentence is "not understood". Words the model's vocabulary
lacks are silently dropped by Vosk; they are looked up first and reported instead
(``unusable_words``). Vosk raises bare ``Exception``; here that becomes ``ModelError``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kille_voice.asr.engine import (LOW_CONFIDENCE, NOT_IN_GRAMMAR, NOTHING_RECOGNISED,
                                    EngineBase)
from kille_voice.audio.wavio import TARGET_RATE
from kille_voice.errors import ModelError
from kille_voice.messages import Utterance, Word

UNKNOWN_WORD = "[unk]"
MAX_PHRASES = 20000      # beyond this Vosk's graph build takes seconds per grammar change


def looks_like_vosk_model(path: Path) -> bool:
    return (path / "am" / "final.mdl").is_file() and (path / "conf").is_dir()


@dataclass(frozen=True)
class VoskSettings:
    min_confidence: float = 0.5     # mean word confidence below this: rejected
    chunk_samples: int = 4000       # what transcribe() feeds per AcceptWaveform call

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError("min_confidence must be between 0 and 1")
        if self.chunk_samples < 160:
            raise ValueError("chunk_samples must be at least 160 (10 ms)")


class VoskEngine(EngineBase):
    """KaldiRecognizer with a grammar phrase list (or the model's own graph without one)."""

    name = "vosk"

    def __init__(self, model_path: str | Path, grammar=None,
                 settings: VoskSettings = VoskSettings()):
        super().__init__(grammar=None)
        self.settings = settings
        self.model_path = Path(model_path)
        if not self.model_path.is_dir():
            raise ModelError(f"The Vosk model {self.model_path} does not exist; run "
                             "`kille-voice models download` or pass --vosk-model DIR.")
        if not looks_like_vosk_model(self.model_path):
            raise ModelError(f"{self.model_path} is not a complete Vosk model (am/final.mdl or "
                             "conf/ is missing); `kille-voice models verify` says more.")
        try:
            import vosk  # lazy: heavy (Kaldi; loads only when a Vosk engine is built)
        except ImportError:
            raise ModelError("vosk is not installed; pip install vosk.") from None
        vosk.SetLogLevel(-1)
        self._vosk = vosk
        try:
            self._model = vosk.Model(str(self.model_path))
        except Exception:     # vosk raises a bare Exception("Failed to create a model")
            raise ModelError(f"Vosk could not load the model in {self.model_path}; it is "
                             "damaged or incomplete (`kille-voice models verify`).") from None
        self._has_unk = self._model.vosk_model_find_word(UNKNOWN_WORD) >= 0
        self._phrases: list[str] | None = None
        self._recognizer = None
        self.set_grammar(grammar)

    def describe_engine(self) -> str:
        return f"Vosk (model {self.model_path.name})"

    # --- grammar -------------------------------------------------------------------------

    def knows_word(self, word: str) -> bool:
        return self._model.vosk_model_find_word(word) >= 0

    def set_grammar(self, grammar) -> list[str]:
        if grammar is None:
            self.grammar, self.unusable_words, self._phrases = None, [], None
            self._recognizer = self._new_recognizer()
            return []
        unusable = sorted(w for w in grammar.vocabulary() if not self.knows_word(w))
        phrases = [p for p in grammar.phrases()
                   if not any(w in unusable for w in p.split())]
        if len(phrases) > MAX_PHRASES:
            raise ModelError(f"The grammar has {len(phrases)} sentences; Vosk takes at most "
                             f"{MAX_PHRASES} (use PocketSphinx for larger grammars).")
        if not phrases:
            raise ModelError(f"None of the grammar's sentences can be heard with the Vosk "
                             f"model {self.model_path.name}: its vocabulary lacks "
                             f"{', '.join(unusable[:6])}.")
        if self._has_unk:
            phrases.append(UNKNOWN_WORD)
        self.grammar, self.unusable_words, self._phrases = grammar, unusable, phrases
        self._recognizer = self._new_recognizer()
        return unusable

    def _new_recognizer(self):
        try:
            if self._phrases is None:
                rec = self._vosk.KaldiRecognizer(self._model, float(TARGET_RATE))
            else:
                rec = self._vosk.KaldiRecognizer(self._model, float(TARGET_RATE),
                                                 json.dumps(self._phrases, ensure_ascii=False))
            rec.SetWords(True)
        except Exception:
            raise ModelError(f"Vosk could not build a recogniser from the model in "
                             f"{self.model_path}.") from None
        return rec

    # --- decoding ------------------------------------------------------------------------

    def _accept(self, pcm: np.ndarray) -> None:
        try:
            self._recognizer.AcceptWaveform(pcm.tobytes())
        except Exception:
            raise ModelError("Vosk failed while processing audio.") from None

    def _decode(self, pcm: np.ndarray) -> Utterance:
        self._recognizer.Reset()
        step = self.settings.chunk_samples
        results = []
        for i in range(0, len(pcm), step):
            self._accept(pcm[i:i + step])
        results.append(json.loads(self._recognizer.FinalResult()))
        return self._judge(results, len(pcm) / TARGET_RATE)

    def _judge(self, results: list[dict], seconds: float) -> Utterance:
        words: list[Word] = []
        for result in results:
            for w in result.get("result", ()):
                words.append(Word(str(w["word"]), float(w.get("conf", 0.0))))
        text = " ".join(w.text for w in words if w.text != UNKNOWN_WORD).strip()
        heard_unknown = any(w.text == UNKNOWN_WORD for w in words)
        confidence = float(np.mean([w.confidence for w in words])) if words else 0.0
        words_t = tuple(words)
        if not text:
            self.last_rejection = NOT_IN_GRAMMAR if heard_unknown else NOTHING_RECOGNISED
            return Utterance("", words=words_t, confidence=0.0, engine=self.name,
                             seconds=seconds)
        if self.grammar is None:
            self.last_rejection = None
            return Utterance(text, words=words_t, confidence=confidence, engine=self.name,
                             seconds=seconds)
        if heard_unknown or self.match(text) is None:
            # [unk] among the words, or words of two phrases spliced together
            self.last_rejection = NOT_IN_GRAMMAR
            return Utterance("", words=words_t, confidence=confidence, engine=self.name,
                             seconds=seconds)
        if confidence < self.settings.min_confidence:
            self.last_rejection = LOW_CONFIDENCE
            return Utterance("", words=words_t, confidence=confidence, engine=self.name,
                             seconds=seconds)
        self.last_rejection = None
        return Utterance(text, words=words_t, confidence=confidence, engine=self.name,
                         in_grammar=True, seconds=seconds)

    # --- streaming -----------------------------------------------------------------------

    def _stream_start(self) -> None:
        self._recognizer.Reset()
        self._segments: list[dict] = []

    def _stream_feed(self, pcm: np.ndarray) -> str:
        try:
            final = self._recognizer.AcceptWaveform(pcm.tobytes())
        except Exception:
            raise ModelError("Vosk failed while processing audio.") from None
        if final:   # Vosk's own endpointer closed a segment; keep it, show it
            result = json.loads(self._recognizer.Result())
            self._segments.append(result)
            return result.get("text", "")
        partial = json.loads(self._recognizer.PartialResult()).get("partial", "")
        done = " ".join(s.get("text", "") for s in self._segments).strip()
        return " ".join(x for x in (done, partial) if x)

    def _stream_finish(self, pcm: np.ndarray) -> Utterance:
        results = self._segments + [json.loads(self._recognizer.FinalResult())]
        self._segments = []
        gated = self.gate(pcm)
        return gated if gated is not None else self._judge(results, len(pcm) / TARGET_RATE)

    def close(self) -> None:
        # Vosk frees its C objects in __del__; dropping the references lets that happen now.
        self._recognizer = None
        self._model = None
