"""The local event stream: one place every stage event goes, many readers follow.

``LiveHub`` is an ``EventCallback``. Each event becomes one JSON object with a sequence
number (``id``), kept in a bounded backlog so a reader that connects late, or reconnects
with Server-Sent Events' ``Last-Event-ID``, misses nothing recent. Beside the stream the
hub keeps what the live page draws: the latest annotated camera frame (JPEG bytes), the
transcript, the knowledge list and the relation samples. Readers never block writers: an
event is appended under a lock and waiting readers are woken.

Programs other than the page drive the agent through ``submit`` (the web view's POST
/say): the text lands on ``inbox``, which the run loop reads like typed input. Text that
starts with a colon is a camera command (``:put cup``): the run loop gives it to the rendered
camera, never to the agent, so the page's camera buttons need no endpoint of their own.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections import deque
from typing import Any, Iterator

from kille_voice.language.names import has_bad_characters
from kille_voice.messages import Event, EventType, Stage

MAX_SUBMIT_CHARS = 500


class LiveHub:
    """Event callback, backlog and live state for the web view and other local programs."""

    def __init__(self, backlog: int = 1000, transcript: int = 200):
        if backlog < 1 or transcript < 1:
            raise ValueError("backlog and transcript sizes must be positive")
        self._lock = threading.Condition()
        self._events: deque[tuple[int, str]] = deque(maxlen=backlog)
        self._next_id = 1
        self._closed = False
        self._frame: bytes | None = None
        self._frame_seq = 0
        self.transcript: deque[dict] = deque(maxlen=transcript)
        self.knowledge: list[dict] = []
        self.relation_samples: list[dict] = []
        self.recognitions: list[dict] = []
        self.status: dict[str, Any] = {}
        # The rendered camera's controls: {"drivable", "catalogue", "objects"} (live.py).
        self.scene: dict[str, Any] = {"drivable": False, "catalogue": [], "objects": []}
        self.inbox: queue.Queue[str] = queue.Queue()

    # -- writing -------------------------------------------------------------------------

    def __call__(self, event: Event) -> None:
        self.publish(event)

    def publish(self, event: Event) -> int:
        """Add an event to the stream; returns its id."""
        data = event.to_dict()
        if not data["time"]:
            data["time"] = time.time()
        with self._lock:
            self._remember(event, data)
            event_id = self._next_id
            self._next_id += 1
            data["id"] = event_id
            self._events.append((event_id, json.dumps(data, default=_jsonable)))
            self._lock.notify_all()
        return event_id

    def _remember(self, event: Event, data: dict) -> None:
        payload = data["payload"]
        if event.type is EventType.UTTERANCE:
            engine = payload.get("engine", "")
            if engine == "typed" and payload.get("source") not in (None, "typed"):
                engine = f"typed ({payload['source']})"        # the web page, the demo
            self.transcript.append({"who": "tutor", "text": payload.get("text", ""),
                                    "engine": engine,
                                    "confidence": payload.get("confidence"),
                                    "time": data["time"]})
        elif event.type is EventType.REPLY:
            self.transcript.append({"who": "kille", "text": payload.get("text", ""),
                                    "act": payload.get("act", ""), "time": data["time"]})
        elif event.type is EventType.NOTICE:
            self.transcript.append({"who": "notice", "text": payload.get("text", ""),
                                    "time": data["time"]})
        elif event.type is EventType.CAMERA:
            # A camera command (":put cup") and its answer: not dialogue, but the tutor
            # should see it in order with the dialogue.
            self.transcript.append({"who": "camera", "text": payload.get("text", ""),
                                    "command": payload.get("command", ""),
                                    "ok": bool(payload.get("ok")), "time": data["time"]})
        elif event.type is EventType.SCENE:
            self.scene = {"drivable": bool(payload.get("drivable")),
                          "catalogue": list(payload.get("catalogue", [])),
                          "objects": list(payload.get("objects", []))}
        elif event.type is EventType.RECOGNITION:
            self.recognitions = list(payload.get("regions", []))
        elif event.type is EventType.KNOWLEDGE:
            self.knowledge = list(payload.get("objects", []))
            self.relation_samples = list(payload.get("relation_samples", []))
        elif event.type is EventType.STATUS:
            self.status.update(payload)

    def notice(self, text: str) -> None:
        """A sentence for the tutor that is not a dialogue reply (fallbacks, camera lost)."""
        self.publish(Event(Stage.DIALOGUE, EventType.NOTICE, {"text": text}, time.time()))

    def set_frame(self, jpeg: bytes, info: dict | None = None) -> None:
        """The newest annotated frame; readers get a small "frame" event, not the pixels."""
        with self._lock:
            self._frame = jpeg
            self._frame_seq += 1
            seq = self._frame_seq
        self.publish(Event(Stage.CAMERA, EventType.FRAME, {"seq": seq, **(info or {})}, time.time()))

    def submit(self, text: str) -> None:
        """Text from another local program, handled as if the tutor had typed it."""
        if not isinstance(text, str) or not text.strip():
            raise ValueError("text must be a non-empty string")
        if len(text) > MAX_SUBMIT_CHARS:
            raise ValueError(f"text must be at most {MAX_SUBMIT_CHARS} characters")
        if has_bad_characters(text):
            # Refused, not escaped and passed on: the agent would echo "\x1b[31m" or learn
            # "bo" from "bo\x07ok" (issue 16); the names module knows which characters.
            raise ValueError("text cannot contain control, invisible or direction-changing "
                             "characters")
        self.inbox.put(" ".join(text.split()))

    def close(self) -> None:
        """Wake every reader so streams end (shutdown)."""
        with self._lock:
            self._closed = True
            self._lock.notify_all()

    # -- reading -------------------------------------------------------------------------

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def frame(self) -> tuple[int, bytes | None]:
        with self._lock:
            return self._frame_seq, self._frame

    def snapshot(self) -> dict:
        """Everything the page shows, as one JSON-able dict (its first paint)."""
        with self._lock:
            return {"transcript": list(self.transcript), "knowledge": list(self.knowledge),
                    "relation_samples": list(self.relation_samples),
                    "recognitions": list(self.recognitions), "status": dict(self.status),
                    "scene": dict(self.scene),
                    "frame_seq": self._frame_seq, "last_id": self._next_id - 1}

    def events_since(self, last_id: int = 0) -> list[tuple[int, str]]:
        with self._lock:
            return [(i, text) for i, text in self._events if i > last_id]

    def follow(self, last_id: int = 0, heartbeat_s: float = 10.0) -> Iterator[tuple[int, str] | None]:
        """Events after ``last_id`` as they come; None every ``heartbeat_s`` of quiet.

        Ends when the hub closes. A reader too slow for the backlog skips what fell out.
        """
        while True:
            with self._lock:
                pending = [(i, t) for i, t in self._events if i > last_id]
                if not pending and not self._closed:
                    self._lock.wait(heartbeat_s)
                    pending = [(i, t) for i, t in self._events if i > last_id]
                closed = self._closed
            if pending:
                for item in pending:
                    yield item
                last_id = pending[-1][0]
            elif closed:
                return
            else:
                yield None


def _jsonable(value: Any) -> Any:
    """numpy numbers and tuples in payloads become plain JSON values."""
    if hasattr(value, "item"):
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    if hasattr(value, "to_dict"):
        return value.to_dict()
    return str(value)
