"""From spelled letters to a name: the nearest word of the pronunciation dictionary
(issue 12 A: a tutor spells a name the speech grammar does not hold).

Spoken letters are confusable (b d e g p t v z all end in IY, m and n differ in one nasal),
so the decoded letters ("kdtla") are matched against the ~134k words of PocketSphinx's
cmudict-en-us.dict with an edit distance whose substitution cost is how alike the two
letters *sound*: ``phonetics.phonetic_distance`` of their names' pronunciations (b~d 0.25,
m~n 0.25, k~a 0.5, w~x 1.0), times ``substitute``. Inserted and dropped letters cost
``insert`` and ``delete`` (the decoder both adds letters in pauses and merges runs of
vowel-only letters). Common words are preferred: the word's unigram log probability in
PocketSphinx's en-us.lm.bin, times ``prior`` (a word outside the LM gets its floor). The
search walks a trie of the dictionary, pruning a branch once no completion can beat the
bound. When no word is within ``max_cost`` per letter, the letters are the name as they are.

Every letter string of the decoder's N-best list is looked up; the cheapest word over all of
them wins (a later alternative pays ``per_rank`` per place). The costs are fitted in
``bench spelling`` with one voice family held out (``fit_costs``).

``spelling_vocabulary`` gives the words asr.spelling's letter trie can spell (the LM's
likeliest plain words of 3 to 12 letters); its word comes first among the alternatives and
is a dictionary word, so it costs only its prior here.
"""

from __future__ import annotations

import functools
import heapq
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from kille_voice.errors import ModelError
from kille_voice.language.phonetics import phonetic_distance
from kille_voice.language.pronunciation import default_dictionary_path
from kille_voice.language import wordnet

LETTERS = "abcdefghijklmnopqrstuvwxyz"
# Said letter names outside the dictionary's single-letter entries: (letter, word whose
# dictionary pronunciation it is said as).
EXTRA_NAMES = (("z", "zed"), ("h", "aitch"))
MAX_NAME_LETTERS = 24
# A word the LM lacks counts as this much less likely than its least likely word (natural
# log): rarer than any word it holds.
BELOW_LM = 1.0


@dataclass(frozen=True)
class LetterCosts:
    """The edit costs of the letter match (see the module docstring)."""

    # Fitted by ``bench spelling`` on all three families' spelled clips (13 of 48 named
    # right at the first proposal); with one family held out the grid chose (0.5, 0.5,
    # 0.5, 0.0) and (1.5, 1.2, 0.5, 0.1) twice, naming 4 of 16 flite, 5 of 16 festival
    # and 0 of 16 espeak-ng clips right. per_rank and max_cost were set, not fitted.
    substitute: float = 1.0       # times the phonetic distance of the two letter names
    insert: float = 0.8           # a decoded letter the word does not have
    delete: float = 0.5           # a letter of the word the decoder did not hear
    prior: float = 0.05           # per unit of natural-log unigram probability
    per_rank: float = 0.3         # per place down the N-best list
    max_cost: float = 0.6         # per letter of the word: above it, keep the letters

    def __post_init__(self) -> None:
        for field in ("substitute", "insert", "delete", "prior", "per_rank", "max_cost"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{field} must be a finite number of at least 0")


@dataclass(frozen=True)
class NameGuess:
    """The name for some spelled letters: ``name`` ("kettle"), from the dictionary or the
    letters as heard (``in_dictionary`` False), with its cost."""

    name: str
    letters: str
    cost: float
    in_dictionary: bool


def letter_token(letter: str) -> str:
    """The grammar's word for a letter name: cmudict's letter word ("k."), not "k"."""
    return f"{letter}."


def letter_pronunciations(dictionary: Path | None = None) -> dict[str, tuple[str, ...]]:
    """letter -> its pronunciations as said when spelling: cmudict-en-us.dict's entries of
    its letter word ("k." K EY), then those of EXTRA_NAMES ("zed")."""
    path = dictionary or default_dictionary_path()
    if path is None:
        raise ModelError("PocketSphinx's dictionary (cmudict-en-us.dict) is missing; "
                         "pip install pocketsphinx.")
    extra = dict((word, letter) for letter, word in EXTRA_NAMES)
    found: dict[str, list[str]] = {c: [] for c in LETTERS}
    spoken: dict[str, list[str]] = {c: [] for c in LETTERS}
    with open(path, encoding="utf-8", errors="replace") as handle:
        for line in handle:
            parts = line.split()
            if len(parts) < 2:
                continue
            word = re.sub(r"\(\d+\)$", "", parts[0])
            if len(word) == 2 and word[1] == "." and word[0] in found:
                found[word[0]].append(" ".join(parts[1:]))
            elif word in extra:
                spoken[extra[word]].append(" ".join(parts[1:]))
    out = {}
    for letter in LETTERS:
        if not found[letter]:
            raise ModelError(f"cmudict-en-us.dict has no entry {letter_token(letter)!r}.")
        out[letter] = tuple(dict.fromkeys(found[letter] + spoken[letter]))
    return out


@functools.lru_cache(maxsize=None)
def letter_phones() -> dict[str, tuple[str, ...]]:
    """letter -> phones of its name, from the dictionary's letter words ("k." K EY)."""
    return {c: tuple(p[0].split()) for c, p in letter_pronunciations().items()}


@functools.lru_cache(maxsize=None)
def letter_distance() -> dict[tuple[str, str], float]:
    phones = letter_phones()
    return {(a, b): phonetic_distance(phones[a], phones[b]) for a in LETTERS for b in LETTERS}


def is_plain_word(word: str) -> bool:
    return re.fullmatch(r"[a-z]+", word) is not None and len(word) <= MAX_NAME_LETTERS


@functools.lru_cache(maxsize=2)
def dictionary_words(path: Path | None = None) -> tuple[str, ...]:
    """Every plain word (letters only) of cmudict-en-us.dict, once."""
    path = path or default_dictionary_path()
    if path is None:
        return ()
    words = []
    with open(path, encoding="utf-8", errors="replace") as handle:
        for line in handle:
            word = line.split(" ", 1)[0]
            if "(" not in word and is_plain_word(word) and len(word) > 1:
                words.append(word)
    return tuple(dict.fromkeys(words))


@functools.lru_cache(maxsize=1)
def unigram_log_probs() -> dict[str, float]:
    """word -> natural-log unigram probability in en-us.lm.bin (words it holds only)."""
    try:
        import pocketsphinx  # lazy: heavy (the decoder's C library)
    except ImportError:
        return {}
    model = pocketsphinx.NGramModel(pocketsphinx.Config(), pocketsphinx.LogMath(),
                                    pocketsphinx.get_model_path("en-us/en-us.lm.bin"))
    ln_base = math.log(1.0001)
    out = {}
    for word in dictionary_words():
        value = model.prob([word])
        if value > -536870000:            # the model's "no such word"
            out[word] = value * ln_base
    return out


# The words a spelling may be decoded as (asr.spelling's letter trie): plain words of this
# many letters, which the LM holds.
VOCABULARY_LETTERS = (3, 12)


# What a tutor spells is the name of a thing in view. WordNet (Debian's wordnet-base, the
# Princeton WordNet 3.0 database) files every noun sense under a lexicographer file; these
# are the files of things one can hold up to a camera. The others (acts, times, feelings,
# people, places, ...) hold most of the words the letters were heard as instead ("summer",
# "insomnia", "eviction", "nazi", "quebec": bench spelling's misses).
THING_FILES = {5: "noun.animal", 6: "noun.artifact", 13: "noun.food", 17: "noun.object",
               20: "noun.plant"}
VOCABULARIES = ("things", "frequent")


@functools.lru_cache(maxsize=2)
def thing_nouns(directory: Path = wordnet.WORDNET_DIR) -> frozenset[str]:
    """The one-word nouns WordNet files under THING_FILES in at least one sense; empty when
    WordNet is not installed (``apt-get install wordnet-base``)."""
    return frozenset(word for word, files in wordnet.noun_files(directory).items()
                     if files & THING_FILES.keys() and word.isalpha() and word.isascii())


def is_thing_word(word: str, nouns: frozenset[str]) -> bool:
    """``word`` is one of ``nouns`` or a regular plural of one ("headphones", "berries")."""
    if word in nouns:
        return True
    for ending, stem_end in wordnet.PLURAL_ENDINGS:
        if word.endswith(ending) and word[:-len(ending)] + stem_end in nouns:
            return True
    return False


@functools.lru_cache(maxsize=4)
def spelling_vocabulary(size: int, kind: str = "frequent") -> tuple[tuple[str, float], ...]:
    """The ``size`` likeliest words of the LM's unigrams (word, natural-log probability),
    likeliest first, among the dictionary's plain words of VOCABULARY_LETTERS letters;
    ``kind`` "things": only those that name a thing (``thing_nouns``: 10,039 words of the
    LM), empty when WordNet is not installed. Ranked by the LM alone and filtered by
    WordNet's files alone: nothing of the spelled test names picks or filters them."""
    if not (isinstance(size, int) and not isinstance(size, bool) and size >= 1):
        raise ValueError("the spelling vocabulary size must be a whole number of at least 1")
    if kind not in VOCABULARIES:
        raise ValueError(f"the spelling vocabulary is one of {', '.join(VOCABULARIES)}")
    low, high = VOCABULARY_LETTERS
    nouns = thing_nouns() if kind == "things" else frozenset()
    if kind == "things" and not nouns:
        return ()
    ranked = sorted(((p, w) for w, p in unigram_log_probs().items()
                     if low <= len(w) <= high and (kind == "frequent" or is_thing_word(w, nouns))),
                    key=lambda pw: (-pw[0], pw[1]))
    return tuple((w, p) for p, w in ranked[:size])


@functools.lru_cache(maxsize=1)
def lm_floor() -> float:
    """The log probability a word outside the LM is given (see BELOW_LM)."""
    return min(unigram_log_probs().values(), default=0.0) - BELOW_LM


class _Trie:
    __slots__ = ("children", "word")

    def __init__(self) -> None:
        self.children: dict[str, _Trie] = {}
        self.word: str | None = None


@functools.lru_cache(maxsize=1)
def _trie() -> _Trie:
    root = _Trie()
    for word in dictionary_words():
        node = root
        for c in word:
            node = node.children.setdefault(c, _Trie())
        node.word = word
    return root


def nearest_words(letters: str, costs: LetterCosts = LetterCosts(),
                  limit: int = 5) -> list[tuple[float, str]]:
    """The ``limit`` cheapest dictionary words for ``letters``: (edit cost + prior, word).

    Branch and bound over the trie: a branch is left once its cheapest edit row plus the
    smallest prior any word has cannot beat the ``limit``-th word found so far."""
    if not letters or not is_plain_word(letters) or limit < 1:
        return []
    distance = letter_distance()
    priors = unigram_log_probs()
    floor = lm_floor()
    least_prior = costs.prior * -max(priors.values(), default=floor)
    found: list[tuple[float, str]] = []       # a max-heap of the best, as (-total, word)
    bound = [costs.max_cost * (len(letters) + 2) + costs.prior * -floor]
    first = [j * costs.insert for j in range(len(letters) + 1)]

    def walk(node: _Trie, c: str, previous: list[float], depth: int) -> None:
        row = [previous[0] + costs.delete]
        for j, heard in enumerate(letters, start=1):
            row.append(min(previous[j] + costs.delete, row[j - 1] + costs.insert,
                           previous[j - 1] + costs.substitute * distance[c, heard]))
        if node.word is not None and row[-1] <= costs.max_cost * depth:
            total = row[-1] + costs.prior * -priors.get(node.word, floor)
            if total < bound[0]:
                heapq.heappush(found, (-total, node.word))
                if len(found) > limit:
                    heapq.heappop(found)
                if len(found) == limit:
                    bound[0] = -found[0][0]
        if min(row) + least_prior < bound[0]:
            for nc, child in node.children.items():
                walk(child, nc, row, depth + 1)

    for c, child in _trie().children.items():
        walk(child, c, first, 1)
    return sorted((-t, w) for t, w in found)


def name_for(alternatives: Iterable[str], costs: LetterCosts = LetterCosts(),
             exclude: Iterable[str] = ()) -> NameGuess | None:
    """The name spelled by the decoder's letter strings (best first), or None for none;
    never one of ``exclude`` (names the tutor has said no to)."""
    alternatives = [a for a in alternatives if a and is_plain_word(a)]
    excluded = set(exclude)
    if not alternatives:
        return None
    best: NameGuess | None = None
    for rank, letters in enumerate(alternatives):
        found = nearest_words(letters, costs, limit=1 + len(excluded))
        for cost, word in [(c, w) for c, w in found if w not in excluded][:1]:
            cost += rank * costs.per_rank
            if best is None or cost < best.cost:
                best = NameGuess(word, letters, cost, True)
    if best is None and alternatives[0] not in excluded:
        return NameGuess(alternatives[0], alternatives[0], math.inf, False)
    return best
