"""Camera sources: everything that yields RGB-D frames, behind one small interface.

A source is a context manager with a ``name`` and ``read() -> Frame | None`` (None: no
frame right now, e.g. a device that dropped one or a recording that ended). Devices are
opened in ``__enter__``, never in a constructor, so building a source costs nothing.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from kille_voice.errors import KilleError
from kille_voice.frames import Frame
from kille_voice.sources.kinect import KinectSource
from kille_voice.sources.recorded import RecordedSource
from kille_voice.sources.rosbag import RosbagSource
from kille_voice.sources.synthetic import SyntheticSource
from kille_voice.sources.webcam import WebcamSource

SPECS = ("kinect", "kinect:INDEX", "webcam", "webcam:INDEX", "recorded:PATH", "synthetic",
         "rosbag:FILE")


@runtime_checkable
class CameraSource(Protocol):
    name: str

    def __enter__(self) -> "CameraSource": ...

    def __exit__(self, *exc) -> None: ...

    def read(self) -> Frame | None: ...


def _index(value: str, spec: str) -> int:
    try:
        index = int(value)
    except ValueError:
        raise KilleError(f"the camera index in {spec!r} must be a whole number.") from None
    if index < 0:
        raise KilleError(f"the camera index in {spec!r} must not be negative.")
    return index


def open_source(spec: str) -> CameraSource:
    """A source for ``spec``: kinect[:N], webcam[:N], recorded:PATH, synthetic, rosbag:FILE.

    Nothing is opened yet: enter the returned source (``with open_source(spec) as cam``).
    """
    kind, _, arg = str(spec).strip().partition(":")
    kind = kind.lower()
    if kind == "kinect":
        return KinectSource(index=_index(arg, spec) if arg else 0)
    if kind == "webcam":
        return WebcamSource(device=_index(arg, spec) if arg else 0)
    if kind == "recorded":
        if not arg:
            raise KilleError("a recorded camera needs a path: recorded:PATH.")
        return RecordedSource(arg)
    if kind == "synthetic":
        return SyntheticSource()
    if kind == "rosbag":
        if not arg:
            raise KilleError("a rosbag camera needs a file: rosbag:FILE.")
        return RosbagSource(arg)
    raise KilleError(f"unknown camera {spec!r}; use one of {', '.join(SPECS)}.")
