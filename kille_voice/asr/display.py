"""Recognised text as it is shown and logged: "a" or "an" as the next word needs.

The grammar offers both articles before every object name (a tutor may say either, and
PocketSphinx cannot tell the reduced vowels apart reliably), so the recogniser returns
"this is an cup" as readily as "this is a cup". The meaning is the same; the text shown
and logged is fitted to the next word, and the recogniser's own hypothesis is kept in
``Utterance.raw_text``.

The choice follows the sound of the next word, by spelling: a vowel letter takes "an",
except the letters that are said with a leading "y" or "w" sound (unit, user, euro, one,
once); a few silent-h words take "an" (hour, honest, honour, heir). Tried and dropped:
looking the word up in the pronunciation dictionary, which ties display text to the
acoustic model that happens to be loaded and is slower than the rule for the same answers
on every object name the grammar holds.
"""

from __future__ import annotations

import dataclasses
import re

from kille_voice.messages import Utterance

# Vowel letters said with a consonant sound first: "a unicorn", "a one-off".
_CONSONANT_SOUND = re.compile(r"^(uni|use|usu|uti|ure|eu|ewe|one\b|once|ubiq|uk\b|ufo)", re.I)
# Consonant letters said with a vowel sound first: "an hour".
_VOWEL_SOUND = re.compile(r"^(hour|honest|honou?r|heir)", re.I)
_WORD = re.compile(r"\S+")


def takes_an(word: str) -> bool:
    """Whether ``word`` is said starting with a vowel sound (so it takes "an")."""
    letters = word.lstrip("\"'([")
    if not letters:
        return False
    if _VOWEL_SOUND.match(letters):
        return True
    if _CONSONANT_SOUND.match(letters):
        return False
    return letters[0].lower() in "aeiou"


def fit_articles(text: str) -> str:
    """``text`` with every "a"/"an" that has a next word fitted to it; spacing kept."""
    tokens = list(_WORD.finditer(text))
    if len(tokens) < 2:
        return text
    pieces, last = [], 0
    for token, following in zip(tokens, tokens[1:]):
        word = token.group()
        if word.lower() in ("a", "an"):
            article = "an" if takes_an(following.group()) else "a"
            if word[0].isupper():
                article = article.capitalize()
            pieces.append(text[last:token.start()])
            pieces.append(article)
            last = token.end()
    pieces.append(text[last:])
    return "".join(pieces)


def as_shown(utterance: Utterance) -> Utterance:
    """The utterance with its text fitted for display; the raw hypothesis in ``raw_text``.

    Unchanged (and ``raw_text`` left "") when fitting changes nothing. The word list stays
    the recogniser's, with its confidences.
    """
    fitted = fit_articles(utterance.text)
    if fitted == utterance.text:
        return utterance
    return dataclasses.replace(utterance, text=fitted, raw_text=utterance.raw_text or utterance.text)
