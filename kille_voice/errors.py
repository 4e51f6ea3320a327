"""The project's own error types.

Every error a user can cause is a ``KilleError`` whose ``str()`` is one clear sentence;
the command line prints that sentence and exits with status 2, never a traceback.

A stage below the dialogue (perception, knowledge, audio, sources, tts) raises its error
with a ``code`` (an ``ErrorCode``) and the fields the sentence needs, not with words of
the agent's: the dialogue maps the code to its own reply (``dialogue.replies.ERROR_REPLIES``)
and fills it from ``exc.fields``. The command line has no dialogue, so each code also has
one plain sentence here (``DETAILS``), written once however many places raise it. A raise
may still pass its own detail message (a path, a count); that is what ``str()`` gives then.

Tried and dropped: putting the command-line sentences in ``dialogue.replies`` too. Then
this module would import the dialogue (the stages sit below it), or every handler would
have to look the code up before printing; a second small table was the lesser evil.
"""

from __future__ import annotations

from enum import Enum
from typing import Any


class ErrorCode(str, Enum):
    """Stable names for what went wrong; the values appear in error events' payloads."""

    UNSPECIFIED = "error"
    # perception
    RELATIONS_NONE_KNOWN = "relations.none_known"
    PERCEPTION_NO_DEPTH = "perception.no_depth"
    PERCEPTION_NO_CENTRE = "perception.no_centre"
    PERCEPTION_ONE_OBJECT = "perception.one_object"
    PERCEPTION_SAME_NAME = "perception.same_name"
    PERCEPTION_NOT_IN_VIEW = "perception.not_in_view"
    PERCEPTION_NOTHING_IN_FRONT = "perception.nothing_in_front"
    PERCEPTION_NOTHING_IN_BAND = "perception.nothing_in_band"
    PERCEPTION_TOO_LITTLE_DETAIL = "perception.too_little_detail"
    # audio
    AUDIO_FOLDER_TAKEN = "audio.folder_taken"
    AUDIO_HEARD_NOTHING = "audio.heard_nothing"
    # knowledge
    KNOWLEDGE_UNKNOWN_NAME = "knowledge.unknown_name"
    KNOWLEDGE_NAME_TAKEN = "knowledge.name_taken"


# One plain sentence per code for the command line and logs (str.format fields from the
# raise). The dialogue does not speak these: it says ``dialogue.replies.ERROR_REPLIES``.
DETAILS: dict[ErrorCode, str] = {
    ErrorCode.UNSPECIFIED: "Something went wrong.",
    ErrorCode.RELATIONS_NONE_KNOWN: "I don't know any spatial relations yet.",
    ErrorCode.PERCEPTION_NO_DEPTH: "I can't tell how far away that object is.",
    ErrorCode.PERCEPTION_NO_CENTRE: "I can't see enough detail to find that object's centre.",
    ErrorCode.PERCEPTION_ONE_OBJECT: "I only see one object, so I can't say where it is "
                                     "relative to another.",
    ErrorCode.PERCEPTION_SAME_NAME: "I see two objects with the same name, so I can't tell "
                                    "which is which.",
    ErrorCode.PERCEPTION_NOT_IN_VIEW: "I don't see the {name}.",
    ErrorCode.PERCEPTION_NOTHING_IN_FRONT: "I don't see anything in front of me.",
    ErrorCode.PERCEPTION_NOTHING_IN_BAND: "I don't see anything between {near_cm:g} and "
                                          "{far_cm:g} cm.",
    ErrorCode.PERCEPTION_TOO_LITTLE_DETAIL: "I can't see enough detail on that object "
                                            "({keypoints} keypoints, I need {needed}).",
    ErrorCode.AUDIO_FOLDER_TAKEN: "{folder} exists and holds no recordings of kille-voice; "
                                  "choose another folder.",
    ErrorCode.AUDIO_HEARD_NOTHING: "I heard nothing for sentence {number} ({prompt!r}); "
                                   "the recording stopped there.",
    ErrorCode.KNOWLEDGE_UNKNOWN_NAME: "I don't know anything called {name!r}.",
    ErrorCode.KNOWLEDGE_NAME_TAKEN: "I already know something called {new!r}; "
                                    "merge {old!r} into it instead.",
}


class KilleError(Exception):
    """An error caused by input or environment, explained in one sentence.

    ``KilleError("one sentence")`` still works (code ``UNSPECIFIED``, or the subclass's
    ``default_code``); ``KilleError(code=ErrorCode.X, name="box")`` takes its sentence from
    ``DETAILS`` and keeps ``fields`` for the dialogue's reply.
    """

    default_code: ErrorCode = ErrorCode.UNSPECIFIED

    def __init__(self, message: str | None = None, *, code: ErrorCode | None = None,
                 **fields: Any) -> None:
        self.code = ErrorCode(code) if code is not None else self.default_code
        self.fields = dict(fields)
        if message is None:
            message = DETAILS[self.code].format(**fields)
        super().__init__(message)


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
