"""How often the dominant colour of a segmented object is named right (issue 14.2).

Synthetic renderer (``sources.synthetic``, where the colour settings were tuned): the right
name is the one the same naming gives the object's unlit paint, the texture of the face
turned to the camera (a box's front, the front half of a cylinder's wrap), so what is
measured is whether light, shading, sensor noise and segmentation keep the paint's name.
Studio renderer (``sources.studio``, not tuned on): the right name is the one the studio
gives each object (``StudioObject.colour``, the hue of the kind's colour family, named by
the studio's own table), so its naming convention is scored as well as the measuring.

    python tests/measure_colour.py [--tune]

prints both figures (``--tune`` first searches the settings on the synthetic renderer).
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kille_voice.perception.describe import (HUE_NAMES, DescribeSettings,  # noqa: E402
                                             dominant_colour, region_colour)
from kille_voice.perception.segment import segment  # noqa: E402
from kille_voice.sources import studio  # noqa: E402
from kille_voice.sources.synthetic import (CATALOG, TEXTURE_PX_PER_MM, SceneObject,  # noqa: E402
                                           render_scene, texture)

# The catalog's objects and as many made-up names (each name seeds its own hues).
SYNTHETIC_NAMES = tuple(CATALOG) + ("kettle", "lamp", "vase", "radio", "brick", "drum",
                                    "teapot", "helmet", "jug", "basket", "clock", "tin",
                                    "purse")


def paint_colour(obj: SceneObject, settings: DescribeSettings = DescribeSettings()) -> str:
    """The name of the unlit paint on the side of ``obj`` (at yaw 0) facing the camera."""
    w, h, _ = obj.size_mm
    px = TEXTURE_PX_PER_MM
    if obj.shape == "box":
        paint = texture(f"{obj.name}/front", max(8, int(w * px)), max(8, int(h * px)))
    else:
        wrap = texture(f"{obj.name}/side", max(8, int(math.pi * w * px)), max(8, int(h * px)))
        quarter = wrap.shape[1] // 4
        paint = wrap[:, quarter:3 * quarter]
    return dominant_colour(paint.reshape(-1, 3), settings)


def synthetic_cases():
    """(frame, mask, right name) per synthetic object, rendered facing the camera."""
    cases = []
    for i, name in enumerate(SYNTHETIC_NAMES):
        obj = SceneObject(name, (float(40 * (i % 3) - 40), 0.0, 820.0 + 15 * (i % 4)))
        frame = render_scene([obj], seed=i)
        regions = segment(frame)
        if regions:
            cases.append((name, frame, regions[0].mask, obj))
    return cases


def studio_cases(variants: int = 3, yaws=(0.0, 90.0, 180.0, 270.0)):
    room = studio.Room.build(0)
    cases = []
    for kind in studio.OBJECTS:
        for variant in range(variants):
            obj = studio.make_object(kind, 0, variant)
            for yaw in yaws:
                frame = studio.render_scene([studio.place(obj, yaw)], room,
                                            seed=int(yaw) + variant)
                regions = segment(frame)
                if regions:
                    focus = min(regions, key=lambda r: abs(r.centroid_mm[0]))
                    cases.append((f"{obj.name}@{yaw:g}", frame, focus.mask, obj.colour))
    return cases


def score_synthetic(cases, settings: DescribeSettings) -> tuple[int, list]:
    misses = []
    for name, frame, mask, obj in cases:
        truth, seen = paint_colour(obj, settings), region_colour(frame, mask, settings)
        if truth != seen:
            misses.append((name, truth, seen))
    return len(cases) - len(misses), misses


def score_studio(cases, settings: DescribeSettings) -> tuple[int, list]:
    misses = [(name, truth, seen) for name, frame, mask, truth in cases
              if (seen := region_colour(frame, mask, settings)) != truth]
    return len(cases) - len(misses), misses


def neighbours(a: str, b: str) -> bool:
    """Whether two hue names are next to each other round the colour wheel."""
    wheel = list(dict.fromkeys(n for _, n in HUE_NAMES))
    if a not in wheel or b not in wheel:
        return False
    return abs(wheel.index(a) - wheel.index(b)) in (1, len(wheel) - 1)


def tune(cases) -> DescribeSettings:
    """The settings (of a small grid) that name most synthetic objects right; the defaults
    when they are among the best (a plateau of ties is common: keep its known middle)."""
    best, best_right = DescribeSettings(), score_synthetic(cases, DescribeSettings())[0]
    for black, grey, white, erode in itertools.product((30, 40, 50, 60), (30, 40, 50, 60, 70),
                                                       (160, 180, 200), (0, 3, 6)):
        settings = replace(DescribeSettings(), black_below=black, grey_below=grey,
                           white_from=white, colour_erode_px=erode)
        right, _ = score_synthetic(cases, settings)
        if right > best_right:
            best, best_right = settings, right
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tune", action="store_true", help="search the settings first")
    args = parser.parse_args(argv)
    synthetic = synthetic_cases()
    settings = tune(synthetic) if args.tune else DescribeSettings()
    print(f"settings: black_below={settings.black_below} grey_below={settings.grey_below} "
          f"white_from={settings.white_from} colour_erode_px={settings.colour_erode_px}")
    right, misses = score_synthetic(synthetic, settings)
    print(f"synthetic (tuned on): {right}/{len(synthetic)} right; misses {misses}")
    cases = studio_cases()
    right, misses = score_studio(cases, settings)
    print(f"tuned on synthetic -> scored on studio: {right}/{len(cases)} right")
    print("studio misses (right -> named):",
          dict(Counter((truth, seen) for _, truth, seen in misses)))
    near = sum(1 for _, truth, seen in misses if neighbours(truth, seen))
    print(f"studio misses one step round the hue circle (a naming convention, not a "
          f"measuring error): {near} of {len(misses)}; right or one step: "
          f"{right + near}/{len(cases)}")
    missed = Counter(name.split("@")[0].rstrip(" 0123456789") for name, _, _ in misses)
    print("studio misses per kind:", dict(missed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
