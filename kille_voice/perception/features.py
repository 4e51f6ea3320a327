"""SIFT features of the masked colour image, with each keypoint's camera position in mm.

Cost (issue 14, the bench's 640x480 frames of one object at 78-90 cm, load 5-8): SIFT runs
on the region's bounding box plus ``margin_px`` only (about 120 x 125 px; 7 of 20 regions
narrower than ``small_region_px`` are enlarged 2x first), 170-220 keypoints, 9-10 ms of
CPU: 3 ms the scale space and extrema, the rest the descriptors. That is the whole cost;
the crop, blanking and camera positions are under 0.3 ms. OpenCV's threads cost no extra
CPU here (``cv2.setNumThreads`` 1: 12.78, 2: 12.75 ms a perceived frame, alternated), so
they are left to OpenCV. A tighter crop would change the descriptors near the outline
(the blurred margin of zeros is part of them), so it was not tried.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from kille_voice.frames import Frame
from kille_voice.messages import Features


@dataclass(frozen=True)
class FeatureSettings:
    """SIFT settings. ``max_keypoints`` bounds memory per stored sample (0 = no limit)."""

    max_keypoints: int = 600
    margin_px: int = 8          # context kept around the mask so edge descriptors are stable
    # Below OpenCV's 0.04: a held-up object is small in a 640x480 frame, and the weaker
    # keypoints on it still match reliably once RANSAC has removed the chance ones.
    contrast_threshold: float = 0.03
    # Regions narrower than this (in either direction) are enlarged 2x before SIFT: a
    # banana or an apple at 85 cm is 30-50 px across, where SIFT's coarse scales see mostly
    # the outline; enlarged, it finds the surface's detail (turned views of the thesis's
    # small objects went from mostly unknown to mostly recognised on rendered scenes).
    small_region_px: int = 96

    def __post_init__(self) -> None:
        if self.max_keypoints < 0 or self.margin_px < 0 or self.small_region_px < 0:
            raise ValueError("max_keypoints, margin_px and small_region_px must not be negative")
        if not 0 < self.contrast_threshold < 1:
            raise ValueError("contrast_threshold must be between 0 and 1")


def extract_features(frame: Frame, mask: np.ndarray | None = None,
                     settings: FeatureSettings = FeatureSettings()) -> Features:
    """SIFT (cv2.SIFT_create) on the colour image with everything outside ``mask`` blanked.

    Blanking the background, as the thesis did, keeps wall texture out of the descriptors
    of keypoints near the object's outline; SIFT runs on the mask's bounding box only.
    """
    gray = frame.rgb
    x0, y0 = 0, 0
    if mask is not None:
        mask = np.ascontiguousarray(mask, dtype=bool)
        if mask.shape != gray.shape[:2]:
            raise ValueError("the mask must have the frame's size")
        if not mask.any():
            return Features.empty()
        bx, by, bw, bh = cv2.boundingRect(mask.view(np.uint8))
        m = settings.margin_px
        y0, y1 = max(0, by - m), min(gray.shape[0], by + bh + m)
        x0, x1 = max(0, bx - m), min(gray.shape[1], bx + bw + m)
        crop_mask = mask[y0:y1, x0:x1].astype(np.uint8) * 255
        gray = cv2.cvtColor(gray[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY)
        gray[crop_mask == 0] = 0
    else:
        gray = cv2.cvtColor(gray, cv2.COLOR_BGR2GRAY)
        crop_mask = None
    sift = cv2.SIFT_create(nfeatures=settings.max_keypoints,
                           contrastThreshold=settings.contrast_threshold)
    scale = 1.0
    if crop_mask is not None and min(gray.shape) < settings.small_region_px:
        scale = 2.0
        gray = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
        crop_mask = cv2.resize(crop_mask, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    keypoints, descriptors = sift.detectAndCompute(gray, crop_mask)
    if descriptors is None or not keypoints:
        return Features.empty()
    # KeyPoint_convert: the same float32 positions as [kp.pt for kp in keypoints], without
    # a Python loop over up to 600 keypoints (0.2 ms a frame)
    points = cv2.KeyPoint_convert(keypoints).reshape(-1, 2) / np.float32(scale) \
        + np.float32([x0, y0])
    return Features(points=points, points_mm=points_mm(frame, points),
                    descriptors=descriptors.astype(np.float32))


def points_mm(frame: Frame, points: np.ndarray) -> np.ndarray:
    """Camera coordinates (mm) of pixel positions; NaN where depth has no reading."""
    h, w = frame.depth.shape
    u = np.clip(np.round(points[:, 0]).astype(int), 0, w - 1)
    v = np.clip(np.round(points[:, 1]).astype(int), 0, h - 1)
    z = frame.depth[v, u].astype(np.float64)
    xyz = frame.intrinsics.backproject(points[:, 0], points[:, 1], z)
    xyz[z == 0] = np.nan
    return xyz.astype(np.float32)
