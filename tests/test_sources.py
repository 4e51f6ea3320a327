"""Camera sources: the renderer, recorded frames, the Kinect adapter and the webcam."""

from __future__ import annotations

import sys

import cv2
import numpy as np
import pytest

from kille_voice.errors import FrameError, KilleError
from kille_voice.frames import write_frame
from kille_voice.sources import open_source
from kille_voice.sources.kinect import KinectSource
from kille_voice.sources.recorded import RecordedSource
from kille_voice.sources.synthetic import (CATALOG, WALL_MM, SceneObject, SyntheticSource,
                                           make_catalog_object, render_scene)
from kille_voice.sources.webcam import DifferenceSettings, WebcamSource, difference_depth

THESIS_OBJECTS = ("apple banana bear book bottle box cap car cup gnome paint can shoe "
                  "shoebox").replace("paint can", "paint_can").split()


def test_catalog_has_the_thesis_objects_and_any_name_gets_a_stable_entry():
    assert {n.replace("_", " ") for n in THESIS_OBJECTS} <= set(CATALOG)
    assert make_catalog_object("Teapot") == make_catalog_object("teapot")
    assert make_catalog_object("teapot").shape in ("box", "cylinder")
    assert make_catalog_object("book") == CATALOG["book"]


def test_render_is_deterministic_by_seed_and_noise_changes_with_it():
    scene = [SceneObject("book", (0, 0, 850), 20)]
    a, b, c = render_scene(scene, seed=1), render_scene(scene, seed=1), render_scene(scene, seed=2)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth)
    assert not np.array_equal(a.depth, c.depth)
    assert a.rgb.shape == (480, 640, 3) and a.depth.dtype == np.uint16


def test_depth_geometry_noise_quantisation_and_shadow():
    obj = SceneObject("shoebox", (0, 0, 850))           # front face at 850 - 100 = 750 mm
    clean = render_scene([obj], noise=False)
    noisy = render_scene([obj], seed=3)
    assert clean.depth[240, 320] == 750 and clean.depth[10, 10] == WALL_MM
    face = noisy.depth[220:260, 300:340].astype(float)
    face = face[face > 0]
    assert abs(np.median(face) - 750) < 4 and face.std() > 0.3     # noisy, but around 750
    assert len(np.unique(face)) < 15                                  # quantised in steps
    # The projector sits right of the camera: a band of holes on the object's left only.
    left_edge = int(320 - 160 * 525 / 750)                           # object's left side, px
    row = noisy.depth[240]
    assert (row[left_edge - 12:left_edge - 2] == 0).sum() >= 6
    right_edge = int(320 + 160 * 525 / 750)
    assert (row[right_edge + 2:right_edge + 12] == 0).sum() <= 2


def test_yaw_shows_another_face_and_names_get_different_textures():
    front = render_scene([SceneObject("box", (0, 0, 850), 0)], noise=False)
    turned = render_scene([SceneObject("box", (0, 0, 850), 90)], noise=False)
    other = render_scene([SceneObject("box", (0, 0, 850), 0, shape="box", size_mm=(200, 150, 150))
                          ], noise=False)
    patch = np.s_[200:280, 280:360]
    assert np.array_equal(front.rgb[patch], other.rgb[patch])
    assert np.abs(front.rgb[patch].astype(int) - turned.rgb[patch]).mean() > 20
    renamed = render_scene([SceneObject("crate", (0, 0, 850), 0, shape="box",
                                        size_mm=(200, 150, 150))], noise=False)
    assert np.abs(front.rgb[patch].astype(int) - renamed.rgb[patch]).mean() > 20
    assert np.array_equal(front.depth, renamed.depth)     # same shape: same geometry


def test_nearer_object_hides_the_farther_one():
    far = SceneObject("shoebox", (0, 0, 950))
    near = SceneObject("book", (0, 0, 760))
    frame = render_scene([far, near], noise=False)
    alone = render_scene([near], noise=False)
    assert frame.depth[240, 320] == alone.depth[240, 320] < 800
    assert np.array_equal(render_scene([near, far], noise=False).rgb, frame.rgb)


def test_scene_object_validation():
    with pytest.raises(ValueError):
        SceneObject("book", (0, 0, -5))
    with pytest.raises(ValueError):
        SceneObject(" ")
    with pytest.raises(ValueError):
        SceneObject("book", shape="sphere")


def test_recorded_source_plays_a_directory_and_loops(tmp_path):
    for i in range(3):
        write_frame(render_scene([SceneObject("cup", (i * 40, 0, 850))], seed=i), tmp_path / f"f{i}")
    with RecordedSource(tmp_path, loop=False) as source:
        frames = [source.read() for _ in range(4)]
    assert frames[3] is None and len({f.depth.tobytes() for f in frames[:3]}) == 3
    with open_source(f"recorded:{tmp_path / 'f1'}") as source:
        assert source.read().depth.tobytes() == source.read().depth.tobytes()
    with pytest.raises(FrameError):
        RecordedSource(tmp_path / "missing").__enter__()


def test_open_source_specs():
    with open_source("synthetic") as source:
        assert isinstance(source, SyntheticSource)
        assert not np.array_equal(source.read().depth, source.read().depth)
    for bad in ("nonsense", "kinect:x", "webcam:-1", "recorded:"):
        with pytest.raises(KilleError):
            open_source(bad)


def test_kinect_adapter_says_no_device_with_the_real_driver():
    pytest.importorskip("freenect")
    import freenect
    context = freenect.init()
    try:
        devices = freenect.num_devices(context)
    finally:
        freenect.shutdown(context)
    if devices:
        pytest.skip("a Kinect is connected to this machine")
    with pytest.raises(KilleError, match="no Kinect found"):
        with open_source("kinect"):
            pass


def test_kinect_adapter_without_freenect(monkeypatch):
    monkeypatch.setitem(sys.modules, "freenect", None)     # import freenect -> ImportError
    source = KinectSource()
    with pytest.raises(KilleError, match="no Kinect found: the freenect module is not installed"):
        source.__enter__()
    with pytest.raises(KilleError, match="not open"):
        source.read()


def test_webcam_without_a_camera():
    with pytest.raises(KilleError, match="no webcam found"):
        with WebcamSource(device=7):
            pass


def test_difference_depth_marks_what_changed():
    empty = render_scene([], noise=False).rgb
    shown = render_scene([SceneObject("book", (0, 0, 850))], noise=False).rgb
    depth = difference_depth(empty, shown)
    settings = DifferenceSettings()
    assert depth[240, 320] == settings.nominal_mm and depth[20, 20] == settings.background_mm


def test_webcam_source_segments_by_background_on_a_real_video(tmp_path):
    from kille_voice.perception.segment import segment
    path = str(tmp_path / "clip.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 10, (640, 480))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    empty = render_scene([], seed=1).rgb
    shown = render_scene([SceneObject("book", (-100, 0, 850))], seed=2).rgb
    for image in [empty] * 5 + [shown] * 3:
        writer.write(image)
    writer.release()
    with WebcamSource(device=path) as camera:     # VideoCapture plays files like a camera
        frame = camera.read()
    regions = segment(frame)
    assert len(regions) == 1
    x, y, w, h = regions[0].bbox
    assert abs(x + w / 2 - (320 - 100 * 525 / 850)) < 15 and 120 < h < 160


def test_synthetic_source_follows_replaced_objects_and_its_scene_control():
    from kille_voice.perception.pipeline import Perceiver

    source = SyntheticSource()
    perceiver = Perceiver()
    assert len(perceiver.perceive(source.read()).regions) == 1
    source.objects = [SceneObject("cup", (-150.0, 65.0, 850.0)),
                      SceneObject("book", (150.0, 0.0, 850.0))]      # the old way: replace
    assert len(perceiver.perceive(source.read()).regions) == 2
    version = source.scene.version
    source.scene.apply(":take cup")                                   # the new way: commands
    assert source.scene.version == version + 1
    assert len(perceiver.perceive(source.read()).regions) == 1
    assert not source.scene.wait_for_change(source.scene.version, timeout=0.05)
