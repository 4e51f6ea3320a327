"""The Kinect v1 through libfreenect's Python binding (``freenect``, extra ``kinect``).

Depth comes as ``DEPTH_REGISTERED``: millimetres, already registered to the colour camera,
which is exactly our frame format. The synchronous API keeps this adapter small; it runs
libfreenect's event loop in its own thread.
"""

from __future__ import annotations

import time

import numpy as np

from kille_voice.errors import KilleError
from kille_voice.frames import Frame, Intrinsics


def _freenect():
    try:
        import freenect
    except ImportError:
        raise KilleError("no Kinect found: the freenect module is not installed "
                         "(pip install 'kille-voice[kinect]' after apt-get install "
                         "libfreenect-dev).") from None
    return freenect


def count_devices() -> int:
    """How many Kinects libfreenect sees (KilleError when freenect is missing)."""
    freenect = _freenect()
    context = freenect.init()
    if context is None:
        raise KilleError("no Kinect found: libfreenect could not start (is the USB "
                         "subsystem available?).")
    try:
        return int(freenect.num_devices(context))
    finally:
        freenect.shutdown(context)


class KinectSource:
    """Registered depth (mm) and colour from Kinect number ``index``."""

    def __init__(self, index: int = 0, intrinsics: Intrinsics = Intrinsics()):
        if index < 0:
            raise ValueError("index must not be negative")
        self.index = index
        self.intrinsics = intrinsics
        self.name = f"kinect:{index}"
        self._freenect = None

    def __enter__(self) -> "KinectSource":
        found = count_devices()
        if found == 0:
            raise KilleError("no Kinect found: freenect sees no device (is it plugged in "
                             "and powered?).")
        if self.index >= found:
            raise KilleError(f"no Kinect found at index {self.index}: freenect sees "
                             f"{found} device(s).")
        self._freenect = _freenect()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._freenect is not None:
            self._freenect.sync_stop()
            self._freenect = None

    def read(self) -> Frame | None:
        """The next frame, or None when the device did not deliver one (e.g. unplugged)."""
        if self._freenect is None:
            raise KilleError("the Kinect source is not open; use it in a with block.")
        fn = self._freenect
        video = fn.sync_get_video(self.index, fn.VIDEO_RGB)
        depth = fn.sync_get_depth(self.index, fn.DEPTH_REGISTERED)
        if video is None or depth is None:
            return None
        rgb = np.ascontiguousarray(video[0][:, :, ::-1])        # freenect gives RGB
        depth_mm = np.asarray(depth[0], np.uint16)
        if not depth_mm.any():
            return None     # the IR projector is still warming up
        return Frame(rgb=rgb, depth=depth_mm, intrinsics=self.intrinsics, timestamp=time.time())
