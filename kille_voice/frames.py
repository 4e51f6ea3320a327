"""One RGB-D frame type and its on-disk format.

A recorded frame is ``PREFIX.rgb.png`` (8-bit BGR, as OpenCV writes it) plus
``PREFIX.depth.png`` (16-bit, millimetres along the optical axis, 0 = no reading),
registered to the colour image. ``PREFIX.json`` beside them, when present, overrides the
Kinect v1 intrinsics (``fx``, ``fy``, ``cx``, ``cy``) and may carry a ``timestamp``; other
keys (e.g. the ``scene`` a renderer wrote) are kept for people and ignored here.
Camera coordinates: x right, y down, z forward, in mm.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from kille_voice.errors import FrameError

RGB_SUFFIX = ".rgb.png"
DEPTH_SUFFIX = ".depth.png"
JSON_SUFFIX = ".json"
# A Kinect v1 frame is 640x480; anything far larger is not a camera frame and would only
# cost memory before we could say so.
MAX_PIXELS = 4096 * 4096
MAX_JSON_BYTES = 1 << 20


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole camera parameters in pixels (Kinect v1 colour camera by default)."""

    fx: float = 525.0
    fy: float = 525.0
    cx: float = 319.5
    cy: float = 239.5

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"intrinsics {name} must be a finite number")
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError("focal lengths fx and fy must be positive")

    def to_dict(self) -> dict[str, float]:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy}

    def backproject(self, u: np.ndarray, v: np.ndarray, z_mm: np.ndarray) -> np.ndarray:
        """Pixel coordinates and depth -> camera points (N x 3, mm)."""
        z = np.asarray(z_mm, np.float64)
        x = (np.asarray(u, np.float64) - self.cx) * z / self.fx
        y = (np.asarray(v, np.float64) - self.cy) * z / self.fy
        return np.stack([x, y, z], axis=-1)


@dataclass(frozen=True, eq=False)
class Frame:
    """A colour image (H x W x 3 uint8, BGR) and registered depth (H x W uint16, mm)."""

    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics = Intrinsics()
    timestamp: float = 0.0

    def __post_init__(self) -> None:
        check_images(self.rgb, self.depth, "frame")

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.rgb.shape[1], self.rgb.shape[0]


def check_images(rgb: np.ndarray, depth: np.ndarray, where: str) -> None:
    """Raise FrameError unless rgb/depth form a usable registered pair."""
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 \
            or rgb.shape[2] != 3:
        raise FrameError(f"the colour image of {where} is not an 8-bit 3-channel image.")
    if not isinstance(depth, np.ndarray) or depth.dtype != np.uint16 or depth.ndim != 2:
        raise FrameError(f"the depth image of {where} is not a 16-bit single-channel image.")
    if depth.shape != rgb.shape[:2]:
        raise FrameError(
            f"the depth image of {where} is {depth.shape[1]}x{depth.shape[0]} but the colour "
            f"image is {rgb.shape[1]}x{rgb.shape[0]}; they must be registered and the same size.")
    if not depth.any():
        raise FrameError(f"the depth image of {where} has no readings (it is all zero).")


def frame_prefix(path: str | Path) -> Path:
    """Accept ``PREFIX``, ``PREFIX.rgb.png`` or ``PREFIX.depth.png`` and return PREFIX."""
    text = str(path)
    for suffix in (RGB_SUFFIX, DEPTH_SUFFIX, JSON_SUFFIX):
        if text.endswith(suffix):
            return Path(text[: -len(suffix)])
    return Path(text)


def _decode(path: Path, flags: int, what: str) -> np.ndarray:
    # Read the bytes ourselves: cv2.imread says nothing useful about a missing file and
    # prints warnings for a corrupt one; imdecode just returns None.
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise FrameError(f"the {what} file {path} does not exist.") from None
    except OSError as exc:
        raise FrameError(f"the {what} file {path} cannot be read ({exc.strerror}).") from None
    if not data:
        raise FrameError(f"the {what} file {path} is empty.")
    try:
        image = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    except cv2.error:
        image = None
    if image is None or image.size == 0:
        raise FrameError(f"the {what} file {path} is not a readable image.")
    if image.shape[0] * image.shape[1] > MAX_PIXELS:
        raise FrameError(f"the {what} file {path} is too large to be a camera frame.")
    return image


def _read_json(path: Path) -> tuple[Intrinsics, float]:
    if not path.exists():
        return Intrinsics(), 0.0
    try:
        if path.stat().st_size > MAX_JSON_BYTES:
            raise FrameError(f"the frame metadata file {path} is too large.")
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FrameError(f"the frame metadata file {path} is not valid JSON ({exc}).") from None
    if not isinstance(data, dict):
        raise FrameError(f"the frame metadata file {path} must hold a JSON object.")
    source = data.get("intrinsics", data)
    if not isinstance(source, dict):
        raise FrameError(f"the intrinsics in {path} must be a JSON object.")
    default = Intrinsics().to_dict()
    values = {}
    for key, fallback in default.items():
        value = source.get(key, fallback)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FrameError(f"the intrinsics value {key} in {path} must be a number.")
        values[key] = float(value)
    try:
        intrinsics = Intrinsics(**values)
    except ValueError as exc:
        raise FrameError(f"the intrinsics in {path} are invalid: {exc}.") from None
    timestamp = data.get("timestamp", 0.0)
    if isinstance(timestamp, bool) or not isinstance(timestamp, (int, float)) \
            or not math.isfinite(timestamp):
        raise FrameError(f"the timestamp in {path} must be a number.")
    return intrinsics, float(timestamp)


def read_frame(prefix: str | Path) -> Frame:
    """Load one recorded frame; every problem is a FrameError naming the file."""
    prefix = frame_prefix(prefix)
    rgb_path = Path(f"{prefix}{RGB_SUFFIX}")
    depth_path = Path(f"{prefix}{DEPTH_SUFFIX}")
    rgb = _decode(rgb_path, cv2.IMREAD_UNCHANGED, "colour")
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise FrameError(f"the colour file {rgb_path} is not an 8-bit 3-channel image.")
    depth = _decode(depth_path, cv2.IMREAD_UNCHANGED, "depth")
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise FrameError(f"the depth file {depth_path} is not a 16-bit single-channel image "
                         "(depth must be millimetres in a 16-bit PNG).")
    intrinsics, timestamp = _read_json(Path(f"{prefix}{JSON_SUFFIX}"))
    check_images(rgb, depth, str(prefix))
    return Frame(rgb=rgb, depth=depth, intrinsics=intrinsics, timestamp=timestamp)


def write_frame(frame: Frame, prefix: str | Path, metadata: dict | None = None) -> Path:
    """Write ``PREFIX.rgb.png``, ``PREFIX.depth.png`` and, when needed, ``PREFIX.json``.

    The JSON file is written when the intrinsics are not the Kinect defaults, the frame has
    a timestamp, or ``metadata`` is given (its keys must not clash with ours).
    """
    prefix = frame_prefix(prefix)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    ok_rgb, rgb_png = cv2.imencode(".png", frame.rgb)
    ok_depth, depth_png = cv2.imencode(".png", frame.depth)
    if not (ok_rgb and ok_depth):
        raise FrameError(f"the frame {prefix} could not be encoded as PNG.")
    extra = dict(metadata or {})
    json_path = Path(f"{prefix}{JSON_SUFFIX}")
    document = None
    if frame.intrinsics != Intrinsics() or frame.timestamp or extra:
        document = {**extra, **frame.intrinsics.to_dict(), "timestamp": frame.timestamp}
    # Encode everything first so a failure leaves no half-written frame behind.
    Path(f"{prefix}{RGB_SUFFIX}").write_bytes(rgb_png.tobytes())
    Path(f"{prefix}{DEPTH_SUFFIX}").write_bytes(depth_png.tobytes())
    if document is not None:
        json_path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    elif json_path.exists():
        json_path.unlink()   # a stale override would change the frame we just wrote
    return prefix


def frame_prefixes(path: str | Path) -> list[Path]:
    """The frame prefixes at ``path``: the prefix itself, or a directory's frames by name."""
    path = Path(path)
    if path.is_dir():
        prefixes = sorted(frame_prefix(p) for p in path.glob(f"*{RGB_SUFFIX}"))
        if not prefixes:
            raise FrameError(f"the directory {path} holds no frames (*{RGB_SUFFIX} files).")
        return prefixes
    prefix = frame_prefix(path)
    if not Path(f"{prefix}{RGB_SUFFIX}").exists() and not Path(f"{prefix}{DEPTH_SUFFIX}").exists():
        raise FrameError(f"there is no frame at {path} (expected {prefix}{RGB_SUFFIX} "
                         f"and {prefix}{DEPTH_SUFFIX}, or a directory of frames).")
    return [prefix]


def read_frames(path: str | Path) -> list[Frame]:
    """One frame (a prefix) or a directory of frames sorted by name."""
    return [read_frame(p) for p in frame_prefixes(path)]
