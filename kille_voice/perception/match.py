"""Object recognisers: the thesis's Algorithm 1 and the project's indexed, verified matcher.

Both follow scikit-learn's shape: ``fit(samples)`` with (name, Features) pairs, then
``predict(features) -> Recognition``; ``predict_frames`` averages several frames (the
thesis's evaluation mode used 10).
"""

from __future__ import annotations

import functools
import logging
import threading
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass, field, replace
from typing import Hashable, Iterable, Sequence

import cv2
import numpy as np

from kille_voice.messages import Features, ObjectScore, Recognition
from kille_voice.perception.describe import DescribeSettings, closest, combine, describe_points
from kille_voice.perception.hugepages import huge_pages_for_new_memory

FLANN_LINEAR = 0
FLANN_KDTREE = 1
SIFT_WIDTH = 128

log = logging.getLogger(__name__)


def harmonic_score(good: int, model_size: int, perceived_size: int) -> float:
    """Thesis Algorithm 1: harmonic mean of good/len(model) and good/len(perceived)."""
    if good <= 0 or model_size <= 0 or perceived_size <= 0:
        return 0.0
    m1, m2 = good / model_size, good / perceived_size
    return 2 * m1 * m2 / (m1 + m2)


def _ranked(scores: dict[str, float]) -> tuple[ObjectScore, ...]:
    """Names by falling score, ties in name order."""
    return tuple(ObjectScore(n, float(s))
                 for n, s in sorted(scores.items(), key=lambda kv: (-kv[1], kv[0])))


def _recognition(scores: dict[str, float], matches: dict[str, int], threshold: float,
                 min_matches: int, ranked: tuple[ObjectScore, ...] | None = None) -> Recognition:
    """The verdict on ``scores``; ``ranked`` may be given when the caller has ranked them."""
    ranked = _ranked(scores) if ranked is None else ranked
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
    # the geometric checks remove what slips through. A view turned 30 degrees past the
    # presentation shares few descriptors with it, and the studio renderer's printed
    # objects share fonts, stripes and barcodes, so at 0.85 the nearest other object
    # took most of such a view's true matches; 0.95 keeps them and the 3-D check below
    # throws out the extra chance ones.
    ratio: float = 0.95
    neighbours: int = 8
    trees: int = 4
    checks: int = 32
    ransac_px: float = 6.0
    # After the affine fit, only matches that one 3-D similarity of the keypoints' camera
    # positions also explains count (see rigid_inliers); 0 turns this check off. 8 mm is
    # depth noise at 1 m plus a keypoint's drift between frames.
    rigid_mm: float = 8.0
    rigid_scale: tuple[float, float] = (0.75, 1.33)
    # Small objects (an apple) carry only 20-40 keypoints, so few inliers must do; the share
    # keeps chance fits among many candidates out. These, the ratio and the floor below were
    # chosen together on rendered turned views (rotation protocol) of the synthetic seeds
    # 0-1 and studio seeds 1-3, with each object also shown to a matcher that was never
    # taught it: 0 of its 8 views answered with a name, for every object of all five sets.
    min_inliers: int = 7
    min_inlier_share: float = 0.25
    # Weak geometry plus appearance (issue 14.1, the sides): a view short of acceptance
    # whose best name still has this many verified inliers (the same share) is named as it
    # when its size, shape and colours agree with that name's stored views and no other's
    # (``predict``'s ``agreeing``). 0: never.
    weak_min_inliers: int = 4
    # Never-taught views still named (issue 14): an instance match on fewer verified inliers
    # than this is refused when the view's colours share less than the back guess's overlap
    # (0.3) with every stored view of that name (``predict``'s ``agreeing``,
    # ``Agreement.unlike``). Each such name on the second tuning sets (studio seeds 8-10,
    # synthetic 5-6; rotation, each object left out in turn or taught alone) had 7-9 inliers
    # and colours overlapping 0.11-0.24 (a jar as the tea tin, a mug as the tissue box, a cup
    # as the apple); every instance match of the object shown there overlapped its name's
    # views by 0.25 or more. Chosen there: never-taught views named 1 -> 0 of 400 left out and
    # 6 -> 0 of 3,600 taught alone; on the first tuning sets (synthetic 0-1, studio 1-3) 0 ->
    # 0 and 4 -> 0; sides (45-315 degrees) and backs unchanged on both, at every bound from 10
    # to 15 (20: one side fewer). Tried and dropped: the main-colour share too (0.35: a side
    # fewer from a bound of 9 or 11), an overlap of 0.25 (2 of the first sets' 4 left), no
    # bound on the inliers (a side fewer). Scored once, held out (studio 0, 4, 5, synthetic 2,
    # 3) and fresh (studio 6, 7, synthetic 4): taught alone, named 2, 3, 0, 1, 2, 1, 0, 0 ->
    # 1, 0, 0, 0, 0, 0, 0, 0 of 720; sides and backs unchanged. 0: never.
    colour_check_below: int = 12
    # ... and a match on fewer than this many inliers is refused when the view's colours
    # share less than BackGuessSettings.very_unlike_overlap (0.2) with every stored view of
    # its name (``Agreement.very_unlike``): colours that far apart are another object, not
    # the same one under other light. On the third tuning sets (studio seeds 11-14,
    # synthetic 7-8; h14b) a soup can at 135 degrees, shown to a matcher taught the mug
    # alone, was named the mug on 17 inliers, colours overlapping 0.11 (the two share a
    # printed label); every instance match of the object shown, on all 16 tuning sets
    # (first, second and third), overlapped its name's views by 0.25 or more (0.26 and
    # 0.28 at 19 and 14 inliers, 0.37 from 30 up). Sides, backs and the category
    # protocol's figures (studio 1, 8, 9) unchanged at every bound from 18 up (none too)
    # and every overlap from 0.12 to 0.25 (0.28: two sides fewer); never-taught named, taught
    # alone, 2 -> 1 of 11,520 there. The bound keeps a match on many inliers whatever its
    # colours. Tried and dropped there: the main colours' share asked of a marginal match
    # too (0.2-0.4 below 9-12 inliers: 1-4 sides fewer; the other never-taught view left,
    # a mug as the soup can on 8 inliers, agrees in colour, 0.44 and 0.36), a limit on its
    # height ratio (sides of the tissue box differ by up to 0.21, that mug by 0.12), and,
    # for the back guess, every tighter size, colour, height or depth limit that refused
    # its 2 never-taught guesses of the second tuning sets (a ball as the mug, a juice
    # carton as the book; sizes within 0.2 and 0.22, colours 0.39 and 0.32): 14 or more
    # of the 360 backs lost. Scored once, held out (studio 0, 4, 5, synthetic 2, 3) and fresh
    # (studio 6, 7, synthetic 4): taught alone, named 1, 0, 0, 0, 0, 0, 0, 0 -> 0 of 720
    # each (studio 0's mug at 225 degrees as the bottle), named or guessed 2 -> 1 there;
    # left out unchanged (studio 0's ball and studio 4's book still guessed); sides, backs
    # and the category protocol (studio 0: 5 of 30 named as the taught one, 23 hedged
    # right) unchanged. 0: never.
    very_unlike_check_below: int = 30
    # With one object known there are no impostors to calibrate on. Taught one object,
    # shown each of the 9 others at 8 angles (studio seed 1, synthetic seed 0), the matcher
    # named 34 and 39 of 720 views at 0.06 before the 3-D check, 1 and 2 at 0.04 with it;
    # views turned 30 degrees past the presentation often score 0.04-0.06.
    unknown_below: float = 0.04
    calibration_samples: int = 24
    calibration_margin: float = 1.5
    unknown_ceiling: float = 0.12
    # Learning without a refit: new samples go to a small exact (FLANN linear) segment
    # beside the kd-tree index; once it holds this many descriptors (about 40 views) the
    # kd-trees are rebuilt over everything, in a background thread. Searching 8192 rows
    # exactly costs about 5 ms for a 200-keypoint view, a sixth of the frame budget.
    recent_rows: int = 8192
    # True: the main index is searched exactly too (FLANN linear), so any sequence of
    # add/remove gives exactly what a full refit gives; used to test that bookkeeping.
    exact: bool = False
    # False: rebuilds run in the calling thread (deterministic; for tests and benches).
    background_rebuild: bool = True
    # The nearest-neighbour search is most of a recognition (15 of 19 ms at 1,000 objects);
    # its query rows are split over this many threads (1: the calling thread only). Same
    # neighbours either way, so the same recognitions.
    search_threads: int = 2
    # A kd-tree segment of at least this many rows is moved to huge pages once built
    # (hugepages.py): at 1,000 objects (880k rows) the search took 10.4 instead of 13.1 ms
    # of CPU a frame, same neighbours, for 2-7 s more per build. 0: never.
    huge_pages_rows: int = 100_000
    describe: DescribeSettings = field(default_factory=DescribeSettings)

    def __post_init__(self) -> None:
        if self.recent_rows < 1:
            raise ValueError("recent_rows must be at least 1")
        if self.search_threads < 1:
            raise ValueError("search_threads must be at least 1")
        if self.huge_pages_rows < 0:
            raise ValueError("huge_pages_rows must not be negative (0 turns huge pages off)")
        if not 0 < self.ratio < 1:
            raise ValueError("ratio must be between 0 and 1")
        if self.neighbours < 2 or self.trees < 1 or self.checks < 1:
            raise ValueError("neighbours must be >= 2, trees and checks >= 1")
        if self.ransac_px <= 0:
            raise ValueError("ransac_px must be positive")
        if self.rigid_mm < 0:
            raise ValueError("rigid_mm must not be negative (0 turns the 3-D check off)")
        if len(self.rigid_scale) != 2 or not 0 < self.rigid_scale[0] <= 1 <= self.rigid_scale[1]:
            raise ValueError("rigid_scale must be (low, high) with 0 < low <= 1 <= high")
        if self.min_inliers < 4:
            raise ValueError("min_inliers must be at least 4 (an affine fit alone needs 3 points)")
        if not 0 <= self.min_inlier_share <= 1:
            raise ValueError("min_inlier_share must be in [0, 1]")
        if self.weak_min_inliers and not 4 <= self.weak_min_inliers <= self.min_inliers:
            raise ValueError("weak_min_inliers must be 0 (off) or between 4 and min_inliers")
        if self.colour_check_below and self.colour_check_below <= self.min_inliers:
            raise ValueError("colour_check_below must be 0 (off) or above min_inliers "
                             "(a match below min_inliers is no instance match to check)")
        if self.very_unlike_check_below and self.very_unlike_check_below <= self.min_inliers:
            raise ValueError("very_unlike_check_below must be 0 (off) or above min_inliers "
                             "(a match below min_inliers is no instance match to check)")
        if not 0 <= self.unknown_below <= self.unknown_ceiling < 1:
            raise ValueError("need 0 <= unknown_below <= unknown_ceiling < 1")
        if self.calibration_samples < 0 or self.calibration_margin < 1:
            raise ValueError("calibration_samples must be >= 0 and calibration_margin >= 1")


def sample_problem(features) -> str | None:
    """Why the matcher cannot use a sample (None when it can).

    A sample that reached the store from a bundle or an older version may carry arrays
    the matcher cannot search (issue 16: 64-wide descriptors stopped every recognition);
    the matcher leaves such a sample out and reports it instead of failing.
    """
    try:
        descriptors = np.asarray(features.descriptors)
        points = np.asarray(features.points)
    except (AttributeError, TypeError, ValueError):
        return "it is not a set of features"
    if descriptors.ndim != 2:
        return f"its descriptors are a {descriptors.ndim}-D array, not a table"
    if descriptors.shape[1] != SIFT_WIDTH:
        return f"its descriptors are {descriptors.shape[1]} wide, SIFT's are {SIFT_WIDTH}"
    if descriptors.dtype.kind not in "fiu":
        return f"its descriptors are {descriptors.dtype}, not numbers"
    if points.ndim != 2 or points.shape != (len(descriptors), 2):
        return (f"it has {len(points)} keypoint positions for {len(descriptors)} descriptors")
    if points.dtype.kind not in "fiu":
        return f"its keypoint positions are {points.dtype}, not numbers"
    if not (np.isfinite(descriptors).all() and np.isfinite(points).all()):
        return "it holds values that are not finite"
    return None


def _camera_points(points_mm, count: int) -> np.ndarray:
    """A sample's keypoints in camera mm (N x 3); all NaN when it came without them."""
    mm = np.asarray(points_mm, np.float32) if points_mm is not None else None
    if mm is None or mm.shape != (count, 3):
        return np.full((count, 3), np.nan, np.float32)
    return np.ascontiguousarray(mm)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # np.cross costs more in argument handling than in arithmetic on rows of 3
    return np.stack([u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1], u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
                     u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]], axis=1)


def _frames(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal frame (T x 3 x 3, axes as columns) and the perimeter of each of T
    triangles p (T x 3 points x 3); degenerate triangles get a zero perimeter."""
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    perimeter = (np.linalg.norm(e1, axis=1) + np.linalg.norm(e2, axis=1)
                 + np.linalg.norm(e2 - e1, axis=1))
    x = e1 / np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-9)
    z = _cross(x, e2)
    size = np.linalg.norm(z, axis=1, keepdims=True)
    perimeter = np.where(size[:, 0] > 1e-6 * perimeter ** 2, perimeter, 0.0)
    z = z / np.maximum(size, 1e-9)
    return np.stack([x, _cross(z, x), z], axis=2), perimeter


def _similarities_3d(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scale (T), rotation (T x 3 x 3) and translation (T x 3) with b ~ s R a + t carrying
    each triangle a (T x 3 x 3) onto b: the triad method (frames of the two triangles, the
    ratio of their perimeters), cheaper than a least-squares fit for RANSAC's samples."""
    # Both sides' frames in one pass (the numpy calls, not the arithmetic, are the cost).
    frames, sizes = _frames(np.concatenate([a, b]))
    frame_a, frame_b = frames[:len(a)], frames[len(a):]
    size_a, size_b = sizes[:len(a)], sizes[len(a):]
    rotation = frame_b @ frame_a.transpose(0, 2, 1)
    scale = np.where((size_a > 0) & (size_b > 0), size_b / np.maximum(size_a, 1e-9), 0.0)
    shift = b.mean(axis=1) - scale[:, None] * (rotation @ a.mean(axis=1)[:, :, None])[:, :, 0]
    return scale, rotation, shift


@functools.lru_cache(maxsize=1024)
def _triangle_picks(points: int, iterations: int) -> np.ndarray:
    """RANSAC's triangles (iterations x 3 point indices) for ``points`` matched points:
    seeded by the count, so the same matches always give the same count; kept, since
    making a Generator cost more than the rest of a small check."""
    picks = np.random.default_rng(points).integers(0, points, (iterations, 3))
    picks.flags.writeable = False
    return picks


def rigid_inliers(model_mm: np.ndarray, seen_mm: np.ndarray, tolerance_mm: float,
                  scale_range: tuple[float, float], fallback: int, iterations: int = 64) -> int:
    """How many of these matched keypoints one 3-D similarity (scale in ``scale_range``)
    carries from the sample's camera positions to the perceived ones within
    ``tolerance_mm``; ``fallback`` when fewer than half of them have depth on both sides.

    Why: an affine map of pixels fits 5-8 chance matches of another object now and then, so
    its threshold had to sit above the 5-10 inliers of a view turned 30 degrees past the
    presentation. Chance matches scattered in depth rarely agree on one rigid motion, so the
    3-D check lets fewer, real matches count. A scale is allowed so that a webcam's nominal
    depth (every pixel at one distance) still verifies like the affine map did.
    """
    return rigid_inliers_many([(model_mm, seen_mm)], tolerance_mm, scale_range, [fallback],
                              iterations)[0]


def rigid_inliers_many(pairs: Sequence[tuple[np.ndarray, np.ndarray]], tolerance_mm: float,
                       scale_range: tuple[float, float], fallbacks: Sequence[int],
                       iterations: int = 64) -> list[int]:
    """rigid_inliers of each (model_mm, seen_mm) pair, with the triangles of all pairs fitted
    in one batch: a recognition checks 3-5 samples, and per pair the fixed cost of some 60
    small numpy calls was most of the check's time. Each pair's count is what it alone gives
    (the same triangles, the same per-row arithmetic)."""
    counts = [0] * len(pairs)
    jobs = []
    for i, (model_mm, seen_mm) in enumerate(pairs):
        usable = np.isfinite(model_mm).all(axis=1) & np.isfinite(seen_mm).all(axis=1)
        if 2 * usable.sum() < len(model_mm):
            counts[i] = fallbacks[i]
            continue
        a, b = model_mm[usable].astype(np.float64), seen_mm[usable].astype(np.float64)
        if len(a) >= 3:          # repeated points in a triangle: degenerate, skipped below
            jobs.append((i, a, b, _triangle_picks(len(a), iterations)))
    if not jobs:
        return counts
    scale, rotation, shift = _similarities_3d(np.concatenate([a[p] for _, a, _, p in jobs]),
                                              np.concatenate([b[p] for _, _, b, p in jobs]))
    low, high = scale_range
    for j, (i, a, b, _) in enumerate(jobs):
        block = slice(j * iterations, (j + 1) * iterations)
        s, r, t = scale[block], rotation[block], shift[block]
        fits = (s >= low) & (s <= high)
        if not fits.any():
            continue
        moved = s[fits, None, None] * (a @ r[fits].transpose(0, 2, 1)) + t[fits, None]
        near = ((moved - b) ** 2).sum(axis=2) < tolerance_mm ** 2
        counts[i] = int(near.sum(axis=1).max())
    return counts


class _Segment:
    """One FLANN index over the descriptors of some samples, with each row's sample."""

    def __init__(self, slots: Sequence[int], descriptors: Sequence[np.ndarray], algorithm: int,
                 trees: int, huge_pages_rows: int = 0):
        sizes = np.array([len(d) for d in descriptors], np.int64)
        self.slots = np.asarray(slots, np.int64)
        self.rows = int(sizes.sum())
        self.row_slot = np.repeat(self.slots, sizes)
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self.row_local = (np.arange(self.rows, dtype=np.int64)
                          - np.repeat(starts, sizes)).astype(np.int32)
        data = np.ascontiguousarray(np.vstack(descriptors), np.float32)
        params = {"algorithm": algorithm}
        if algorithm == FLANN_KDTREE:
            params["trees"] = trees
        # cv2.flann_Index keeps its own copy of the descriptors, so ``data`` can go; that
        # copy and the trees' nodes are what a large index moves to huge pages.
        huge = 0 < huge_pages_rows <= self.rows
        with huge_pages_for_new_memory() if huge else nullcontext({"bytes": 0}) as paged:
            self.index = cv2.flann_Index(data, params)
        self.huge_page_bytes = paged["bytes"]

    def search(self, query: np.ndarray, k: int, checks: int, threads: int = 1):
        """k nearest rows of each query row: (sample slot, row within it, squared L2).

        With ``threads`` > 1 the query rows are split into that many blocks searched at
        once (OpenCV releases the GIL; each row's search is independent of the others and
        reads the index only, so the answer is the same as one call's).
        """
        k = min(k, self.rows)
        blocks = min(threads, len(query) // _MIN_BLOCK_ROWS)
        if blocks > 1:
            parts = np.array_split(query, blocks)
            pending = [_search_pool(blocks - 1).submit(self._knn, part, k, checks)
                       for part in parts[1:]]
            found = [self._knn(parts[0], k, checks)] + [p.result() for p in pending]
            idx = np.concatenate([i for i, _ in found])
            d2 = np.concatenate([d for _, d in found])
        else:
            idx, d2 = self._knn(query, k, checks)
        missing = idx < 0                       # FLANN pads with -1 when it finds fewer
        idx = np.where(missing, 0, idx)
        return (self.row_slot[idx], self.row_local[idx].astype(np.int64),
                np.where(missing, np.inf, d2))

    def _knn(self, query: np.ndarray, k: int, checks: int) -> tuple[np.ndarray, np.ndarray]:
        idx, d2 = self.index.knnSearch(query, k, params={"checks": checks})
        return (idx.astype(np.int64).reshape(len(query), k),
                d2.astype(np.float64).reshape(len(query), k))


# A block smaller than this is not worth a thread's hand-off (about 0.1 ms).
_MIN_BLOCK_ROWS = 32
_pools: dict[int, ThreadPoolExecutor] = {}
_pools_lock = threading.Lock()


def _search_pool(workers: int) -> ThreadPoolExecutor:
    """A process-wide pool of ``workers`` search threads (made on first use, kept)."""
    with _pools_lock:
        pool = _pools.get(workers)
        if pool is None:
            pool = _pools[workers] = ThreadPoolExecutor(workers,
                                                        thread_name_prefix="kille-search")
        return pool


@dataclass(frozen=True)
class _IndexState:
    """What a query reads: replaced whole (never changed in place) on add/remove/rebuild."""

    main: _Segment | None = None
    recent: _Segment | None = None
    recent_slots: tuple[int, ...] = ()
    removed_rows: int = 0                       # rows of ``main`` that belong to removed samples
    alive: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    name_of_slot: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    names: tuple[str, ...] = ()
    live_rows: int = 0

    @functools.cached_property
    def zero_scores(self) -> tuple[ObjectScore, ...]:
        """Every name at score 0, in name order: the tail of most rankings (made once per
        state; building 1,000 ObjectScores took 2-3 ms of every recognition)."""
        return tuple(ObjectScore(n, 0.0) for n in self.names)

    @functools.cached_property
    def name_index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    def zero_scores_without(self, scored: Iterable[str]) -> tuple[ObjectScore, ...]:
        """zero_scores less the ``scored`` names (a few slices, not a pass over all)."""
        cuts = sorted(self.name_index[n] for n in scored if n in self.name_index)
        zeros, tail, start = self.zero_scores, (), 0
        for cut in cuts:
            tail += zeros[start:cut]
            start = cut + 1
        return tail + zeros[start:]


class ObjectMatcher(_FrameAveraging):
    """One approximate-nearest-neighbour index over every stored descriptor, then RANSAC.

    A perceived descriptor is matched once against the whole index instead of once per
    sample. Lowe's ratio test compares the nearest neighbour with the nearest one of a
    *different* object, so several views of one object do not cancel each other out. Each
    sample's matches are then checked geometrically: only the inliers of a RANSAC affine
    fit between the sample's keypoints and the perceived ones count, and of those only the
    ones whose camera positions (from depth) one rigid motion explains, which removes the
    chance matches that make Algorithm 1's scores noisy.

    Learning without a refit (issue 14): ``add`` puts new samples in a small segment that
    is searched exactly (FLANN's linear index) beside the kd-tree segment; the nearest
    neighbours of both are merged by distance, so a new view is recognisable as soon as
    ``add`` returns. ``remove`` hides a sample's rows at once and rebuilds the kd-trees
    without them; ``rename`` only relabels. Once the exact segment holds
    ``recent_rows`` descriptors, or rows were removed, the kd-trees are rebuilt over every
    live sample in a background thread and swapped in when done.

    Tried and dropped (measured on 1,000 generated objects x 4 views, 880k descriptors,
    2 cores): faiss-cpu 1.16's IndexHNSWFlat took 544 s to build and 1.4 s to add one
    view; IndexIVFFlat (nlist 1024-4096) added a view in 30-50 ms but answered a 209-
    keypoint view in 70-300 ms against FLANN kd-trees' 35 ms at the same top-1 recall.

    Weak geometry plus appearance (issue 14.1, the sides: 45/90/270/315 degrees after one
    presentation, goal >= 85%). Most side misses were "unknown" at 90 and 270 degrees, 30
    degrees past the last view shown, with a few verified matches too few to accept. Given
    ``predict(..., agreeing=...)`` (the taught names whose stored views the view's size,
    shape and colours agree with: ``describe.BackGuesser.agreeing``, the back guess's
    tests), a view the matcher would refuse is named when that is exactly one name and that
    name has the best verified support short of acceptance: a score under the unknown
    threshold, or a sample's matches checked again with ``weak_min_inliers`` (4) as the
    minimum (affine RANSAC and the 3-D check, the same share of its candidates). Neither
    alone: the appearance names strangers (the back guess's trouble), and a weakly
    supported name is common for a stranger too (78 of the 400 left-out views of the tuning
    sets had one, diagnosed there with the same minimum). Not tuned: 4 is the least the 3-D
    check can test (three points always fit), the appearance tests are BackGuessSettings'.
    With the rule frozen, ``tests/measure_weak_geometry.py`` (the rotation protocol's
    ``run_protocol``, the project's recogniser alone, as it is and with the rule; the
    held-out "before" figures are the README's): sides, by score (``goal.accuracy``), of
    40 --
      tuning sets (the matcher's): synthetic 0 38 -> 38, synthetic 1 36 -> 36, studio 1
      36 -> 37, studio 2 35 -> 36, studio 3 35 -> 36; never-taught views named the same
      before and after (left out 0 of 80 on each; as the only object taught 2, 1, 1, 0, 0
      of 720, named by the instance match, the same views); baseline 40/40 on all five;
      held out, scored once before: studio 0 35 -> 38, studio 4 36 -> 38, studio 5 33 ->
      38 (82.5 -> 95%), synthetic 2 37 -> 38, synthetic 3 35 -> 36;
      fresh, never used for this matcher, scored once: studio 6 36 -> 39, studio 7 35 ->
      37, synthetic 4 37 -> 39.
    The backs (135-225 degrees) and every never-taught figure (named, and named or
    back-guessed) were unchanged on all 13 sets. What the never-taught check cannot see:
    another object of a taught kind (the category protocol, checked on tuning seeds studio
    1 and synthetic 0 only) got the taught one's name in 12 instead of 10 of 30 views on
    studio 1 ("the mug" for another mug; the category figure counts that right, hedged 20
    -> 21), 9 of 30 on synthetic 0 before and after. Cost: nothing for a view the matcher
    accepts or when ``agreeing`` is not given (``bench recognition --objects 100 --frames
    20``, project CPU 10.9 / 11.1 / 11.3 ms a frame before, 9.9 / 11.9 / 11.8 after,
    alternated, load 1.0-1.2); for a refused view the appearance test (0.1 ms) and, when it
    agrees with exactly one name, that name's weakly matched samples and only the rivals'
    that could outscore them are checked (checking every sample with 4-6 matches cost 1.4
    ms, the same answers): 0.0-0.45 ms of CPU more a refused view (min of 7 passes over the
    25-30 refused views of each tuning set, 10 objects taught, load 0.9-1.0). The
    recognisers that pass ``agreeing`` are the callers' (eval.objects.ProjectRecogniser,
    dialogue.scene): until they do, the agent and ``eval objects`` answer as before.

    Speed of one recognition (issue 14: < 30 ms a 640x480 frame at 1,000 objects on 2
    cores), profiled on the bench's own frames (1,000 objects x 4 views, 883,017 rows; 20
    frames of 125-471 keypoints): of 16-19 ms of matching, 12-15 ms was the FLANN kd-tree
    search and 2.6-5.3 ms the rest -- an ObjectScore made for each of the 1,000 names,
    the 3-D checks (3-4 a frame, 0.4-0.7 ms each, nearly all fixed numpy cost, 0.07 ms of
    it making the RANSAC Generator), a pass over the matches for each of ~100 samples hit.
    Kept, each giving the same recognitions (same ranked names and scores, verdicts,
    margins, matches, threshold; every ``eval objects`` JSON identical): the query rows
    split over ``search_threads`` (15.1 -> 8.8 ms wall at load 2, same CPU; it needs the
    second core free, and under others' load it gains nothing); the all-zero tail of the
    ranking made once per index state; the 3-D checks of a recognition batched, their
    triangles cached per match count; only samples with ``min_inliers`` matches visited.
    The rest fell to 1.2-1.6 ms.

    Tried and dropped: a uint8 FLANN index (SIFT components are whole numbers, so the
    distances would be exact and the rows a quarter of the memory traffic) -- OpenCV 5.1's
    flann_Index refuses 8-bit data for L2; FLANN's ``cores`` search parameter -- ignored
    (15.3 ms); fewer neighbours -- k = 1, 2, 8 cost 14.4, 17.8, 13.8 ms (the cost is the
    descents, not k); query rows sorted so that similar ones follow each other -- 12.3-12.8
    against 12.7-12.9 ms, nothing. The search is memory-latency bound (about 2 us a check),
    mostly TLB misses: ``GLIBC_TUNABLES=glibc.malloc.hugetlb=1`` in the process's
    environment took it from 12.4 to 10.7 ms with the same answers. Kept instead, since
    that is the launcher's setting: a segment of ``huge_pages_rows`` rows or more has the
    memory its build mapped (FLANN's float32 copy, 431 MB at 1,000 objects, and the trees'
    nodes, 220 MB) collapsed into 2 MiB pages once built (hugepages.py). One process, the
    same queries, search_threads=1, load 5-8: 12.8-13.3 -> 10.1-10.7 ms of search CPU a
    frame (the nodes alone gave 1.5 ms of it, the rows 0.6); it held over four background
    rebuilds (10.1-11.1 ms). It costs 2-11 s more per build at 1,000 objects (the VM's first
    touch of fresh memory is slow), in ``fit`` and in the background rebuild; the exact
    segment of recent samples (``add``) is far under the limit, so learning is not slowed.
    OpenCV's own threads (``cv2.setNumThreads`` 1 against 2) cost the same CPU in
    perception (12.78 against 12.75 ms, alternated, load 7), and the search split over two
    threads as much as one (13.18 against 13.25 ms), so both stay. Fewer ``checks`` (1 / 16 / 32 / 64:
    5.2 / 9.1 / 13.8 / 27.5 ms) change the neighbours: at 16, rotation 45-315 degrees
    went from 87.5% to 85% on studio seed 0 and from 90% to 85% on held-out studio seed 4
    (synthetic seed 0: 95% both), so 32 stays. Two fits of the same samples build
    different kd-trees (FLANN draws from the C library's rand()), so "the same" is checked
    within one sequence of fits, as the evaluations and tests/test_match_speed.py do.
    """

    def __init__(self, settings: MatcherSettings = MatcherSettings()):
        self.settings = settings
        self.threshold_ = settings.unknown_below
        self.skipped_: list[tuple[Hashable, str, str]] = []   # (key, name, why)
        self._lock = threading.RLock()
        self._rebuilding: threading.Thread | None = None
        self._rebuild_again = False
        self._reset()

    # -- bookkeeping -----------------------------------------------------------------------

    def _reset(self) -> None:
        self._key_slot: dict[Hashable, int] = {}
        self._slot_key: list[Hashable] = []
        self._slot_name: list[str | None] = []        # None once removed
        self._points: list[np.ndarray | None] = []
        self._points_mm: list[np.ndarray | None] = []  # camera mm per keypoint, NaN: no depth
        self._descriptors: list[np.ndarray | None] = []
        self._sizes: list[int] = []
        self._described: list = []                  # describe.Description per slot, or None
        self._kinds: dict[str, object] | None = None  # per name, combined; None = stale
        self._state = _IndexState()

    @property
    def names_(self) -> list[str]:
        return list(self._state.names)

    @property
    def descriptor_bytes_(self) -> int:
        return int(sum(d.nbytes for d in self._descriptors if d is not None))

    @property
    def kept_bytes_(self) -> int:
        """Bytes of the arrays kept for the live samples and the index segments.

        Per keypoint: its descriptor as stored for rebuilds (uint8 SIFT, 128 bytes), its
        image position (float32 x, y: 8) and camera position (float32 mm x, y, z: 12, for
        the 3-D check), and per index row the row's sample and place in it (int64 + int32:
        12) and FLANN's own float32 copy of the descriptor (512; FLANN does not expose its
        buffer, so that part is computed from the rows). kd-tree nodes are not counted.
        """
        with self._lock:
            live = self._live_slots()
            total = self.descriptor_bytes_
            total += sum(self._points[s].nbytes + self._points_mm[s].nbytes for s in live)
            for segment in (self._state.main, self._state.recent):
                if segment is None:
                    continue
                width = next((self._descriptors[s].shape[1] for s in segment.slots
                              if self._descriptors[s] is not None), 0)
                total += (segment.row_slot.nbytes + segment.row_local.nbytes
                          + segment.rows * width * np.dtype(np.float32).itemsize)
        return int(total)

    @property
    def huge_page_bytes_(self) -> int:
        """Bytes of the index segments' memory moved to huge pages when they were built
        (0 when none was: a small index, or a system without MADV_COLLAPSE)."""
        state = self._state
        return int(sum(segment.huge_page_bytes for segment in (state.main, state.recent)
                       if segment is not None))

    def keys(self) -> list[Hashable]:
        """Keys of the samples in the index, oldest first."""
        return [self._slot_key[s] for s in self._live_slots()]

    def _live_slots(self) -> list[int]:
        return [s for s, n in enumerate(self._slot_name) if n is not None]

    def live_samples(self) -> list[tuple[str, Features]]:
        """(name, Features) of every sample in the index, oldest first."""
        out = []
        for s in self._live_slots():
            d = self._descriptors[s].astype(np.float32)
            out.append((self._slot_name[s], Features(self._points[s], self._points_mm[s], d)))
        return out

    @staticmethod
    def _compact(descriptors: np.ndarray) -> np.ndarray:
        # OpenCV's SIFT rounds every component to an integer in 0..255 (calcSIFTDescriptor
        # saturates to uchar), so uint8 keeps them exactly at a quarter of the memory; kept
        # for rebuilds, since FLANN holds its own float32 copy.
        d = np.asarray(descriptors)
        if d.dtype == np.uint8:
            return d
        small = d.astype(np.uint8)
        if d.size and d.min() >= 0 and d.max() <= 255 and np.array_equal(small, d):
            return small
        return np.ascontiguousarray(d, np.float32)

    def _labels(self) -> dict:
        names = tuple(sorted({n for n in self._slot_name if n is not None}))
        index = {n: i for i, n in enumerate(names)}
        name_of_slot = np.array([index.get(n, -1) if n is not None else -1
                                 for n in self._slot_name], np.int64)
        alive = name_of_slot >= 0
        live_rows = int(np.asarray(self._sizes, np.int64)[alive].sum()) if alive.any() else 0
        return {"names": names, "name_of_slot": name_of_slot, "alive": alive,
                "live_rows": live_rows}

    def _accept(self, samples: Iterable[tuple[str, Features]],
                keys: Sequence[Hashable] | None) -> list[int]:
        """Record usable samples; returns their slots. Unusable ones go to ``skipped_``."""
        samples = list(samples)
        if keys is None:
            keys = [("sample", len(self._slot_key) + i) for i in range(len(samples))]
        if len(keys) != len(samples):
            raise ValueError("one key per sample")
        slots = []
        for key, (name, features) in zip(keys, samples):
            if key in self._key_slot:
                raise ValueError(f"sample {key!r} is already in the index")
            problem = sample_problem(features)
            if problem is None and len(features) == 0:
                continue
            if problem is not None:
                self.skipped_.append((key, str(name), problem))
                log.warning("sample %r of %r left out of recognition: %s", key, name, problem)
                continue
            slot = len(self._slot_key)
            self._key_slot[key] = slot
            self._slot_key.append(key)
            self._slot_name.append(str(name))
            self._points.append(np.ascontiguousarray(features.points, np.float32))
            self._points_mm.append(_camera_points(features.points_mm, len(features)))
            self._descriptors.append(self._compact(features.descriptors))
            self._sizes.append(len(features))
            self._described.append(describe_points(features.points_mm, self.settings.describe)
                                   if np.shape(features.points_mm) == (len(features), 3) else None)
            slots.append(slot)
        self._kinds = None
        return slots

    def _segment(self, slots: Sequence[int], exact: bool) -> _Segment | None:
        if not slots:
            return None
        algorithm = FLANN_LINEAR if exact or self.settings.exact else FLANN_KDTREE
        return _Segment(slots, [self._descriptors[s] for s in slots], algorithm,
                        self.settings.trees, self.settings.huge_pages_rows)

    # -- learning --------------------------------------------------------------------------

    def fit(self, samples: Sequence[tuple[str, Features]],
            keys: Sequence[Hashable] | None = None) -> "ObjectMatcher":
        """Index ``samples`` from scratch (one kd-tree segment) and calibrate."""
        self.wait_for_rebuild()
        with self._lock:
            self._reset()
            self.skipped_ = []
            slots = self._accept(samples, keys)
            self._state = _IndexState(main=self._segment(slots, exact=False), **self._labels())
        self.recalibrate()
        return self

    def add(self, samples: Sequence[tuple[str, Features]],
            keys: Sequence[Hashable] | None = None) -> list[Hashable]:
        """Index more samples without a refit; returns the keys of those accepted.

        The threshold is not recalibrated here (24 probe recognitions would cost more
        than the learning itself); it is after each rebuild, or on ``recalibrate()``.
        """
        with self._lock:
            slots = self._accept(samples, keys)
            if not slots:
                return []
            state = self._state
            recent_slots = state.recent_slots + tuple(slots)
            self._state = _IndexState(
                main=state.main, recent=self._segment(recent_slots, exact=True),
                recent_slots=recent_slots, removed_rows=state.removed_rows, **self._labels())
            if self._state.recent.rows > self.settings.recent_rows:
                self._schedule_rebuild()
            return [self._slot_key[s] for s in slots]

    def remove(self, keys: Iterable[Hashable]) -> int:
        """Take samples out of recognition at once (their rows are masked, then dropped at
        the next rebuild, which this schedules); returns how many were in the index."""
        with self._lock:
            state = self._state
            gone = {self._key_slot.pop(k) for k in keys if k in self._key_slot}
            if not gone:
                return 0
            self._kinds = None
            for slot in gone:
                self._slot_name[slot] = None
                self._points[slot] = self._points_mm[slot] = self._descriptors[slot] = None
            recent_slots = tuple(s for s in state.recent_slots if s not in gone)
            main_gone = sum(self._sizes[s] for s in gone if s not in state.recent_slots)
            recent = (state.recent if len(recent_slots) == len(state.recent_slots)
                      else self._segment(recent_slots, exact=True))
            self._state = _IndexState(main=state.main, recent=recent, recent_slots=recent_slots,
                                      removed_rows=state.removed_rows + main_gone,
                                      **self._labels())
            if main_gone:
                self._schedule_rebuild()
            return len(gone)

    def remove_name(self, name: str) -> int:
        """Forget every sample of ``name``; returns how many there were."""
        with self._lock:
            return self.remove([self._slot_key[s] for s in self._live_slots()
                                if self._slot_name[s] == name])

    def rename(self, old: str, new: str) -> int:
        """Relabel every sample of ``old`` as ``new`` (a rename, or a merge into ``new``)."""
        return self.relabel({self._slot_key[s]: new for s in self._live_slots()
                             if self._slot_name[s] == old})

    def relabel(self, names_by_key: dict[Hashable, str]) -> int:
        """Give samples new names; no index change, only labels."""
        with self._lock:
            changed = 0
            for key, name in names_by_key.items():
                slot = self._key_slot.get(key)
                if slot is not None and self._slot_name[slot] != name:
                    self._slot_name[slot] = str(name)
                    changed += 1
            if changed:
                self._kinds = None
                state = self._state
                self._state = _IndexState(main=state.main, recent=state.recent,
                                          recent_slots=state.recent_slots,
                                          removed_rows=state.removed_rows, **self._labels())
            return changed

    def sync(self, listing: Sequence[tuple[Hashable, str]], load) -> dict[str, int]:
        """Bring the index in line with a store's ``listing`` of (key, name), oldest first.

        ``load(keys)`` returns (name, Features) for the keys not indexed yet; only those are
        read. Keys gone from the listing are removed, renamed ones relabelled. Returns the
        counts of each change.
        """
        wanted = dict(listing)
        with self._lock:
            present = set(self._key_slot)
            gone = [k for k in present if k not in wanted]
            new = [k for k, _ in listing if k not in present and
                   k not in {key for key, _, _ in self.skipped_}]
            renamed = {k: n for k, n in wanted.items()
                       if k in present and self._slot_name[self._key_slot[k]] != n}
            removed = self.remove(gone) if gone else 0
            relabelled = self.relabel(renamed) if renamed else 0
            added = len(self.add(load(new), keys=new)) if new else 0
        return {"added": added, "removed": removed, "relabelled": relabelled}

    # -- rebuilds --------------------------------------------------------------------------

    def _schedule_rebuild(self) -> None:
        if not self.settings.background_rebuild:
            self._rebuild()
            return
        if self._rebuilding is not None and self._rebuilding.is_alive():
            self._rebuild_again = True
            return
        self._rebuilding = threading.Thread(target=self._rebuild_loop, daemon=True,
                                            name="kille-index-rebuild")
        self._rebuilding.start()

    def _rebuild_loop(self) -> None:
        while True:
            self._rebuild()
            with self._lock:
                if not self._rebuild_again:
                    return
                self._rebuild_again = False

    def _rebuild(self) -> None:
        """kd-trees over every live sample, swapped in with what was learned meanwhile."""
        with self._lock:
            slots = self._live_slots()
            descriptors = [self._descriptors[s] for s in slots]
        main = None
        if slots:
            algorithm = FLANN_LINEAR if self.settings.exact else FLANN_KDTREE
            # The slow part (seconds at 1,000 objects) runs without the lock; OpenCV
            # releases the GIL while it builds, so recognition goes on meanwhile.
            main = _Segment(slots, descriptors, algorithm, self.settings.trees,
                            self.settings.huge_pages_rows)
        with self._lock:
            covered = set(slots)
            live = set(self._live_slots())
            recent_slots = tuple(s for s in self._live_slots() if s not in covered)
            removed_rows = sum(self._sizes[s] for s in covered - live)
            self._state = _IndexState(main=main, recent=self._segment(recent_slots, exact=True),
                                      recent_slots=recent_slots, removed_rows=removed_rows,
                                      **self._labels())
        if not self.settings.background_rebuild or not self._rebuild_again:
            self.recalibrate()

    def wait_for_rebuild(self, timeout: float | None = None) -> None:
        """Block until a background rebuild (if any) has been swapped in."""
        thread = self._rebuilding
        if thread is not None:
            thread.join(timeout)

    def recalibrate(self) -> float:
        """Raise the unknown threshold to what impostors score (see MatcherSettings)."""
        self.threshold_ = self._calibrate()
        return self.threshold_

    def _calibrate(self) -> float:
        """Impostor scores: each probed sample matched with its own name excluded."""
        s = self.settings
        with self._lock:
            state = self._state
            slots = self._live_slots()
            probes = []
            if len(state.names) >= 2 and s.calibration_samples > 0 and slots:
                picks = np.linspace(0, len(slots) - 1, min(s.calibration_samples, len(slots)))
                for i in np.unique(picks.astype(int)):
                    slot = slots[int(i)]
                    d = self._descriptors[slot].astype(np.float32)
                    probes.append((self._slot_name[slot], Features(
                        self._points[slot], self._points_mm[slot], d)))
        if not probes:
            return s.unknown_below
        best = [max(self._scores(f, exclude=name, state=state)[0].values(), default=0.0)
                for name, f in probes]
        # Capped: one object taught under two names (a misheard word not yet merged) makes
        # its impostor score as high as a true match and must not silence every answer.
        raised = np.quantile(best, 0.9) * s.calibration_margin
        return float(max(s.unknown_below, min(s.unknown_ceiling, raised)))

    # -- recognition -----------------------------------------------------------------------

    def _threshold(self) -> tuple[float, int]:
        return self.threshold_, self.settings.min_inliers

    def _neighbours(self, state: _IndexState, query: np.ndarray, k: int):
        """k nearest live rows over both segments: (slot, row within sample, distance)."""
        parts = []
        for segment, extra in ((state.main, state.removed_rows), (state.recent, 0)):
            if segment is None:
                continue
            # Removed rows are still in the kd-trees until the rebuild: ask for more
            # neighbours so that masking them leaves k.
            slot, local, d2 = segment.search(query, k + min(extra, k), self.settings.checks,
                                             self.settings.search_threads)
            d2 = np.where(state.alive[slot], d2, np.inf)
            parts.append((slot, local, d2))
        slot, local, d2 = (np.concatenate(p, axis=1) for p in zip(*parts))
        order = np.argsort(d2, axis=1, kind="stable")[:, :k]
        slot, local, d2 = (np.take_along_axis(a, order, 1) for a in (slot, local, d2))
        return slot, local, np.sqrt(np.maximum(d2, 0))   # FLANN gives squared L2

    def _scores(self, features: Features, exclude: str | None = None,
                state: _IndexState | None = None):
        """(score by name, inliers by name) for the names that scored above 0; every other
        name of ``state`` (but ``exclude``) scores 0."""
        scores, inliers, _ = self._match(features, exclude, state)
        return scores, inliers

    def _match(self, features: Features, exclude: str | None = None,
               state: _IndexState | None = None):
        """``_scores`` and what a second, weaker check of the same matches needs: the
        correspondences (perceived keypoint, sample row, sample slot, and the perceived
        positions), the slots accepted, and the samples hit with their match counts (None
        when nothing matched)."""
        s = self.settings
        state = state or self._state
        scores: dict[str, float] = {}
        inliers_by_name: dict[str, int] = {}
        if not state.names or len(features) < 2 or sample_problem(features) is not None:
            return scores, inliers_by_name, None
        query = np.ascontiguousarray(features.descriptors, np.float32)
        k = int(min(s.neighbours, state.live_rows))
        slots, local, dist = self._neighbours(state, query, k)
        names = np.where(np.isfinite(dist), state.name_of_slot[slots], -1)
        if exclude is not None:
            excluded = state.names.index(exclude)
            dist = np.where(names == excluded, np.inf, dist)
            order = np.argsort(dist, axis=1, kind="stable")
            slots, local, dist, names = (np.take_along_axis(a, order, 1)
                                         for a in (slots, local, dist, names))
        first = names[:, 0]
        every = np.arange(len(query))
        other = (names != first[:, None]) & np.isfinite(dist)
        # The second distance of the ratio test: the nearest descriptor of another object;
        # failing that (one object known, or all k neighbours on it), the second nearest
        # of the same sample (Lowe's own test, as in Algorithm 1); failing that, the k-th.
        same_sample = slots == slots[:, :1]
        same_sample[:, 0] = False
        second = np.where(other.any(axis=1), dist[every, other.argmax(axis=1)],
                          np.where(same_sample.any(axis=1), dist[every, same_sample.argmax(axis=1)],
                                   dist[:, -1]))
        accepted = np.isfinite(dist[:, 0]) & (dist[:, 0] < s.ratio * second)
        # Every neighbour of the same object within the ratio is a candidate for its sample.
        candidate = accepted[:, None] & (names == first[:, None]) & (dist < s.ratio * second[:, None])
        q_idx, col = np.nonzero(candidate)
        if not len(q_idx):
            return scores, inliers_by_name, None
        sample = slots[q_idx, col]
        row = local[q_idx, col]
        # One correspondence per (perceived keypoint, sample): the nearest (columns are sorted).
        _, first_hit = np.unique(q_idx * (int(sample.max()) + 1) + sample, return_index=True)
        q_idx, row, sample = q_idx[first_hit], row[first_hit], sample[first_hit]
        seen = np.asarray(features.points, np.float32)
        seen_mm = _camera_points(features.points_mm, len(features))
        matches = (q_idx, row, sample, seen, seen_mm)
        kept = set()
        # Most of the ~100 samples hit have a match or two; only those with enough are
        # looked at (counted at once, not one pass over the matches per sample).
        hit, hits = np.unique(sample, return_counts=True)
        for slot, inliers, score in self._supported(matches, hit[hits >= s.min_inliers],
                                                    s.min_inliers, len(features)):
            kept.add(slot)
            name = state.names[state.name_of_slot[slot]]
            if score > scores.get(name, 0.0):
                scores[name] = score
                inliers_by_name[name] = inliers
        return scores, inliers_by_name, (matches, kept, hit, hits)

    def _supported(self, matches, slots, minimum: int,
                   perceived: int) -> list[tuple[int, int, float]]:
        """(slot, verified inliers, score) of each sample of ``slots`` whose share of
        ``matches`` (``_match``'s correspondences) holds at least ``minimum`` verified
        inliers, and a good share of its candidates (the 3-D check runs on affine fits of
        ``minimum`` inliers or more); ``perceived``: the view's keypoints."""
        q_idx, row, sample, seen, seen_mm = matches
        checked, matched = [], []
        for slot in slots:
            pick = sample == slot
            model_pts, model_mm = self._points[slot], self._points_mm[slot]
            if model_pts is None or model_mm is None:      # removed while this query ran
                continue
            checked.append((slot, int(pick.sum())))
            matched.append((model_pts[row[pick]], seen[q_idx[pick]],
                            model_mm[row[pick]], seen_mm[q_idx[pick]]))
        # Three points always fit an affine map, so a few "inliers" among many candidates
        # are chance; a real view explains a good share of its matches.
        share = self.settings.min_inlier_share
        return [(slot, inliers, harmonic_score(inliers, int(self._sizes[slot]), perceived))
                for (slot, candidates), inliers in zip(checked, self._inliers(matched, minimum))
                if inliers >= minimum and inliers >= share * candidates]

    def _weak_support(self, name: str, features: Features, scores: dict[str, float],
                      inliers_by_name: dict[str, int], found, state: _IndexState):
        """(score, inliers) of ``name`` when it is the name with the best verified support
        that fell short of acceptance, else None. Support: a name's score under the unknown
        threshold, or a sample's matches checked again with ``weak_min_inliers`` as the
        minimum (the same share of its candidates); ties go to the first name in order.
        ``name``'s samples are checked first, then only the other samples whose matches,
        all verified, could score as high (the result is the same as checking every
        sample, for a fraction of the RANSAC fits)."""
        s = self.settings
        if found is None and name not in scores:
            return None
        best = (scores[name], inliers_by_name[name]) if name in scores else (0.0, 0)

        def beats(score: float, other: str) -> bool:
            return score > best[0] or (score == best[0] and other < name)
        if found is not None:
            matches, kept, hit, hits = found
            weak = [(slot, h) for slot, h in zip(hit, hits)
                    if h >= s.weak_min_inliers and slot not in kept]
            own = state.name_index.get(name, -1)
            mine = [slot for slot, _ in weak if state.name_of_slot[slot] == own]
            for _, inliers, score in self._supported(matches, mine, s.weak_min_inliers,
                                                     len(features)):
                if score > best[0]:
                    best = (score, inliers)
        if best[0] <= 0:
            return None
        if any(beats(v, n) for n, v in scores.items() if n != name):
            return None
        if found is not None:
            # a sample can score at most what all its matches verified would give
            rivals = [slot for slot, h in weak if state.name_of_slot[slot] != own
                      and beats(harmonic_score(int(h), int(self._sizes[slot]), len(features)),
                                state.names[state.name_of_slot[slot]])]
            for slot, _, score in self._supported(matches, rivals, s.weak_min_inliers,
                                                  len(features)):
                if beats(score, state.names[state.name_of_slot[slot]]):
                    return None
        return best

    def _inliers(self, matched: Sequence[tuple[np.ndarray, ...]],
                 verify_from: int | None = None) -> list[int]:
        """Verified matches of each (model_pts, seen_pts, model_mm, seen_mm) candidate set;
        the 3-D check runs on affine fits of ``verify_from`` (default ``min_inliers``)
        inliers or more."""
        verify_from = self.settings.min_inliers if verify_from is None else verify_from
        counts, rigid, rigid_at = [], [], []
        for model_pts, seen_pts, model_mm, seen_mm in matched:
            # A full affine map absorbs the foreshortening of a turned face, which a
            # similarity cannot; RANSAC keeps the matches consistent with the dominant face.
            _, mask = cv2.estimateAffine2D(model_pts, seen_pts, method=cv2.RANSAC,
                                           ransacReprojThreshold=self.settings.ransac_px,
                                           maxIters=500, confidence=0.99, refineIters=0)
            if mask is None:
                counts.append(0)
                continue
            mask = mask.ravel().astype(bool)
            counts.append(int(mask.sum()))
            # Fewer than that are too few to count whatever the 3-D check says.
            if self.settings.rigid_mm > 0 and mask.sum() >= verify_from:
                rigid_at.append(len(counts) - 1)
                rigid.append((model_mm[mask], seen_mm[mask]))
        if rigid:
            checked = rigid_inliers_many(rigid, self.settings.rigid_mm, self.settings.rigid_scale,
                                         [counts[i] for i in rigid_at])
            for i, count in zip(rigid_at, checked):
                counts[i] = count
        return counts

    def kinds(self) -> dict:
        """Each known name's coarse description (describe.combine over its samples)."""
        with self._lock:
            if self._kinds is None:
                views: dict[str, list] = defaultdict(list)
                for slot in self._live_slots():
                    views[self._slot_name[slot]].append(self._described[slot])
                self._kinds = {n: d for n, d in ((n, combine(v)) for n, v in views.items())
                               if d is not None}
            return self._kinds

    def looks_like(self, features: Features) -> str | None:
        """The known name whose size and shape are nearest this view's, if near enough."""
        if np.shape(features.points_mm) != (len(features), 3):
            return None
        return closest(describe_points(features.points_mm, self.settings.describe),
                       self.kinds(), self.settings.describe)

    def predict(self, features: Features, agreeing=None) -> Recognition:
        """The recognition of one view. ``agreeing``, when given, is called (at most once,
        only for a view the matcher would call unknown or names on fewer than
        ``colour_check_below`` or ``very_unlike_check_below`` inliers) and returns the
        taught names whose stored views the view's appearance agrees with
        (``describe.BackGuesser.agreeing``, an ``Agreement``): when that is exactly the best
        weakly supported name, the view is named as it (``weak_min_inliers``); a marginal
        match to a name in its ``unlike`` (colours unlike all its stored views) is refused,
        and so is a match on fewer than ``very_unlike_check_below`` inliers to a name in its
        ``very_unlike``."""
        state = self._state
        scores, inliers, found = self._match(features, state=state)
        # What _ranked gives for every name with the zeros filled in: the scored names
        # first, then the rest (all at 0) in name order, as state.names already is.
        ranked = _ranked(scores) + state.zero_scores_without(scores)
        result = _recognition(scores, inliers, self.threshold_, self.settings.min_inliers,
                              ranked=ranked)
        s = self.settings
        # asked once, and only when one of the checks needs it
        agreement = functools.cache(agreeing) if agreeing is not None else None
        if (result.verdict == "known" and agreeing is not None
                and result.matches < max(s.colour_check_below, s.very_unlike_check_below)):
            # A marginal instance match whose colours agree with none of its name's stored
            # views is refused (colour_check_below), and so is one on fewer inliers than
            # very_unlike_check_below whose colours are far from all of them; without an
            # appearance of the view or of the name's stored views nothing is said
            # against it.
            agreed = agreement()
            if ((result.matches < s.colour_check_below
                 and result.name in getattr(agreed, "unlike", ()))
                    or (result.matches < s.very_unlike_check_below
                        and result.name in getattr(agreed, "very_unlike", ()))):
                result = replace(result, verdict="unknown")
        if result.verdict == "unknown" and agreeing is not None and s.weak_min_inliers:
            # Asked first: the appearance test is cheap (0.1 ms), the weak check is not,
            # and only a view that agrees with exactly one taught name can be named.
            agreed = tuple(agreement())
            weak = (self._weak_support(agreed[0], features, scores, inliers, found, state)
                    if len(agreed) == 1 else None)
            if weak is not None:
                name, (score, used) = agreed[0], weak
                scores = {**scores, name: max(score, scores.get(name, 0.0))}
                ranked = _ranked(scores) + state.zero_scores_without(scores)
                second = ranked[1].score if len(ranked) > 1 else 0.0
                return Recognition(ranked=ranked, verdict="known",
                                   margin=float(ranked[0].score - second), matches=used)
        if result.verdict == "unknown":
            # An instance match always wins; only a view no instance explains is hedged.
            return replace(result, looks_like=self.looks_like(features))
        return result

    def predict_frames(self, frames: Sequence[Features]) -> Recognition:
        result = super().predict_frames(frames)
        if result.verdict == "unknown":
            votes = [k for k in map(self.looks_like, frames) if k is not None]
            if votes:
                return replace(result, looks_like=max(sorted(set(votes)), key=votes.count))
        return result
