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
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import cv2
import numpy as np

from kille_voice.errors import FrameError
from kille_voice.language.names import terminal_text

RGB_SUFFIX = ".rgb.png"
DEPTH_SUFFIX = ".depth.png"
JSON_SUFFIX = ".json"
# A Kinect v1 frame is 640x480; anything far larger is not a camera frame and would only
# cost memory before we could say so.
MAX_PIXELS = 4096 * 4096
# A PNG of MAX_PIXELS 8-bit colour pixels stored uncompressed is ~48 MiB; no camera frame's
# file is larger, so a bigger file is refused before it is read.
MAX_IMAGE_BYTES = 64 << 20
MAX_JSON_BYTES = 1 << 20
# |fx|, |fy|, |cx|, |cy| in pixels: a 4096-pixel-wide image with a 1-degree field of view
# has fx ~ 235,000, so a million is beyond any real camera.
MAX_INTRINSIC = 1e6
# How many frames one argument (a presentation folder, a scene) may hold. 300 frames are ten
# seconds at 30 fps, more than any presentation the thesis describes (13 views); each frame
# is read, used and dropped, so this also bounds what a caller keeps.
MAX_FRAMES = 300
# A path longer than this is not a frame; the OS would say "File name too long" anyway.
MAX_PATH_CHARS = 4096

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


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


def shown_path(path: object) -> str:
    """A path as it may appear in a message: escaped, and cut if absurdly long."""
    text = terminal_text(path)
    return text if len(text) <= 200 else f"{text[:120]}...({len(text)} characters)"


def png_size(header: bytes) -> tuple[int, int] | None:
    """(width, height) from a PNG's first 24 bytes (its IHDR chunk), or None if not a PNG.

    Read by hand so that an image's size is known before anything decodes it: a 1 MB PNG
    can declare 20000 x 20000 pixels, which cv2.imdecode would allocate (2.4 GB) first.
    """
    if len(header) < 24 or header[:8] != _PNG_SIGNATURE or header[12:16] != b"IHDR":
        return None
    width, height = struct.unpack(">II", header[16:24])
    return width, height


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
    # Header first: the file's size and the PNG's declared width and height are checked
    # before the image is read or decoded.
    shown = shown_path(path)
    try:
        with open(path, "rb") as handle:
            size = _file_size(handle)
            if size > MAX_IMAGE_BYTES:
                raise FrameError(f"the {what} file {shown} is too large to be a camera frame "
                                 f"({size} bytes).")
            header = handle.read(24)
            if not header:
                raise FrameError(f"the {what} file {shown} is empty.")
            dimensions = png_size(header)
            if dimensions is None:
                raise FrameError(f"the {what} file {shown} is not a readable image (not a PNG).")
            width, height = dimensions
            if width == 0 or height == 0 or width * height > MAX_PIXELS:
                raise FrameError(f"the {what} file {shown} is {width}x{height} pixels, too "
                                 "large to be a camera frame.")
            data = header + handle.read(MAX_IMAGE_BYTES)
    except FileNotFoundError:
        raise FrameError(f"the {what} file {shown} does not exist.") from None
    except OSError as exc:
        raise FrameError(f"the {what} file {shown} cannot be read ({exc.strerror}).") from None
    try:
        image = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    except cv2.error:
        image = None
    if image is None or image.size == 0:
        raise FrameError(f"the {what} file {shown} is not a readable image.")
    if image.shape[0] * image.shape[1] > MAX_PIXELS:
        raise FrameError(f"the {what} file {shown} is too large to be a camera frame.")
    return image


def _file_size(handle) -> int:
    import os
    return os.fstat(handle.fileno()).st_size


def _read_json(path: Path) -> tuple[Intrinsics, float]:
    shown = shown_path(path)
    try:
        with open(path, "rb") as handle:
            if _file_size(handle) > MAX_JSON_BYTES:
                raise FrameError(f"the frame metadata file {shown} is too large.")
            text = handle.read(MAX_JSON_BYTES).decode("utf-8")
    except FileNotFoundError:
        return Intrinsics(), 0.0
    except (OSError, UnicodeDecodeError) as exc:
        reason = "it is not UTF-8 text" if isinstance(exc, UnicodeDecodeError) \
            else exc.strerror
        raise FrameError(f"the frame metadata file {shown} cannot be read ({reason}).") from None
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        # ValueError covers a 5,000-digit number (Python's int digit limit) as well as bad
        # syntax; RecursionError is [[[[...]]]] nested thousands deep.
        if isinstance(exc, RecursionError):
            reason = "it is nested too deeply"
        elif "digits" in str(exc):
            reason = "a number in it has thousands of digits"
        else:
            reason = terminal_text(exc)[:120]
        raise FrameError(f"the frame metadata file {shown} is not valid JSON ({reason}).") from None
    if not isinstance(data, dict):
        raise FrameError(f"the frame metadata file {shown} must hold a JSON object.")
    source = data.get("intrinsics", data)
    if not isinstance(source, dict):
        raise FrameError(f"the intrinsics in {shown} must be a JSON object.")
    default = Intrinsics().to_dict()
    values = {}
    for key, fallback in default.items():
        values[key] = _bounded_number(source.get(key, fallback), MAX_INTRINSIC,
                                      f"the intrinsics value {key} in {shown}")
    try:
        intrinsics = Intrinsics(**values)
    except ValueError as exc:
        raise FrameError(f"the intrinsics in {shown} are invalid: {exc}.") from None
    timestamp = _bounded_number(data.get("timestamp", 0.0), 1e11, f"the timestamp in {shown}")
    return intrinsics, timestamp


def _bounded_number(value: object, most: float, where: str) -> float:
    """A JSON number within +-``most``; compared before float() so 9...9 cannot overflow."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FrameError(f"{where} must be a number.")
    if (isinstance(value, float) and not math.isfinite(value)) or not -most <= value <= most:
        raise FrameError(f"{where} must be a number between {-most:g} and {most:g}.")
    return float(value)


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


def frame_prefixes(path: str | Path, most: int = MAX_FRAMES) -> list[Path]:
    """The frame prefixes at ``path``: the prefix itself, or a directory's frames by name.

    A directory of more than ``most`` frames is refused before any frame is read.
    """
    shown = shown_path(path)
    if len(str(path)) > MAX_PATH_CHARS:
        raise FrameError(f"there is no frame at {shown} (the path is too long to be a file).")
    path = Path(path)
    try:
        if path.is_dir():
            prefixes = []
            for p in path.glob(f"*{RGB_SUFFIX}"):
                prefixes.append(frame_prefix(p))
                if len(prefixes) > most:
                    raise FrameError(f"the directory {shown} holds more than {most} frames; "
                                     "one presentation or scene is at most "
                                     f"{most} frames.")
            if not prefixes:
                raise FrameError(f"the directory {shown} holds no frames (*{RGB_SUFFIX} files).")
            return sorted(prefixes)
        prefix = frame_prefix(path)
        if not Path(f"{prefix}{RGB_SUFFIX}").exists() and \
                not Path(f"{prefix}{DEPTH_SUFFIX}").exists():
            raise FrameError(f"there is no frame at {shown} (expected "
                             f"{shown_path(prefix)}{RGB_SUFFIX} and {DEPTH_SUFFIX}, or a "
                             "directory of frames).")
    except OSError as exc:
        raise FrameError(f"there is no frame at {shown} ({exc.strerror}).") from None
    except ValueError:              # "embedded null byte": no file can have that name
        raise FrameError(f"there is no frame at {shown} (a path cannot hold a NUL).") from None
    return [prefix]


def iter_frames(path: str | Path, most: int = MAX_FRAMES) -> Iterator[tuple[Path, Frame]]:
    """(prefix, frame) of every frame at ``path``, read one at a time (constant memory)."""
    for prefix in frame_prefixes(path, most):
        yield prefix, read_frame(prefix)


def read_frames(path: str | Path, most: int = MAX_FRAMES) -> list[Frame]:
    """One frame (a prefix) or a directory of at most ``most`` frames sorted by name."""
    return [read_frame(p) for p in frame_prefixes(path, most)]


def read_many(paths: Iterable[str | Path], most: int = MAX_FRAMES) -> list[Frame]:
    """The frames of several arguments (``show a b c``), at most ``most`` in all.

    Every prefix is listed (cheap) before any frame is read, so ``show`` with 5,000 prefixes
    is refused in a moment instead of decoding gigabytes first.
    """
    prefixes: list[Path] = []
    for path in paths:
        prefixes.extend(frame_prefixes(path, most))
        if len(prefixes) > most:
            raise FrameError(f"that is more than {most} frames at once; show at most {most}.")
    return [read_frame(p) for p in prefixes]
