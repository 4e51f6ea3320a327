"""WordNet's kinds of nouns: which lexicographer files a word's noun senses are filed under.

Princeton WordNet 3.0 (Debian's ``wordnet-base``, read where it is installed) files every noun
sense under one of 26 lexicographer files: ``noun.artifact`` (6), ``noun.food`` (13),
``noun.feeling`` (12), ``noun.person`` (18), ``noun.time`` (28), and so on. Two parts of the
agent ask which files a word belongs to:

- the spelling decoder's letter trie spells only the words of things one can hold up
  (``spelled_names.thing_nouns``);
- the parser asks about a new name whose head noun WordNet files under no kind of thing a
  tutor could show ("this is a vibe ngl": a feeling), or whose last word WordNet does not
  know as a noun at all ("here's my controller cara": a form of address after the name)
  (``nlu.doubt.unshown_head``).

Without WordNet installed every look-up answers "unknown" and both fall back to what they
did before it (the LM's likeliest words; no such question).
"""

from __future__ import annotations

import functools
from pathlib import Path

WORDNET_DIR = Path("/usr/share/wordnet")
NOUN_DATA = "data.noun"
NOUN_EXCEPTIONS = "noun.exc"
# The lexicographer files of nouns (WordNet's lexnames), by number.
NOUN_FILES = {
    3: "noun.Tops", 4: "noun.act", 5: "noun.animal", 6: "noun.artifact", 7: "noun.attribute",
    8: "noun.body", 9: "noun.cognition", 10: "noun.communication", 11: "noun.event",
    12: "noun.feeling", 13: "noun.food", 14: "noun.group", 15: "noun.location",
    16: "noun.motive", 17: "noun.object", 18: "noun.person", 19: "noun.phenomenon",
    20: "noun.plant", 21: "noun.possession", 22: "noun.process", 23: "noun.quantity",
    24: "noun.relation", 25: "noun.shape", 26: "noun.state", 27: "noun.substance",
    28: "noun.time"}
# Regular plural endings and what their singular ends in ("berries" -> "berry").
PLURAL_ENDINGS = (("ies", "y"), ("es", ""), ("s", ""))


def noun_files(directory: Path = WORDNET_DIR) -> dict[str, frozenset[int]]:
    """Every noun lemma of WordNet (lower case, words of a compound joined by "_") and the
    lexicographer files of its senses; empty when WordNet is not installed. Read once:
    about 0.5 s of CPU for its 82,000 synsets."""
    return _noun_files(Path(directory))     # (one cache key however it is called)


@functools.lru_cache(maxsize=2)
def _noun_files(directory: Path) -> dict[str, frozenset[int]]:
    files: dict[str, set[int]] = {}
    try:
        with open(Path(directory) / NOUN_DATA, encoding="latin-1") as handle:
            for line in handle:
                fields = line.split()
                # "offset lex_filenum ss_type w_cnt word lex_id [word lex_id ...] ...";
                # the licence at the top is indented by two spaces
                if line.startswith("  ") or len(fields) < 5 or not fields[1].isdigit():
                    continue
                lexicographer_file = int(fields[1])
                for k in range(int(fields[3], 16)):
                    files.setdefault(fields[4 + 2 * k].lower(), set()).add(lexicographer_file)
    except (OSError, ValueError, IndexError):
        return {}
    return {word: frozenset(numbers) for word, numbers in files.items()}


def noun_exceptions(directory: Path = WORDNET_DIR) -> dict[str, str]:
    """WordNet's irregular plurals ("mice" -> "mouse"); empty when not installed."""
    return _noun_exceptions(Path(directory))


@functools.lru_cache(maxsize=2)
def _noun_exceptions(directory: Path) -> dict[str, str]:
    out: dict[str, str] = {}
    try:
        with open(Path(directory) / NOUN_EXCEPTIONS, encoding="latin-1") as handle:
            for line in handle:
                fields = line.split()
                if len(fields) >= 2:
                    out.setdefault(fields[0], fields[1])
    except OSError:
        return {}
    return out


def installed(directory: Path = WORDNET_DIR) -> bool:
    return bool(noun_files(directory))


def files_of(word: str, directory: Path = WORDNET_DIR) -> frozenset[int] | None:
    """The lexicographer files of ``word``'s noun senses, as it is or as the plural of a
    WordNet noun ("headphones", "mice"); None when WordNet has no such noun (or is not
    installed)."""
    files = noun_files(directory)
    key = word.lower().replace(" ", "_")
    if key in files:
        return files[key]
    singular = noun_exceptions(directory).get(key)
    if singular is not None and singular in files:
        return files[singular]
    for ending, stem_end in PLURAL_ENDINGS:
        if key.endswith(ending) and key[:-len(ending)] + stem_end in files:
            return files[key[:-len(ending)] + stem_end]
    return None
