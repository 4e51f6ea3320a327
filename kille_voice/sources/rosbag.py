"""``--camera rosbag:FILE``: RGB-D frames played from a ROS 1 bag or a ROS 2 bag folder.

The thesis recorded its Kinect through ROS (``/camera/rgb/image_color`` and
``/camera/depth/image_raw``); people who already have such recordings can teach from them.
The ``rosbags`` library reads both bag generations without a ROS installation.

Topics are found by name unless given: colour is an Image (or CompressedImage) topic with
"rgb" or "color" in its name, depth an Image topic with "depth" in it (registered depth
preferred). Each colour message is paired with the first depth message within
``max_skew_s`` of it (drivers publish the two a few milliseconds apart); intrinsics
come from the colour camera's CameraInfo when the bag has it.
Encodings: rgb8, bgr8, rgba8, bgra8, mono8 for colour; 16UC1 / mono16 (mm) and 32FC1
(metres, as openni2/freenect drivers publish) for depth.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from kille_voice.errors import FrameError
from kille_voice.frames import Frame, Intrinsics

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"

_COLOUR_CODES = {
    "rgb8": cv2.COLOR_RGB2BGR, "rgba8": cv2.COLOR_RGBA2BGR, "bgra8": cv2.COLOR_BGRA2BGR,
    "mono8": cv2.COLOR_GRAY2BGR, "8uc1": cv2.COLOR_GRAY2BGR,
}


class RosbagSource:
    """A camera source over a recorded bag; ``read`` returns None after the last frame.

    ``realtime`` (the default, as for a camera) plays the bag at its recorded speed: a reader
    that asks more slowly than the recording runs (the live agent looks a few times a
    second) gets the frame of the moment, frames already past are skipped. Without it every
    frame is returned in turn, as fast as asked (tests, batch learning).
    """

    def __init__(self, path: str | Path, color_topic: str | None = None,
                 depth_topic: str | None = None, max_skew_s: float = 0.05,
                 realtime: bool = True):
        if max_skew_s <= 0:
            raise ValueError("max_skew_s must be positive")
        self.path = Path(path)
        self.name = f"rosbag:{self.path}"
        self.color_topic = color_topic
        self.depth_topic = depth_topic
        self.max_skew_ns = int(max_skew_s * 1e9)
        self.realtime = realtime
        self.intrinsics = Intrinsics()
        self._reader = None
        self._pairs: Iterator[Frame] | None = None
        self._clock: tuple[float, float] | None = None

    def __enter__(self) -> "RosbagSource":
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.typesys import Stores, get_typestore

        if not self.path.exists():
            raise FrameError(f"The bag {self.path} does not exist.")
        store = Stores.ROS1_NOETIC if self.path.suffix == ".bag" else Stores.ROS2_HUMBLE
        try:
            self._reader = AnyReader([self.path], default_typestore=get_typestore(store))
            self._reader.open()
        except (AnyReaderError, OSError, ValueError, KeyError) as exc:
            self._reader = None
            raise FrameError(f"{self.path} cannot be read as a ROS bag ({_first_line(exc)}).") from None
        try:
            self._choose_topics()
            self.intrinsics = self._camera_intrinsics()
        except BaseException:
            self.close()
            raise
        self._pairs = self._frames()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        reader, self._reader = self._reader, None
        if reader is not None:
            reader.close()

    # -- topics ---------------------------------------------------------------------------

    def _choose_topics(self) -> None:
        topics = {name: info.msgtype for name, info in self._reader.topics.items()}
        images = [n for n, t in topics.items() if t in (IMAGE, COMPRESSED)]
        if self.color_topic is None:
            colour = [n for n in images if ("rgb" in n or "color" in n or "colour" in n)
                      and "depth" not in n]
            colour.sort(key=lambda n: (topics[n] != IMAGE, "raw" in n, n))
            self.color_topic = colour[0] if colour else None
        if self.depth_topic is None:
            depth = [n for n in images if "depth" in n and topics[n] == IMAGE]
            depth.sort(key=lambda n: ("registered" not in n, n))
            self.depth_topic = depth[0] if depth else None
        listed = ", ".join(sorted(topics)) or "none"
        for role, topic in (("colour", self.color_topic), ("depth", self.depth_topic)):
            if topic is None:
                raise FrameError(f"{self.path} has no {role} image topic (its topics: {listed}).")
            if topic not in topics:
                raise FrameError(f"{self.path} has no topic {topic} (its topics: {listed}).")

    def _connections(self, topic: str):
        return [c for c in self._reader.connections if c.topic == topic]

    def _camera_intrinsics(self) -> Intrinsics:
        namespace = self.color_topic.rsplit("/", 1)[0]
        infos = [c for c in self._reader.connections
                 if c.msgtype == CAMERA_INFO and c.topic.startswith(namespace + "/")]
        for connection, _stamp, raw in self._reader.messages(connections=infos):
            msg = self._reader.deserialize(raw, connection.msgtype)
            k = np.asarray(getattr(msg, "k", getattr(msg, "K", ())), np.float64)
            if k.size == 9 and k[0] > 0 and k[4] > 0:
                return Intrinsics(float(k[0]), float(k[4]), float(k[2]), float(k[5]))
        return Intrinsics()

    # -- frames ---------------------------------------------------------------------------

    def _frames(self) -> Iterator[Frame]:
        colour_conns = self._connections(self.color_topic)
        depth_conns = self._connections(self.depth_topic)
        wanted = colour_conns + depth_conns
        colour: tuple[int, np.ndarray] | None = None
        depth: tuple[int, np.ndarray] | None = None
        for connection, stamp, raw in self._reader.messages(connections=wanted):
            msg = self._reader.deserialize(raw, connection.msgtype)
            if connection.topic == self.depth_topic:
                depth = (stamp, _depth_mm(msg, self.depth_topic))
            else:
                colour = (stamp, _colour_bgr(msg, connection.msgtype, self.color_topic))
            if colour is not None and depth is not None and \
                    abs(colour[0] - depth[0]) <= self.max_skew_ns:
                yield self._frame(colour, depth)
                colour = None

    def _frame(self, colour: tuple[int, np.ndarray], depth: tuple[int, np.ndarray]) -> Frame:
        rgb, d = colour[1], depth[1]
        if d.shape != rgb.shape[:2]:
            # Registered depth of another resolution: nearest neighbour keeps millimetres real.
            d = cv2.resize(d, (rgb.shape[1], rgb.shape[0]), interpolation=cv2.INTER_NEAREST)
        return Frame(rgb=rgb, depth=d, intrinsics=self.intrinsics, timestamp=colour[0] / 1e9)

    def read(self) -> Frame | None:
        if self._pairs is None:
            raise FrameError(f"The bag {self.path} is not open.")
        frame = next(self._pairs, None)
        if frame is None or not self.realtime:
            return frame
        now = time.monotonic()
        if self._clock is None:
            self._clock = (now, frame.timestamp)
            return frame
        due = self._clock[0] + (frame.timestamp - self._clock[1])
        while due < now - 0.05:                      # already past: take a later one
            later = next(self._pairs, None)
            if later is None:
                return frame                         # the last frame of the bag
            frame = later
            due = self._clock[0] + (frame.timestamp - self._clock[1])
        if due > now:
            time.sleep(min(due - now, 1.0))
        return frame


def _image_array(msg, topic: str, channels: int, dtype) -> np.ndarray:
    itemsize = np.dtype(dtype).itemsize
    row = msg.width * channels * itemsize
    data = np.asarray(msg.data, np.uint8)
    if msg.step < row or len(data) < msg.step * msg.height or msg.height == 0 or msg.width == 0:
        raise FrameError(f"An image on {topic} is truncated or has an impossible size.")
    rows = data[:msg.step * msg.height].reshape(msg.height, msg.step)[:, :row]
    order = ">" if msg.is_bigendian else "<"
    array = np.ascontiguousarray(rows).view(np.dtype(dtype).newbyteorder(order))
    return array.reshape(msg.height, msg.width, channels).astype(dtype)


def _colour_bgr(msg, msgtype: str, topic: str) -> np.ndarray:
    if msgtype == COMPRESSED:
        image = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise FrameError(f"A compressed image on {topic} cannot be decoded.")
        return image
    encoding = msg.encoding.lower()
    if encoding == "bgr8":
        return _image_array(msg, topic, 3, np.uint8)
    if encoding in _COLOUR_CODES:
        channels = 4 if encoding in ("rgba8", "bgra8") else 1 if encoding in ("mono8", "8uc1") else 3
        image = _image_array(msg, topic, channels, np.uint8)
        return cv2.cvtColor(image if channels > 1 else image[:, :, 0], _COLOUR_CODES[encoding])
    raise FrameError(f"The colour topic {topic} uses encoding {msg.encoding!r}; "
                     "rgb8, bgr8, rgba8, bgra8 or mono8 are supported.")


def _depth_mm(msg, topic: str) -> np.ndarray:
    encoding = msg.encoding.lower()
    if encoding in ("16uc1", "mono16"):
        return _image_array(msg, topic, 1, np.uint16)[:, :, 0]
    if encoding == "32fc1":
        metres = _image_array(msg, topic, 1, np.float32)[:, :, 0]
        mm = np.where(np.isfinite(metres) & (metres > 0), metres * 1000.0, 0.0)
        return np.clip(np.round(mm), 0, 65535).astype(np.uint16)
    raise FrameError(f"The depth topic {topic} uses encoding {msg.encoding!r}; "
                     "16UC1 (millimetres) or 32FC1 (metres) are supported.")


def _first_line(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0].rstrip(".") if text else type(exc).__name__
