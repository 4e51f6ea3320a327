"""Relations on rendered pixels: centres from segmented depth, and eval relations --synthetic."""

from __future__ import annotations


import numpy as np
import pytest

from kille_voice.cli import main
from kille_voice.eval.relations import PLACEMENTS, SyntheticSettings, evaluate_synthetic
from kille_voice.perception.features import extract_features
from kille_voice.perception.relations import (centre_of_regions, region_centre,
                                              relation_vector, thesis_centre)
from kille_voice.perception.segment import segment
from kille_voice.sources.synthetic import SceneObject, render_scene


def test_region_centres_give_the_true_offset():
    # A cup 25 cm to the camera's right of a box, both 85 cm away, same size in depth.
    scene = [SceneObject("box", (-100.0, 100.0, 850.0)), SceneObject("cup", (150.0, 120.0, 850.0))]
    frame = render_scene(scene, seed=3)
    regions = segment(frame)
    assert len(regions) == 2
    box, cup = (region_centre(r) for r in regions)   # sorted left to right
    dx, dy, dz = relation_vector(cup, box)
    assert dx == pytest.approx(250, abs=15)
    assert abs(dz) < 40          # front surfaces: box 75 mm, cup 42 mm in front of centre
    np.testing.assert_allclose(centre_of_regions(frame, [regions[1].mask]), cup, atol=1.0)


def test_thesis_keypoint_centre_on_rendered_pixels():
    learned = render_scene([SceneObject("cup", (0.0, 100.0, 850.0))], seed=1)
    model = extract_features(learned, segment(learned)[0].mask).descriptors
    shown = render_scene([SceneObject("cup", (120.0, 80.0, 800.0), yaw_deg=10.0)], seed=2)
    region = segment(shown)[0]
    centre = thesis_centre(extract_features(shown, region.mask), model)
    # Both estimates sit on the cup's visible surface, near each other.
    assert np.linalg.norm(centre - region_centre(region)) < 40
    assert centre[0] == pytest.approx(120, abs=30)


def test_placements_are_the_thesis_figure_13_layout():
    assert len(PLACEMENTS) == 16
    assert sum(p.unambiguous for p in PLACEMENTS) == 12
    assert {len(p.labels()) for p in PLACEMENTS if p.distance == "far" and p.angle_deg % 90}\
        == {2}


def test_synthetic_teaching_round_then_held_out_round():
    settings = SyntheticSettings(rounds=1, test_rounds=1, seed=5)
    result = evaluate_synthetic(settings)
    assert result["taught_samples"] >= 15
    assert result["tested_placements"] >= 15
    assert result["heldout_accuracy"] >= 0.9
    assert result["reversed_roles_accuracy"] >= 0.9
    assert result["near_and_direction_rate"] >= 0.75
    errors = result["centre_error_mm"]
    assert 0 < errors["region"] < 30 and errors["thesis_keypoints"] > 0


def test_settings_validation_and_cli_error(capsys):
    with pytest.raises(ValueError):
        SyntheticSettings(rounds=0)
    assert main(["eval", "relations", "--synthetic", "--rounds", "0"]) == 2
    assert "rounds" in capsys.readouterr().err
