"""Choose a few diverse views from the frames of one presentation.

While the tutor turns an object in front of the camera, consecutive frames look alike; a
stored sample per frame would multiply memory and matching time for little gain. Instead
start from the middle frame (the object facing the camera, as tutors show things) and keep
adding the frame least like everything kept so far, while it is unlike enough to be a new
side. Similarity is the thesis's harmonic score of ratio-test matches, so "unlike" means
"would not have been recognised from the views already kept".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from kille_voice.messages import Features
from kille_voice.perception.match import harmonic_score
from kille_voice.perception.pipeline import MIN_KEYPOINTS


@dataclass(frozen=True)
class ViewSettings:
    """``new_view_below``: a frame whose similarity to every kept view is below this is new."""

    max_views: int = 5
    new_view_below: float = 0.3
    min_keypoints: int = MIN_KEYPOINTS
    ratio: float = 0.75

    def __post_init__(self) -> None:
        if self.max_views < 1:
            raise ValueError("max_views must be at least 1")
        if not 0 < self.new_view_below <= 1:
            raise ValueError("new_view_below must be in (0, 1]")
        if self.min_keypoints < 2:
            raise ValueError("min_keypoints must be at least 2")
        if not 0 < self.ratio < 1:
            raise ValueError("ratio must be between 0 and 1")


def _features(item) -> Features:
    return item if isinstance(item, Features) else item.features


def similarity(a: Features, b: Features, ratio: float = 0.75) -> float:
    """Harmonic score of ratio-test matches between two views (0 = nothing in common)."""
    if len(a) < 2 or len(b) < 2:
        return 0.0
    matcher = cv2.BFMatcher(cv2.NORM_L2)
    pairs = matcher.knnMatch(np.float32(a.descriptors), np.float32(b.descriptors), k=2)
    good = sum(1 for p in pairs if len(p) == 2 and p[0].distance < ratio * p[1].distance)
    return harmonic_score(good, len(a), len(b))


def select_view_indices(items: Sequence, settings: ViewSettings = ViewSettings()) -> list[int]:
    """Indices (in presentation order) of the views worth storing."""
    usable = [i for i, item in enumerate(items) if len(_features(item)) >= settings.min_keypoints]
    if not usable:
        return []
    kept = [usable[len(usable) // 2]]
    # closest[i]: similarity of frame i to the most similar kept view
    closest = {i: similarity(_features(items[i]), _features(items[kept[0]]), settings.ratio)
               for i in usable if i not in kept}
    while closest and len(kept) < settings.max_views:
        candidate = min(closest, key=lambda i: (closest[i], i))
        if closest[candidate] >= settings.new_view_below:
            break
        kept.append(candidate)
        del closest[candidate]
        chosen = _features(items[candidate])
        for i in closest:
            closest[i] = max(closest[i], similarity(_features(items[i]), chosen, settings.ratio))
    return sorted(kept)


def select_views(items: Sequence, settings: ViewSettings = ViewSettings()) -> list[Features]:
    """The chosen views' Features. ``items`` are Features or objects with ``.features``."""
    return [_features(items[i]) for i in select_view_indices(items, settings)]
