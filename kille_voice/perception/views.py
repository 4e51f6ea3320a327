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


# --------------------------------------------------------------------- active learning

@dataclass(frozen=True)
class SideSettings:
    """``ratio``/``min_matches``: 3-D matches two views need before their relative turn is
    trusted; ``inlier_mm``: RANSAC's tolerance on a keypoint's camera position (depth at
    85 cm scatters by 2-3 mm, keypoints move a few mm more between frames)."""

    ratio: float = 0.75
    min_matches: int = 8
    inlier_mm: float = 8.0
    iterations: int = 200
    half_span_degrees: float = 60.0
    # Relating views costs one match per pair tried (about 20 ms each): an object with more
    # stored views is judged on this many of them, spread evenly (16 take about half a
    # second on 2 cores, and the dialogue waits for it after a lesson).
    max_views: int = 16

    def __post_init__(self) -> None:
        if not 0 < self.ratio < 1 or self.min_matches < 3 or self.inlier_mm <= 0:
            raise ValueError("need 0 < ratio < 1, min_matches >= 3 and inlier_mm > 0")
        if self.iterations < 1 or not 0 < self.half_span_degrees < 180:
            raise ValueError("iterations must be >= 1 and half_span_degrees in (0, 180)")
        if self.max_views < 2:
            raise ValueError("max_views must be at least 2")


def _rigid(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation R (Kabsch) with b - mean(b) ~ R (a - mean(a))."""
    ca, cb = a - a.mean(axis=0), b - b.mean(axis=0)
    u, _, vt = np.linalg.svd(ca.T @ cb)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def relative_turn(a: Features, b: Features, settings: SideSettings = SideSettings()) -> float | None:
    """Degrees the object turned about the vertical axis from view ``a`` to view ``b``, from
    their matched keypoints' camera positions (a rigid fit under RANSAC); None when the two
    views share too little to tell (as the front and the back of a box do)."""
    if len(a) < settings.min_matches or len(b) < settings.min_matches:
        return None
    pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(np.float32(a.descriptors),
                                               np.float32(b.descriptors), k=2)
    good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < settings.ratio * p[1].distance]
    pa = np.array([a.points_mm[m.queryIdx] for m in good], np.float64).reshape(-1, 3)
    pb = np.array([b.points_mm[m.trainIdx] for m in good], np.float64).reshape(-1, 3)
    finite = np.isfinite(pa).all(axis=1) & np.isfinite(pb).all(axis=1)
    pa, pb = pa[finite], pb[finite]
    if len(pa) < settings.min_matches:
        return None
    rng = np.random.default_rng(0)              # the same views always give the same answer
    best = np.zeros(len(pa), bool)
    for _ in range(settings.iterations):
        pick = rng.choice(len(pa), 3, replace=False)
        r = _rigid(pa[pick], pb[pick])
        t = pb[pick].mean(axis=0) - r @ pa[pick].mean(axis=0)
        inliers = np.linalg.norm(pa @ r.T + t - pb, axis=1) < settings.inlier_mm
        if inliers.sum() > best.sum():
            best = inliers
    if best.sum() < settings.min_matches:
        return None
    r = _rigid(pa[best], pb[best])
    return float(np.degrees(np.arctan2(r[0, 2], r[2, 2])))


@dataclass(frozen=True)
class SideCoverage:
    """How far apart an object's stored views are: ``turns`` are degrees relative to the
    first view for those that could be related to it (directly or through another view);
    ``unrelated`` counts the rest."""

    turns: tuple[float, ...]
    unrelated: int
    span_degrees: float
    needs_other_side: bool


def side_coverage(views: Sequence, settings: SideSettings = SideSettings()) -> SideCoverage:
    """Whether every stored view of an object lies within +-``half_span_degrees`` of the
    others, so the dialogue can ask "Could you show me the back of the book?".

    A view that cannot be related to the first one shares nothing with it, which happens
    when it shows another side; then the object is not asked about. Of more than
    ``max_views`` views, that many spread evenly over them are compared (``turns`` and
    ``unrelated`` then count those).
    """
    features = [_features(v) for v in views]
    if not features:
        return SideCoverage((), 0, 0.0, False)
    if len(features) > settings.max_views:
        keep = np.linspace(0, len(features) - 1, settings.max_views).round().astype(int)
        features = [features[i] for i in keep]
    # Chained: a view at +60 shares little with one at -60 but much with the one at 0.
    placed: dict[int, float] = {0: 0.0}
    grew = True
    while grew and len(placed) < len(features):
        grew = False
        for i in range(len(features)):
            if i in placed:
                continue
            for j, at in list(placed.items()):
                turn = relative_turn(features[j], features[i], settings)
                if turn is not None:
                    placed[i] = at + turn
                    grew = True
                    break
    turns = [placed[i] for i in sorted(placed)]
    unrelated = len(features) - len(placed)
    span = max(turns) - min(turns)
    return SideCoverage(tuple(round(t, 1) for t in turns), unrelated, round(span, 1),
                        unrelated == 0 and span <= 2 * settings.half_span_degrees)
