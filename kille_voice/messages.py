"""The small typed values that travel between pipeline stages.

One frozen dataclass per message, each with ``to_dict`` / ``from_dict`` so it can cross a
process or a socket as JSON (the event stream, ``--json`` output) and come back unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Iterator, Mapping

import numpy as np


class Stage(str, Enum):
    """Pipeline stages, in the order a spoken turn passes through them."""

    CAMERA = "camera"
    AUDIO = "audio"
    ASR = "asr"
    NLU = "nlu"
    DIALOGUE = "dialogue"
    PERCEPTION = "perception"
    KNOWLEDGE = "knowledge"
    TTS = "tts"


class DialogueAct(str, Enum):
    """What a system turn does; every ``SystemTurn`` carries exactly one."""

    GREET = "greet"
    LEARNED = "learned"
    RECOGNIZED = "recognized"
    UNKNOWN = "unknown"
    REINFORCED = "reinforced"
    UNLEARNED = "unlearned"
    FORGOT = "forgot"
    RELABELED = "relabeled"
    MERGED = "merged"
    ASK_NAME = "ask_name"
    ASK_RELATION = "ask_relation"
    RELATION_LEARNED = "relation_learned"
    RELATION_DESCRIBED = "relation_described"
    ASK_MORE_SAMPLES = "ask_more_samples"
    KNOWLEDGE = "knowledge"
    CLARIFY = "clarify"
    NOT_UNDERSTOOD = "not_understood"
    ERROR = "error"
    # Beyond the list: a rename is not a relearn, and a farewell is not a greeting.
    RENAMED = "renamed"
    GOODBYE = "goodbye"


# Why a recogniser gave no sentence (``SpeechEngine.last_rejection``): the asr stage's
# error codes. The asr stage sets them and the dialogue words them (replies.py), so they
# live here, between the two.
SILENCE = "silence"                  # nothing loud enough: "I didn't hear anything"
NOT_IN_GRAMMAR = "not_in_grammar"    # heard words, but not a sentence of the grammar
LOW_CONFIDENCE = "low_confidence"    # a sentence, but the engine was too unsure of it
NOTHING_RECOGNISED = "nothing"       # the engine returned no words
NO_SPEECH = "no_speech"              # loud, but no voiced (pitched) frames: noise, a cough
# Rejections of no speech at all. Every other rejection is speech the grammar could not use.
NOT_SPEECH = (SILENCE, NO_SPEECH)


# Intent names the parser produces and the policy understands.
INTENTS = (
    "learn",        # this is a <object>            slots: object
    "recognize",    # what is this
    "correct",      # that is correct / correct / yes
    "deny",         # no (answer to a confirmation question)
    "wrong",        # that is not what I said
    "relabel",      # I said a <object>             slots: object
    "forget",       # forget <object>               slots: object
    "merge",        # when I said <a> I meant <b>   slots: source, target
    "rename",       # call the <a> a <b>            slots: source, target
    "relation",     # the <a> is <rel> the <b>      slots: target, relation, landmark
    "where_these",  # where are these
    "where_is",     # where is the <object>         slots: object
    "knowledge",    # what do you know
    "bye",          # goodbye
    "choose",       # the left one / the one on the right / the other one   slots: which
    "help",         # help / what can i say
    "check_relation",  # is the <a> <rel> the <b>   slots: target, relation, landmark
)


@dataclass(frozen=True)
class Word:
    """One recognised word and the engine's confidence in it (0..1)."""

    text: str
    confidence: float

    def to_dict(self) -> dict[str, Any]:
        return {"text": self.text, "confidence": self.confidence}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Word":
        return cls(text=str(data["text"]), confidence=float(data["confidence"]))


@dataclass(frozen=True)
class Utterance:
    """What the tutor said (or typed), as the recogniser heard it."""

    text: str
    words: tuple[Word, ...] = ()
    confidence: float = 1.0
    engine: str = "typed"          # "typed", "vosk", "sphinx"
    in_grammar: bool = False       # the text is a sentence of the loaded grammar
    seconds: float = 0.0           # audio duration; 0 for typed text
    # Slots whose spoken name is none the grammar holds, mapped to the recogniser's best
    # free-vocabulary guess at the new name ("" when it has none). The dialogue confirms
    # such a name before anything is stored; it never takes the in-grammar stand-in.
    new_names: Mapping[str, str] = field(default_factory=dict)
    # The decode sits in the middle confidence band: right often enough to keep, not often
    # enough to act on, so the dialogue asks "Did you say ...?" first.
    unsure: bool = False
    # The recogniser's own hypothesis before display clean-up (articles fitted to the next
    # word); "" when it is the same as ``text``.
    raw_text: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "new_names", dict(self.new_names))

    def to_dict(self) -> dict[str, Any]:
        return {
            "text": self.text,
            "words": [w.to_dict() for w in self.words],
            "confidence": self.confidence,
            "engine": self.engine,
            "in_grammar": self.in_grammar,
            "seconds": self.seconds,
            "new_names": dict(self.new_names),
            "unsure": self.unsure,
            "raw_text": self.raw_text,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Utterance":
        return cls(
            text=str(data["text"]),
            words=tuple(Word.from_dict(w) for w in data.get("words", ())),
            confidence=float(data.get("confidence", 1.0)),
            engine=str(data.get("engine", "typed")),
            in_grammar=bool(data.get("in_grammar", False)),
            seconds=float(data.get("seconds", 0.0)),
            new_names={str(k): str(v) for k, v in dict(data.get("new_names", {})).items()},
            unsure=bool(data.get("unsure", False)),
            raw_text=str(data.get("raw_text", "")),
        )


@dataclass(frozen=True)
class Intent:
    """What the tutor meant: one of ``INTENTS`` plus its slots."""

    name: str
    slots: Mapping[str, str] = field(default_factory=dict)
    confidence: float = 1.0
    text: str = ""

    def __post_init__(self) -> None:
        if self.name not in INTENTS:
            raise ValueError(f"unknown intent {self.name!r}")
        object.__setattr__(self, "slots", dict(self.slots))

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "slots": dict(self.slots),
                "confidence": self.confidence, "text": self.text}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Intent":
        return cls(name=str(data["name"]),
                   slots={str(k): str(v) for k, v in dict(data.get("slots", {})).items()},
                   confidence=float(data.get("confidence", 1.0)), text=str(data.get("text", "")))


@dataclass(frozen=True)
class ObjectScore:
    """A name and how well the current view matches it."""

    name: str
    score: float

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "score": self.score}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ObjectScore":
        return cls(name=str(data["name"]), score=float(data["score"]))


@dataclass(frozen=True)
class Recognition:
    """The recogniser's answer for one region: ranked names, a verdict and a margin.

    ``margin`` is the best score minus the second best (the thesis's correct-next seen from
    the inside); ``verdict`` is "unknown" when the best score is below the calibrated threshold.
    """

    ranked: tuple[ObjectScore, ...]
    verdict: str                      # "known" or "unknown"
    margin: float = 0.0
    matches: int = 0                  # matches (or inliers) behind the best score
    # A coarse kind ("cup", from size, shape and colour) for a view no instance matches:
    # the dialogue hedges with it ("I don't know this one; it looks like a cup"). An
    # instance match always wins over it, so it is None whenever the verdict is known.
    looks_like: str | None = None
    # A taught object this view may be, seen from a side never shown (issue 14.1: the same
    # size, shape and colours as one of its stored views; perception.describe.BackGuesser):
    # "I'm not sure; perhaps it is the book, from a side I haven't seen". A guess, never an
    # instance match: it is None whenever the verdict is known, and ``name`` ignores it.
    back_guess: str | None = None

    @property
    def name(self) -> str | None:
        """The recognised name, or None when the verdict is unknown."""
        if self.verdict != "known" or not self.ranked:
            return None
        return self.ranked[0].name

    def to_dict(self) -> dict[str, Any]:
        return {"ranked": [s.to_dict() for s in self.ranked], "verdict": self.verdict,
                "margin": self.margin, "matches": self.matches, "looks_like": self.looks_like,
                "back_guess": self.back_guess}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Recognition":
        return cls(ranked=tuple(ObjectScore.from_dict(s) for s in data["ranked"]),
                   verdict=str(data["verdict"]), margin=float(data.get("margin", 0.0)),
                   matches=int(data.get("matches", 0)),
                   looks_like=(None if data.get("looks_like") is None
                               else str(data["looks_like"])),
                   back_guess=(None if data.get("back_guess") is None
                               else str(data["back_guess"])))


@dataclass(frozen=True)
class SystemTurn:
    """What the agent says back, and which dialogue act that is."""

    act: DialogueAct
    text: str
    objects: tuple[ObjectScore, ...] = ()
    relation: str | None = None
    # The dialogue.replies key the text was made from ("learned"); "" for text joined
    # from several sentences or an error's own sentence.
    reply: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"act": self.act.value, "text": self.text,
                "objects": [o.to_dict() for o in self.objects], "relation": self.relation,
                "reply": self.reply}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "SystemTurn":
        return cls(act=DialogueAct(data["act"]), text=str(data["text"]),
                   objects=tuple(ObjectScore.from_dict(o) for o in data.get("objects", ())),
                   relation=data.get("relation"), reply=str(data.get("reply", "")))


@dataclass(frozen=True)
class TurnResult:
    """One handled tutor turn: what was heard, what the parser made of it (None: not
    understood, or nothing was heard) and the agent's replies.

    A turn is read mostly for its replies, so it iterates over, indexes and counts them
    (``[reply] = agent.handle_text("what is this")``, ``result[-1]``, ``len(result)``), and
    is true when there is a reply.
    """

    utterance: Utterance
    intent: Intent | None
    replies: tuple[SystemTurn, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "replies", tuple(self.replies))

    def __iter__(self) -> Iterator[SystemTurn]:
        return iter(self.replies)

    def __len__(self) -> int:
        return len(self.replies)

    def __getitem__(self, index):
        return self.replies[index]

    def to_dict(self) -> dict[str, Any]:
        return {"utterance": self.utterance.to_dict(),
                "intent": self.intent.to_dict() if self.intent is not None else None,
                "replies": [r.to_dict() for r in self.replies]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "TurnResult":
        intent = data.get("intent")
        return cls(utterance=Utterance.from_dict(data["utterance"]),
                   intent=Intent.from_dict(intent) if intent is not None else None,
                   replies=tuple(SystemTurn.from_dict(r) for r in data.get("replies", ())))


class EventType(str, Enum):
    """What an ``Event`` reports. A str-Enum: ``EventType.START == "start"``, and the JSON
    on /events keeps the plain strings it had before the enum."""

    START = "start"
    END = "end"
    ERROR = "error"
    # the live session's own kinds (live.py, web/hub.py, the page's script)
    UTTERANCE = "utterance"
    REPLY = "reply"
    NOTICE = "notice"
    CAMERA = "camera"
    SCENE = "scene"
    RECOGNITION = "recognition"
    KNOWLEDGE = "knowledge"
    FRAME = "frame"
    LISTENING = "listening"
    STATUS = "status"


@dataclass(frozen=True)
class Event:
    """One report from a stage: the stream the web view and other programs follow."""

    stage: Stage
    type: EventType
    payload: Mapping[str, Any] = field(default_factory=dict)
    time: float = 0.0
    # Which tutor turn the event belongs to: the agent counts handled turns (1, 2, ...) and
    # stamps every event with the count so far; 0 before the first (greeting, first scene).
    turn: int = 0

    def __post_init__(self) -> None:
        # A plain string is still accepted ("start"), and one no kind names is refused.
        object.__setattr__(self, "type", EventType(self.type))

    def to_dict(self) -> dict[str, Any]:
        return {"stage": self.stage.value, "type": self.type.value,
                "payload": dict(self.payload), "time": self.time, "turn": self.turn}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Event":
        return cls(stage=Stage(data["stage"]), type=EventType(data["type"]),
                   payload=dict(data.get("payload", {})), time=float(data.get("time", 0.0)),
                   turn=int(data.get("turn", 0)))


@dataclass(frozen=True, eq=False)
class Features:
    """Local image features of one view: what perception hands to knowledge.

    ``points`` are pixel coordinates (N x 2), ``points_mm`` the matching camera coordinates
    (N x 3, NaN where depth had no reading), ``descriptors`` SIFT vectors (N x 128).
    """

    points: np.ndarray
    points_mm: np.ndarray
    descriptors: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.descriptors)
        if self.points.shape != (n, 2) or self.points_mm.shape != (n, 3):
            raise ValueError("points, points_mm and descriptors must describe the same keypoints")
        if n and self.descriptors.ndim != 2:
            raise ValueError("descriptors must be a 2-D array")

    def __len__(self) -> int:
        return len(self.descriptors)

    @classmethod
    def empty(cls, width: int = 128) -> "Features":
        return cls(np.zeros((0, 2), np.float32), np.zeros((0, 3), np.float32),
                   np.zeros((0, width), np.float32))
