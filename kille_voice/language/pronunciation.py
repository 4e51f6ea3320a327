"""How names sound: CMU (ARPAbet) pronunciations of words and names.

The speech engines need a pronunciation for every new word a tutor teaches (PocketSphinx's
``Decoder.add_word(word, "B AA K S")``) and the phonetic distance (``phonetics``) compares
them. A pronunciation comes from PocketSphinx's bundled US-English dictionary
(cmudict-en-us.dict), else from espeak-ng's IPA output mapped to ARPAbet, else from simple
letter-to-sound rules. Phones carry no stress digits, the form PocketSphinx's dictionary uses.
"""

from __future__ import annotations

import functools
import re
import shutil
import subprocess
import unicodedata
from pathlib import Path

ARPABET = frozenset(
    "AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P R S SH T TH "
    "UH UW V W Y Z ZH".split())
VOWELS = frozenset("AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW".split())
MAX_WORD_CHARS = 100

# espeak-ng's IPA for US English -> ARPAbet; longest symbols first when reading.
IPA_TO_ARPABET = {
    "aɪ": "AY", "aʊ": "AW", "eɪ": "EY", "oʊ": "OW", "ɔɪ": "OY", "əʊ": "OW",
    "ɑː": "AA", "ɑ": "AA", "ɒ": "AA", "a": "AA", "æ": "AE", "ʌ": "AH", "ə": "AH", "ɐ": "AH",
    "ɚ": "ER", "ɝ": "ER", "ɜː": "ER", "ɜ": "ER", "ɔː": "AO", "ɔ": "AO", "oː": "AO",
    "o": "OW", "ɛ": "EH", "e": "EH", "ɪ": "IH", "ᵻ": "IH", "iː": "IY", "i": "IY",
    "ʊ": "UH", "uː": "UW", "u": "UW",
    "tʃ": "CH", "dʒ": "JH", "b": "B", "d": "D", "f": "F", "ɡ": "G", "g": "G", "h": "HH",
    "k": "K", "l": "L", "ɫ": "L", "m": "M", "n": "N", "ŋ": "NG", "p": "P", "ɹ": "R", "r": "R",
    "s": "S", "ʃ": "SH", "t": "T", "ɾ": "T", "θ": "TH", "ð": "DH", "v": "V", "w": "W",
    "j": "Y", "z": "Z", "ʒ": "ZH", "x": "K", "ç": "HH", "ʔ": "T",
}
_IPA_IGNORED = set("ˈˌ.ː_-'ʲʰ̃ ") | {"\u0303", "\u02de"}
_IPA_KEYS = sorted(IPA_TO_ARPABET, key=len, reverse=True)

# Letter-to-sound rules for when neither the dictionary nor espeak-ng is there.
LETTER_RULES = (
    ("tch", "CH"), ("sch", "S K"), ("igh", "AY"), ("ch", "CH"), ("sh", "SH"), ("th", "TH"),
    ("ph", "F"), ("ng", "NG"), ("ck", "K"), ("qu", "K W"), ("wh", "W"), ("ee", "IY"),
    ("ea", "IY"), ("oo", "UW"), ("ai", "EY"), ("ay", "EY"), ("oa", "OW"), ("ou", "AW"),
    ("ow", "OW"), ("oi", "OY"), ("oy", "OY"), ("au", "AO"), ("aw", "AO"), ("ie", "IY"),
    ("er", "ER"), ("ir", "ER"), ("ur", "ER"), ("ar", "AA R"), ("or", "AO R"),
    ("a", "AE"), ("b", "B"), ("c", "K"), ("d", "D"), ("e", "EH"), ("f", "F"), ("g", "G"),
    ("h", "HH"), ("i", "IH"), ("j", "JH"), ("k", "K"), ("l", "L"), ("m", "M"), ("n", "N"),
    ("o", "AA"), ("p", "P"), ("q", "K"), ("r", "R"), ("s", "S"), ("t", "T"), ("u", "AH"),
    ("v", "V"), ("w", "W"), ("x", "K S"), ("y", "IY"), ("z", "Z"),
)


def default_dictionary_path() -> Path | None:
    """PocketSphinx's bundled US-English dictionary, if pocketsphinx is installed."""
    try:
        import pocketsphinx  # lazy: heavy (the decoder's C library)
    except ImportError:
        return None
    path = Path(pocketsphinx.get_model_path()) / "en-us" / "cmudict-en-us.dict"
    return path if path.is_file() else None


class Pronouncer:
    """Pronunciations from a CMU-format dictionary, espeak-ng, or letter rules (in that order)."""

    def __init__(self, dictionary_path: str | Path | None = None, use_espeak: bool = True):
        self.dictionary_path = (Path(dictionary_path) if dictionary_path is not None
                                else default_dictionary_path())
        self.espeak = (shutil.which("espeak-ng") or shutil.which("espeak")) if use_espeak else None
        self._entries: dict[str, tuple[str, ...]] | None = None

    def _dictionary(self) -> dict[str, tuple[str, ...]]:
        if self._entries is None:
            self._entries = {}
            if self.dictionary_path is not None and self.dictionary_path.is_file():
                self._entries = read_dictionary(self.dictionary_path)
        return self._entries

    def lookup(self, word: str) -> tuple[tuple[str, ...], str]:
        """(phones, source) for one word or a several-word name; source says where from:
        "dictionary", "espeak-ng" or "rules" (the weakest source any word needed)."""
        words = spoken_words(word)
        if not words:
            return (), "rules"
        phones: list[str] = []
        rank = {"dictionary": 0, "espeak-ng": 1, "rules": 2}
        worst = "dictionary"
        for w in words:
            found, source = self._lookup_word(w)
            phones.extend(found)
            worst = max(worst, source, key=rank.__getitem__)
        return tuple(phones), worst

    def _lookup_word(self, word: str) -> tuple[tuple[str, ...], str]:
        entry = self._dictionary().get(word)
        if entry:
            return entry, "dictionary"
        if self.espeak is not None:
            phones = espeak_phones(word, self.espeak)
            if phones:
                return phones, "espeak-ng"
        return letter_to_sound(word), "rules"

    def pronunciation(self, word: str) -> tuple[str, ...]:
        return self.lookup(word)[0]


def read_dictionary(path: str | Path) -> dict[str, tuple[str, ...]]:
    """A CMU-format dictionary: ``word PH PH ...``; the first of ``word(2)`` variants wins."""
    entries: dict[str, tuple[str, ...]] = {}
    with open(path, encoding="utf-8", errors="replace") as handle:
        for line in handle:
            parts = line.split()
            if len(parts) < 2 or line.startswith(";;;"):
                continue
            word = re.sub(r"\(\d+\)$", "", parts[0]).casefold()
            if word not in entries:
                entries[word] = tuple(re.sub(r"\d", "", p).upper() for p in parts[1:])
    return entries


def espeak_phones(word: str, program: str = "espeak-ng") -> tuple[str, ...]:
    """ARPAbet phones from espeak-ng's US-English IPA; () when espeak-ng gives nothing."""
    try:
        # The word goes in on stdin so it can never be read as an option.
        done = subprocess.run([program, "-q", "--ipa", "-v", "en-us", "--stdin"],
                              input=word, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return ()
    if done.returncode != 0:
        return ()
    return ipa_to_arpabet(done.stdout)


def ipa_to_arpabet(ipa: str) -> tuple[str, ...]:
    phones: list[str] = []
    text = unicodedata.normalize("NFC", ipa.strip())
    i = 0
    while i < len(text):
        if text[i] in _IPA_IGNORED or text[i].isspace():
            i += 1
            continue
        if text[i] == "\u0329":            # syllabic consonant: "bottle" b-ɑ-ɾ-l̩
            phones.insert(len(phones) - 1 if phones else 0, "AH")
            i += 1
            continue
        for key in _IPA_KEYS:
            if text.startswith(key, i):
                phones.extend(IPA_TO_ARPABET[key].split())
                i += len(key)
                break
        else:
            i += 1                          # a symbol we do not map: skip it
    return tuple(phones)


def letter_to_sound(word: str) -> tuple[str, ...]:
    letters = "".join(c for c in unicodedata.normalize("NFKD", word.casefold())
                      if "a" <= c <= "z")
    if len(letters) > 3 and letters.endswith("e") and letters[-2] not in "aeiou":
        letters = letters[:-1]               # silent final e: "cake"
    phones: list[str] = []
    i = 0
    while i < len(letters):
        for spelling, sound in LETTER_RULES:
            if letters.startswith(spelling, i):
                new = sound.split()
                if not (phones and phones[-1] == new[0] and new[0] not in VOWELS):
                    phones.extend(new)         # "ll", "ss" are one phone
                else:
                    phones.extend(new[1:])
                i += len(spelling)
                break
    return tuple(phones)


def spoken_words(text: str) -> list[str]:
    """The words of a name as they are pronounced: NFKC, case-folded, no punctuation."""
    text = unicodedata.normalize("NFKC", str(text))[:MAX_WORD_CHARS].casefold()
    return [w.strip("'-") for w in re.split(r"[^\w'\-]+", text) if w.strip("'-_")]


@functools.lru_cache(maxsize=1)
def default_pronouncer() -> Pronouncer:
    return Pronouncer()


@functools.lru_cache(maxsize=4096)
def pronunciation(word: str) -> tuple[str, ...]:
    """CMU phones (no stress digits) for a word or name; () when it has no letters."""
    return default_pronouncer().pronunciation(word)


def espeak_pronunciations(words: list[str]) -> dict[str, str]:
    """ARPAbet pronunciations from one espeak-ng run over all ``words`` (one per line)."""
    words = [w for w in words if w and "\n" not in w]
    if not words:
        return {}
    program = shutil.which("espeak-ng") or shutil.which("espeak")
    if program is None:
        return {}
    try:
        # Words go in on stdin so none can be read as an option.
        done = subprocess.run([program, "-q", "--ipa", "-v", "en-us", "--stdin"],
                              input="".join(f"{w}.\n" for w in words), capture_output=True, text=True,
                              timeout=30)
    except (OSError, subprocess.SubprocessError):
        return {}
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    if done.returncode != 0 or len(lines) != len(words):
        return {}
    out = {}
    for word, ipa in zip(words, lines):
        phones = [p for p in ipa_to_arpabet(ipa) if p in ARPABET]
        if phones:
            out[word] = " ".join(phones)
    return out
