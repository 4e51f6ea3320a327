"""Reading the language files (grammars, objects.txt, relations.tsv) with one set of errors.

Every failure is a GrammarError that names the file, so a typo in ``--grammar`` or a binary
file given as a grammar is one sentence, not a traceback.
"""

from __future__ import annotations

from pathlib import Path

from kille_voice.errors import GrammarError

# Larger than any grammar or vocabulary file the project ships (kille.jsgf is ~6 kB) by three
# orders of magnitude; past it the file is not one a person wrote.
MAX_FILE_BYTES = 4_000_000


def read_text(path: Path) -> str:
    """The UTF-8 text of a language file, or GrammarError naming the file."""
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise GrammarError("the file is too large to be a grammar", str(path))
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GrammarError("no such file", str(path)) from None
    except IsADirectoryError:
        raise GrammarError("this is a directory, not a file", str(path)) from None
    except UnicodeDecodeError:
        raise GrammarError("the file is not UTF-8 text", str(path)) from None
    except OSError as exc:
        raise GrammarError(f"cannot be read ({exc.strerror or exc})", str(path)) from None
    except ValueError:                   # e.g. a NUL byte in the path
        raise GrammarError("this is not a usable file name", repr(str(path))) from None
