"""A coarse description of an object from depth: metric size, shape and colour (issue 14.2).

Instance matching (SIFT + RANSAC) says "this is the book I was shown"; it has nothing to
say about a mug it never saw. The depth camera makes a cheap description of *kinds*
possible: how big the object is in millimetres, whether its surface facing the camera is
flat (a box), curved about the vertical axis (a cylinder) or neither, and its colour. The
matcher keeps one description per known name and, when no instance matches, names the
closest described one as what the view *looks like* ("I don't know this one; it looks
like a cup").

Sizes come from the keypoints' camera positions (``Features.points_mm``), which the store
keeps for every sample, so every stored view can be described without its image. Colour
needs the image and is given only by ``describe_region``: every pixel of the object's mask
(shrunk a little, as the outline mixes in the wall) is named in HSV from a small fixed set
(``COLOUR_NAMES``: black by value, grey and white by saturation, else by hue) and the
commonest name is the object's colour ("a red box-like thing"). A vote of names, not a mean
colour: a red label with white letters is red, where its mean would be pink, and red's hue
wraps round (a mean of 2 and 178 is cyan).

Tried and dropped: the visible depth extent as a third size (it follows the yaw, not the
object: a box's depth is 0 face-on and its diagonal turned); the region's outline width
(the mask includes the hand in live frames).

Also tried and dropped (issue 14.1, the backs): a description naming the *instance* seen
from a side never shown ("perhaps the book, from a side I haven't seen"), for a view the
matcher calls unknown. A box or cylinder turned 180 degrees fills the same space, so the
view at yaw + 180 matches the stored view at yaw in width, height, depth extent and shape;
the rule compared the view with each stored view (not the combined description) and
guessed the nearest name within a distance. Set on synthetic seeds 0-1 and studio seeds 1-3
(most backs with never-taught views guessed at most 3 per 80 and per 720): shapes equal,
0.5 |log width ratio| + |log height ratio| + 0.25 |log ratio of depth + 30 mm| <= 0.05.
Held out, the backs (135-225 degrees) rose from 5 to 16 of 30 on studio seed 0, 4 to 14 on
studio seed 4 and 7 to 18 on synthetic seed 2, but never-taught objects got a name far more
often: left out of the taught set, 0 -> 2, 1 -> 5 and 0 -> 1 of 80 views; as the only object
taught, 2 -> 4, 3 -> 7 and 1 -> 2 of 720. Ten objects of a few sizes leave little room
between "the same object turned" (log distance under 0.05) and "another object of about
its size and shape" (0.05-0.1: a juice carton read as the bottle, a mug as the soup can),
and every object taught adds sizes a stranger can fall near. On the tuning sets a margin
over the second nearest name and a profile of depth across the width cost more backs than
strangers' guesses, and a veto by the matcher's best sub-threshold name changed nothing.

Colour separates them where size cannot, but the store keeps no colour of a sample, so it
was measured only with the stored views' colours taken from the presentation's frames, and
both renderers paint every face of an object from one hue (synthetic: the name's base hue;
studio: the kind's colour family), which real packaging need not do. A stored view counts
when its hue x saturation histogram (18 x 4, the region shrunk as for the colour name)
shares at least 0.3 with the view's, and width and height within 0.25 (|log| ratios summed,
shapes equal). Set on the same tuning sets, held out: backs 23, 24 and 25 of 30 (studio
seeds 0 and 4, synthetic seed 2); never-taught views named, left out 3, 2 and 2 of 80 (0,
1, 0 today), the only object taught 5, 4 and 3 of 720 (2, 3, 1 today). Built with
these settings (``BackGuessSettings``, not tuned again): each learned sample keeps its
``Appearance`` (sizes, shape and the histogram's pixel counts) in its view metadata, the
region a "what is this" is about is described the same way, and a view the matcher calls
unknown gets ``Recognition.back_guess`` from ``BackGuesser`` ("I'm not sure; perhaps it is
the book, from a side I haven't seen"); a sample stored before has no appearance and takes
no part. ``tests/measure_back_guess.py`` reproduces these figures (both rules, ``--tune``
picks them again); ``eval objects --protocol rotation`` counts the guesses too.

The guess still named never-taught objects: on the tuning sets 12 views, each a stranger
whose histogram met a taught object's in a second colour only (a purple book and a cereal
box with a purple panel). A third test now asks the main colours to agree: each view's
commonest hue, give or take one bin, covers at least 0.35 of the other's pixels
(``dominant_hue_shares``; picked with no never-taught guess on the tuning sets). Held out,
scored once: backs 23, 22 and 23 of 30 (studio seeds 0 and 4, synthetic seed 2) and 24 and
23 on seeds never looked at before (studio 5, synthetic 3); never-taught views guessed 2,
1, 0, 0 and 0 of 80 left out, and as many of 720 as the only object taught
(``BackGuessSettings`` has the rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

SHAPES = ("box", "cylinder", "other")
# Hue ranges (OpenCV's 0..180, half of degrees) of the colour wheel's basic names, split
# half-way between the names' centres (red 0, orange 15, yellow 30, green 60, cyan 90,
# blue 120, purple 140, pink 160); not tuned. Red wraps round: below 8 and from 170.
HUE_NAMES = ((8, "red"), (22, "orange"), (40, "yellow"), (78, "green"), (100, "cyan"),
             (130, "blue"), (150, "purple"), (170, "pink"), (181, "red"))
COLOUR_NAMES = ("black", "grey", "white") + tuple(dict.fromkeys(n for _, n in HUE_NAMES))


@dataclass(frozen=True)
class DescribeSettings:
    """``surface_noise_mm``: depth scatter of a flat face at 85 cm (the Kinect's disparity
    step there is about 2.3 mm); ``max_distance``: how unlike (sum of log size ratios plus
    a shape penalty) a view may be and still "look like" a known object."""

    min_points: int = 12
    surface_noise_mm: float = 3.0
    # Chosen on the project's own rendered category protocol (eval objects --synthetic
    # --protocol category: members of a kind at 0.85-1.3x size), not on the studio frames.
    max_distance: float = 0.45
    shape_penalty: float = 0.3
    # Colour naming (0..255 as OpenCV's HSV): darker than ``black_below`` is black; less
    # saturated than ``grey_below`` is white from ``white_from`` up, else grey. Tuned on
    # the synthetic renderer only (a rendered view's name against its unlit paint's,
    # tests/measure_colour.py), then scored on the studio renderer.
    black_below: int = 50
    grey_below: int = 50
    white_from: int = 180
    colour_erode_px: int = 3

    def __post_init__(self) -> None:
        if self.min_points < 6:
            raise ValueError("min_points must be at least 6 (a surface fit needs them)")
        if self.surface_noise_mm <= 0 or self.max_distance <= 0 or self.shape_penalty < 0:
            raise ValueError("surface_noise_mm and max_distance must be positive, "
                             "shape_penalty not negative")
        for name in ("black_below", "grey_below", "white_from"):
            if not 0 <= getattr(self, name) <= 255:
                raise ValueError(f"{name} must lie between 0 and 255")
        if self.colour_erode_px < 0:
            raise ValueError("colour_erode_px must not be negative")


@dataclass(frozen=True)
class Description:
    """Width and height (mm, as seen), visible depth extent (mm), shape and colour."""

    width_mm: float
    height_mm: float
    depth_mm: float
    shape: str
    colour: tuple[int, int, int] | None = None   # mean BGR of the region, when known
    colour_name: str | None = None               # one of COLOUR_NAMES, when known

    def to_dict(self) -> dict:
        return {"size_mm": [round(self.width_mm, 1), round(self.height_mm, 1),
                            round(self.depth_mm, 1)],
                "shape": self.shape,
                "colour": list(self.colour) if self.colour is not None else None,
                "colour_name": self.colour_name}


def colour_names(bgr_pixels: np.ndarray,
                 settings: DescribeSettings = DescribeSettings()) -> np.ndarray:
    """The name (an index into COLOUR_NAMES) of every pixel of an N x 3 uint8 BGR array."""
    pixels = np.asarray(bgr_pixels, np.uint8).reshape(-1, 1, 3)
    if not len(pixels):                          # cvtColor refuses an empty image
        return np.zeros(0, np.int64)
    hsv = cv2.cvtColor(pixels, cv2.COLOR_BGR2HSV).reshape(-1, 3).astype(np.int32)
    hue, sat, val = hsv[:, 0], hsv[:, 1], hsv[:, 2]
    hue_names = [COLOUR_NAMES.index(n) for _, n in HUE_NAMES]
    named = np.asarray(hue_names)[np.searchsorted([b for b, _ in HUE_NAMES], hue, side="right")]
    grey = np.where(val >= settings.white_from, COLOUR_NAMES.index("white"),
                    COLOUR_NAMES.index("grey"))
    named = np.where(sat < settings.grey_below, grey, named)
    return np.where(val < settings.black_below, COLOUR_NAMES.index("black"), named)


def dominant_colour(bgr_pixels: np.ndarray,
                    settings: DescribeSettings = DescribeSettings()) -> str | None:
    """The commonest colour name among the pixels (None for no pixels)."""
    names = colour_names(bgr_pixels, settings)
    if not len(names):
        return None
    counts = np.bincount(names, minlength=len(COLOUR_NAMES))
    return COLOUR_NAMES[int(counts.argmax())]


def region_colour(frame, mask: np.ndarray,
                  settings: DescribeSettings = DescribeSettings()) -> str | None:
    """The dominant colour of the frame's pixels inside ``mask``, shrunk by
    ``colour_erode_px`` first (the outline's pixels blend object and wall); the whole mask
    when shrinking would leave nothing."""
    inner = _inner(mask, settings)
    return dominant_colour(frame.rgb[inner], settings) if inner.any() else None


def _inner(mask: np.ndarray, settings: DescribeSettings) -> np.ndarray:
    """``mask`` shrunk by ``colour_erode_px`` (the outline's pixels blend object and wall),
    or the whole mask when shrinking leaves nothing."""
    mask = np.asarray(mask, bool)
    if not settings.colour_erode_px:
        return mask
    size = 2 * settings.colour_erode_px + 1
    inner = cv2.erode(mask.astype(np.uint8), np.ones((size, size), np.uint8)).astype(bool)
    return inner if inner.any() else mask


def _surface_shape(xyz: np.ndarray, settings: DescribeSettings) -> str:
    """box: one plane, or two meeting at a vertical edge; cylinder: an arc about the
    vertical axis; other: neither explains the depth within the noise."""
    x, y, z = (xyz[:, i] - np.median(xyz[:, i]) for i in range(3))
    ones = np.ones_like(x)

    def residual(columns) -> float:
        a = np.column_stack(columns)
        coef, *_ = np.linalg.lstsq(a, z, rcond=None)
        return float(np.sqrt(np.mean((a @ coef - z) ** 2)))
    plane = residual([ones, x, y])
    arc = residual([ones, x, y, x * x])
    # Two faces of a turned box: |x - edge| at the best of 19 edge positions (the edge of
    # a box turned 35 degrees lies among the outer keypoints, not near the middle).
    split = min(residual([ones, x, y, np.abs(x - s)])
                for s in np.quantile(x, np.linspace(0.05, 0.95, 19)))
    noise = settings.surface_noise_mm
    if plane <= noise:
        return "box"
    if split <= noise and split <= arc:
        return "box"
    if arc <= noise * 1.5:
        return "cylinder"
    return "other"


def describe_points(points_mm: np.ndarray,
                    settings: DescribeSettings = DescribeSettings()) -> Description | None:
    """A Description from keypoints' camera positions (None with too few depth readings)."""
    xyz = np.asarray(points_mm, np.float64).reshape(-1, 3)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    if len(xyz) < settings.min_points:
        return None
    # Keypoints on the outline may read the wall behind: keep the object's own depths.
    z = xyz[:, 2]
    xyz = xyz[np.abs(z - np.median(z)) < 150.0]
    if len(xyz) < settings.min_points:
        return None
    lo, hi = np.quantile(xyz, [0.03, 0.97], axis=0)
    width, height, depth = (float(v) for v in hi - lo)
    return Description(width, height, depth, _surface_shape(xyz, settings))


def describe_region(frame, region, points_mm: np.ndarray | None = None,
                    settings: DescribeSettings = DescribeSettings()) -> Description | None:
    """Like ``describe_points`` (from ``points_mm``, or the region's depth pixels) plus the
    region's mean colour."""
    mask = np.asarray(region.mask, bool)
    if points_mm is None:
        v, u = np.nonzero(mask & (frame.depth > 0))
        if len(v) > 4000:                       # a sample is plenty for quantiles and fits
            keep = np.linspace(0, len(v) - 1, 4000).astype(int)
            v, u = v[keep], u[keep]
        points_mm = frame.intrinsics.backproject(u, v, frame.depth[v, u].astype(np.float64))
    described = describe_points(points_mm, settings)
    if described is None:
        return None
    colour = tuple(int(c) for c in frame.rgb[mask].mean(axis=0)) if mask.any() else None
    return Description(described.width_mm, described.height_mm, described.depth_mm,
                       described.shape, colour, region_colour(frame, mask, settings))


def combine(descriptions: Sequence[Description]) -> Description | None:
    """One description of an object from its views: median sizes, the commonest shape."""
    views = [d for d in descriptions if d is not None]
    if not views:
        return None
    shapes = [d.shape for d in views]
    shape = max(SHAPES, key=lambda s: (shapes.count(s), -SHAPES.index(s)))
    colours = [d.colour for d in views if d.colour is not None]
    colour = tuple(int(c) for c in np.median(colours, axis=0)) if colours else None
    names = [d.colour_name for d in views if d.colour_name is not None]
    colour_name = max(sorted(set(names)), key=names.count) if names else None
    return Description(float(np.median([d.width_mm for d in views])),
                       float(np.median([d.height_mm for d in views])),
                       float(np.median([d.depth_mm for d in views])), shape, colour,
                       colour_name)


def distance(a: Description, b: Description,
             settings: DescribeSettings = DescribeSettings()) -> float:
    """How unlike two descriptions are: log size ratios (width, height) plus shape.

    A turned object shows another width, so width counts half; height, which a turn about
    the vertical axis leaves alone, counts fully.
    """
    def ratio(p: float, q: float) -> float:
        return abs(math.log(max(p, 1.0) / max(q, 1.0)))
    d = 0.5 * ratio(a.width_mm, b.width_mm) + ratio(a.height_mm, b.height_mm)
    if a.shape != b.shape:
        d += settings.shape_penalty
    return d


def closest(view: Description | None, known: dict[str, Description],
            settings: DescribeSettings = DescribeSettings()) -> str | None:
    """The known name whose description is nearest ``view``, if near enough."""
    if view is None or not known:
        return None
    name, d = min(((n, distance(view, k, settings)) for n, k in known.items()),
                  key=lambda item: (item[1], item[0]))
    return name if d <= settings.max_distance else None


# --- the instance guess for a side never shown (issue 14.1, the backs) ---------------------

HUE_BINS, SATURATION_BINS = 18, 4


def colour_histogram(frame, mask: np.ndarray,
                     settings: DescribeSettings = DescribeSettings()) -> np.ndarray | None:
    """Pixel counts of the mask's hue (18 bins of OpenCV's 0..180) x saturation (4 bins of
    0..255), flattened hue-major; the mask shrunk by ``colour_erode_px`` first, as for the
    colour name (the whole mask when shrinking leaves nothing). None for an empty mask."""
    inner = _inner(mask, settings)
    if not inner.any():
        return None
    pixels = np.ascontiguousarray(frame.rgb[inner], np.uint8).reshape(-1, 1, 3)
    hsv = cv2.cvtColor(pixels, cv2.COLOR_BGR2HSV).reshape(-1, 3).astype(np.int64)
    hue_bin = np.minimum(hsv[:, 0] * HUE_BINS // 180, HUE_BINS - 1)
    saturation_bin = np.minimum(hsv[:, 1] * SATURATION_BINS // 256, SATURATION_BINS - 1)
    return np.bincount(hue_bin * SATURATION_BINS + saturation_bin,
                       minlength=HUE_BINS * SATURATION_BINS).astype(np.int64)


@dataclass(frozen=True, eq=False)
class Appearance:
    """What the back guess compares of one view: its description (sizes and shape from the
    keypoints' depth) and its hue x saturation pixel counts. Kept in a sample's view
    metadata as JSON (``to_dict``), sizes unrounded so that a stored view compares as it
    did when it was seen."""

    description: Description
    hue_saturation: np.ndarray          # HUE_BINS * SATURATION_BINS pixel counts

    def shares(self) -> np.ndarray:
        counts = np.asarray(self.hue_saturation, np.float64)
        return counts / counts.sum()

    def to_dict(self) -> dict:
        d = self.description
        return {"size_mm": [float(d.width_mm), float(d.height_mm), float(d.depth_mm)],
                "shape": d.shape, "hue_saturation_bins": [HUE_BINS, SATURATION_BINS],
                "hue_saturation": [int(c) for c in self.hue_saturation]}

    @classmethod
    def from_dict(cls, data) -> "Appearance | None":
        """The appearance a view metadata entry holds; None for anything else (an older
        sample's, or a damaged one: such a sample takes no part in the guess)."""
        if not isinstance(data, dict):
            return None
        size, shape = data.get("size_mm"), data.get("shape")
        counts = data.get("hue_saturation")
        if (data.get("hue_saturation_bins") != [HUE_BINS, SATURATION_BINS]
                or shape not in SHAPES or not isinstance(size, list) or len(size) != 3
                or not isinstance(counts, list) or len(counts) != HUE_BINS * SATURATION_BINS):
            return None
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                   and math.isfinite(v) and v >= 0 for v in size):
            return None
        if not all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in counts):
            return None
        if sum(counts) <= 0:
            return None
        return cls(Description(float(size[0]), float(size[1]), float(size[2]), shape),
                   np.asarray(counts, np.int64))


def appearance(frame, region, features,
               settings: DescribeSettings = DescribeSettings()) -> Appearance | None:
    """The Appearance of a perceived region: sizes and shape from its keypoints' camera
    positions (``describe_points``, as the stored samples are described), colours from its
    pixels. None without a frame, with too few depth readings, or with no pixels."""
    if frame is None or region is None or features is None:
        return None
    points_mm = np.asarray(features.points_mm)
    if len(features) == 0 or points_mm.shape != (len(features), 3):
        return None
    described = describe_points(points_mm, settings)
    if described is None:
        return None
    counts = colour_histogram(frame, region.mask, settings)
    if counts is None:
        return None
    return Appearance(described, counts)


def dominant_hue_shares(view_shares: np.ndarray, stored_shares: np.ndarray) -> np.ndarray:
    """How well each stored view's main colour and the view's agree, both ways: the share of
    the stored view's pixels within one hue bin (20 degrees) of the view's commonest hue,
    and the share of the view's pixels within one bin of the stored view's commonest hue;
    the smaller of the two, per stored view (``stored_shares``: one row of
    ``Appearance.shares`` per stored view). Saturation is summed over, so a shaded face of
    one paint counts as the same hue. 1: both are painted mostly in the other's main hue."""
    view_hue = np.asarray(view_shares, np.float64).reshape(HUE_BINS, SATURATION_BINS).sum(1)
    stored_hue = np.asarray(stored_shares, np.float64).reshape(
        -1, HUE_BINS, SATURATION_BINS).sum(2)

    def around(hue: np.ndarray) -> np.ndarray:        # hue wraps round: bin 17 is next to 0
        return hue + np.roll(hue, 1, axis=-1) + np.roll(hue, -1, axis=-1)
    stored_near_view = around(stored_hue)[:, int(np.argmax(view_hue))]
    view_near_stored = around(view_hue)[np.argmax(stored_hue, axis=1)]
    return np.minimum(stored_near_view, view_near_stored)


@dataclass(frozen=True)
class BackGuessSettings:
    """The rule of ``tests/measure_back_guess.py`` (its ``PICKED`` dominant-colour form): a
    stored view counts when its shape is the same as the view's, its colours share at
    least ``min_colour_overlap`` with the view's (histogram intersection of shares), each
    one's commonest hue covers at least ``min_dominant_share`` of the other's pixels
    (``dominant_hue_shares``), and

        width_weight |log width ratio| + |log height ratio|
            + depth_weight |log ratio of (depth + 30 mm)|  <=  max_distance;

    the nearest such view's name is the guess.

    Chosen on synthetic seeds 0-1 and studio seeds 1-3 (the matcher's tuning sets), scored
    on studio seeds 0, 4 and 5 and synthetic seeds 2 and 3 (module docstring). The sizes'
    settings and the overlap were set by the colour form (never-taught views guessed at
    most 3 per set); they guessed a name for 12 never-taught views on the tuning sets (6 of 400 left out, 6 of
    3,600 as the only one taught), each a view whose histogram met another object's in a
    second colour only: a purple book and a cereal box with a purple panel (overlap 0.36 to
    0.39), a shoe and a shoebox, a soup can and a jar. ``min_dominant_share`` asks the main
    colours to agree. On a grid of max_distance (0.1-0.3), width_weight (0.5, 1),
    min_colour_overlap (0-0.4) and min_dominant_share (0-0.5), the pick is the most backs
    with no never-taught view guessed on the tuning sets, at the rule and at its neighbours
    along max_distance and min_dominant_share (not a lone zero): it kept the colour form's
    settings and added 0.35. The backs there 46 of 60 (synthetic) and 67 of 90 (studio),
    from 51 and 67 with the 12 guesses; 45/90/270/315 unchanged. Scored once, held out:
    backs 23, 22 and 23 of 30 on studio seeds 0 and 4 and synthetic seed 2 (23, 24 and 25
    before), 24 and 23 on the fresh studio seed 5 and synthetic seed 3 (24 and 26 by the
    colour form); never-taught views guessed, left out 2, 1, 0, 0, 0 of 80 (3, 1, 2, 0, 2
    before), the only object taught 2, 1, 0, 0, 0 of 720 (3, 1, 2, 0, 2).

    Tried and dropped on the same sets: the colour overlap raised instead (0.35: 3 + 3
    guesses remain; 0.4: none, but backs 46 and 54, as the back of a two-coloured object
    overlaps its front by 0.3-0.4 too); the dominant test without
    the overlap (no guess at max_distance 0.15, backs 45 and 74, but 3 + 3 at 0.2 and
    10 + 10 at 0.25: zero only at an edge); a limit on the depth extent's |log ratio|
    (0.25-1.0: 4-5 of the 6 left-out guesses remain); a margin over the second-nearest
    name's distance (0.02-0.1: 4-5 left out and all 6 one-taught guesses remain, since a
    lone taught object has no second name, and backs fall)."""

    # the colour form's (set with at most 3 never-taught guesses per tuning set)
    max_distance: float = 0.25
    width_weight: float = 1.0
    depth_weight: float = 0.0
    min_colour_overlap: float = 0.3
    # added: no never-taught guess on the first tuning sets from 0.3 to 0.5 (2 at 0.25, 12
    # at 0); 0.35 kept the most backs there (113 of 150, as 0.3; 0.4-0.5: 112 and 103).
    # Raised to 0.4 on the second tuning sets (studio seeds 8-10, synthetic 5-6; see
    # agreeing_max_distance): never-taught views guessed 5 -> 2 of 400 left out (a ball as
    # the mug, a book and a juice carton as each other), backs 119 of 150 and on the first
    # tuning sets 113 of 150 at every share from 0.36 to 0.43 (0.44: 117 of 150). Scored
    # once on the held-out and fresh sets (studio 0, 4-7, synthetic 2-4): left out, guessed
    # or named 2 -> 1 of 80 on studio 0 (its ball at 225 degrees as the mug), the rest the
    # same (studio 4's book at 45 degrees still guessed the juice carton); its cost there,
    # a back of studio 0 (23 -> 22 of 30), the others' backs the same
    min_dominant_share: float = 0.4
    # What the matcher's weak geometry asks of the appearance (``agreeing``: exactly one
    # name agrees, issue 14.1) may differ from the guess's: a few verified inliers of
    # another member of a taught kind (another mug) agree with the taught one's colours
    # and roughly its size. On the second tuning sets (category protocol, studio seeds 8
    # and 9) such views named as the taught one: 20 of 60 at the guess's 0.25, 14 at 0.1
    # (one of them hedged right before), while every weakly named side view (45-315
    # degrees) there and on the first tuning sets lay within 0.06 of its name's stored
    # views; sides 188 of 200 and 182 of 200 and backs unchanged from 0.06 to 0.2 (0.05:
    # 2 sides fewer on the first sets). 0.1 leaves room above 0.06; 0.08 gave 13. The
    # main-colour share stays the guess's former 0.35: at 0.4 a weakly named back of the
    # first sets (studio seed 3) was lost. Scored once, category protocol studio seed 0:
    # another member named as the taught one 12 -> 6 of 30 (with the matcher's colour
    # check 5), hedged right 25 -> 23 of 30 (two had counted right as the taught name);
    # rotation sides and backs on the held-out and fresh sets unchanged.
    agreeing_max_distance: float = 0.1
    agreeing_min_dominant_share: float = 0.35
    # Colours this far from every stored view of a name (overlap below it) put the name in
    # ``Agreement.very_unlike``: the matcher refuses an instance match to it on fewer than
    # ``MatcherSettings.very_unlike_check_below`` inliers (where it was chosen, with figures).
    very_unlike_overlap: float = 0.2

    def __post_init__(self) -> None:
        if not self.max_distance > 0 or not self.agreeing_max_distance > 0:
            raise ValueError("max_distance and agreeing_max_distance must be positive")
        if not 0 <= self.agreeing_min_dominant_share <= 1:
            raise ValueError("agreeing_min_dominant_share must lie between 0 and 1")
        if self.width_weight < 0 or self.depth_weight < 0:
            raise ValueError("width_weight and depth_weight must not be negative")
        if not 0 <= self.min_colour_overlap <= 1:
            raise ValueError("min_colour_overlap must lie between 0 and 1")
        if not 0 <= self.very_unlike_overlap <= 1:
            raise ValueError("very_unlike_overlap must lie between 0 and 1")
        if not 0 <= self.min_dominant_share <= 1:
            raise ValueError("min_dominant_share must lie between 0 and 1")


class BackGuesser:
    """The stored views' appearances, by name; ``guess`` names the taught object a view no
    instance matched may be, seen from a side never shown (None: none is near enough).

    A guess is never an instance match: the recogniser gives it as
    ``Recognition.back_guess`` beside an "unknown" verdict.
    """

    def __init__(self, views: Sequence[tuple[str, Appearance]] = (),
                 settings: BackGuessSettings = BackGuessSettings()) -> None:
        self.settings = settings
        views = [(str(n), a) for n, a in views if a is not None]
        self.names = tuple(n for n, _ in views)
        self._shapes = np.array([a.description.shape for _, a in views], dtype=object)
        self._sizes = np.array([[a.description.width_mm, a.description.height_mm,
                                 a.description.depth_mm] for _, a in views],
                               np.float64).reshape(-1, 3)
        self._shares = np.array([a.shares() for _, a in views],
                                np.float64).reshape(-1, HUE_BINS * SATURATION_BINS)

    def __len__(self) -> int:
        return len(self.names)

    def _near(self, view: Appearance, max_distance: float | None = None,
              min_dominant_share: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the stored views ``view`` agrees with (shape, colours, main colour,
        size; see BackGuessSettings; the guess's limits unless others are given) and every
        stored view's size distance."""
        s = self.settings
        max_distance = s.max_distance if max_distance is None else max_distance
        if min_dominant_share is None:
            min_dominant_share = s.min_dominant_share
        d = view.description
        same_shape = self._shapes == d.shape
        overlap = np.minimum(self._shares, view.shares()[None, :]).sum(axis=1)

        def ratio(seen: float, stored: np.ndarray) -> np.ndarray:
            return np.abs(np.log(max(seen, 1.0) / np.maximum(stored, 1.0)))
        distance = (s.width_weight * ratio(d.width_mm, self._sizes[:, 0])
                    + ratio(d.height_mm, self._sizes[:, 1])
                    + s.depth_weight * ratio(d.depth_mm + 30.0, self._sizes[:, 2] + 30.0))
        main_colours = dominant_hue_shares(view.shares(), self._shares)
        near = np.nonzero(same_shape & (overlap >= s.min_colour_overlap)
                          & (main_colours >= min_dominant_share)
                          & (distance <= max_distance))[0]
        return near, distance

    def guess(self, view: Appearance | None) -> str | None:
        if view is None or not self.names:
            return None
        near, distance = self._near(view)
        if not len(near):
            return None
        # the nearest; on a tie the first name in order, as min over (distance, name)
        return min((float(distance[i]), self.names[i]) for i in near)[1]

    def agreeing(self, view: Appearance | None) -> "Agreement":
        """Every taught name with a stored view ``view`` agrees with by the guess's tests,
        sizes within ``agreeing_max_distance`` and main colours sharing
        ``agreeing_min_dominant_share``, in name order (the matcher's weak-geometry
        acceptance asks for exactly one), and, as ``Agreement.unlike``, every taught name
        whose stored views' colours all share less than ``min_colour_overlap`` with the
        view's (the matcher's colour check of a marginal instance match), and as
        ``Agreement.very_unlike`` those whose all share less than ``very_unlike_overlap``.
        A name with no stored appearance, or a view without one, is in none."""
        if view is None or not self.names:
            return Agreement(())
        s = self.settings
        near, _ = self._near(view, s.agreeing_max_distance, s.agreeing_min_dominant_share)
        overlap = np.minimum(self._shares, view.shares()[None, :]).sum(axis=1)
        names = np.array(self.names, dtype=object)
        alike = set(names[overlap >= s.min_colour_overlap])
        not_far = set(names[overlap >= s.very_unlike_overlap])
        return Agreement(sorted({self.names[i] for i in near}),
                         unlike=sorted(set(self.names) - alike),
                         very_unlike=sorted(set(self.names) - not_far))


class Agreement(tuple):
    """The names a view's appearance agrees with (``BackGuesser.agreeing``): a tuple of
    names, in name order, so that it compares with one; ``unlike``: the names whose every
    stored view's colours differ from the view's (nothing is said of a name without a
    stored appearance); ``very_unlike``: those whose every stored view's colours are far
    from the view's (``BackGuessSettings.very_unlike_overlap``; at the defaults, a subset of
    ``unlike``)."""

    unlike: tuple[str, ...]
    very_unlike: tuple[str, ...]

    def __new__(cls, names=(), unlike=(), very_unlike=()) -> "Agreement":
        made = super().__new__(cls, tuple(names))
        made.unlike = tuple(unlike)
        made.very_unlike = tuple(very_unlike)
        return made
