"""Draw what the agent sees onto the camera frame: depth mask, keypoints, labels, scores.

Pure function from a frame and a scene view to a BGR image (and its JPEG bytes for the
page); OpenCV does the drawing.
"""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

from kille_voice.messages import Recognition

MASK_COLOUR = np.array([60, 200, 60], np.float32)        # BGR green
KEYPOINT_COLOUR = (0, 215, 255)                           # amber
BOX_COLOUR = (255, 160, 40)
UNKNOWN_COLOUR = (60, 60, 230)


def annotate(frame, regions: Sequence = (), features: Sequence = (),
             recognitions: Sequence[Recognition | None] = ()) -> np.ndarray:
    """The colour image with each region's depth mask tinted, its keypoints and its label."""
    image = frame.rgb.copy()
    if regions:
        masked = np.zeros(image.shape[:2], bool)
        for region in regions:
            masked |= region.mask
        tinted = image[masked].astype(np.float32) * 0.6 + MASK_COLOUR * 0.4
        image[masked] = tinted.astype(np.uint8)
    for region_features in features:
        for x, y in np.asarray(region_features.points)[:400]:
            cv2.circle(image, (int(round(x)), int(round(y))), 2, KEYPOINT_COLOUR, 1, cv2.LINE_AA)
    for index, region in enumerate(regions):
        x, y, w, h = (int(v) for v in region.bbox)
        recognition = recognitions[index] if index < len(recognitions) else None
        colour = BOX_COLOUR
        label = f"object {index + 1}"
        if recognition is not None and recognition.ranked:
            best = recognition.ranked[0]
            if recognition.verdict == "known":
                label = f"{best.name} {best.score:.2f}"
            else:
                label = f"unknown ({best.name}? {best.score:.2f})"
                colour = UNKNOWN_COLOUR
        elif recognition is not None:
            label, colour = "unknown", UNKNOWN_COLOUR
        cv2.rectangle(image, (x, y), (x + w, y + h), colour, 2)
        _label(image, label, x, max(y - 6, 14), colour)
    return image


def _label(image: np.ndarray, text: str, x: int, y: int, colour) -> None:
    font, scale, thick = cv2.FONT_HERSHEY_SIMPLEX, 0.55, 1
    (w, h), base = cv2.getTextSize(text, font, scale, thick)
    cv2.rectangle(image, (x, y - h - 4), (x + w + 6, y + base), colour, -1)
    cv2.putText(image, text, (x + 3, y - 2), font, scale, (255, 255, 255), thick, cv2.LINE_AA)


def to_jpeg(image: np.ndarray, quality: int = 80) -> bytes:
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("the frame could not be encoded as JPEG")
    return data.tobytes()
