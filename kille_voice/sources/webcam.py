"""An ordinary webcam through OpenCV: colour only, foreground by background difference.

Without depth the object cannot be cut out by distance, so (as the thesis suggests in
section 4) a background frame is captured when the source opens and everything that
differs from it is foreground. The frame still carries a depth image, so the rest of
the pipeline is unchanged: foreground pixels read ``nominal_mm`` (the middle of the default
band), background pixels read the far wall, and only the centroid's z is not a measurement.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from kille_voice.errors import KilleError
from kille_voice.frames import Frame, Intrinsics


@dataclass(frozen=True)
class DifferenceSettings:
    threshold: int = 30           # grey-level difference that counts as "changed"
    nominal_mm: int = 850         # depth given to foreground pixels (inside 700-1000 mm)
    background_mm: int = 2000     # depth given to unchanged pixels (outside the band)
    warmup_frames: int = 5        # auto-exposure settles during the first frames

    def __post_init__(self) -> None:
        if not 0 < self.threshold < 256:
            raise ValueError("threshold must be between 1 and 255")
        if not 0 < self.nominal_mm < 65536 or not 0 < self.background_mm < 65536:
            raise ValueError("nominal_mm and background_mm must fit in 16 bits")
        if self.warmup_frames < 1:
            raise ValueError("warmup_frames must be at least 1")


def difference_depth(background: np.ndarray, image: np.ndarray,
                     settings: DifferenceSettings = DifferenceSettings()) -> np.ndarray:
    """A stand-in depth image: ``nominal_mm`` where ``image`` differs from ``background``."""
    if background.shape != image.shape:
        raise KilleError("the webcam frame size changed since the background was captured.")
    blur = lambda img: cv2.GaussianBlur(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), (5, 5), 0)
    changed = cv2.absdiff(blur(background), blur(image)) > settings.threshold
    depth = np.full(changed.shape, settings.background_mm, np.uint16)
    depth[changed] = settings.nominal_mm
    return depth


class WebcamSource:
    """Frames from ``cv2.VideoCapture(device)`` (a camera index, or a video file path)."""

    def __init__(self, device: int | str = 0, settings: DifferenceSettings = DifferenceSettings(),
                 intrinsics: Intrinsics | None = None):
        self.device = device
        self.settings = settings
        self.intrinsics = intrinsics
        self.name = f"webcam:{device}"
        self._capture = None
        self.background: np.ndarray | None = None

    def __enter__(self) -> "WebcamSource":
        # OpenCV logs its own warnings for a missing camera; we say it in one sentence.
        level = cv2.utils.logging.getLogLevel()
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
        try:
            capture = cv2.VideoCapture(self.device)
        finally:
            cv2.utils.logging.setLogLevel(level)
        if not capture.isOpened():
            capture.release()
            raise KilleError(f"no webcam found at {self.device!r} (OpenCV could not open it).")
        frames = []
        for _ in range(self.settings.warmup_frames):
            ok, image = capture.read()
            if ok and image is not None:
                frames.append(image)
        if not frames:
            capture.release()
            raise KilleError(f"the webcam at {self.device!r} opened but delivered no image.")
        self._capture = capture
        # The last warm-up frame: exposure has settled, and the scene is still empty.
        self.background = frames[-1]
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None

    def read(self) -> Frame | None:
        if self._capture is None:
            raise KilleError("the webcam source is not open; use it in a with block.")
        ok, image = self._capture.read()
        if not ok or image is None:
            return None
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        h, w = image.shape[:2]
        intrinsics = self.intrinsics or Intrinsics(fx=525.0 * w / 640, fy=525.0 * w / 640,
                                                   cx=(w - 1) / 2, cy=(h - 1) / 2)
        return Frame(rgb=image, depth=difference_depth(self.background, image, self.settings),
                     intrinsics=intrinsics, timestamp=time.time())
