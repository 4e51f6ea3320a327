"""Object recognisers: the thesis's Algorithm 1 and the project's indexed, verified matcher.

Both follow scikit-learn's shape: ``fit(samples)`` with (name, Features) pairs, then
``predict(features) -> Recognition``; ``predict_frames`` averages several frames (the
thesis's evaluation mode used 10).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from kille_voice.messages import Features, ObjectScore, Recognition

FLANN_KDTREE = 1


def harmonic_score(good: int, model_size: int, perceived_size: int) -> float:
    """Thesis Algorithm 1: harmonic mean of good/len(model) and good/len(perceived)."""
    if good <= 0 or model_size <= 0 or perceived_size <= 0:
        return 0.0
    m1, m2 = good / model_size, good / perceived_size
    return 2 * m1 * m2 / (m1 + m2)


def _recognition(scores: dict[str, float], matches: dict[str, int], threshold: float,
                 min_matches: int) -> Recognition:
    ranked = tuple(ObjectScore(n, float(s))
                   for n, s in sorted(scores.items(), key=lambda kv: (-kv[1], kv[0])))
    if not ranked:
        return Recognition(ranked=(), verdict="unknown")
    best = ranked[0]
    second = ranked[1].score if len(ranked) > 1 else 0.0
    used = int(matches.get(best.name, 0))
    known = best.score > 0 and best.score >= threshold and used >= min_matches
    return Recognition(ranked=ranked, verdict="known" if known else "unknown",
                       margin=float(best.score - second), matches=used)


class _FrameAveraging:
    """Multi-frame recognition shared by both matchers: mean score per name over frames."""

    def _threshold(self) -> tuple[float, int]:
        raise NotImplementedError

    def predict(self, features: Features) -> Recognition:
        raise NotImplementedError

    def predict_frames(self, frames: Sequence[Features]) -> Recognition:
        if not frames:
            raise ValueError("predict_frames needs at least one frame's features")
        totals: dict[str, float] = defaultdict(float)
        matches: dict[str, int] = defaultdict(int)
        for features in frames:
            result = self.predict(features)
            for item in result.ranked:
                totals[item.name] += item.score / len(frames)
            if result.ranked:
                top = result.ranked[0].name
                matches[top] = max(matches[top], result.matches)
        threshold, min_matches = self._threshold()
        return _recognition(dict(totals), dict(matches), threshold, min_matches)


class ThesisMatcher(_FrameAveraging):
    """Thesis Algorithm 1: a FLANN kNN match against every stored sample in turn.

    For each sample: k = 2 nearest neighbours from the longer descriptor list into the
    shorter, Lowe's ratio test at 0.75, score = harmonic mean; samples of one name averaged.
    The thesis always answered with the best name; ``unknown_below`` (default 0) lets the
    baseline say "unknown" too when it is compared with a calibrated recogniser.
    """

    def __init__(self, ratio: float = 0.75, unknown_below: float = 0.0, checks: int = 50):
        if not 0 < ratio < 1:
            raise ValueError("ratio must be between 0 and 1")
        if unknown_below < 0:
            raise ValueError("unknown_below must not be negative")
        self.ratio = ratio
        self.unknown_below = unknown_below
        self.checks = checks
        self.samples_: list[tuple[str, np.ndarray]] = []

    def fit(self, samples: Sequence[tuple[str, Features]]) -> "ThesisMatcher":
        self.samples_ = [(name, np.ascontiguousarray(f.descriptors, np.float32))
                         for name, f in samples]
        return self

    def _threshold(self) -> tuple[float, int]:
        return self.unknown_below, 0

    def _good_matches(self, model: np.ndarray, perceived: np.ndarray) -> int:
        if len(model) < 2 or len(perceived) < 2:
            return 0
        query, train = (model, perceived) if len(model) >= len(perceived) else (perceived, model)
        # A new matcher per sample, as the thesis's loop did: the index is built on every call.
        flann = cv2.FlannBasedMatcher({"algorithm": FLANN_KDTREE, "trees": 5},
                                      {"checks": self.checks})
        pairs = flann.knnMatch(query, train, k=2)
        return sum(1 for pair in pairs
                   if len(pair) == 2 and pair[0].distance < self.ratio * pair[1].distance)

    def predict(self, features: Features) -> Recognition:
        perceived = np.ascontiguousarray(features.descriptors, np.float32)
        per_name: dict[str, list[float]] = defaultdict(list)
        good_per_name: dict[str, list[int]] = defaultdict(list)
        for name, model in self.samples_:
            good = self._good_matches(model, perceived)
            per_name[name].append(harmonic_score(good, len(model), len(perceived)))
            good_per_name[name].append(good)
        scores = {n: float(np.mean(v)) for n, v in per_name.items()}
        matches = {n: int(round(np.mean(v))) for n, v in good_per_name.items()}
        return _recognition(scores, matches, self.unknown_below, 0)


@dataclass(frozen=True)
class MatcherSettings:
    """Settings of ObjectMatcher.

    ``unknown_below`` is the floor of the unknown threshold; ``fit`` raises it to what
    impostors score (stored samples matched with their own name left out) so the verdict
    follows the knowledge actually stored.
    """

    # Looser than the thesis's 0.75 because the second neighbour here is the nearest of a
    # *different* object (a stricter test than a second match inside the same sample) and
    # RANSAC removes what slips through; 0.85 recognised more turned views at no cost in
    # false "known" answers on rendered scenes.
    ratio: float = 0.85
    neighbours: int = 8
    trees: int = 4
    checks: int = 32
    ransac_px: float = 6.0
    # Small objects (an apple) carry only 20-40 keypoints, so few inliers must do; the share
    # keeps chance fits among many candidates out. Both chosen on rendered turned views
    # (kille-voice eval objects --protocol rotation) with 30 never-taught objects at 0 known.
    min_inliers: int = 6
    min_inlier_share: float = 0.25
    # With one object known there are no impostors to calibrate on; never-taught objects
    # then scored up to 0.046 on rendered scenes, true (even turned) views rarely below 0.07.
    unknown_below: float = 0.06
    calibration_samples: int = 24
    calibration_margin: float = 1.5
    unknown_ceiling: float = 0.12

    def __post_init__(self) -> None:
        if not 0 < self.ratio < 1:
            raise ValueError("ratio must be between 0 and 1")
        if self.neighbours < 2 or self.trees < 1 or self.checks < 1:
            raise ValueError("neighbours must be >= 2, trees and checks >= 1")
        if self.ransac_px <= 0:
            raise ValueError("ransac_px must be positive")
        if self.min_inliers < 4:
            raise ValueError("min_inliers must be at least 4 (an affine fit alone needs 3 points)")
        if not 0 <= self.min_inlier_share <= 1:
            raise ValueError("min_inlier_share must be in [0, 1]")
        if not 0 <= self.unknown_below <= self.unknown_ceiling < 1:
            raise ValueError("need 0 <= unknown_below <= unknown_ceiling < 1")
        if self.calibration_samples < 0 or self.calibration_margin < 1:
            raise ValueError("calibration_samples must be >= 0 and calibration_margin >= 1")


class ObjectMatcher(_FrameAveraging):
    """One approximate-nearest-neighbour index over every stored descriptor, then RANSAC.

    A perceived descriptor is matched once against the whole index (FLANN kd-trees built in
    ``fit``) instead of once per sample. Lowe's ratio test compares the nearest neighbour
    with the nearest one of a *different* object, so several views of one object do not
    cancel each other out. Each sample's matches are then checked geometrically: only the
    inliers of a RANSAC affine fit between the sample's keypoints and the perceived ones
    count, which removes the chance matches that make Algorithm 1's scores noisy.
    """

    def __init__(self, settings: MatcherSettings = MatcherSettings()):
        self.settings = settings
        self.names_: list[str] = []
        self.threshold_ = settings.unknown_below

    def fit(self, samples: Sequence[tuple[str, Features]]) -> "ObjectMatcher":
        s = self.settings
        samples = [(n, f) for n, f in samples if len(f) > 0]
        self.names_ = sorted({n for n, _ in samples})
        name_index = {n: i for i, n in enumerate(self.names_)}
        self.sample_name_ = np.array([name_index[n] for n, _ in samples], np.int64)
        self.sample_size_ = np.array([len(f) for _, f in samples], np.int64)
        self.points_ = [np.asarray(f.points, np.float32) for _, f in samples]
        self.offsets_ = np.concatenate([[0], np.cumsum(self.sample_size_)]).astype(np.int64)
        self.index_ = None
        if samples:
            descriptors = np.ascontiguousarray(
                np.vstack([f.descriptors for _, f in samples]), np.float32)
            self.row_sample_ = np.repeat(np.arange(len(samples)), self.sample_size_)
            self.row_name_ = self.sample_name_[self.row_sample_]
            self.index_ = cv2.flann_Index(descriptors, {"algorithm": FLANN_KDTREE, "trees": s.trees})
            # cv2.flann_Index keeps its own copy of the descriptors, so ours can go.
            self.descriptor_bytes_ = descriptors.nbytes
        self.threshold_ = self._calibrate(samples)
        return self

    def _calibrate(self, samples) -> float:
        """Impostor scores: each probed sample matched with its own name excluded."""
        s = self.settings
        if len(self.names_) < 2 or s.calibration_samples == 0:
            return s.unknown_below
        picks = np.linspace(0, len(samples) - 1, min(s.calibration_samples, len(samples)))
        impostor = [self._scores(samples[int(i)][1], exclude=samples[int(i)][0])
                    for i in np.unique(picks.astype(int))]
        best = [max(scores.values(), default=0.0) for scores, _ in impostor]
        # Capped: one object taught under two names (a misheard word not yet merged) makes
        # its impostor score as high as a true match and must not silence every answer.
        raised = np.quantile(best, 0.9) * s.calibration_margin
        return float(max(s.unknown_below, min(s.unknown_ceiling, raised)))

    def _threshold(self) -> tuple[float, int]:
        return self.threshold_, self.settings.min_inliers

    def _scores(self, features: Features, exclude: str | None = None):
        s = self.settings
        scores = {n: 0.0 for n in self.names_ if n != exclude}
        inliers_by_name: dict[str, int] = {}
        if self.index_ is None or len(features) < 2:
            return scores, inliers_by_name
        query = np.ascontiguousarray(features.descriptors, np.float32)
        k = int(min(s.neighbours, len(self.row_name_)))
        rows, dist = self.index_.knnSearch(query, k, params={"checks": s.checks})
        rows = rows.astype(np.int64).reshape(len(query), k)
        dist = np.sqrt(np.maximum(dist.reshape(len(query), k), 0))   # FLANN gives squared L2
        names = self.row_name_[rows]
        if exclude is not None:
            excluded = self.names_.index(exclude)
            dist = np.where(names == excluded, np.inf, dist)
            order = np.argsort(dist, axis=1, kind="stable")
            rows, dist, names = (np.take_along_axis(a, order, 1) for a in (rows, dist, names))
        first = names[:, 0]
        every = np.arange(len(query))
        other = names != first[:, None]
        # The second distance of the ratio test: the nearest descriptor of another object;
        # failing that (one object known, or all k neighbours on it), the second nearest
        # of the same sample (Lowe's own test, as in Algorithm 1); failing that, the k-th.
        samples_k = self.row_sample_[rows]
        same_sample = samples_k == samples_k[:, :1]
        same_sample[:, 0] = False
        second = np.where(other.any(axis=1), dist[every, other.argmax(axis=1)],
                          np.where(same_sample.any(axis=1), dist[every, same_sample.argmax(axis=1)],
                                   dist[:, -1]))
        accepted = np.isfinite(dist[:, 0]) & (dist[:, 0] < s.ratio * second)
        # Every neighbour of the same object within the ratio is a candidate for its sample.
        candidate = accepted[:, None] & (names == first[:, None]) & (dist < s.ratio * second[:, None])
        q_idx, col = np.nonzero(candidate)
        if not len(q_idx):
            return scores, inliers_by_name
        row = rows[q_idx, col]
        sample = self.row_sample_[row]
        # One correspondence per (perceived keypoint, sample): the nearest (columns are sorted).
        _, first_hit = np.unique(q_idx * len(self.sample_size_) + sample, return_index=True)
        q_idx, row, sample = q_idx[first_hit], row[first_hit], sample[first_hit]
        for sample_id in np.unique(sample):
            pick = sample == sample_id
            if pick.sum() < s.min_inliers:
                continue
            model_pts = self.points_[sample_id][row[pick] - self.offsets_[sample_id]]
            seen_pts = np.asarray(features.points, np.float32)[q_idx[pick]]
            inliers = self._inliers(model_pts, seen_pts)
            # Three points always fit an affine map, so a few "inliers" among many
            # candidates are chance; a real view explains a good share of its matches.
            if inliers < s.min_inliers or inliers < s.min_inlier_share * pick.sum():
                continue
            name = self.names_[self.sample_name_[sample_id]]
            score = harmonic_score(inliers, int(self.sample_size_[sample_id]), len(features))
            if score > scores.get(name, 0.0):
                scores[name] = score
                inliers_by_name[name] = inliers
        return scores, inliers_by_name

    def _inliers(self, model_pts: np.ndarray, seen_pts: np.ndarray) -> int:
        # A full affine map absorbs the foreshortening of a turned face, which a similarity
        # cannot; RANSAC keeps the matches consistent with the dominant face.
        _, mask = cv2.estimateAffine2D(model_pts, seen_pts, method=cv2.RANSAC,
                                       ransacReprojThreshold=self.settings.ransac_px,
                                       maxIters=500, confidence=0.99, refineIters=0)
        return int(mask.sum()) if mask is not None else 0

    def predict(self, features: Features) -> Recognition:
        scores, inliers = self._scores(features)
        return _recognition(scores, inliers, self.threshold_, self.settings.min_inliers)
