"""The one reader of relations.tsv: which relations there are, and each one's counterpart.

The file is ``relation<TAB>counterpart`` lines under that header; blank lines and lines
starting with # are skipped wherever they are. The grammar takes its relation words from it
(both columns) and the relation models their counterparts ("to the left of" A is "to the
right of" B), so what can be said and what can be learned come from the same lines.

Tried and dropped: two readers, one for the grammar and one for the models (until issue 17).
The grammar's took the header only on line 1, so a comment above it made "relation" and
"counterpart" relation words; the models' one skipped the comment and read the header.
"""

from __future__ import annotations

from pathlib import Path

from kille_voice import config
from kille_voice.errors import GrammarError
from kille_voice.language.files import read_text
from kille_voice.language.names import grammar_name, plain_name

RELATIONS_FILE = "relations.tsv"
HEADER = ("relation", "counterpart")


def read_relation_pairs(path: str | Path) -> list[tuple[str, str]]:
    """(relation, counterpart) for each line under the header, in file order.

    A file with no lines (or only comments) gives []; anything else must start with the
    header. Errors are GrammarErrors that name the file and the line.
    """
    path = Path(path)
    pairs: list[tuple[str, str]] = []
    header_seen = False
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = line.split("\t")
        if not header_seen:
            if tuple(plain_name(f) for f in fields) != HEADER:
                raise GrammarError("the header must be 'relation<TAB>counterpart'",
                                   str(path), number)
            header_seen = True
            continue
        if len(fields) != 2 or not all(f.strip() for f in fields):
            raise GrammarError("each line needs a relation and its counterpart separated by "
                               "one tab", str(path), number)
        clean = []
        for field in fields:
            name = grammar_name(field)
            if name is None:
                raise GrammarError(f"{field.strip()[:60]!r} cannot be a relation name "
                                   "(use letters, digits, ' and -)", str(path), number)
            clean.append(name)
        pairs.append((clean[0], clean[1]))
    return pairs


def read_counterparts(path: str | Path | None = None) -> dict[str, str]:
    """relation -> counterpart from relations.tsv (default: the project's grammars/).

    The table must be symmetric (if A's counterpart is B, B's is A); a relation may be its
    own counterpart ("near"). Errors name the file (and the line where there is one).
    """
    path = Path(path) if path is not None else config.grammars_dir() / RELATIONS_FILE
    table: dict[str, str] = {}
    for relation, counterpart in read_relation_pairs(path):
        if relation in table and table[relation] != counterpart:
            raise GrammarError(f"'{relation}' is given two different counterparts", str(path))
        table[relation] = counterpart
    if not table:
        raise GrammarError("the relation table is empty", str(path))
    for relation, counterpart in table.items():
        if table.get(counterpart) != relation:
            raise GrammarError(f"the counterpart of '{counterpart}' must be '{relation}' "
                               "(the table must be symmetric)", str(path))
    return table
