"""A typed sentence with typos -> the grammar sentence it was probably meant to be.

"thsi is a bok" -> "this is a book", so the dialogue can ask "Did you mean 'this is a
book'?" (issue 15). Each word the grammar does not have is replaced by grammar words
within a small edit distance (Damerau-Levenshtein: a swapped pair of letters is one edit,
and a doubled letter typed once, "bok" for "book", half of one); the corrected sentences
are tried cheapest first, and the first one that is a sentence of the grammar is the
suggestion. Text that needs no correction, or has too many unknown words, or no correction
that makes a grammar sentence, gives None.

Tried and dropped: nearest grammar sentence by character trigrams over every sentence of
the grammar (the sentences grow with the square of the names taught, and "the cup is near
the bok" had a dozen near ties that differ in a name).
"""

from __future__ import annotations

import heapq
import itertools

from kille_voice.language.grammar import Grammar
from kille_voice.language.names import normalize_words

MAX_UNKNOWN_WORDS = 3
MAX_WORDS = 20
CANDIDATES_PER_WORD = 3
MAX_TRIES = 64
DOUBLED_LETTER = 0.5


def word_distance(typed: str, word: str) -> float:
    """Edits from ``typed`` to ``word``; a letter typed once where ``word`` doubles it
    costs DOUBLED_LETTER, a swapped pair of neighbours one edit."""
    n, m = len(typed), len(word)
    d = [[0.0] * (m + 1) for _ in range(n + 1)]
    for i in range(n + 1):
        d[i][0] = float(i)
    for j in range(m + 1):
        d[0][j] = float(j)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            insert = DOUBLED_LETTER if j > 1 and word[j - 1] == word[j - 2] else 1.0
            best = min(d[i - 1][j] + 1.0, d[i][j - 1] + insert,
                       d[i - 1][j - 1] + (typed[i - 1] != word[j - 1]))
            if (i > 1 and j > 1 and typed[i - 1] == word[j - 2]
                    and typed[i - 2] == word[j - 1]):
                best = min(best, d[i - 2][j - 2] + 1.0)
            d[i][j] = best
    return d[n][m]


def allowed_edits(word: str) -> float:
    return 1.0 if len(word) <= 4 else 2.0


def suggest(text: str, grammar: Grammar) -> str | None:
    """The grammar sentence ``text`` was probably meant to be, or None."""
    words = normalize_words(text) if isinstance(text, str) else []
    if not words or len(words) > MAX_WORDS or grammar.match(" ".join(words)) is not None:
        return None
    vocabulary = sorted(grammar.vocabulary())
    known = set(vocabulary)
    unknown = [i for i, w in enumerate(words) if w not in known]
    if not unknown or len(unknown) > MAX_UNKNOWN_WORDS:
        return None
    options = []
    for i in unknown:
        typed = words[i]
        scored = sorted((word_distance(typed, v), v) for v in vocabulary
                        if abs(len(v) - len(typed)) <= 2)
        near = [(d, v) for d, v in scored if d <= allowed_edits(typed)][:CANDIDATES_PER_WORD]
        if not near:
            return None
        options.append(near)
    tries = []
    for combination in itertools.product(*options):
        cost = sum(d for d, _ in combination)
        tries.append((cost, tuple(v for _, v in combination)))
    for _, replacement in heapq.nsmallest(MAX_TRIES, tries):
        fixed = list(words)
        for i, value in zip(unknown, replacement):
            fixed[i] = value
        sentence = " ".join(fixed)
        if grammar.match(sentence) is not None:
            return sentence
    return None
