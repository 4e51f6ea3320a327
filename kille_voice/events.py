"""Stage events: every stage reports start / end / error through one callback.

This mirrors Home Assistant's assist pipeline: a test can run a scripted session and compare
the stream of ``Event`` values it produced with the expected one.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Callable, Iterator

from kille_voice.messages import Event, Stage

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
        return [(e.stage.value, e.type) for e in self.events]


@contextmanager
def stage_events(callback: EventCallback, stage: Stage, **payload) -> Iterator[dict]:
    """Report ``start`` now, then ``end`` or ``error`` when the block finishes.

    The block may add to the yielded dict; what it adds goes into the ``end`` payload.
    """
    callback(Event(stage=stage, type="start", payload=dict(payload), time=time.time()))
    result: dict = {}
    try:
        yield result
    except Exception as exc:
        callback(Event(stage=stage, type="error", payload={"message": str(exc)}, time=time.time()))
        raise
    callback(Event(stage=stage, type="end", payload=result, time=time.time()))
