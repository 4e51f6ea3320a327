"""``bench recognition`` runs both matchers on the same rendered knowledge (numbers, no timing asserts)."""

from __future__ import annotations

import json

import numpy as np

import pytest

from kille_voice.bench.recognition import BenchSettings, format_report, object_names, run_recognition_bench
from kille_voice.cli import main


def test_small_run_reports_both_matchers_side_by_side():
    report = run_recognition_bench(BenchSettings(objects=(2, 4), samples=2, frames=2, rendered=3,
                                                 learns=2))
    assert [r["objects"] for r in report["runs"]] == [2, 4]
    for run in report["runs"]:
        assert run["samples"] == 2 * run["objects"]
        assert run["thesis_ms"] > 0 and run["project_ms"] > 0 and run["ratio"] > 0
        assert run["bytes_per_sample"] > 128 * 4 * 10     # at least ten SIFT descriptors
        # Each frame shows one of the learned objects at a new place and yaw (seeded): both
        # matchers name it (a bound such as 0 <= n <= 2 passed for a matcher that never did).
        assert run["project_correct"] == 2 and run["thesis_correct"] == 2
        assert run["project_frame_ms"] >= run["perception_ms"]
        assert set(run["cpu_ms"]) == {"perception", "thesis", "project"}
        # a few thousand rows are far under MatcherSettings.huge_pages_rows: left alone
        assert run["index_huge_pages_mb"] == 0
        # learning went through a real store and the matcher's add, and was recognised
        assert run["learn_ms"] > 0 and run["forget_ms"] > 0 and run["rebuild_ms"] > 0
        assert run["learns"] == 2 and run["learned_recognised"] == 2
        assert run["forgotten_hidden"] is True
        assert run["matcher_bytes_per_sample"] > 600 * 10
    assert report["runs"][1]["rendered_objects"] == 3       # the fourth from its texture
    assert "learn ms" in format_report(report)


def test_thesis_left_out_above_its_limit_keeps_its_keys():
    report = run_recognition_bench(BenchSettings(objects=(3,), samples=1, frames=1, rendered=2,
                                                 learns=1, thesis_max_objects=2))
    run = report["runs"][0]
    assert run["thesis_ms"] is None and run["thesis_correct"] is None and run["ratio"] is None
    assert run["project_ms"] > 0
    assert " - " in format_report(report)


def test_texture_views_are_sift_of_distinct_objects():
    from kille_voice.bench.recognition import texture_views
    a, b = texture_views("object 0001", 4), texture_views("object 0002", 4)
    assert len(a) == 4 and all(len(f) >= 20 and f.descriptors.shape[1] == 128 for f in a)
    assert not np.array_equal(a[0].descriptors[:20], b[0].descriptors[:20])


def test_cli_json_and_bad_arguments(capsys):
    assert main(["bench", "recognition", "--objects", "2", "--samples", "1", "--frames", "1",
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["runs"][0]["objects"] == 2 and report["samples_per_object"] == 1
    assert main(["bench", "recognition", "--objects", "ten"]) == 2
    assert "--objects takes counts" in capsys.readouterr().err
    assert main(["bench", "recognition", "--objects", "3", "--samples", "0"]) == 2


def test_names_and_settings():
    names = object_names(20)
    assert len(set(names)) == 20 and names[0] == "apple"
    with pytest.raises(ValueError):
        BenchSettings(objects=())


def _random_view(rng, keypoints: int, whole: bool = True):
    from kille_voice.messages import Features
    descriptors = rng.integers(0, 256, (keypoints, 128)).astype(np.float32)
    if not whole:
        descriptors += 0.5             # not SIFT's integers: the matcher keeps float32
    return Features(rng.uniform(0, 640, (keypoints, 2)).astype(np.float32),
                    rng.uniform(-200, 200, (keypoints, 3)).astype(np.float32), descriptors)


def test_matcher_bytes_count_what_the_matcher_keeps_per_keypoint():
    from kille_voice.perception.match import MatcherSettings, ObjectMatcher
    rng = np.random.default_rng(0)
    matcher = ObjectMatcher(MatcherSettings(calibration_samples=0, background_rebuild=False))
    matcher.fit([("a", _random_view(rng, 30)), ("b", _random_view(rng, 50))])
    # uint8 SIFT 128 + image x, y 8 + camera mm x, y, z 12 + row bookkeeping 12 + FLANN's
    # float32 copy 512, for each of the 80 keypoints
    per_keypoint = 128 + 8 + 12 + 12 + 128 * 4
    assert matcher.kept_bytes_ == 80 * per_keypoint
    # a sample added later sits in the exact segment and counts the same
    matcher.add([("c", _random_view(rng, 20))])
    assert matcher.kept_bytes_ == 100 * per_keypoint
    # descriptors that are not whole numbers are kept as float32: four times the bytes
    matcher.add([("d", _random_view(rng, 10, whole=False))])
    assert matcher.kept_bytes_ == 100 * per_keypoint + 10 * (per_keypoint + 3 * 128)
    matcher.remove_name("a")
    matcher.wait_for_rebuild()
    assert matcher.kept_bytes_ == 70 * per_keypoint + 10 * (per_keypoint + 3 * 128)
