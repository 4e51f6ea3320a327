"""How every stage spells an object or relation name, and how any text is shown on a terminal.

``clean_name`` is THE normaliser: every name is passed through it before it is stored,
compared or printed (the store, an imported bundle, the command line, the parser). It
refuses what can hide or disguise a name rather than quietly dropping it: "bo\\x07ok" is not
"book" and must not become "bo" either, and a right-to-left override would make a name print
as something else. ``plain_name`` is the lenient spelling for looking things up (it never
raises); ``terminal_text`` escapes any text for printing. ``normalize_words`` reduces typed
and recognised text to the grammar's words ("What's this?" -> what is this), and
``grammar_name`` is ``clean_name`` plus the grammar's rule that a name is words that read back
unchanged from such text (None otherwise, so an odd stored name cannot stop the recogniser).

Tried and dropped: stripping the bad characters silently. It turns "bo\\x07ok" into "book"
and so learns a name the tutor never typed; refusing says what happened. Also dropped: the
grammar's own normaliser with its own limit of 100 characters (until issue 17); a name the
store refuses at 81 characters could still become a grammar word.
"""

from __future__ import annotations

import re
import unicodedata

# One limit for every name everywhere (store, bundle, parser); 80 characters is longer than
# any object name in the thesis's corpus (the longest, "coffee mug lid", is 14).
MAX_NAME_LENGTH = 80

# Bidi embeddings/overrides/isolates and the zero-width characters (ZWSP, ZWNJ, ZWJ, word
# joiner, BOM, Mongolian vowel separator): invisible, or they reorder what is printed.
_INVISIBLE = frozenset(
    [0x200B, 0x200C, 0x200D, 0x2060, 0xFEFF, 0x180E, 0x200E, 0x200F, 0x061C]
    + list(range(0x202A, 0x202F)) + list(range(0x2066, 0x206A)))


# str.split() also splits at \x1c-\x1f and \x85, which are controls: only these separate words.
_PLAIN_SPACE = frozenset(" \t\n\r")


class NameProblem(ValueError):
    """Why a name was refused; ``str()`` is the end of a sentence ("... cannot contain X")."""


def _bad_character(ch: str) -> str | None:
    code = ord(ch)
    if code < 0x20 or 0x7F <= code <= 0x9F:
        return "control characters"
    if 0xD800 <= code <= 0xDFFF:
        return "bytes that are not UTF-8 text"
    if code in _INVISIBLE:
        return "invisible or direction-changing characters"
    if unicodedata.category(ch) in ("Cc", "Cf", "Co", "Cn"):
        return "invisible or unassigned characters"
    return None


def clean_name(value: object, what: str = "name") -> str:
    """NFC, lower case, single spaces; raises NameProblem with one sentence otherwise.

    Ordinary whitespace (space, tab, newline) separates words; any other control, a lone
    surrogate (a non-UTF-8 byte from the shell), DEL, C1 controls, bidi overrides and
    zero-width characters are refused, as is a name longer than MAX_NAME_LENGTH.
    """
    if not isinstance(value, str):
        raise NameProblem(f"A {what} must be text, not {type(value).__name__}.")
    if len(value) > 4 * MAX_NAME_LENGTH:     # before any work on a huge string
        raise NameProblem(f"A {what} can have at most {MAX_NAME_LENGTH} characters.")
    for ch in value:
        if ch in _PLAIN_SPACE:
            continue
        reason = _bad_character(ch)
        if reason is not None:
            raise NameProblem(f"A {what} cannot contain {reason} ({ascii(ch)[1:-1]}).")
    clean = unicodedata.normalize("NFC", " ".join(value.split())).lower()
    if not clean:
        raise NameProblem(f"A {what} cannot be empty.")
    if len(clean) > MAX_NAME_LENGTH:
        raise NameProblem(f"A {what} can have at most {MAX_NAME_LENGTH} characters.")
    return clean


def plain_name(value: object) -> str:
    """``"  Paint  Can "`` -> ``"paint can"``; None -> ``""``; never raises (for lookups)."""
    text = " ".join(str(value or "").split())
    return unicodedata.normalize("NFC", text).lower()


def has_bad_characters(text: str) -> bool:
    """True when ``text`` holds anything ``clean_name`` refuses (besides whitespace)."""
    return any(_bad_character(ch) is not None for ch in text if ch not in _PLAIN_SPACE)


_ESCAPE = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u180e\u200b-\u200f\u202a-\u202e"
                     "\u2060-\u2069\ufeff\ud800-\udfff]")


def terminal_text(value: object) -> str:
    """``value`` as text safe for a terminal: controls, bidi and zero-width as \\x.. escapes.

    Newlines and tabs are kept (messages have lines); an escape sequence such as "\\x1b[31m"
    prints as the letters "\\x1b[31m" and colours nothing.
    """
    return _ESCAPE.sub(lambda m: ascii(m.group())[1:-1], str(value))


# Typed and recognised text is reduced to the grammar's form: "What's this?" -> what is this.
CONTRACTIONS = {
    "what's": "what is", "that's": "that is", "it's": "it is", "this's": "this is",
    "where's": "where is", "here's": "here is", "there's": "there is", "i'm": "i am",
    "don't": "do not", "didn't": "did not", "doesn't": "does not", "isn't": "is not",
    "aren't": "are not", "wasn't": "was not", "can't": "cannot", "i've": "i have",
    "you've": "you have", "what're": "what are", "where're": "where are", "who's": "who is",
    "let's": "let us", "good-bye": "good bye",
    # Dialect and the rest of the negatives ("that ain't right": writer AP, tuned on).
    "ain't": "is not", "weren't": "were not", "won't": "will not", "haven't": "have not",
    "hasn't": "has not", "wouldn't": "would not", "couldn't": "could not",
    "shouldn't": "should not", "where'd": "where did",
    # The same typed without the apostrophe; none of these is a word of its own.
    "whats": "what is", "thats": "that is", "wheres": "where is", "heres": "here is",
    "didnt": "did not", "dont": "do not", "isnt": "is not", "aint": "is not",
}
_APOSTROPHES = str.maketrans({"\u2019": "'", "\u2018": "'", "\u02bc": "'", "`": "'"})
_NOT_WORD = re.compile(r"[^\w'\-]+")
_NAME_WORD = re.compile(r"^[\w][\w'\-]*$")


def normalize_words(text: str) -> list[str]:
    """Lower-case words without punctuation, contractions spelled out."""
    text = unicodedata.normalize("NFKC", str(text)).translate(_APOSTROPHES).casefold()
    words: list[str] = []
    for raw in _NOT_WORD.sub(" ", text).split():
        word = raw.strip("'-_")
        if not word:
            continue
        words.extend(CONTRACTIONS.get(word, word).split())
    return words


def grammar_name(name: object) -> str | None:
    """``clean_name`` of the name as the grammar reads text (NFKC, case-folded), or None when
    it is refused or cannot be a word sequence of the grammar ("<b>", "a|b")."""
    try:
        clean = clean_name(unicodedata.normalize("NFKC", str(name)).casefold())
    except NameProblem:
        return None
    if not all(_NAME_WORD.match(w) for w in clean.split()):
        return None
    # A name must read back unchanged from typed or recognised text.
    return clean if normalize_words(clean) == clean.split() else None
