"""Rendered scenes for the dialogue tests, and a check that they show what they claim.

The chat scripts in tests/scripts/ say ``show scenes/book`` etc.; ``write_scenes(dir)``
renders those frames (real pixels and Kinect-like depth from the synthetic renderer) into
``dir/scenes/``. Camera coordinates: x to the right in the image, so "to the left of" is a
negative dx, as the tutor sees the image.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from kille_voice.sources.synthetic import SceneObject, render_scene

LEFT, RIGHT = (-170.0, 0.0, 850.0), (170.0, 0.0, 850.0)

SCENES: dict[str, list[SceneObject]] = {
    "book": [SceneObject("book", (0.0, 0.0, 850.0))],
    "book2": [SceneObject("book", (40.0, -20.0, 820.0), yaw_deg=15.0)],
    "box": [SceneObject("box", (0.0, 0.0, 850.0))],
    "box2": [SceneObject("box", (-30.0, 10.0, 830.0), yaw_deg=-10.0)],
    "gnome": [SceneObject("gnome", (0.0, 0.0, 850.0))],
    "gnome2": [SceneObject("gnome", (30.0, 0.0, 870.0), yaw_deg=10.0)],
    "bottle": [SceneObject("bottle", (0.0, 0.0, 850.0))],
    "bottle2": [SceneObject("bottle", (-20.0, 0.0, 830.0), yaw_deg=-10.0)],
    "box_gnome": [SceneObject("box", LEFT), SceneObject("gnome", RIGHT)],
    "gnome_box": [SceneObject("gnome", LEFT), SceneObject("box", RIGHT)],
    "bottle_book": [SceneObject("bottle", LEFT), SceneObject("book", RIGHT)],
    "book_bottle": [SceneObject("book", LEFT), SceneObject("bottle", RIGHT)],
    "book_box": [SceneObject("book", LEFT), SceneObject("box", RIGHT)],
    "cup_book": [SceneObject("cup", LEFT), SceneObject("book", RIGHT)],
    "cup": [SceneObject("cup", (0.0, 0.0, 850.0))],
    "kettle": [SceneObject("kettle", (0.0, 0.0, 850.0))],
    "kettle_book": [SceneObject("kettle", LEFT), SceneObject("book", RIGHT)],
    "cup_book_bottle": [SceneObject("cup", (-220.0, 0.0, 850.0)),
                        SceneObject("book", (0.0, 0.0, 850.0)),
                        SceneObject("bottle", (220.0, 0.0, 850.0))],
    "empty": [],
}


def scene_frame(name: str, seed: int | None = None):
    """The rendered frame of a named scene (deterministic: the seed follows the name)."""
    return render_scene(SCENES[name], seed=sum(map(ord, name)) if seed is None else seed)


def write_scenes(directory: Path, names=None) -> Path:
    """Render scenes as frame files ``directory/scenes/NAME.rgb.png`` (+ depth)."""
    from kille_voice.frames import write_frame

    out = Path(directory) / "scenes"
    out.mkdir(parents=True, exist_ok=True)
    for name in names or SCENES:
        write_frame(scene_frame(name), out / name)
    return out


@pytest.mark.parametrize("name,regions", [("book", 1), ("box_gnome", 2), ("empty", 0)])
def test_scenes_segment_into_the_objects_they_hold(name, regions):
    from kille_voice.perception.segment import segment
    from kille_voice.errors import PerceptionError

    frame = scene_frame(name)
    try:
        found = segment(frame)
    except PerceptionError:
        found = []
    assert len(found) == regions
    if regions == 2:
        left, right = found
        assert left.centroid_mm[0] < 0 < right.centroid_mm[0]
