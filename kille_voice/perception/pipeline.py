"""Frame -> regions -> features: what the dialogue sees of the scene."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from kille_voice.errors import ErrorCode, PerceptionError
from kille_voice.frames import Frame
from kille_voice.messages import Features
from kille_voice.perception.features import FeatureSettings, extract_features
from kille_voice.perception.segment import DepthBand, Region, SegmentSettings, segment

# Fewer keypoints than this cannot be told apart from chance matches (an affine RANSAC
# fit needs a handful of inliers on top of the 3 it is built from).
MIN_KEYPOINTS = 20


@dataclass(frozen=True, eq=False)
class SceneView:
    """One frame, its object regions (left to right) and one Features per region."""

    frame: Frame
    regions: list[Region] = field(default_factory=list)
    features: list[Features] = field(default_factory=list)

    def focus(self) -> int | None:
        """Index of the region of interest, or None when nothing is in view.

        The thesis's "object in focus": the region nearest the optical axis (the tutor holds
        the object up in front of the camera), the nearer one on a tie. The dialogue picks
        the same one, so the command line and the agent learn the same object.
        """
        if not self.regions:
            return None

        def off_axis(i: int) -> tuple[float, float]:
            x, y, z = self.regions[i].centroid_mm
            return (math.hypot(x, y), z)

        return min(range(len(self.regions)), key=off_axis)

    def focus_features(self, min_keypoints: int = MIN_KEYPOINTS) -> Features:
        """Features of the region of interest; PerceptionError when there is too little."""
        index = self.focus()
        if index is None:
            raise PerceptionError(code=ErrorCode.PERCEPTION_NOTHING_IN_FRONT)
        features = self.features[index]
        if len(features) < min_keypoints:
            raise PerceptionError(code=ErrorCode.PERCEPTION_TOO_LITTLE_DETAIL,
                                  keypoints=len(features), needed=min_keypoints)
        return features


class Perceiver:
    """Segments a frame by depth and extracts SIFT features of every region."""

    def __init__(self, band: DepthBand = DepthBand(), min_keypoints: int = MIN_KEYPOINTS,
                 segment_settings: SegmentSettings = SegmentSettings(),
                 feature_settings: FeatureSettings = FeatureSettings()):
        if min_keypoints < 1:
            raise ValueError("min_keypoints must be at least 1")
        self.band = band
        self.min_keypoints = min_keypoints
        self.segment_settings = segment_settings
        self.feature_settings = feature_settings

    def perceive(self, frame: Frame) -> SceneView:
        """The scene as regions and features; no objects in the band -> empty lists."""
        try:
            regions = segment(frame, self.band, self.segment_settings)
        except PerceptionError:
            return SceneView(frame=frame)
        features = [extract_features(frame, r.mask, self.feature_settings) for r in regions]
        return SceneView(frame=frame, regions=regions, features=features)
