"""Sentence templates, the intent parser's training data: the grammar's sentence patterns
plus grammars/paraphrases.txt.

A template is an intent and a word tuple in which a slot is one marker word such as
"{object}" (see the head of paraphrases.txt for the file's format). Both sources give the
same shape, so a sentence added to kille.jsgf or a line added to paraphrases.txt is
training data the next time the parser starts.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from kille_voice import config
from kille_voice.errors import GrammarError
from kille_voice.language import jsgf
from kille_voice.language.files import read_text
from kille_voice.language.grammar import Grammar
from kille_voice.language.names import normalize_words
from kille_voice.messages import INTENTS

PARAPHRASES_FILE = "paraphrases.txt"
OOD = "ood"                               # the class of sentences not meant for the agent
SLOT_NAMES = ("object", "target", "relation", "landmark", "source", "any")
MARKERS = frozenset("{" + name + "}" for name in SLOT_NAMES)
# One line of the file expands to at most this many templates; more means a line with so
# many alternatives that it is a word list, not a sentence pattern.
MAX_TEMPLATES_PER_LINE = 2_000
MAX_LINE_CHARS = 1_000
_SLOT = re.compile(r"\{([^{}]*)\}")


@dataclass(frozen=True)
class Template:
    intent: str                           # one of messages.INTENTS, or "ood"
    words: tuple[str, ...]                # words and slot markers
    source: str                           # "grammar" or "paraphrases"
    line: int = 0                         # the paraphrase file's line (0 for the grammar)

    # Worked out once per template (each sentence asks many templates for them).
    @cached_property
    def slots(self) -> tuple[str, ...]:
        return tuple(w[1:-1] for w in self.words if w in MARKERS and w != "{any}")

    @cached_property
    def fixed(self) -> tuple[str, ...]:
        return tuple(w for w in self.words if w not in MARKERS)


def default_paraphrases_path() -> Path:
    return config.grammars_dir() / PARAPHRASES_FILE


def grammar_templates(grammar: Grammar) -> list[Template]:
    return [Template(intent, words, "grammar") for intent, words in grammar.templates()
            if all(w in MARKERS or not w.startswith("{") for w in words)]


def read_paraphrases(path: str | Path | None = None) -> list[Template]:
    """Templates of a paraphrase file; a malformed line is a GrammarError naming it."""
    path = Path(path) if path is not None else default_paraphrases_path()
    text = read_text(path)
    out: dict[tuple[str, tuple[str, ...]], Template] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if len(line) > MAX_LINE_CHARS:
            raise GrammarError(f"the line is longer than {MAX_LINE_CHARS} characters",
                               str(path), number)
        intent, tab, pattern = line.partition("\t")
        intent, pattern = intent.strip(), pattern.strip()
        if not tab or not pattern:
            raise GrammarError("expected 'intent<TAB>template'", str(path), number)
        if intent != OOD and intent not in INTENTS:
            raise GrammarError(f"{intent[:40]!r} is not an intent (known: {', '.join(INTENTS)}, "
                               f"{OOD})", str(path), number)
        for words in expand_pattern(pattern, str(path), number):
            out.setdefault((intent, words), Template(intent, words, "paraphrases", number))
    return list(out.values())


def expand_pattern(pattern: str, path: str = "<pattern>", line: int = 1) -> list[tuple[str, ...]]:
    """Every word tuple of one template line: (a | b), [a] and {slot} as in the file."""

    def slot_ref(found: re.Match) -> str:
        name = found.group(1).strip()
        if name not in SLOT_NAMES:
            raise GrammarError(f"{{{name[:30]}}} is not a slot (write one of "
                               f"{', '.join('{' + s + '}' for s in SLOT_NAMES)})", path, line)
        return f" <kille_slot_{name}> "

    body = _SLOT.sub(slot_ref, pattern)
    if "{" in body or "}" in body:
        raise GrammarError("a '{' or '}' that is not part of a {slot}", path, line)
    if "<" in pattern or ">" in pattern or ";" in pattern:
        raise GrammarError("write words, (a | b), [a] and {slot} only: '<', '>' and ';' "
                           "have no meaning here", path, line)
    slot_rules = "".join(f"<kille_slot_{s}> = kille_slot_{s};\n" for s in SLOT_NAMES)
    try:
        parsed = jsgf.parse_jsgf(f"#JSGF V1.0;\ngrammar p;\npublic <p> = {body};\n{slot_rules}")
    except GrammarError as exc:
        message = str(exc).split(": ", 1)[-1]
        raise GrammarError(message, path, line) from None
    rules = {name: rule.expansion for name, rule in parsed.rules.items()}
    out: dict[tuple[str, ...], None] = {}
    for words in jsgf.expand(rules["p"], rules):
        normal: list[str] = []
        for word in words:
            if word.startswith("kille_slot_"):
                normal.append("{" + word[len("kille_slot_"):] + "}")
            else:
                normal.extend(normalize_words(word))
        if normal:
            out.setdefault(tuple(normal), None)
        if len(out) > MAX_TEMPLATES_PER_LINE:
            raise GrammarError(f"the line expands to more than {MAX_TEMPLATES_PER_LINE} "
                               "sentences; split it", path, line)
    return list(out)
