"""The dataset layout: the synthetic writer produces it, bad datasets are named clearly."""

import json
import shutil

import numpy as np
import pytest

from kille_voice.errors import DataFileError
from kille_voice.eval.dataset import (PROTOCOLS, ObjectDataset, SyntheticSettings,
                                      synthetic_views, write_synthetic_dataset)
from kille_voice.frames import Frame, read_frame, write_frame

SMALL = SyntheticSettings(objects=("cup", "paint can"), turn_frames=3, others=2,
                          width=320, height=240)


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("dataset")
    write_synthetic_dataset(root, SMALL)
    return root


def copy_of(small_dataset, tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(small_dataset, root)
    return root


def test_synthetic_dataset_has_every_view_of_every_protocol(small_dataset):
    ds = ObjectDataset.open(small_dataset)
    assert ds.objects == ("cup", "paint can")
    assert (small_dataset / "paint_can" / "round1.rgb.png").is_file()
    for name in ds.objects:
        assert ds.series(name, "turn") == ("turn00", "turn01", "turn02")
        assert ds.series(name, "other") == ("other1", "other2")
        assert {"round4", "test4", "yaw000", "yaw315"} <= set(ds.views[name])
    for protocol in PROTOCOLS:
        assert ds.check(protocol) == (320, 240)


def test_synthetic_views_are_real_renders_of_the_named_scene(small_dataset):
    frame = read_frame(small_dataset / "cup" / "yaw090")
    assert frame.size == (320, 240)
    scene = json.loads((small_dataset / "cup" / "yaw090.json").read_text())["scene"]
    assert scene[0]["name"] == "cup" and abs(scene[0]["yaw_deg"] - 90) <= SMALL.jitter_deg
    # the object sits inside the 700-1000 mm band, the wall behind it
    z = frame.depth[frame.depth > 0]
    assert ((z > 700) & (z < 1000)).sum() > 200 and (z > 1400).sum() > 1000
    # the presentation turns the object from -60 to +60 degrees, frames in time order
    yaws = [json.loads((small_dataset / "cup" / f"turn0{i}.json").read_text())["scene"][0]["yaw_deg"]
            for i in range(3)]
    assert yaws == [-60.0, 0.0, 60.0]
    assert read_frame(small_dataset / "cup" / "turn02").timestamp == pytest.approx(0.2)
    # consecutive rounds place the object a little differently
    a = read_frame(small_dataset / "cup" / "round1").rgb
    b = read_frame(small_dataset / "cup" / "round2").rgb
    assert np.abs(a.astype(int) - b.astype(int)).mean() > 1


def test_category_variants_are_other_objects_of_the_same_shape():
    views = {(o, v): scene for o, v, scene, _ in synthetic_views(SMALL)}
    base = views[("cup", "round1")][0]
    first, second = views[("cup", "other1")][0], views[("cup", "other2")][0]
    assert first.shape == second.shape == base.shape
    assert first.size_mm != base.size_mm
    assert second.name != "cup"


def test_missing_view_names_the_file(small_dataset, tmp_path):
    root = copy_of(small_dataset, tmp_path)
    (root / "paint_can" / "test3.depth.png").unlink()
    ds = ObjectDataset.open(root)
    with pytest.raises(DataFileError, match=r"paint_can/test3\.depth\.png is missing"):
        ds.check("baseline")
    ds.check("rotation")          # the rotation protocol does not need test3


def test_missing_series_names_the_first_file(small_dataset, tmp_path):
    root = copy_of(small_dataset, tmp_path)
    for p in (root / "cup").glob("turn*"):
        p.unlink()
    with pytest.raises(DataFileError, match=r"cup/turn00\.rgb\.png"):
        ObjectDataset.open(root).check("rotation")


def test_mixed_frame_sizes_name_the_odd_file(small_dataset, tmp_path):
    root = copy_of(small_dataset, tmp_path)
    odd = Frame(np.zeros((120, 160, 3), np.uint8), np.full((120, 160), 850, np.uint16))
    write_frame(odd, root / "paint_can" / "yaw045")
    with pytest.raises(DataFileError, match=r"paint_can/yaw045\.rgb\.png is 160x120 .* 320x240"):
        ObjectDataset.open(root).check("rotation")


def test_unknown_protocol_and_empty_directory(small_dataset, tmp_path):
    with pytest.raises(DataFileError, match="unknown protocol 'spin'"):
        ObjectDataset.open(small_dataset).check("spin")
    with pytest.raises(DataFileError, match="at least two object directories"):
        ObjectDataset.open(tmp_path)
    with pytest.raises(DataFileError, match="does not exist"):
        ObjectDataset.open(tmp_path / "nowhere")


def test_settings_are_validated():
    with pytest.raises(ValueError):
        SyntheticSettings(objects=("cup",))
    with pytest.raises(ValueError):
        SyntheticSettings(protocols=("spin",))
    with pytest.raises(ValueError):
        SyntheticSettings(turn_frames=0)


def test_a_view_looks_the_same_whichever_protocols_are_rendered():
    alone = {(o, v): scene for o, v, scene, _ in synthetic_views(
        SyntheticSettings(objects=SMALL.objects, protocols=("rotation",), turn_frames=3))}
    together = {(o, v): scene for o, v, scene, _ in synthetic_views(SMALL)}
    assert alone[("cup", "yaw045")] == together[("cup", "yaw045")]
    other_seed = {(o, v): scene for o, v, scene, _ in synthetic_views(
        SyntheticSettings(objects=SMALL.objects, seed=1))}
    assert other_seed[("cup", "yaw045")] != together[("cup", "yaw045")]
