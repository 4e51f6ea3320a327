"""Hearing a name spelled letter by letter ("k e double t l e"), for names the grammar
does not hold (issue 12 A).

A second PocketSphinx decoder of its own, with the bundled acoustic model (or the adapted
one the engine uses: the same ``SphinxSettings``) and a grammar of letter names: an
optional carrier ("spelled", "it is spelled", "it's spelled"), then one or more letters,
each optionally "double". Letter pronunciations are cmudict-en-us.dict's own letter words
("a." EY, "k." K EY, "x." EH K S), plus "zed" and "aitch" as British voices say z and h. The engine's grammar decode is not touched; the
dialogue asks for this decode only while it waits for a name (``Agent``).

Before the free loop, the audio is decoded against a letter trie (``letter_trie_fsg``,
TRIE_VOCABULARY words of the LM): a grammar that can only spell real words, so a pause
cannot become a letter and a confusable letter must fit a word. Its word comes first among
the alternatives, the loop's letters second: ``name_for`` weighs both (the trie's word
costs only its prior, so it wins unless the tutor has said no to it), and a name the
vocabulary lacks is still heard through the loop's letters. The trie is built on the first
spelling decode, not at start-up (TRIE_VOCABULARY's figures).

``decode`` gives the letter string of the best path (and of the lattice's next best paths
when ``nbest`` > 1: letters are confusable, and the name is looked up for each; off by
default, see NBEST) and the best path's score per frame minus
the all-phone loop's on the same audio: the normalised score of confidence.py, so that it
can be weighed against the grammar decode's (``spelling_wins``); the trie's path gets its
own (``lexicon_normalised``), and that is the one weighed when the trie found a word.
"""

from __future__ import annotations

import math
import re
import threading
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kille_voice.asr.confidence import normalised_score
from kille_voice.asr.sphinx_engine import SphinxSettings, _log_score, _model_options
from kille_voice.audio.wavio import TARGET_RATE
from kille_voice.errors import ModelError
from kille_voice.language.spelled_names import (LETTERS, VOCABULARIES, letter_pronunciations,
                                                letter_token, spelling_vocabulary, thing_nouns)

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
# The letter trie (``letter_trie_fsg``): a grammar that can only spell the TRIE_VOCABULARY
# likeliest words of the LM (``spelled_names.spelling_vocabulary``), decoded before the free
# loop, whose letters stay the fallback for names the vocabulary lacks. Measured on the 48
# clips of voices/spelled/ (load 2-3 on the shared 2 cores, trie decode alone, word right
# when it is the name): 5k words (12.7k states) 0.75 s a clip, 5-7 of 48 right (most
# names are not among the 5k); 20k words (48k states, 390 MB peak) 2.8-3.5 s a clip, 25-26
# of 48; all 65k words: over 10 s a clip, dropped as too slow for a turn. Chosen per
# fold by the two training families: 20k over 5k and weighted (TRIE_WEIGHT 0.5: flite 8,
# festival 11, espeak-ng 7) over uniform (8, 11, 6) in each fold (a tie in one). Wider beams
# (1e-80) gave 27 of 48 but 4.7 s a clip; maxhmmpf 2000 saved nothing. The trie's word
# insertion penalty (0.01, its own decoder) beat the loop's 1e-4 (3/3/4 against 3/2/2 of
# 5k words) and 0.65 (3/3/3): the lexicon, not the penalty, keeps pauses from turning into
# letters. Building it (its decoder, the vocabulary and the grammar): 0.9 s of CPU on the
# first spelling turn. Through bench spelling's lessons, held out by family: 21 of 48 right
# (9 before), 0 wrong stored; 24 of 48 since the choice weighs the trie's own score
# (SPELLING_MARGIN); a spelling decode takes 2.7-2.9 s of CPU on average (0.26 s for the
# loop alone), which is the price: see the bench's docstring.
# Since 2026-12-17 the trie's words are those of the LM that WordNet files as things
# (``spelled_names.thing_nouns``: animals, artifacts, food, natural objects, plants; all
# 10,039 of them, TRIE_VOCABULARY caps nothing), chosen on the 48 clips of voices/spelled/
# against the 20k likeliest words: the trie's word was the name in 30 of 48 clips (flite 8,
# festival 12, espeak-ng 10) against 26 (8, 11, 7) (load 2.8-3.3; CPU per decode about the
# same under that load). Through bench spelling's lessons 24 -> 28 of 48 right, and on
# voices/spelled_heldout/ (48 other names written blind, scored once the choice was made:
# bench spelling --set heldout) 18 -> 25 of 48; a decode 2.8 s of CPU instead of 5.0 at
# the same load. Without WordNet installed it falls back to "frequent".
TRIE_SEARCH = "kille_spelling_trie"
TRIE_VOCABULARY = 20_000
TRIE_VOCABULARY_KIND = "things"
TRIE_WEIGHT = 0.5
TRIE_DECODER_OPTIONS = {"bestpath": False, "wip": 0.01, "silprob": 0.5}
# Tried on the trie and dropped (2026-12-16, load 5-8 on the shared 2 cores):
# - its lattice's N best paths as further words (the vocabulary words among the first 30
#   paths, up to 4): cheap to list, but through bench spelling's lessons (simulated from
#   the same decodes, which reproduce the bench's 8/10/6 per fold) 24 of 48 right as
#   without, none at a second proposal: the next path's word is another wrong one
#   ("hummer", "eller", then "hammer"; "par", "bar", "dar" for "pear"), and the denied
#   word's nearest spelling ("summer") still comes first. A decode took about 1 s more
#   CPU (2.5 -> 3.7 s, at load 8 against 5: partly the load).
# - the learn clip ("this is a kettle", the name said) as a second opinion (2026-12-17): its
#   audio decoded against "[this|that|it] [is] [a|an|the|called] <word>" with the words
#   the spelling gave (the trie's word and up to 5 of its lattice's next ones, and the 5
#   nearest words to the loop's letters). The right name is among them in only 5 of the
#   22 clips whose trie word is wrong, and the spoken pass chose it in 1 (festival's
#   stapler), while it turned 3 right trie words wrong ("hemmer", "scapegoats",
#   "assertive"): the spoken name alone is no better than the spelling, as the free
#   naming of the README's Speech section found.
# - fillprob 0.1 (fillers between letters) on the 24 noisy clips: 10 right, as without;
#   remove_noise or cmn "batch" on flite's 8 noisy clips: the same words, 0 of 8 right.
# The misses are the letters as heard: flite's noisy clips said again clean (with the
# same voices and carriers, rendered by make_spelled.py's code for the check only) give 6
# of 8 right (stapler is outside the vocabulary, pear is heard as "pair"), and without the
# carrier but still noisy 1 of 8: the noise, not the voice or "spelled", makes the model
# hear f for s and w, n for m (bench spelling's docstring has the breakdown).


@dataclass(frozen=True)
class SpelledLetters:
    """What the spelling decoder heard: letter strings best first ("kettle", "kettde"),
    the free loop's normalised score (its path minus the phone loop, per frame; the trie's
    when the loop heard no letters) and the letter trie's word with its own normalised
    score (against the same phone loop)."""

    alternatives: tuple[str, ...]
    normalised: float
    text: str = ""                   # the best path as decoded ("spelled k e double t ...")
    lexicon_word: str = ""           # the letter trie's word ("" when off or none)
    lexicon_normalised: float = -math.inf   # the trie path's normalised score (-inf: none)

    @property
    def letters(self) -> str:
        return self.alternatives[0] if self.alternatives else ""

    @property
    def choice_normalised(self) -> float:
        """The score ``spelling_wins`` weighs against the grammar's: the trie's when it
        found a word (it spells only real words, so it tells a spelling from a spoken
        answer better than the loop, which fits letters to anything: SPELLING_MARGIN's
        figures), else the free loop's."""
        return self.lexicon_normalised if self.lexicon_word else self.normalised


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

    def __init__(self, settings: SphinxSettings = SphinxSettings(), nbest: int = NBEST,
                 vocabulary_size: int = TRIE_VOCABULARY,
                 vocabulary_kind: str = TRIE_VOCABULARY_KIND):
        if not 1 <= nbest <= 50:
            raise ValueError("nbest must be between 1 and 50")
        if not (isinstance(vocabulary_size, int) and 0 <= vocabulary_size <= 200_000):
            raise ValueError("vocabulary_size must be a whole number from 0 (no letter trie) "
                             "to 200000")
        if vocabulary_kind not in VOCABULARIES:
            raise ValueError(f"vocabulary_kind must be one of {', '.join(VOCABULARIES)}")
        self.nbest = nbest
        self.vocabulary_size = vocabulary_size
        # "things" needs WordNet (wordnet-base); without it, the LM's likeliest words
        self.vocabulary_kind = vocabulary_kind if vocabulary_kind == "frequent" or \
            thing_nouns() else "frequent"
        self._settings = settings
        self._decoder = _letter_decoder(settings, DECODER_OPTIONS)
        try:
            self._decoder.add_jsgf_string(SPELLING_SEARCH, spelling_jsgf())
        except RuntimeError as exc:
            raise ModelError(f"PocketSphinx cannot build the spelling grammar ({exc}).") \
                from None
        # The letter trie's decoder is made on the first decode (``_trie_decoder``).
        self._trie = None
        self.trie_build_seconds: float | None = None
        # The engine's padding: the same quiet at both ends, so scores compare.
        rng = np.random.default_rng(0)
        self._pad = (rng.standard_normal(int(settings.pad_seconds * TARGET_RATE))
                     * 32768 * 10 ** (settings.pad_dbfs / 20)).astype(np.int16)
        self._lock = threading.Lock()

    def _trie_decoder(self):
        """The decoder of the letter trie, built on first use (0.9 s of CPU for 20k
        words, see TRIE_VOCABULARY) so that start-up never waits for it."""
        if self._trie is None:
            started = time.process_time()
            decoder = _letter_decoder(self._settings, TRIE_DECODER_OPTIONS)
            fsg = letter_trie_fsg(decoder.get_logmath(), self._settings.language_weight,
                                  self.vocabulary(), TRIE_WEIGHT)
            try:
                decoder.add_fsg(TRIE_SEARCH, fsg)
            except RuntimeError as exc:
                raise ModelError(f"PocketSphinx cannot build the letter trie ({exc}).") \
                    from None
            self._trie = decoder
            self.trie_build_seconds = time.process_time() - started
        return self._trie

    def vocabulary(self) -> tuple[tuple[str, float], ...]:
        """The words the letter trie can spell, with their LM log probabilities."""
        return spelling_vocabulary(self.vocabulary_size, self.vocabulary_kind) \
            if self.vocabulary_size else ()

    def _run(self, search: str, pcm: np.ndarray, decoder=None):
        decoder = decoder or self._decoder
        decoder.activate_search(search)
        with warnings.catch_warnings():
            # start_stream resets the noise estimate (see SphinxEngine._fresh_utterance).
            warnings.simplefilter("ignore", DeprecationWarning)
            decoder.start_stream()
        decoder.start_utt()
        decoder.process_raw(pcm.tobytes(), full_utt=True)
        decoder.end_utt()
        return decoder.hyp()

    def decode(self, pcm16k: np.ndarray) -> SpelledLetters:
        """The letters spelled in ``pcm16k`` (16 kHz mono int16); empty when none.

        The letter trie's word (when the trie is on and its path reaches a word's end)
        comes first, then the free loop's letters: a name the vocabulary lacks is still
        heard, and the lookup (``name_for``) weighs both."""
        pcm = np.asarray(pcm16k, dtype=np.int16)
        padded = np.concatenate([self._pad, pcm, self._pad])
        frames = max(1.0, len(padded) / TARGET_RATE * _FRAMES_PER_SECOND)
        with self._lock:
            word, trie_text, trie_per_frame = "", "", -math.inf
            if self.vocabulary_size:
                found = self._run(TRIE_SEARCH, padded, self._trie_decoder())
                word = letters_of(found.hypstr) if found is not None else ""
                if word:
                    trie_text = found.hypstr
                    trie_per_frame = _log_score(found.best_score) / frames
            hyp = self._run(SPELLING_SEARCH, padded)
            alternatives = [word] if word else []
            text, per_frame = "", -math.inf
            loop_letters = letters_of(hyp.hypstr) if hyp is not None else ""
            if loop_letters:
                text = hyp.hypstr
                per_frame = _log_score(hyp.best_score) / frames
                alternatives.append(loop_letters)
                for other in (self._decoder.nbest() or ()) if self.nbest > 1 else ():
                    if len(alternatives) >= self.nbest + bool(word):
                        break
                    letters = letters_of(other.hypstr) if other is not None else ""
                    if letters:
                        alternatives.append(letters)
            if not alternatives:
                return SpelledLetters((), -math.inf)
            if not text:
                text, per_frame = trie_text, trie_per_frame
            loop = self._run(PHONE_SEARCH, padded)
        loop_per_frame = _log_score(loop.best_score) / frames if loop is not None else 0.0
        # One phone loop for both paths: the trie's decoder scores it the same (its own
        # options change neither the phone loop's penalty nor its silence).
        return SpelledLetters(tuple(dict.fromkeys(alternatives)),
                              normalised_score(per_frame, loop_per_frame), text, word,
                              normalised_score(trie_per_frame, loop_per_frame) if word
                              else -math.inf)


def _letter_decoder(settings: SphinxSettings, options: dict):
    """A decoder of the acoustic model ``settings`` names, whose dictionary holds the
    letter names as said when spelling (``letter_pronunciations``)."""
    try:
        import pocketsphinx  # lazy: heavy (the decoder's C library)
    except ImportError:
        raise ModelError("pocketsphinx is not installed; pip install pocketsphinx.") from None
    _, model, _ = _model_options(settings)
    try:
        decoder = pocketsphinx.Decoder(
            samprate=TARGET_RATE, loglevel="FATAL", topn=settings.topn,
            lw=settings.language_weight, lm=None, **options, **model)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"PocketSphinx could not load its model for spelling ({exc}).") \
            from None
    try:
        # A search must exist before words can be added to the dictionary.
        decoder.add_allphone_file(PHONE_SEARCH, None)
    except RuntimeError as exc:
        raise ModelError(f"PocketSphinx cannot build its phone loop ({exc}).") from None
    # The letter words are the dictionary's own ("k."); the extra names are added as
    # their further pronunciations ("z.(2)" Z EH D).
    additions = []
    for letter, phones in letter_pronunciations().items():
        token = letter_token(letter)
        for n, said in enumerate(phones[1:], start=2):
            if decoder.lookup_word(f"{token}({n})") is None:
                additions.append((f"{token}({n})", said))
    for i, (word, phones) in enumerate(additions):
        decoder.add_word(word, phones, update=i == len(additions) - 1)
    return decoder


def letter_trie_fsg(logmath, language_weight: float,
                    vocabulary: Sequence[tuple[str, float]], weight: float):
    """A PocketSphinx grammar that can only spell the words of ``vocabulary`` ((word,
    natural-log unigram probability) pairs): a prefix trie whose states are the prefixes
    and whose arcs are letter words ("k."); a doubled letter may also be said "double k.";
    an optional carrier ("spelled", "it is spelled", "it's spelled") comes first, and
    every word's end has an empty arc to the one final state.

    An arc's log probability is ``weight`` times log(subtree mass / parent's mass) (the
    end arc: the word's own mass over its node's), so a path's total is ``weight`` times
    its word's unigram log probability; weight 0 makes every arc free."""
    import pocketsphinx  # lazy: heavy (the decoder's C library); the caller has loaded it

    children: list[dict[str, int]] = [{}]
    own = [0.0]              # probability of the word ending at a node
    mass = [0.0]             # probability of every word below a node, its own included
    for word, logp in vocabulary:
        p = math.exp(logp)
        node = 0
        mass[0] += p
        for c in word:
            nxt = children[node].get(c)
            if nxt is None:
                nxt = len(children)
                children[node][c] = nxt
                children.append({})
                own.append(0.0)
                mass.append(0.0)
            node = nxt
            mass[node] += p
        own[node] += p
    nodes = len(children)
    doubles = [(n, c) for n in range(nodes) for c, k in children[n].items()
               if c in children[k]]
    start, final, it_state, is_state = nodes, nodes + 1, nodes + 2, nodes + 3
    fsg = pocketsphinx.FsgModel("kille_letter_trie", logmath, language_weight,
                                nodes + 4 + len(doubles))
    word_ids: dict[str, int] = {}

    def wid(token: str) -> int:
        if token not in word_ids:
            word_ids[token] = fsg.word_add(token)
        return word_ids[token]

    def logp(ratio: float) -> int:
        return int(logmath.ln_to_log(math.log(ratio)) * language_weight * weight) \
            if weight else 0

    fsg.set_start_state(start)
    fsg.set_final_state(final)
    fsg.null_trans_add(start, 0, 0)
    fsg.trans_add(start, it_state, 0, wid("it"))
    fsg.trans_add(it_state, is_state, 0, wid("is"))
    fsg.trans_add(is_state, 0, 0, wid("spelled"))
    fsg.trans_add(start, is_state, 0, wid("it's"))
    fsg.trans_add(start, 0, 0, wid("spelled"))
    for n in range(nodes):
        for c, k in children[n].items():
            fsg.trans_add(n, k, logp(mass[k] / mass[n]), wid(letter_token(c)))
        if own[n] > 0:
            fsg.null_trans_add(n, final, logp(own[n] / mass[n]))
    for i, (n, c) in enumerate(doubles):
        said_double, twice = nodes + 4 + i, children[children[n][c]][c]
        fsg.trans_add(n, said_double, logp(mass[twice] / mass[n]), wid("double"))
        fsg.trans_add(said_double, twice, 0, wid(letter_token(c)))
    return fsg


# The rule between the grammar decode and the spelling decode of one turn while a name is
# asked for: the letters win when the grammar decode gave no sentence, or when their
# normalised score (``SpelledLetters.choice_normalised``: the letter trie's path when it
# found a word, else the free loop's) beats the grammar sentence's by more than this (per
# frame; negative: a letter path carries its word insertion penalties, so it scores lower
# than a grammar sentence on the same audio). Fitted by ``bench spelling`` as the midpoint
# between the highest answer sentence the grammar accepted (yes, no, "I meant a box", ... of
# voices/known/ and make_fixtures.py's espeak-ng clips) and the next spelled clip above it:
# -0.36 on all three families (this value; 2026-12-16). With one family held out: -0.36
# (tuned on festival + espeak-ng) took 0 of 25 accepted flite answers and 14 of 16 flite
# spellings; -0.36 (flite + espeak-ng) 0 of 29 festival answers, 14 of 16 spellings; -7.688
# (flite + festival) 10 of 63 espeak-ng answers, 14 of 16 spellings: espeak-ng's short
# answers ("yes", "no") score close to letters, and a rule fitted without them lets some
# through. Weighing the free loop's score instead (-2.874 on all families) took 15 of those
# 63 and gave 21 right lessons of 48 held out, against 24 (bench spelling's docstring).
SPELLING_MARGIN = -0.36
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
    return spelled.choice_normalised - grammar > margin
