"""Hearing a name spelled letter by letter ("k e double t l e"), for names the grammar
does not hold (issue 12 A).

A second PocketSphinx decoder of its own, with the bundled acoustic model (or the adapted
one the engine uses: the same ``SphinxSettings``) and a grammar of letter names: an
optional carrier ("spelled", "it is spelled", "it's spelled"), then one or more letters,
each optionally "double". Letter pronunciations are cmudict-en-us.dict's own letter words
("a." EY, "k." K EY, "x." EH K S), plus "zed" and "aitch" as British voices say z and h. The engine's grammar decode is not touched; the
dialogue asks for this decode only while it waits for a name (``Agent``).

``decode`` gives the letter string of the best path (and of the lattice's next best paths
when ``nbest`` > 1: letters are confusable, and the name is looked up for each; off by
default, see NBEST) and the best path's score per frame minus
the all-phone loop's on the same audio: the normalised score of confidence.py, so that it
can be weighed against the grammar decode's (``choose_spelling``).
"""

from __future__ import annotations

import math
import re
import threading
import warnings
from dataclasses import dataclass

import numpy as np

from kille_voice.asr.confidence import normalised_score
from kille_voice.asr.sphinx_engine import SphinxSettings, _log_score, _model_options
from kille_voice.audio.wavio import TARGET_RATE
from kille_voice.errors import ModelError
from kille_voice.language.spelled_names import LETTERS, letter_pronunciations, letter_token

SPELLING_SEARCH = "kille_spelling"
PHONE_SEARCH = "kille_spelling_phones"
# Letter strings of the lattice's N best paths. Off (1) by default: building the N-best
# list took 3.5-4 s of CPU on noisy clips (0.2 s for the decode itself), too slow for a turn.
NBEST = 1
# Decoder options of the letter loop. bestpath=True (the lattice's best path, as the engine
# uses) took 6-70 s a clip on a loop of 26 letters; the Viterbi path takes 0.2-0.4 s. The
# default word insertion penalty (0.65) and silence probability (0.005) put letters in the
# pauses between letters ("k e t t l e" as "quepettelobe"); these were chosen by looking
# at the first 12 clips of voices/spelled/ (4 names, all three families: tuned on every
# family, not cross-validated like the margin and the letter costs of bench spelling).
DECODER_OPTIONS = {"bestpath": False, "wip": 1e-4, "silprob": 0.5}
_FRAMES_PER_SECOND = 100


@dataclass(frozen=True)
class SpelledLetters:
    """What the spelling decoder heard: letter strings best first ("kettle", "kettde"),
    and the best path's normalised score (grammar path minus phone loop, per frame)."""

    alternatives: tuple[str, ...]
    normalised: float
    text: str = ""                   # the best path as decoded ("spelled k e double t ...")

    @property
    def letters(self) -> str:
        return self.alternatives[0] if self.alternatives else ""


def spelling_jsgf() -> str:
    letters = " | ".join(letter_token(c) for c in LETTERS)
    return ("#JSGF V1.0;\ngrammar spelling;\n"
            "public <spelling> = [[it is | it's] spelled] <item>+;\n"
            "<item> = <letter> | double <letter>;\n"
            f"<letter> = {letters};\n")


def letters_of(text: str) -> str:
    """The letters a decoded path spells: "spelled k. e. double t. l. e." -> "kettle"."""
    out: list[str] = []
    double = False
    for word in text.split():
        word = re.sub(r"\(\d+\)$", "", word)
        if word == "double":
            double = True
        elif len(word) == 2 and word.endswith(".") and word[0] in LETTERS:
            out.append(word[0] * (2 if double else 1))
            double = False
    return "".join(out)


class SpellingDecoder:
    """Decodes audio against the spelling grammar (see the module docstring).

    One decode at a time (PocketSphinx is not thread-safe): a lock keeps them in turn.
    """

    def __init__(self, settings: SphinxSettings = SphinxSettings(), nbest: int = NBEST):
        if not 1 <= nbest <= 50:
            raise ValueError("nbest must be between 1 and 50")
        try:
            import pocketsphinx  # lazy: heavy (the decoder's C library)
        except ImportError:
            raise ModelError("pocketsphinx is not installed; pip install pocketsphinx.") from None
        self.nbest = nbest
        _, model, _ = _model_options(settings)
        try:
            self._decoder = pocketsphinx.Decoder(
                samprate=TARGET_RATE, loglevel="FATAL", topn=settings.topn,
                lw=settings.language_weight, lm=None, **DECODER_OPTIONS, **model)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"PocketSphinx could not load its model for spelling ({exc}).") \
                from None
        try:
            # A search must exist before words can be added to the dictionary.
            self._decoder.add_allphone_file(PHONE_SEARCH, None)
        except RuntimeError as exc:
            raise ModelError(f"PocketSphinx cannot build its phone loop ({exc}).") from None
        # The letter words are the dictionary's own ("k."); the extra names are added as
        # their further pronunciations ("z.(2)" Z EH D).
        additions = []
        for letter, phones in letter_pronunciations().items():
            token = letter_token(letter)
            for n, said in enumerate(phones[1:], start=2):
                if self._decoder.lookup_word(f"{token}({n})") is None:
                    additions.append((f"{token}({n})", said))
        for i, (word, phones) in enumerate(additions):
            self._decoder.add_word(word, phones, update=i == len(additions) - 1)
        try:
            self._decoder.add_jsgf_string(SPELLING_SEARCH, spelling_jsgf())
        except RuntimeError as exc:
            raise ModelError(f"PocketSphinx cannot build the spelling grammar ({exc}).") \
                from None
        # The engine's padding: the same quiet at both ends, so scores compare.
        rng = np.random.default_rng(0)
        self._pad = (rng.standard_normal(int(settings.pad_seconds * TARGET_RATE))
                     * 32768 * 10 ** (settings.pad_dbfs / 20)).astype(np.int16)
        self._lock = threading.Lock()

    def _run(self, search: str, pcm: np.ndarray):
        self._decoder.activate_search(search)
        with warnings.catch_warnings():
            # start_stream resets the noise estimate (see SphinxEngine._fresh_utterance).
            warnings.simplefilter("ignore", DeprecationWarning)
            self._decoder.start_stream()
        self._decoder.start_utt()
        self._decoder.process_raw(pcm.tobytes(), full_utt=True)
        self._decoder.end_utt()
        return self._decoder.hyp()

    def decode(self, pcm16k: np.ndarray) -> SpelledLetters:
        """The letters spelled in ``pcm16k`` (16 kHz mono int16); empty when none."""
        pcm = np.asarray(pcm16k, dtype=np.int16)
        padded = np.concatenate([self._pad, pcm, self._pad])
        frames = max(1.0, len(padded) / TARGET_RATE * _FRAMES_PER_SECOND)
        with self._lock:
            hyp = self._run(SPELLING_SEARCH, padded)
            if hyp is None or not letters_of(hyp.hypstr):
                return SpelledLetters((), -math.inf)
            text = hyp.hypstr
            per_frame = _log_score(hyp.best_score) / frames
            alternatives = [letters_of(text)]
            for other in (self._decoder.nbest() or ()) if self.nbest > 1 else ():
                if len(alternatives) >= self.nbest:
                    break
                letters = letters_of(other.hypstr) if other is not None else ""
                if letters and letters not in alternatives:
                    alternatives.append(letters)
            loop = self._run(PHONE_SEARCH, padded)
        loop_per_frame = _log_score(loop.best_score) / frames if loop is not None else 0.0
        return SpelledLetters(tuple(alternatives), normalised_score(per_frame, loop_per_frame),
                              text)


# The rule between the grammar decode and the spelling decode of one turn while a name is
# asked for: the letters win when the grammar decode gave no sentence, or when their
# normalised score beats the grammar sentence's by more than this (per frame; negative: the
# letter loop's path carries its word insertion penalty, so it scores lower than a grammar
# sentence on the same audio). Fitted by ``bench spelling`` as the midpoint between the
# highest answer sentence the grammar accepted (yes, no, "I meant a box", ... of
# voices/known/ and make_fixtures.py's espeak-ng clips) and the next spelled clip above it:
# -2.874 on all three families (this value). With one family held out: -2.874 (tuned on
# festival + espeak-ng) took 0 of 25 accepted flite answers and 14 of 16 flite spellings;
# -5.323 (flite + espeak-ng) 0 of 29 festival answers, 12 of 16 spellings; -10.645 (flite +
# festival) 8 of 63 espeak-ng answers, 11 of 16 spellings: espeak-ng's short answers ("yes",
# "no") score close to letters, and a rule fitted without them lets some through.
SPELLING_MARGIN = -2.874
# Fewer letters than this are no spelled name: a short answer ("yes") fits a letter or two
# ("u", "p s") nearly as well as its sentence, and names of one or two letters are rare.
MIN_LETTERS = 3


def spelling_wins(utterance, engine_scores: dict, spelled: SpelledLetters,
                  margin: float = SPELLING_MARGIN) -> bool:
    """Whether a turn is the spelled name ``spelled`` rather than the grammar decode
    ``utterance`` (whose engine's ``last_scores`` are ``engine_scores``)."""
    if len(spelled.letters) < MIN_LETTERS:
        return False
    if not utterance.text:
        return True
    grammar = engine_scores.get("normalised")
    if not isinstance(grammar, (int, float)):
        return False        # a sentence without a comparable score: keep the sentence
    return spelled.normalised - grammar > margin
