"""``rosbag:FILE`` camera source on bags written with the rosbags library itself."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from kille_voice.errors import FrameError
from kille_voice.sources.rosbag import RosbagSource
from kille_voice.sources.synthetic import SceneObject, render_scene

COLOUR = "/camera/rgb/image_color"
DEPTH = "/camera/depth/image_raw"
INFO = "/camera/rgb/camera_info"
START_NS = 1_700_000_000 * 10**9


@pytest.fixture(scope="module")
def scenes():
    return [render_scene([SceneObject("book", (x, 0.0, 850.0))], seed=i)
            for i, x in enumerate((-120.0, 0.0, 120.0))]


def _messages(typestore, frames, ros1: bool, depth_metres: bool, step_pad: int = 0):
    T = typestore.types
    Time, Header, Image = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"], T["sensor_msgs/msg/Image"]
    Info, Roi = T["sensor_msgs/msg/CameraInfo"], T["sensor_msgs/msg/RegionOfInterest"]

    def header(ns, frame_id):
        stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
        return Header(seq=0, stamp=stamp, frame_id=frame_id) if ros1 else Header(stamp=stamp, frame_id=frame_id)

    out = []
    k = np.array([530.0, 0, 318.0, 0, 531.0, 241.0, 0, 0, 1])
    zeros = np.zeros(9)
    info_fields = dict(D=np.zeros(5), K=k, R=zeros, P=np.zeros(12)) if ros1 else \
        dict(d=np.zeros(5), k=k, r=zeros, p=np.zeros(12))
    out.append((INFO, "sensor_msgs/msg/CameraInfo", START_NS,
                Info(header=header(START_NS, "rgb"), height=480, width=640,
                     distortion_model="plumb_bob", binning_x=0, binning_y=0,
                     roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
                     **info_fields)))
    for i, frame in enumerate(frames):
        t = START_NS + i * 100_000_000
        rgb = frame.rgb[:, :, ::-1]                     # published as rgb8
        row = np.zeros((480, 640 * 3 + step_pad), np.uint8)
        row[:, :640 * 3] = rgb.reshape(480, -1)
        out.append((COLOUR, "sensor_msgs/msg/Image", t,
                    Image(header=header(t, "rgb"), height=480, width=640, encoding="rgb8",
                          is_bigendian=0, step=640 * 3 + step_pad, data=row.ravel())))
        if depth_metres:
            metres = frame.depth.astype(np.float32) / 1000.0
            metres[frame.depth == 0] = np.nan
            data, encoding, step = metres.view(np.uint8).ravel(), "32FC1", 640 * 4
        else:
            data, encoding, step = frame.depth.astype("<u2").view(np.uint8).ravel(), "16UC1", 640 * 2
        td = t + 8_000_000                              # depth 8 ms after colour
        out.append((DEPTH, "sensor_msgs/msg/Image", td,
                    Image(header=header(td, "depth"), height=480, width=640, encoding=encoding,
                          is_bigendian=0, step=step, data=data)))
    return sorted(out, key=lambda m: m[2])


def write_ros1(path, frames, **kw):
    typestore = get_typestore(Stores.ROS1_NOETIC)
    with Writer1(path) as writer:
        connections = {}
        for topic, msgtype, t, msg in _messages(typestore, frames, ros1=True, **kw):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=typestore)
            writer.write(connections[topic], t, typestore.serialize_ros1(msg, msgtype))
    return path


def write_ros2(path, frames, **kw):
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    with Writer2(path, version=9) as writer:
        connections = {}
        for topic, msgtype, t, msg in _messages(typestore, frames, ros1=False, **kw):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=typestore)
            writer.write(connections[topic], t, typestore.serialize_cdr(msg, msgtype))
    return path


def _read_all(path, **kw):
    kw.setdefault("realtime", False)
    with RosbagSource(path, **kw) as source:
        frames = []
        while (frame := source.read()) is not None:
            frames.append(frame)
        return source, frames


def test_ros1_bag_with_kinect_topics_plays_back_the_recorded_frames(tmp_path, scenes):
    bag = write_ros1(tmp_path / "kinect.bag", scenes, depth_metres=False, step_pad=16)
    source, frames = _read_all(bag)
    assert (source.color_topic, source.depth_topic) == (COLOUR, DEPTH)
    assert len(frames) == 3
    for original, played in zip(scenes, frames):
        assert np.array_equal(played.rgb, original.rgb)        # rgb8 -> BGR, row padding dropped
        assert np.array_equal(played.depth, original.depth)
    assert frames[0].intrinsics.fx == 530.0 and frames[0].intrinsics.cy == 241.0
    assert frames[1].timestamp - frames[0].timestamp == pytest.approx(0.1)


def test_ros2_bag_with_depth_in_metres_is_converted_to_millimetres(tmp_path, scenes):
    bag = write_ros2(tmp_path / "kinect_ros2", scenes[:2], depth_metres=True)
    _source, frames = _read_all(bag)
    assert len(frames) == 2
    for original, played in zip(scenes, frames):
        assert np.array_equal(played.rgb, original.rgb)
        assert played.depth.dtype == np.uint16
        assert np.max(np.abs(played.depth.astype(int) - original.depth.astype(int))) <= 1
        assert np.array_equal(played.depth == 0, original.depth == 0)   # NaN -> no reading
    assert frames[0].intrinsics.fx == 530.0


def test_played_frames_segment_like_the_originals(tmp_path, scenes):
    from kille_voice.perception.segment import segment

    bag = write_ros1(tmp_path / "seg.bag", scenes[:1], depth_metres=False)
    _source, frames = _read_all(bag)
    original, played = segment(scenes[0]), segment(frames[0])
    assert [r.bbox for r in played] == [r.bbox for r in original]


def test_colour_without_a_near_depth_is_not_paired(tmp_path, scenes):
    bag = write_ros1(tmp_path / "skew.bag", scenes[:2], depth_metres=False)
    _source, frames = _read_all(bag, max_skew_s=0.002)       # depth is 8 ms late
    assert frames == []


def test_missing_file_and_non_bag_are_one_sentence_frame_errors(tmp_path):
    with pytest.raises(FrameError, match="does not exist"):
        RosbagSource(tmp_path / "nope.bag").__enter__()
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"this is not a bag at all")
    with pytest.raises(FrameError, match="cannot be read as a ROS bag") as info:
        RosbagSource(junk).__enter__()
    assert "\n" not in str(info.value)


def test_bag_without_depth_names_its_topics(tmp_path, scenes):
    typestore = get_typestore(Stores.ROS1_NOETIC)
    path = tmp_path / "colour_only.bag"
    with Writer1(path) as writer:
        conn = None
        for topic, msgtype, t, msg in _messages(typestore, scenes[:1], ros1=True, depth_metres=False):
            if topic == COLOUR:
                conn = conn or writer.add_connection(topic, msgtype, typestore=typestore)
                writer.write(conn, t, typestore.serialize_ros1(msg, msgtype))
    with pytest.raises(FrameError, match=r"no depth image topic \(its topics: /camera/rgb/image_color\)"):
        RosbagSource(path).__enter__()
    with pytest.raises(FrameError, match="no topic /kinect/depth"):
        RosbagSource(path, depth_topic="/kinect/depth").__enter__()


def test_played_in_real_time_a_slow_reader_gets_the_frame_of_the_moment(tmp_path, scenes):
    import time

    bag = write_ros1(tmp_path / "rt.bag", scenes, depth_metres=False)   # frames 0.1 s apart
    with RosbagSource(bag) as source:                                   # realtime by default
        first = source.read()
        time.sleep(0.35)                       # a live loop that looks less often
        second = source.read()
        assert source.read() is None
    assert np.array_equal(first.rgb, scenes[0].rgb)
    assert np.array_equal(second.rgb, scenes[2].rgb)                    # frame 1 was skipped
