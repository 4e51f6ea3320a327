"""The project's own error types.

Every error a user can cause is a ``KilleError`` whose ``str()`` is one clear sentence;
the command line prints that sentence and exits with status 2, never a traceback.
"""

from __future__ import annotations


class KilleError(Exception):
    """An error caused by input or environment, explained in one sentence."""


class FrameError(KilleError):
    """A frame file is missing, unreadable or inconsistent."""


class PerceptionError(KilleError):
    """The scene cannot be used: nothing in view, too little detail, ..."""


class StoreError(KilleError):
    """The knowledge store or an export file is corrupt, locked or too new."""


class GrammarError(KilleError):
    """A grammar file has a syntax error; the message names its file and line."""

    def __init__(self, message: str, path: str | None = None, line: int | None = None):
        where = ""
        if path is not None:
            where = f"{path}:{line}: " if line is not None else f"{path}: "
        super().__init__(f"{where}{message}")
        self.path = path
        self.line = line


class AudioError(KilleError):
    """An audio file or device cannot be used."""


class ModelError(KilleError):
    """A speech model is missing or broken."""


class DataFileError(KilleError):
    """A data file (samples, judgements, datasets) is malformed."""
