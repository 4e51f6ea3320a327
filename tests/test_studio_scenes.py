"""The studio renderer (sources/studio.py): a second scene generator for issue 14's figures.

Frames go through the project's own loader and segmenter's band; geometry is checked against
the objects' sizes in mm; the dataset is opened with eval/dataset.py's loader.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from kille_voice.errors import KilleError
from kille_voice.eval.dataset import PROTOCOLS, ObjectDataset
from kille_voice.frames import Intrinsics, read_frame, write_frame
from kille_voice.perception.segment import segment
from kille_voice.sources import studio

NEAR, FAR = studio.BAND_MM
# a quarter-size camera for the tests that only need layout and consistency
SMALL = studio.StudioCamera(width=160, height=120, intrinsics=Intrinsics(131.25, 131.25, 79.5, 59.5))


@pytest.fixture(scope="module")
def room():
    return studio.Room.build(0)


@pytest.fixture(scope="module")
def cereal():
    return studio.make_object("cereal box", 0)


@pytest.fixture(scope="module")
def cereal_frames(room, cereal):
    return {yaw: studio.render_scene([studio.place(cereal, yaw)], room, seed=3)
            for yaw in (0, 90, 180)}


def _largest_band_region(depth: np.ndarray) -> np.ndarray:
    band = ((depth >= NEAR) & (depth <= FAR)).astype(np.uint8)
    band = cv2.morphologyEx(band, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(band)
    assert count > 1, "nothing in the 700-1000 mm band"
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == biggest


def test_frames_round_trip_through_the_loader(tmp_path, cereal_frames):
    frame = cereal_frames[0]
    write_frame(frame, tmp_path / "view", metadata={"scene": {"generator": "studio"}})
    loaded = read_frame(tmp_path / "view")
    assert loaded.size == (640, 480)
    assert np.array_equal(loaded.rgb, frame.rgb) and np.array_equal(loaded.depth, frame.depth)
    assert loaded.intrinsics == Intrinsics()


def test_the_object_alone_is_in_the_band_at_its_metric_size(cereal_frames, cereal):
    depth = cereal_frames[0].depth
    region = _largest_band_region(depth)
    band = (depth >= NEAR) & (depth <= FAR)
    # the object is one region of plausible size, and nearly all of the band is the object
    assert 5000 < region.sum() < 40000
    assert (band & ~region).sum() < 0.01 * depth.size
    # its width in mm from depth and pixels matches the box it is (170 mm +-10%)
    ys, xs = np.nonzero(region)
    z = np.median(depth[region])
    width_mm = (np.percentile(xs, 99.5) - np.percentile(xs, 0.5)) * z / 525.0
    assert abs(width_mm - cereal.size_mm[0]) < 0.12 * cereal.size_mm[0]
    # the wall (top rows) is beyond the band; the table's front edge is nearer than it;
    # the glass table top between them returns (almost) nothing
    wall = depth[:60][depth[:60] > 0]
    assert wall.min() > FAR
    rows_below = depth[ys.max() + 15: ys.max() + 60]
    in_band_below = (rows_below >= NEAR) & (rows_below <= FAR)
    assert in_band_below.mean() < 0.03
    edge = depth[-70:-60][depth[-70:-60] > 0]
    assert np.median(edge) < NEAR or np.median(edge) > FAR


def test_the_project_segmenter_finds_one_object(cereal_frames):
    for frame in cereal_frames.values():
        regions = segment(frame)
        assert len(regions) == 1
        assert NEAR < regions[0].centroid_mm[2] < FAR


def test_depth_looks_like_a_kinect(cereal_frames):
    depth = cereal_frames[0].depth.astype(np.float64)
    region = _largest_band_region(cereal_frames[0].depth)
    values = depth[region & (depth > 0)]
    # quantised in disparity: every reading is f*b / (k / 8) for a whole k
    k = np.round(580.0 * 75.0 * 8 / values)
    assert np.abs(580.0 * 75.0 * 8 / k - values).max() <= 0.5
    # so the readings skip millimetres (steps of about 1.9 mm at 820 mm)
    assert len(np.unique(values)) < 0.7 * (values.max() - values.min() + 1) + 2
    # the projector 75 mm to the right leaves a hole in the wall left of the object
    ys, xs = np.nonzero(region)
    row = int(np.percentile(ys, 20))
    left = int(xs[ys == row].min())
    assert (cereal_frames[0].depth[row, left - 12:left - 2] == 0).mean() > 0.5
    right = int(xs[ys == row].max())
    assert (cereal_frames[0].depth[row, right + 3:right + 13] > FAR).mean() > 0.5


def test_turning_shows_other_faces(cereal_frames, cereal):
    front, side, back = (cereal_frames[a] for a in (0, 90, 180))
    # geometry: at 90 degrees the narrow side (60 mm) faces the camera, not the front (170)
    def width(frame):
        xs = np.nonzero(_largest_band_region(frame.depth))[1]
        return np.percentile(xs, 99.5) - np.percentile(xs, 0.5)
    assert width(side) < 0.6 * width(front)
    assert abs(width(back) - width(front)) < 0.1 * width(front)
    # the back is printed differently: the same silhouette, other pixels
    mask = _largest_band_region(front.depth) & _largest_band_region(back.depth)
    diff = np.abs(front.rgb.astype(int) - back.rgb.astype(int))[mask].mean()
    assert diff > 25


def test_a_full_turn_is_the_same_view(room):
    mug = studio.make_object("mug", 0)
    a = studio.render_scene([studio.place(mug, 30.0)], room, SMALL, seed=5, noise=False)
    b = studio.render_scene([studio.place(mug, 390.0)], room, SMALL, seed=5, noise=False)
    assert np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max() <= 2
    assert np.abs(a.depth.astype(int) - b.depth.astype(int)).max() <= 4


def test_every_object_fits_the_band_at_every_turn():
    # every instance the datasets use, at every yaw and the largest placement jitter
    camera = studio.StudioCamera()
    settings = studio.StudioSettings()
    for kind in studio.OBJECTS:
        for variant in range(settings.others + 1):
            obj = studio.make_object(kind, 0, variant)
            for yaw in range(0, 360, 15):
                for dz in (-settings.jitter_mm, settings.jitter_mm):
                    placed = studio.place(obj, yaw, camera, settings.jitter_mm, dz)
                    z = camera.camera_z(placed.world_corners())
                    assert NEAR < z.min() and z.max() < FAR, (obj.name, yaw)


def test_other_instances_are_the_same_kind_but_another_object():
    first, other = studio.make_object("mug", 0, 0), studio.make_object("mug", 0, 1)
    assert first.kind == other.kind == "mug" and first.shape == other.shape == "cylinder"
    assert first.name != other.name
    ratio = np.array(other.size_mm) / np.array(first.size_mm)
    assert np.all((ratio > 0.75) & (ratio < 1.3))
    assert not np.array_equal(first.parts[0].materials[0].texture,
                              other.parts[0].materials[0].texture)


def _small_settings(**kw):
    return studio.StudioSettings(objects=("soup can", "book"), turn_frames=7, others=2,
                                 camera=SMALL, **kw)


def test_the_dataset_opens_with_the_eval_loader(tmp_path):
    root = studio.write_dataset(tmp_path / "ds", "all", settings=_small_settings())
    ds = ObjectDataset.open(root)
    assert ds.objects == ("book", "soup can")
    for protocol in PROTOCOLS:
        assert ds.check(protocol) == (160, 120)
    assert ds.series("soup can", "turn") == tuple(f"turn{i:02d}" for i in range(7))
    assert ds.series("book", "other") == ("other1", "other2")
    meta = json.loads((root / "soup_can" / "turn03.json").read_text())
    assert meta["scene"]["generator"] == "studio" and meta["scene"]["kind"] == "soup can"
    assert abs(meta["scene"]["yaw_deg"]) < 1e-6             # the middle of -60..+60
    assert meta["timestamp"] == pytest.approx(0.3)
    other = json.loads((root / "book" / "other2.json").read_text())["scene"]
    assert other["kind"] == "book" and other["name"] == "book 3"
    # one protocol asks only for its own views
    names = {view for obj, view, *_ in studio.dataset_views("rotation", _small_settings())
             if obj == "book"}
    assert names == {f"turn{i:02d}" for i in range(7)} | {f"yaw{a:03d}" for a in studio.TEST_ANGLES}
    names = {view for obj, view, *_ in studio.dataset_views("category", _small_settings())
             if obj == "book"}
    assert names == {"round1", "round2", "round3", "round4", "test4", "other1", "other2"}


def test_the_same_seed_gives_the_same_frames(tmp_path):
    settings = studio.StudioSettings(objects=("jar", "ball"), camera=SMALL, seed=4, others=1)
    a = studio.write_dataset(tmp_path / "a", "category", seed=4, settings=settings)
    b = studio.write_dataset(tmp_path / "b", "category", seed=4, settings=settings)
    c = studio.write_dataset(tmp_path / "c", "category", settings=studio.StudioSettings(
        objects=("jar", "ball"), camera=SMALL, seed=5, others=1))
    for view in ("round1.rgb.png", "test4.depth.png", "other1.rgb.png"):
        assert (a / "jar" / view).read_bytes() == (b / "jar" / view).read_bytes()
        assert (a / "jar" / view).read_bytes() != (c / "jar" / view).read_bytes()


def test_bad_input_is_one_sentence_and_writes_nothing(tmp_path, capsys):
    with pytest.raises(KilleError, match="unknown protocol"):
        studio.write_dataset(tmp_path / "x", "sideways", settings=_small_settings())
    assert not (tmp_path / "x").exists()
    assert studio.main(["--out", str(tmp_path / "y"), "--objects", "mug,spaceship"]) == 2
    assert "no object 'spaceship'" in capsys.readouterr().err
    assert not (tmp_path / "y").exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(KilleError, match="is a file"):
        studio.write_dataset(tmp_path / "file", "baseline", settings=_small_settings())
    with pytest.raises(SystemExit):
        studio.main(["--out", str(tmp_path / "z"), "--protocol", "sideways"])
    with pytest.raises(ValueError):
        studio.StudioSettings(objects=("mug",))


def test_the_command_line_writes_a_dataset(tmp_path, monkeypatch):
    # the command renders with the default camera; a small one keeps the test fast
    full = studio.StudioSettings
    monkeypatch.setattr(studio, "StudioSettings", lambda **kw: full(camera=SMALL, **kw))
    out = tmp_path / "cli"
    code = studio.main(["--out", str(out), "--protocol", "category", "--objects",
                        "tea_tin,ball", "--others", "1", "--quiet"])
    assert code == 0
    ds = ObjectDataset.open(out)
    assert ds.check("category") == (160, 120)
    assert set(ds.views["tea tin"]) == {"round1", "round2", "round3", "round4", "test4", "other1"}


def test_add_parser_gives_a_scene_studio_command(tmp_path):
    import argparse
    parser = argparse.ArgumentParser(prog="kille-voice")
    scene = parser.add_subparsers().add_parser("scene").add_subparsers()
    studio.add_parser(scene)
    args = parser.parse_args(["scene", "studio", "--out", str(tmp_path / "d"),
                              "--protocol", "rotation", "--turn-frames", "7"])
    assert args.func is studio.run_command
    assert (args.protocol, args.turn_frames, args.seed, args.others) == ("rotation", 7, 0, 3)
