"""Catching mishearings before they reach the store (issue 4 §2-3, thesis section 6.1).

The thesis's Sphinx plugin gave every grammar result the same probability, so a misheard
"boss" was stored as readily as a clear "box". Here the policy asks first when the name was
heard with low confidence ("Did you say box?") or when a new name sounds like one it already
knows ("Did you mean box?"). Later repairs (merge, rename) live in the policy itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.language.phonetics import sounds_like
from kille_voice.language.pronunciation import default_pronouncer
from kille_voice.messages import Utterance


@dataclass(frozen=True)
class NameCheck:
    """Why a heard name needs confirming, and what to ask about.

    kind "heard": the name itself was heard unclearly; ask "Did you say <name>?".
    kind "similar": a new name sounds like the known ``suggestion``; ask "Did you mean it?".
    kind "typo": as "similar", but the name was typed and is no English word while its
    spelling is close to the suggestion's ("boox" for "box"): a no then asks for the name
    again instead of learning the typo (issue 15).
    """

    kind: str
    name: str
    suggestion: str
    confidence: float


def name_confidence(utterance: Utterance, name: str) -> float:
    """The engine's confidence in the words of ``name`` (their minimum).

    Looks for the name's words as the last matching run in the utterance; falls back to the
    utterance's overall confidence when the engine gave no word timings (typed text: 1.0).
    """
    wanted = name.lower().split()
    words = [w for w in utterance.words if w.text]
    texts = [w.text.lower() for w in words]
    for start in range(len(texts) - len(wanted), -1, -1):
        if texts[start:start + len(wanted)] == wanted:
            return min(w.confidence for w in words[start:start + len(wanted)])
    return float(utterance.confidence)


def check_name(name: str, utterance: Utterance, known: Sequence[str],
               settings: DialogueSettings, vocabulary: Sequence[str] = ()) -> NameCheck | None:
    """A reason to confirm ``name`` before storing it, or None when it can be stored.

    ``vocabulary``: the names the grammar starts with (grammars/objects.txt), taught or
    not. A typed name that is a typo of one of them is asked about too: "thats a cuo" was
    learned as "cuo" in an empty store (writer R of tests/data/nlu_heldout). Only a typo,
    not a sound-alike: "boss" is a word, and the tutor may have a boss to show.
    """
    confidence = name_confidence(utterance, name)
    if confidence < settings.confirm_below:
        return NameCheck("heard", name, name, confidence)
    if settings.warn_sounds_like and name not in known:
        others = [k for k in known if k != name]
        similar = sounds_like(name, others) if others else None
        if similar:
            kind = "typo" if utterance.engine == "typed" and is_typo(name, similar) else "similar"
            return NameCheck(kind, name, similar, confidence)
        if utterance.engine == "typed" and name not in vocabulary:
            # By spelling, not by sound: "cuo" sounds nothing like "cup".
            untaught = [v for v in vocabulary if v not in known]
            meant = min(untaught, key=lambda v: _edits(name, v), default=None)
            if meant is not None and 2 * _edits(name, meant) < len(name) and \
                    is_typo(name, meant):
                return NameCheck("typo", name, meant, confidence)
    return None


# A typo is at most this many letters away from the name meant ("boox" - "box": 1).
TYPO_EDITS = 2


def is_typo(name: str, known: str) -> bool:
    """``name`` is no word of the pronunciation dictionary and is spelled within
    ``TYPO_EDITS`` edits of ``known``. "boss" (a word) next to "box" is not a typo: the
    tutor may well have a boss object; "boox" is."""
    if default_pronouncer().lookup(name)[1] == "dictionary":
        return False
    return _edits(name, known) <= TYPO_EDITS


def _edits(a: str, b: str) -> int:
    previous = list(range(len(b) + 1))
    for i, x in enumerate(a, start=1):
        current = [i]
        for j, y in enumerate(b, start=1):
            current.append(min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (x != y)))
        previous = current
    return previous[-1]
