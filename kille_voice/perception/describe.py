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
needs the image and is given only by ``describe_region``.

Tried and dropped: the visible depth extent as a third size (it follows the yaw, not the
object: a box's depth is 0 face-on and its diagonal turned); the region's outline width
(the mask includes the hand in live frames).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

SHAPES = ("box", "cylinder", "other")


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

    def __post_init__(self) -> None:
        if self.min_points < 6:
            raise ValueError("min_points must be at least 6 (a surface fit needs them)")
        if self.surface_noise_mm <= 0 or self.max_distance <= 0 or self.shape_penalty < 0:
            raise ValueError("surface_noise_mm and max_distance must be positive, "
                             "shape_penalty not negative")


@dataclass(frozen=True)
class Description:
    """Width and height (mm, as seen), visible depth extent (mm), shape and colour."""

    width_mm: float
    height_mm: float
    depth_mm: float
    shape: str
    colour: tuple[int, int, int] | None = None   # mean BGR of the region, when known

    def to_dict(self) -> dict:
        return {"size_mm": [round(self.width_mm, 1), round(self.height_mm, 1),
                            round(self.depth_mm, 1)],
                "shape": self.shape,
                "colour": list(self.colour) if self.colour is not None else None}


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
                       described.shape, colour)


def combine(descriptions: Sequence[Description]) -> Description | None:
    """One description of an object from its views: median sizes, the commonest shape."""
    views = [d for d in descriptions if d is not None]
    if not views:
        return None
    shapes = [d.shape for d in views]
    shape = max(SHAPES, key=lambda s: (shapes.count(s), -SHAPES.index(s)))
    colours = [d.colour for d in views if d.colour is not None]
    colour = tuple(int(c) for c in np.median(colours, axis=0)) if colours else None
    return Description(float(np.median([d.width_mm for d in views])),
                       float(np.median([d.height_mm for d in views])),
                       float(np.median([d.depth_mm for d in views])), shape, colour)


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
