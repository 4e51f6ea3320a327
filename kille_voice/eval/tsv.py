"""Reading the thesis's tab-separated data files (judgements, relation samples)."""

from __future__ import annotations

import csv
from pathlib import Path

from kille_voice.errors import DataFileError


def read_tsv(path: str | Path, kind: str) -> tuple[list[str], list[list[str]]]:
    """The lower-cased header and the data rows of a non-empty TSV file.

    ``kind`` names the file in messages ("sample", "judgements"); every problem is a
    DataFileError naming the file. Blank lines are skipped.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataFileError(f"{path}: no such {kind} file.") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{path}: cannot read the {kind} file "
                            f"({exc.__class__.__name__}).") from None
    lines = [line for line in text.splitlines() if line.strip()]
    if not lines:
        raise DataFileError(f"{path}: the {kind} file is empty.")
    rows = list(csv.reader(lines, delimiter="\t"))
    return [h.strip().lower() for h in rows[0]], rows[1:]
