"""The camera thread: read, perceive, recognise and publish frames, reconnecting a lost camera.

Idle CPU: with the rendered camera, the camera thread renders and perceives only while the
scene changes (and ``SETTLE_FRAMES`` more, to fill the recognition window), then sleeps on
the scene's condition variable. An idle ``run --camera synthetic`` used 21% of one core
before and 0.2% after (20 s of /proc/PID/stat, 2-core machine; the mechanism is tested in
tests/test_live_camera.py). A Kinect or webcam still streams, since its scene can change.
"""

from __future__ import annotations

import threading
import time
from typing import Callable

from kille_voice.dialogue.scene import central_features, min_keypoints
from kille_voice.errors import KilleError
from kille_voice.messages import Event, Stage, SystemTurn
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources import open_source
from kille_voice.web.annotate import annotate, to_jpeg

# Frames an unchanged rendered scene is still processed for: the dialogue recognises one
# object over its last DialogueSettings.recognition_frames (3) frames, so the page's label
# and the spoken answer both rest on a full window before the camera thread sleeps.
SETTLE_FRAMES = 3


class CameraWorker:
    """Reads, perceives, recognises and publishes frames on its own thread.

    A source that raises, or (for live devices) delivers nothing for ``lost_after_s``, is
    lost: the tutor is told once, the view is emptied, and the source is reopened every
    ``retry_s`` until it answers again. A recording that ends keeps its last view.
    """

    def __init__(self, spec: str, agent, hub, notice: Callable[[str], None],
                 on_turns: Callable[[list[SystemTurn]], None], fps: float = 3.0,
                 retry_s: float = 2.0, lost_after_s: float = 3.0, open_source=None):
        self.spec = spec
        self.agent = agent
        self.hub = hub
        self.notice = notice
        self.on_turns = on_turns
        self.period = 1.0 / fps
        self.retry_s = retry_s
        self.lost_after_s = lost_after_s
        self.live_device = spec.split(":")[0] in ("kinect", "webcam")
        self.perceiver = Perceiver()
        self._open_source = open_source
        self._stop = threading.Event()
        # Set while the dialogue handles a turn: on 2 cores, SIFT on the next frame would
        # take CPU from the recogniser exactly when the tutor is waiting for the answer.
        self.turn_in_progress = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.lost = False
        self.ended = False
        self.error: str | None = None
        self.sleeping = False            # True while waiting for a rendered scene to change
        self._scene = None
        self._settled = threading.Condition()
        self.settled_version: int | None = None   # scene version whose window is full

    def start(self) -> "CameraWorker":
        self._thread = threading.Thread(target=self._run, name="kille-camera", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._scene is not None:
            self._scene.wake()
        if self._thread is not None:
            self._thread.join(timeout=10)

    def wait_settled(self, version: int, timeout: float = 15.0) -> bool:
        """Block until the rendered scene's ``version`` has filled the recognition window
        (a camera command's change is seen before the next sentence is answered)."""
        with self._settled:
            return self._settled.wait_for(
                lambda: self.settled_version is not None and self.settled_version >= version
                or self._stop.is_set() or self.lost or self.ended, timeout)

    def _open(self):
        if self._open_source is not None:
            return self._open_source(self.spec)

        return open_source(self.spec)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                with self._open() as source:
                    if self.lost:
                        self.lost = False
                        self.notice(f"The camera ({source.name}) is back.")
                    self._frames_from(source)
            except KilleError as exc:
                self._lose(str(exc))
            except Exception as exc:        # a driver's own exception: still just "lost"
                self._lose(f"{type(exc).__name__}: {exc}")
            if self.ended or self._stop.is_set():
                return
            self._stop.wait(self.retry_s)

    def _frames_from(self, source) -> None:
        quiet_since = time.monotonic()
        # A rendered scene says when it changes; a device or recording may change any time.
        scene = self._scene = getattr(source, "scene", None)
        version, unchanged = None, 0
        while not self._stop.is_set():
            if scene is not None:
                if scene.version == version:
                    unchanged += 1
                else:
                    version, unchanged = scene.version, 0
                if unchanged >= SETTLE_FRAMES:
                    with self._settled:
                        self.settled_version = version
                        self._settled.notify_all()
                    self.sleeping = True
                    scene.wait_for_change(version, timeout=5.0)   # woken by a change or stop
                    self.sleeping = False
                    continue
            started = time.monotonic()
            frame = source.read()
            if frame is None:
                if not self.live_device:
                    self.ended = True
                    self.notice("The recording has ended; I keep its last picture in view.")
                    return
                if time.monotonic() - quiet_since > self.lost_after_s:
                    raise KilleError(f"{source.name} has sent no frame for "
                                     f"{self.lost_after_s:.0f} seconds")
                self._stop.wait(0.05)
                continue
            quiet_since = time.monotonic()
            while self.turn_in_progress.is_set() and not self._stop.is_set():
                self._stop.wait(0.02)
            self.process(frame)
            self._stop.wait(max(0.0, self.period - (time.monotonic() - started)))

    def process(self, frame) -> None:
        """Perceive one frame, give it to the agent, and label it for the page.

        The label is the recognition the agent's "what is this" would give for this very
        view (``smoothed_recognitions``), so the page and the spoken answer agree. Tried and
        dropped: labelling each frame on its own, which flickered between names while the
        spoken answer (averaged over the last frames) said "I don't know".
        """
        view = self.perceiver.perceive(frame)
        turns = self.agent.set_view(view)
        publish_view(self.hub, view, smoothed_recognitions(self.agent, view))
        self.frames += 1
        if turns:
            self.on_turns(turns)

    def _lose(self, reason: str) -> None:
        self.error = reason
        if self._stop.is_set():
            return                  # shutting down: not a lost camera
        if not self.lost:
            self.lost = True
            self.agent.show_nothing()
            self.notice(f"I lost the camera ({reason.rstrip('.')}); I keep listening and "
                        "try to reconnect.")


def smoothed_recognitions(agent, view) -> list:
    """What the agent would answer "what is this" with, per region of ``view``.

    One object in view, part of the agent's current presentation: the mean over the last
    ``recognition_frames`` frames, exactly as ``DialoguePolicy._see_presented`` does; two or
    more: each region from this frame, as ``_recognize_scene`` does. The agent's own
    ``recognize_presented`` is used when it has one (the dialogue owner's API).
    """
    own = getattr(agent, "recognize_presented", None)
    if own is not None:
        return own(view)

    if view is not None and len(view.regions) == 1:
        views = list(agent.presentation.views)
        if views and views[-1] is view:
            frames = central_features(views[-agent.policy.settings.recognition_frames:],
                                      min_keypoints())
            if len(frames) >= 2:
                with agent._lock:         # the recogniser refits from the store: one thread
                    return [agent.policy._recognizer.predict_frames(frames)]
    return [s.recognition for s in agent.recognize(view)]


def publish_view(hub, view, recognitions) -> None:
    """The annotated frame and the recognition of each region, onto the live stream."""
    image = annotate(view.frame, view.regions, view.features, recognitions)
    hub.set_frame(to_jpeg(image), {"regions": len(view.regions)})
    regions = []
    for region, features, recognition in zip(view.regions, view.features, recognitions):
        entry = {"bbox": [int(v) for v in region.bbox], "keypoints": len(features),
                 "centroid_mm": [round(float(v), 1) for v in region.centroid_mm]}
        if recognition is not None:
            entry.update(recognition.to_dict())
        else:
            entry.update({"ranked": [], "verdict": "unknown"})
        regions.append(entry)
    hub.publish(Event(Stage.PERCEPTION, "recognition", {"regions": regions}, time.time()))

