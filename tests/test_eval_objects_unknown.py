"""eval objects, rotation protocol: never-taught objects' views must be answered "unknown"."""

import json

import pytest

from kille_voice.cli import main
from kille_voice.eval.commands import format_objects, format_side_by_side, side_by_side
from kille_voice.eval.dataset import ObjectDataset, SyntheticSettings, write_synthetic_dataset
from kille_voice.eval.objects import (ProjectRecogniser, ThesisRecogniser, protocol_views,
                                      run_protocol)
from kille_voice.perception.match import MatcherSettings
from kille_voice.perception.pipeline import Perceiver

OBJECTS = ("book", "paint can", "shoebox")
ANGLES = 8


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("unknown")
    write_synthetic_dataset(root, SyntheticSettings(objects=OBJECTS, protocols=("rotation",),
                                                    turn_frames=7))
    return root


class CountingPerceiver(Perceiver):
    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def perceive(self, frame):
        self.calls += 1
        return super().perceive(frame)


@pytest.fixture(scope="module")
def default_run(dataset_dir):
    perceiver = CountingPerceiver()
    ds = ObjectDataset.open(dataset_dir)
    result = run_protocol(ds, "rotation", [ProjectRecogniser(), ThesisRecogniser("one")],
                          perceiver=perceiver)
    return result, perceiver.calls, protocol_views(ds, "rotation")


def test_every_never_taught_view_is_counted_on_the_protocols_own_features(default_run):
    result, perceived, views_read = default_run
    # the check reused the protocol's features: no view was perceived a second time
    assert perceived == views_read
    unknown = result.to_dict()["unknown"]
    assert unknown["recogniser"] == "kille-voice"
    # left out in turn: each object's 8 test views; one taught: the other two objects' views
    assert unknown["left_out"]["views"] == len(OBJECTS) * ANGLES
    assert unknown["one_taught"]["views"] == len(OBJECTS) * (len(OBJECTS) - 1) * ANGLES
    for variant in ("left_out", "one_taught"):
        entry = unknown[variant]
        assert entry["named"] == len(entry["named_as"])
        for named in entry["named_as"]:
            # a never-taught object can only be named as some other, taught, object
            assert named["answered"] in OBJECTS and named["answered"] != named["object"]
            assert named["view"].startswith("yaw")


def test_a_matcher_that_accepts_everything_names_more_never_taught_views(dataset_dir,
                                                                          default_run):
    # No ratio worth the name, no 3-D check, four inliers and a zero threshold: chance
    # affine fits now name objects the matcher was never taught.
    anything = MatcherSettings(ratio=0.999, rigid_mm=0.0, min_inliers=4, min_inlier_share=0.0,
                               unknown_below=0.0, calibration_samples=0)
    loose = run_protocol(ObjectDataset.open(dataset_dir), "rotation",
                         [ProjectRecogniser(anything), ThesisRecogniser("one")]).to_dict()
    strict = default_run[0].to_dict()
    for variant in ("left_out", "one_taught"):
        assert loose["unknown"][variant]["views"] == strict["unknown"][variant]["views"]
    for variant in ("left_out", "one_taught"):
        assert loose["unknown"][variant]["named"] > strict["unknown"][variant]["named"]


def test_the_check_can_be_left_out_and_other_protocols_have_none(dataset_dir, default_run):
    data = run_protocol(ObjectDataset.open(dataset_dir), "rotation",
                        [ProjectRecogniser(), ThesisRecogniser("one")], unknown=False).to_dict()
    assert "unknown" not in data
    # the rest of the protocol's figures do not depend on it
    assert data["per_angle"] == default_run[0].to_dict()["per_angle"]


def test_text_json_and_side_by_side_show_the_counts(dataset_dir, default_run, capsys):
    data = default_run[0].to_dict()
    text = format_objects(data)
    left, one = data["unknown"]["left_out"], data["unknown"]["one_taught"]
    assert f"named as a taught object: {left['named']} of {left['views']}" in text
    assert f"others' views named as it: {one['named']} of {one['views']}" in text
    table = side_by_side({"synthetic": data, "studio": data})
    assert table["studio"]["unknown"]["one_taught"] == {"named": one["named"],
                                                       "views": one["views"]}
    assert f"{one['named']}/{one['views']}" in format_side_by_side(table)
    assert main(["eval", "objects", "--dataset", str(dataset_dir), "--protocol", "rotation",
                 "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["unknown"]["left_out"]["views"] == left["views"]
    assert {"accuracy", "per_angle", "goal", "recognisers"} <= set(printed)
