"""Depth-band segmentation on rendered frames."""

from __future__ import annotations

import numpy as np
import pytest

from kille_voice.errors import ErrorCode, PerceptionError
from kille_voice.frames import Frame
from kille_voice.perception.segment import DepthBand, SegmentSettings, band_mask, segment
from kille_voice.sources.synthetic import SceneObject, render_scene


def test_one_object_one_region_with_its_centroid():
    frame = render_scene([SceneObject("book", (-100, 40, 850), 15)], seed=4)
    regions = segment(frame)
    assert len(regions) == 1
    x, y, z = regions[0].centroid_mm
    # the visible front of a 35 mm deep book: about 830 mm away
    assert abs(x + 100) < 15 and abs(y - 40) < 15 and 815 < z < 850
    assert regions[0].area == regions[0].mask.sum() > 5000


def test_two_objects_apart_sorted_left_to_right():
    frame = render_scene([SceneObject("cup", (150, 0, 800)), SceneObject("bottle", (-150, 0, 900))],
                         seed=2)
    regions = segment(frame)
    assert len(regions) == 2
    assert regions[0].centroid_mm[0] < -100 and regions[1].centroid_mm[0] > 100


def test_overlapping_objects_one_in_front_stay_two_regions():
    # The book covers the right part of the shoebox in the image (thesis Figure 13, pos. 1/9).
    frame = render_scene([SceneObject("shoebox", (-40, 0, 930)), SceneObject("book", (80, -10, 760))],
                         seed=5)
    regions = segment(frame)
    assert len(regions) == 2
    back, front = sorted(regions, key=lambda r: r.centroid_mm[2])[::-1]
    assert back.centroid_mm[2] > 800 and front.centroid_mm[2] < 760
    assert not (back.mask & front.mask).any()
    # without the depth cut the two are one connected blob
    assert len(segment(frame, settings=SegmentSettings(jump_mm=2000))) == 1


def test_touching_side_by_side_at_different_depths_stay_two():
    # a box and a book touching edge to edge; their fronts are 60 mm apart in depth
    frame = render_scene([SceneObject("box", (-100, 0, 850)), SceneObject("book", (77, 0, 850))],
                         seed=6)
    assert len(segment(frame)) == 2


def test_turned_box_and_cylinder_are_not_cut_apart():
    frame = render_scene([SceneObject("shoebox", (-120, 0, 880), 40),
                          SceneObject("paint can", (170, 0, 850))], seed=7)
    assert len(segment(frame)) == 2


def test_nothing_in_band_and_configurable_band():
    frame = render_scene([SceneObject("book", (0, 0, 1200))], seed=1)
    with pytest.raises(PerceptionError, match="I don't see anything between 70 and 100 cm") \
            as nothing:
        segment(frame)
    assert nothing.value.code is ErrorCode.PERCEPTION_NOTHING_IN_BAND
    assert nothing.value.fields == {"near_cm": 70.0, "far_cm": 100.0}
    assert len(segment(frame, DepthBand(1100, 1300))) == 1


def test_speckle_is_not_an_object():
    depth = np.full((120, 160), 1500, np.uint16)
    rng = np.random.default_rng(0)
    ys, xs = rng.integers(0, 120, 40), rng.integers(0, 160, 40)
    depth[ys, xs] = 850                                # isolated noise pixels in the band
    frame = Frame(np.zeros((120, 160, 3), np.uint8), depth)
    assert segment(frame) == []


def test_settings_are_validated():
    with pytest.raises(ValueError):
        DepthBand(1000, 700)
    with pytest.raises(ValueError):
        SegmentSettings(jump_mm=0)


@pytest.mark.parametrize("near, far", [(700.0, 1000.0), (700.3, 999.7), (699.5, 700.5),
                                       (0.1, 0.9), (1.0, 65535.0)])
def test_band_mask_takes_whole_millimetres_at_both_ends(near, far):
    depth = np.random.default_rng(1).integers(0, 65536, (48, 64)).astype(np.uint16)
    depth[0, :6] = [0, 699, 700, 701, 1000, 65535]
    frame = Frame(np.zeros((48, 64, 3), np.uint8), depth)
    mask = band_mask(frame, DepthBand(near, far))
    assert mask.dtype == bool
    np.testing.assert_array_equal(mask, (depth >= near) & (depth <= far))
