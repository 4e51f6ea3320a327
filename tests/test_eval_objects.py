"""eval objects: the protocols on rendered frames, real OpenCV, both recognisers."""

import json

import numpy as np
import pytest

from kille_voice.cli import main
from kille_voice.eval.commands import format_objects
from kille_voice.eval.dataset import ObjectDataset, SyntheticSettings, write_synthetic_dataset
from kille_voice.eval.objects import (ProjectRecogniser, ScoreMatrix, ThesisRecogniser,
                                      correct_next, run_protocol)
from kille_voice.frames import Frame, write_frame

OBJECTS = ("book", "paint can", "shoebox")
SETTINGS = SyntheticSettings(objects=OBJECTS, turn_frames=7, others=1)


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("objects")
    write_synthetic_dataset(root, SETTINGS)
    return root


@pytest.fixture(scope="module")
def baseline(dataset_dir):
    return run_protocol(ObjectDataset.open(dataset_dir), "baseline")


def test_baseline_learns_cumulatively_and_recognises_every_object(baseline):
    assert baseline.conditions == ("round1", "round2", "round3", "round4")
    assert list(baseline.results) == ["kille-voice", "thesis"]
    for label, result in baseline.results.items():
        # four learning rounds of one frame per object, cumulative
        assert result.samples == 4 * len(OBJECTS)
        for m in result.matrices.values():
            assert m.shown == OBJECTS and m.scored == OBJECTS
            assert m.values.shape == (3, 3) and (m.values >= 0).all()
    data = baseline.to_dict()
    assert data["accuracy"] == 1.0 and data["correct"] == data["total"] == 12
    assert data["goal"] == {"target": 12, "correct": 12, "met": True}
    # on textured objects shown as they were taught the thesis algorithm also gets them
    assert data["baseline_accuracy"] == 1.0
    # the verdicts: kille-voice names them (above its calibrated threshold); the thesis's
    # algorithm always names its best match, so its verdicts are its accuracy
    assert data["answered_accuracy"] == 1.0
    assert data["baseline_answered_accuracy"] == data["baseline_accuracy"]
    answers = baseline.results["kille-voice"].answers
    assert set(answers) == set(baseline.conditions)
    assert all(a == OBJECTS for a in answers.values())


def test_correct_next_in_the_output_is_the_measure_of_the_matrix_rows(baseline):
    data = baseline.to_dict()
    for label, result in baseline.results.items():
        for c, m in result.matrices.items():
            for i, name in enumerate(m.shown):
                expected = correct_next(m.row(i), name)
                assert data["per_object"][name]["by_condition"][label][c] == expected
                assert expected > 0          # recognised, as the accuracy said
    per_round = data["per_round"]["round2"]
    assert per_round["correct_next"] == pytest.approx(
        np.mean(baseline.results["kille-voice"].matrices["round2"].correct_next()))


def test_rotation_teaches_one_presentation_and_tests_eight_angles(dataset_dir):
    ds = ObjectDataset.open(dataset_dir)
    chosen: list[int] = []

    def every_other(presentation):
        chosen.append(len(presentation))
        return [o.features for o in presentation[::2]]

    recognisers = [ProjectRecogniser(select_views=every_other), ThesisRecogniser("one"),
                   ThesisRecogniser("all")]
    result = run_protocol(ds, "rotation", recognisers)
    # three presentations for the protocol, then the never-taught check's fresh copies
    # (same selector): each object left out in turn (2 taught x 3), each taught alone (3)
    assert chosen == [7] * (3 + 3 * 2 + 3)
    assert result.results["thesis"].samples == 3          # the middle frame of each
    assert result.results["thesis-all-frames"].samples == 21
    assert result.results["kille-voice"].samples == 12    # frames 0, 2, 4, 6 of each
    data = result.to_dict()
    assert list(data["per_angle"]) == ["0", "45", "90", "135", "180", "225", "270", "315"]
    for entry in data["per_angle"].values():
        assert set(entry) >= {"accuracy", "baseline_accuracy", "correct_next",
                              "baseline_correct_next", "thesis_all_frames_accuracy"}
    # facing the camera, as taught: every recogniser gets every object
    assert data["per_angle"]["0"]["accuracy"] == 1.0
    assert data["per_angle"]["0"]["baseline_accuracy"] == 1.0
    goal = data["goal"]
    assert goal["angles"] == [45, 90, 270, 315] and goal["target"] == 0.85
    hits = sum(result.results["kille-voice"].matrices[f"yaw{a:03d}"].correct_count()
               for a in (45, 90, 270, 315))
    assert goal["accuracy"] == hits / 12


def test_cli_json_keys(dataset_dir, capsys):
    assert main(["eval", "objects", "--dataset", str(dataset_dir), "--protocol", "baseline",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["protocol"] == "baseline" and data["objects"] == list(OBJECTS)
    assert {"accuracy", "baseline_accuracy", "per_round", "per_object", "goal",
            "recognisers"} <= set(data)
    assert set(data["recognisers"]) == {"kille-voice", "thesis"}
    assert list(data["per_round"]) == ["round1", "round2", "round3", "round4"]
    matrix = data["recognisers"]["kille-voice"]["matrices"]["round3"]
    assert matrix["shown"] == list(OBJECTS) and len(matrix["values"]) == 3


@pytest.fixture(scope="module")
def category(dataset_dir):
    return run_protocol(ObjectDataset.open(dataset_dir), "category")


def test_category_accuracy_counts_the_other_objects_only(category):
    assert category.conditions == ("baseline", "other1") and category.scored == ("other1",)
    data = category.to_dict()
    assert data["total"] == 3
    assert data["per_variant"]["baseline"]["accuracy"] == 1.0
    assert data["accuracy"] == category.results["kille-voice"].matrices["other1"].accuracy()


def test_text_shows_matrices_correct_next_and_accuracy(category):
    out = format_objects(category.to_dict())
    assert "Score matrix, kille-voice" in out and "Score matrix, thesis" in out
    assert "Correct-next per object, kille-voice" in out
    assert "baseline" in out and "other1" in out
    assert "Accuracy: kille-voice" in out
    # the matrix has a row per shown object, with the correct cell bracketed
    row = next(line for line in out.splitlines() if line.startswith("paint can ")
               and "[" in line)
    assert len(row.split()) == 2 + len(OBJECTS)


def test_cli_bad_input_is_one_sentence_naming_the_file(dataset_dir, tmp_path, capsys):
    assert main(["eval", "objects", "--dataset", str(dataset_dir), "--protocol", "spin"]) == 2
    err = capsys.readouterr()
    assert "unknown protocol 'spin'" in err.err and err.out == ""
    assert main(["eval", "objects", "--synthetic", "--protocol", "spin"]) == 2
    assert "unknown protocol" in capsys.readouterr().err

    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("cup", "car"):
        for view in ("round1", "round2", "round3", "round4", "test1", "test2", "test3", "test4"):
            size = (120, 160) if (name, view) == ("car", "test2") else (240, 320)
            write_frame(Frame(np.zeros(size + (3,), np.uint8),
                              np.full(size, 850, np.uint16)), broken / name / view)
    assert main(["eval", "objects", "--dataset", str(broken)]) == 2
    err = capsys.readouterr().err
    assert "car/test2.rgb.png is 160x120" in err and err.count("\n") == 1

    (broken / "car" / "test2.rgb.png").unlink()
    (broken / "car" / "test2.depth.png").unlink()
    assert main(["eval", "objects", "--dataset", str(broken)]) == 2
    assert "car/test2.rgb.png is missing" in capsys.readouterr().err
    assert main(["eval", "objects", "--dataset", str(tmp_path / "nowhere")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_score_matrix_mean_and_markdown():
    a = ScoreMatrix(("x", "y"), ("x", "y"), np.array([[.4, .1], [.3, .2]]))
    b = ScoreMatrix(("x", "y"), ("x", "y"), np.array([[.2, .1], [.1, .4]]))
    mean = ScoreMatrix.mean([a, b])
    assert np.allclose(mean.values, [[.3, .1], [.2, .3]])
    assert mean.recognised() == ["x", "y"]
    text = mean.to_markdown()
    assert "**<u>0.300</u>**" in text and "| y | 0.200 | **<u>0.300</u>** |" in text
    with pytest.raises(ValueError):
        ScoreMatrix.mean([a, ScoreMatrix(("y", "x"), ("x", "y"), np.zeros((2, 2)))])


@pytest.mark.slow
def test_cli_synthetic_renders_the_thesis_objects_and_keeps_them(tmp_path, capsys):
    keep = tmp_path / "kept"
    assert main(["eval", "objects", "--synthetic", "--protocol", "baseline", "--keep", str(keep),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["dataset"] == str(keep)
    assert data["objects"] == ["apple", "banana", "bear", "book", "cap", "car", "cup",
                               "paint can", "shoe", "shoebox"]
    assert data["total"] == 40 and 0 <= data["correct"] <= 40
    # only the views the protocol needs were rendered, in the documented layout
    views = sorted(p.name for p in (keep / "paint_can").glob("*.rgb.png"))
    assert views == [f"{k}{r}.rgb.png" for k in ("round", "test") for r in range(1, 5)]
