"""Stage events: every stage reports start / end / error through one callback.

This mirrors Home Assistant's assist pipeline: a test can run a scripted session and compare
the stream of ``Event`` values it produced with the expected one.
"""

from __future__ import annotations

import dataclasses
import time
from contextlib import contextmanager
from typing import Callable, Iterator

from kille_voice.errors import KilleError
from kille_voice.messages import Event, EventType, Stage

EventCallback = Callable[[Event], None]


def ignore(_event: Event) -> None:
    """The default callback: nobody is listening."""


class EventRecorder:
    """A callback that keeps every event, for tests and the transcript."""

    def __init__(self) -> None:
        self.events: list[Event] = []

    def __call__(self, event: Event) -> None:
        self.events.append(event)

    def kinds(self) -> list[tuple[str, str]]:
        """(stage, type) pairs in order: the shape of a session, without payloads."""
        return [(e.stage.value, e.type.value) for e in self.events]


@contextmanager
def stage_events(callback: EventCallback, stage: Stage, **payload) -> Iterator[dict]:
    """Report ``start`` now, then ``end`` or ``error`` when the block finishes.

    The block may add to the yielded dict; what it adds goes into the ``end`` payload.
    """
    callback(Event(stage=stage, type=EventType.START, payload=dict(payload), time=time.time()))
    result: dict = {}
    try:
        yield result
    except Exception as exc:
        callback(Event(stage=stage, type=EventType.ERROR, payload=error_payload(exc),
                       time=time.time()))
        raise
    callback(Event(stage=stage, type=EventType.END, payload=result, time=time.time()))


def error_payload(exc: BaseException) -> dict:
    """An error event's payload: the sentence, and the code (``ErrorCode`` value) of a
    KilleError; anything else (a bug) has code "" so a listener can tell the two apart."""
    code = exc.code.value if isinstance(exc, KilleError) else ""
    return {"message": str(exc), "code": code}


def stamped(callback: EventCallback, turn: Callable[[], int]) -> EventCallback:
    """A callback that passes each event on with ``turn()`` as its turn id."""
    def forward(event: Event) -> None:
        callback(dataclasses.replace(event, turn=turn()))
    return forward
