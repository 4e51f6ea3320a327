"""How alike two names sound: an edit distance on their CMU phones.

The dialogue warns when a new name sounds like a known one ("boss" and "box" differ by one
phone: "Did you mean box?"); the pronunciations come from ``pronunciation``.
"""

from __future__ import annotations

from typing import Iterable, Sequence

from kille_voice.language.pronunciation import VOWELS, pronunciation, spoken_words

# Phones of one manner of articulation are easy to confuse; a swap within a class costs
# half a swap across classes.
PHONE_CLASSES = (VOWELS, frozenset("P B T D K G".split()),
                 frozenset("F V TH DH S Z SH ZH HH".split()), frozenset("CH JH".split()),
                 frozenset("M N NG".split()), frozenset("L R W Y".split()))
SOUNDS_LIKE_THRESHOLD = 0.3     # boss~box 0.25, cap~cup 0.17; book~box 0.38, car~cap 0.5


def phonetic_distance(a: str | Sequence[str], b: str | Sequence[str]) -> float:
    """0 (same sounds) .. 1 (nothing alike): edit distance on phones, divided by the
    longer pronunciation; a swap within a phone class costs half. Strings are words."""
    pa = pronunciation(a) if isinstance(a, str) else tuple(a)
    pb = pronunciation(b) if isinstance(b, str) else tuple(b)
    if not pa and not pb:
        return 0.0
    if not pa or not pb:
        return 1.0
    previous = [float(j) for j in range(len(pb) + 1)]
    for i, x in enumerate(pa, start=1):
        current = [float(i)]
        for j, y in enumerate(pb, start=1):
            current.append(min(previous[j] + 1, current[j - 1] + 1,
                               previous[j - 1] + _swap_cost(x, y)))
        previous = current
    return previous[-1] / max(len(pa), len(pb))


def _swap_cost(x: str, y: str) -> float:
    if x == y:
        return 0.0
    if any(x in c and y in c for c in PHONE_CLASSES):
        return 0.5
    return 1.0


def sounds_like(name: str, candidates: Iterable[str],
                threshold: float = SOUNDS_LIKE_THRESHOLD) -> str | None:
    """The candidate that sounds most like ``name`` (within ``threshold``), else None.
    A candidate spelled the same as ``name`` is not a sound-alike: it is the name itself."""
    own = " ".join(spoken_words(name))
    best, best_distance = None, threshold
    for candidate in candidates:
        if " ".join(spoken_words(candidate)) == own:
            continue
        distance = phonetic_distance(own, candidate)
        if distance <= best_distance and (best is None or distance < best_distance):
            best, best_distance = candidate, distance
    return best
