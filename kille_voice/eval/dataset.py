"""Object-recognition datasets: a directory of frames named by object and view.

Layout (every view is one frame in the format of ``kille_voice.frames``: ``VIEW.rgb.png``
8-bit BGR, ``VIEW.depth.png`` 16-bit millimetres, optional ``VIEW.json`` intrinsics)::

    DATASET/
      apple/                    one directory per object; "_" stands for a space
      paint_can/                ("paint_can" is the object "paint can")
        round1 .. round4        baseline: the view learned in learning round N
        test1  .. test4         baseline: the view shown (not learned) after round N
        turn00 .. turnNN        rotation: one presentation, the object turned from about
                                -60 to +60 degrees, frames in order (any number, >= 1)
        yaw000 yaw045 .. yaw315 rotation: test views, the object turned by that many degrees
        other1 .. otherN        category: other objects of the same category (N >= 1),
                                shown after the four baseline rounds were learned

A protocol needs only its own views (``PROTOCOL_VIEWS``); ``check`` names the first missing
file or the first frame whose size differs from the rest. ``synthetic`` writes a dataset in
this layout with the project's renderer.
"""

from __future__ import annotations

import hashlib
import re
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from kille_voice.errors import DataFileError
from kille_voice.frames import DEPTH_SUFFIX, RGB_SUFFIX, Frame, read_frame, write_frame
from kille_voice.sources.synthetic import SceneObject, make_catalog_object, render_scene

PROTOCOLS = ("baseline", "rotation", "category")
ROUNDS = 4
TEST_ANGLES = (0, 45, 90, 135, 180, 225, 270, 315)

# Fixed views each protocol needs for every object; the numbered series (turnNN, otherN)
# must each have at least one member.
PROTOCOL_VIEWS: Mapping[str, tuple[str, ...]] = {
    "baseline": tuple(f"round{r}" for r in range(1, ROUNDS + 1))
    + tuple(f"test{r}" for r in range(1, ROUNDS + 1)),
    "rotation": tuple(f"yaw{a:03d}" for a in TEST_ANGLES),
    "category": tuple(f"round{r}" for r in range(1, ROUNDS + 1)) + (f"test{ROUNDS}",),
}
PROTOCOL_SERIES: Mapping[str, str] = {"rotation": "turn", "category": "other"}
VIEW_NAME = re.compile(r"^(round\d+|test\d+|turn\d+|yaw\d{3}|other\d+)$")


def object_dir_name(name: str) -> str:
    return name.replace(" ", "_")


def check_protocol(protocol: str) -> str:
    if protocol not in PROTOCOLS:
        raise DataFileError(f"unknown protocol {protocol!r}; choose one of {', '.join(PROTOCOLS)}.")
    return protocol


def _png_size(path: Path) -> tuple[int, int] | None:
    """(width, height) from a PNG header without decoding the image; None if not a PNG."""
    try:
        with path.open("rb") as f:
            head = f.read(24)
    except OSError:
        return None
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    width, height = struct.unpack(">II", head[16:24])
    return width, height


def _series_key(view: str) -> tuple[str, int]:
    match = re.match(r"^([a-z]+)(\d+)$", view)
    return (match.group(1), int(match.group(2))) if match else (view, 0)


@dataclass(frozen=True)
class ObjectDataset:
    """An opened dataset directory: its objects and the views each of them has."""

    root: Path
    objects: tuple[str, ...]
    views: Mapping[str, tuple[str, ...]]

    @classmethod
    def open(cls, root: str | Path) -> "ObjectDataset":
        root = Path(root)
        if not root.is_dir():
            raise DataFileError(f"the dataset directory {root} does not exist.")
        objects, views = [], {}
        for sub in sorted(p for p in root.iterdir() if p.is_dir()):
            names = {p.name[: -len(RGB_SUFFIX)] for p in sub.glob(f"*{RGB_SUFFIX}")}
            names |= {p.name[: -len(DEPTH_SUFFIX)] for p in sub.glob(f"*{DEPTH_SUFFIX}")}
            names = {n for n in names if VIEW_NAME.match(n)}
            if not names:
                continue
            name = sub.name.replace("_", " ")
            objects.append(name)
            views[name] = tuple(sorted(names, key=_series_key))
        if len(objects) < 2:
            raise DataFileError(f"the dataset {root} must hold at least two object directories "
                                "of frames (see the layout in the kille-voice README).")
        return cls(root=root, objects=tuple(objects), views=views)

    def prefix(self, name: str, view: str) -> Path:
        return self.root / object_dir_name(name) / view

    def series(self, name: str, stem: str) -> tuple[str, ...]:
        """The numbered views ``stem0``, ``stem1``, ... of an object, in number order."""
        return tuple(v for v in self.views[name] if _series_key(v)[0] == stem)

    def frame(self, name: str, view: str) -> Frame:
        return read_frame(self.prefix(name, view))

    def check(self, protocol: str) -> tuple[int, int]:
        """Raise DataFileError naming the first missing or odd-sized file; return (w, h)."""
        check_protocol(protocol)
        needed: list[tuple[str, str]] = []
        for name in self.objects:
            for view in PROTOCOL_VIEWS[protocol]:
                needed.append((name, view))
            stem = PROTOCOL_SERIES.get(protocol)
            if stem:
                series = self.series(name, stem)
                if not series:
                    missing = self.prefix(name, f"{stem}{'00' if stem == 'turn' else '1'}")
                    raise DataFileError(f"the {protocol} protocol needs {missing}{RGB_SUFFIX} "
                                        f"(no {stem}* views for {name!r}).")
                needed.extend((name, v) for v in series)
        size, size_file = None, None
        for name, view in needed:
            prefix = self.prefix(name, view)
            for suffix in (RGB_SUFFIX, DEPTH_SUFFIX):
                path = Path(f"{prefix}{suffix}")
                if not path.is_file():
                    raise DataFileError(f"the view {path} is missing (the {protocol} protocol "
                                        f"needs it for {name!r}).")
                this = _png_size(path)
                if this is None:
                    raise DataFileError(f"the view {path} is not a PNG image.")
                if size is None:
                    size, size_file = this, path
                elif this != size:
                    raise DataFileError(
                        f"the view {path} is {this[0]}x{this[1]} but {size_file} is "
                        f"{size[0]}x{size[1]}; every frame of a dataset must be the same size.")
        return size or (0, 0)   # every protocol needs views, so size is set by now


# --- the synthetic dataset ----------------------------------------------------------------

THESIS_OBJECTS = ("apple", "banana", "bear", "book", "cap", "car", "cup", "paint can",
                  "shoe", "shoebox")


@dataclass(frozen=True)
class SyntheticSettings:
    """What ``write_synthetic_dataset`` renders.

    ``turn_frames`` frames span ``-turn_range_deg..+turn_range_deg`` (the presentation,
    ``frame_interval_s`` apart, as a camera would deliver them); ``jitter_mm`` and
    ``jitter_deg`` are how far a tutor's placements differ from round to round.
    """

    objects: tuple[str, ...] = THESIS_OBJECTS
    protocols: tuple[str, ...] = PROTOCOLS
    turn_frames: int = 25
    turn_range_deg: float = 60.0
    frame_interval_s: float = 0.1
    others: int = 3
    jitter_mm: float = 20.0
    jitter_deg: float = 5.0
    seed: int = 0
    noise: bool = True
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        if len(self.objects) < 2 or len(set(self.objects)) != len(self.objects):
            raise ValueError("a dataset needs at least two distinct objects")
        for p in self.protocols:
            if p not in PROTOCOLS:
                raise ValueError(f"unknown protocol {p!r}")
        if self.turn_frames < 1 or self.others < 1:
            raise ValueError("turn_frames and others must be at least 1")
        if not 0 <= self.turn_range_deg <= 180 or self.frame_interval_s <= 0:
            raise ValueError("turn_range_deg must be 0..180 and frame_interval_s positive")
        if self.jitter_mm < 0 or self.jitter_deg < 0:
            raise ValueError("jitter must not be negative")


def _home_position(name: str) -> tuple[float, float, float]:
    """Where the tutor holds an object: centred, far enough back that it stays inside the
    700-1000 mm band at every yaw (the band's near edge would clip a turned shoebox)."""
    entry = make_catalog_object(name)
    w, _, d = entry.size_mm
    reach = (w / 2) if entry.shape == "cylinder" else float(np.hypot(w / 2, d / 2))
    return (0.0, 0.0, max(850.0, 720.0 + reach))


def view_seed(seed: int, name: str, view: str) -> int:
    """A seed per (dataset seed, object, view): a view looks the same whichever protocols
    are rendered with it, so ``eval objects --synthetic`` and ``eval report`` agree."""
    digest = hashlib.sha256(f"{seed}\x1f{name}\x1f{view}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


def synthetic_views(settings: SyntheticSettings) -> list[tuple[str, str, list, float]]:
    """(object, view, scene objects, timestamp) for every view the settings ask for."""
    out: list[tuple[str, str, list, float]] = []

    def placed(name: str, yaw: float, jitter: bool = True, view: str = "") -> SceneObject:
        x, y, z = _home_position(name)
        if jitter:
            rng = np.random.default_rng(view_seed(settings.seed, name, view))
            dx, dy, dz = rng.uniform(-1, 1, 3) * settings.jitter_mm
            yaw += rng.uniform(-1, 1) * settings.jitter_deg
            x, y, z = x + dx, y + dy * 0.5, z + dz
        return SceneObject(name, (x, y, z), yaw_deg=yaw)

    for name in settings.objects:
        if "baseline" in settings.protocols or "category" in settings.protocols:
            for r in range(1, ROUNDS + 1):
                out.append((name, f"round{r}", [placed(name, 0.0, view=f"round{r}")], 0.0))
                out.append((name, f"test{r}", [placed(name, 0.0, view=f"test{r}")], 0.0))
        if "rotation" in settings.protocols:
            n = settings.turn_frames
            for i in range(n):
                frac = i / (n - 1) if n > 1 else 0.5
                yaw = -settings.turn_range_deg + 2 * settings.turn_range_deg * frac
                # a hand-held turn sways a little; the yaw itself follows the hand
                obj = placed(name, yaw, jitter=False)
                sway = 8.0 * np.sin(np.pi * frac)
                obj = SceneObject(name, (obj.position_mm[0] + sway, obj.position_mm[1],
                                         obj.position_mm[2]), yaw_deg=yaw)
                out.append((name, f"turn{i:02d}", [obj], i * settings.frame_interval_s))
            for a in TEST_ANGLES:
                out.append((name, f"yaw{a:03d}", [placed(name, float(a), view=f"yaw{a:03d}")],
                            0.0))
        if "category" in settings.protocols:
            entry = make_catalog_object(name)
            for k in range(1, settings.others + 1):
                # Another member of the category: the same kind of shape at another size,
                # with its own surface (another name seeds another texture; the first
                # variant keeps the name, so its colours stay in the same family).
                scale = (0.85, 1.15, 1.0, 0.75, 1.3)[(k - 1) % 5]
                size = tuple(s * scale for s in entry.size_mm)
                variant = name if k == 1 else f"{name} {k}"
                where = placed(name, 0.0, view=f"other{k}")
                out.append((name, f"other{k}", [SceneObject(
                    variant, where.position_mm, where.yaw_deg, shape=entry.shape,
                    size_mm=size)], 0.0))
    return out


def write_synthetic_dataset(root: str | Path, settings: SyntheticSettings = SyntheticSettings(),
                            progress=None) -> ObjectDataset:
    """Render a dataset in the documented layout under ``root`` and open it."""
    root = Path(root)
    views = synthetic_views(settings)
    for name, view, scene, stamp in views:
        frame = render_scene(scene, seed=view_seed(settings.seed, name, view), noise=settings.noise,
                             width=settings.width, height=settings.height)
        if stamp:
            frame = Frame(frame.rgb, frame.depth, frame.intrinsics, timestamp=stamp)
        write_frame(frame, root / object_dir_name(name) / view,
                    metadata={"scene": [o.to_dict() for o in scene]})
        if progress:
            progress(1)
    return ObjectDataset.open(root)
