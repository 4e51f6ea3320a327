"""The recorded frame format: round trips, intrinsics overrides and every bad input."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kille_voice.errors import FrameError
from kille_voice.frames import Frame, Intrinsics, read_frame, read_frames, write_frame


def small_frame(seed: int = 0, w: int = 64, h: int = 48) -> Frame:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    depth = rng.integers(0, 4000, (h, w), dtype=np.uint16)
    depth[0, 0] = 850
    return Frame(rgb=rgb, depth=depth)


def test_round_trip_is_exact_and_writes_no_json_for_defaults(tmp_path):
    frame = small_frame()
    write_frame(frame, tmp_path / "f")
    assert (tmp_path / "f.rgb.png").exists() and (tmp_path / "f.depth.png").exists()
    assert not (tmp_path / "f.json").exists()
    back = read_frame(tmp_path / "f")
    assert np.array_equal(back.rgb, frame.rgb) and np.array_equal(back.depth, frame.depth)
    assert back.depth.dtype == np.uint16 and back.intrinsics == Intrinsics()
    # the colour or depth file name works as the prefix too
    assert np.array_equal(read_frame(tmp_path / "f.rgb.png").depth, frame.depth)


def test_files_are_what_opencv_writes(tmp_path):
    frame = small_frame()
    write_frame(frame, tmp_path / "f")
    assert cv2.imread(str(tmp_path / "f.depth.png"), cv2.IMREAD_UNCHANGED).dtype == np.uint16
    assert cv2.imread(str(tmp_path / "f.rgb.png")).shape == (48, 64, 3)


def test_json_overrides_intrinsics_and_round_trips(tmp_path):
    frame = Frame(small_frame().rgb, small_frame().depth, Intrinsics(600, 601, 30, 20), 12.5)
    write_frame(frame, tmp_path / "f", metadata={"scene": ["a book"]})
    data = json.loads((tmp_path / "f.json").read_text())
    assert data["fx"] == 600 and data["scene"] == ["a book"]
    back = read_frame(tmp_path / "f")
    assert back.intrinsics == Intrinsics(600, 601, 30, 20) and back.timestamp == 12.5
    # a hand-written partial override keeps the Kinect defaults for the rest
    (tmp_path / "f.json").write_text('{"intrinsics": {"fx": 570}}')
    assert read_frame(tmp_path / "f").intrinsics == Intrinsics(fx=570.0)


def test_directory_is_read_in_name_order(tmp_path):
    for i in (2, 0, 1):
        write_frame(small_frame(i), tmp_path / "seq" / f"frame_{i}")
    frames = read_frames(tmp_path / "seq")
    assert [f.rgb.tobytes() for f in frames] == [small_frame(i).rgb.tobytes() for i in range(3)]
    assert len(read_frames(tmp_path / "seq" / "frame_1")) == 1


def _write_pair(tmp_path, rgb, depth):
    cv2.imwrite(str(tmp_path / "f.rgb.png"), rgb)
    cv2.imwrite(str(tmp_path / "f.depth.png"), depth)
    return tmp_path / "f"


@pytest.mark.parametrize("case, message", [
    ("no_rgb", "does not exist"),
    ("no_depth", "does not exist"),
    ("depth_8bit", "not a 16-bit"),
    ("depth_colour", "not a 16-bit"),
    ("size_mismatch", "must be registered and the same size"),
    ("all_zero", "all zero"),
    ("rgb_grey", "not an 8-bit 3-channel"),
    ("rgb_garbage", "not a readable image"),
    ("depth_empty", "is empty"),
    ("bad_json", "not valid JSON"),
    ("json_not_number", "must be a number"),
    ("json_negative_focal", "invalid"),
])
def test_bad_frames_raise_one_clear_frame_error(tmp_path, case, message):
    rgb = np.full((48, 64, 3), 100, np.uint8)
    depth = np.full((48, 64), 850, np.uint16)
    prefix = _write_pair(tmp_path, rgb, depth)
    if case == "no_rgb":
        (tmp_path / "f.rgb.png").unlink()
    elif case == "no_depth":
        (tmp_path / "f.depth.png").unlink()
    elif case == "depth_8bit":
        cv2.imwrite(str(tmp_path / "f.depth.png"), np.full((48, 64), 85, np.uint8))
    elif case == "depth_colour":
        cv2.imwrite(str(tmp_path / "f.depth.png"), np.full((48, 64, 3), 850, np.uint16))
    elif case == "size_mismatch":
        cv2.imwrite(str(tmp_path / "f.depth.png"), np.full((24, 32), 850, np.uint16))
    elif case == "all_zero":
        cv2.imwrite(str(tmp_path / "f.depth.png"), np.zeros((48, 64), np.uint16))
    elif case == "rgb_grey":
        cv2.imwrite(str(tmp_path / "f.rgb.png"), np.full((48, 64), 100, np.uint8))
    elif case == "rgb_garbage":
        (tmp_path / "f.rgb.png").write_bytes(b"\x89PNG\r\n\x1a\n not really a png")
    elif case == "depth_empty":
        (tmp_path / "f.depth.png").write_bytes(b"")
    elif case == "bad_json":
        (tmp_path / "f.json").write_text("{fx: 5")
    elif case == "json_not_number":
        (tmp_path / "f.json").write_text('{"fx": "wide"}')
    elif case == "json_negative_focal":
        (tmp_path / "f.json").write_text('{"fx": -1}')
    with pytest.raises(FrameError) as err:
        read_frame(prefix)
    text = str(err.value)
    assert message in text
    assert "\n" not in text and text.endswith(".")


def test_missing_frame_and_empty_directory(tmp_path):
    with pytest.raises(FrameError, match="there is no frame at"):
        read_frames(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FrameError, match="holds no frames"):
        read_frames(tmp_path / "empty")


def test_frame_constructor_checks_arrays():
    with pytest.raises(FrameError, match="all zero"):
        Frame(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4), np.uint16))
    with pytest.raises(FrameError, match="same size"):
        Frame(np.zeros((4, 4, 3), np.uint8), np.ones((4, 5), np.uint16))
    with pytest.raises(ValueError):
        Intrinsics(fx=0)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rgb_bytes=st.binary(max_size=600), depth_bytes=st.binary(max_size=600),
       keep_png_header=st.booleans())
def test_fuzzed_files_raise_only_frame_error(tmp_path, rgb_bytes, depth_bytes, keep_png_header):
    header = b"\x89PNG\r\n\x1a\n" if keep_png_header else b""
    (tmp_path / "f.rgb.png").write_bytes(header + rgb_bytes)
    (tmp_path / "f.depth.png").write_bytes(header + depth_bytes)
    try:
        frame = read_frame(tmp_path / "f")
    except FrameError as exc:
        assert str(exc) and "\n" not in str(exc)
    else:   # random bytes that happen to decode must still be a valid frame
        assert frame.depth.dtype == np.uint16 and frame.rgb.shape[:2] == frame.depth.shape


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(position=st.integers(0, 2000), value=st.integers(0, 255))
def test_corrupted_real_png_raises_only_frame_error(tmp_path, position, value):
    write_frame(small_frame(), tmp_path / "f")
    data = bytearray((tmp_path / "f.depth.png").read_bytes())
    data[position % len(data)] = value
    (tmp_path / "f.depth.png").write_bytes(bytes(data[: max(8, position % len(data) + 1)]))
    try:
        read_frame(tmp_path / "f")
    except FrameError as exc:
        # One sentence on one line that says which frame and that its depth image is at fault.
        message = str(exc)
        assert "\n" not in message and message.endswith(".")
        assert "depth" in message and str(tmp_path / "f") in message


# -- hostile frames (issue 16) ---------------------------------------------------------------

def _png_declaring(width: int, height: int) -> bytes:
    import struct
    import zlib

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + \
            struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2,
                                                               0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\0" * (1 + 3 * min(width, 4096)) * 4))
            + chunk(b"IEND", b""))


def test_a_huge_png_is_refused_from_its_header_without_decoding(tmp_path, monkeypatch):
    """A 1 MB PNG of 20000 x 20000 was decoded (2.4 GB) before it was refused."""
    import cv2
    from kille_voice.frames import png_size

    assert png_size(_png_declaring(20000, 20000)[:24]) == (20000, 20000)
    (tmp_path / "f.rgb.png").write_bytes(_png_declaring(20000, 20000))
    (tmp_path / "f.depth.png").write_bytes(_png_declaring(20000, 20000))

    def no_decoding(*args, **kwargs):
        raise AssertionError("cv2.imdecode was called on a frame refused by its header")

    monkeypatch.setattr(cv2, "imdecode", no_decoding)
    with pytest.raises(FrameError, match="20000x20000 pixels, too large"):
        read_frame(tmp_path / "f")


@pytest.mark.parametrize("text, message", [
    ('{"fx": ' + "9" * 5000 + "}", "thousands of digits"),
    ('{"fx": ' + "9" * 400 + "}", "between"),
    ('{"timestamp": ' + "9" * 400 + "}", "between"),
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ('{"intrinsics": ' + "{" * 50_000, "nested too deeply|not valid JSON"),
    ('{"fx": 1e999}', "between"),
])
def test_hostile_frame_json_is_one_sentence(tmp_path, text, message):
    prefix = tmp_path / "f"
    write_frame(small_frame(), prefix)
    (tmp_path / "f.json").write_text(text)
    with pytest.raises(FrameError, match=message) as info:
        read_frame(prefix)
    assert "\n" not in str(info.value) and len(str(info.value)) < 400


def test_a_folder_over_the_frame_cap_is_refused_before_reading(tmp_path, monkeypatch):
    import kille_voice.frames as frames

    for i in range(frames.MAX_FRAMES + 1):
        (tmp_path / f"f{i:04d}.rgb.png").touch()
    monkeypatch.setattr(frames, "read_frame", lambda p: pytest.fail("a frame was read"))
    with pytest.raises(FrameError, match=f"more than {frames.MAX_FRAMES} frames"):
        list(frames.iter_frames(tmp_path))
    with pytest.raises(FrameError, match=f"more than {frames.MAX_FRAMES} frames"):
        frames.read_many([tmp_path])


def test_read_many_refuses_too_many_prefixes_before_reading_any(tmp_path, monkeypatch):
    import kille_voice.frames as frames

    write_frame(small_frame(), tmp_path / "f")
    read = []
    monkeypatch.setattr(frames, "read_frame", lambda p: read.append(p))
    with pytest.raises(FrameError, match="more than 300 frames at once"):
        frames.read_many([tmp_path / "f"] * 5000)
    assert read == []
    assert len(frames.read_many([tmp_path / "f"] * 3)) == 3


def test_a_megabyte_path_is_one_short_sentence():
    from kille_voice.frames import frame_prefixes
    with pytest.raises(FrameError) as info:
        frame_prefixes("a" * (1 << 20))
    assert len(str(info.value)) < 400 and "too long" in str(info.value)
