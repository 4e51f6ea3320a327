"""RelationModel, counterparts, describe, and eval relations on the thesis's Table 25."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from kille_voice.cli import main
from kille_voice.errors import DataFileError, GrammarError, PerceptionError
from kille_voice.eval.relations import leave_one_out, read_relation_samples
from kille_voice.perception.relations import (
    RelationModel, RelationSettings, ThesisRelationModel, UntrainedRelationsError, describe,
    load_counterparts, model_from_samples, relation_groups, samples_with_counterparts,
    thesis_keypoint_centre)

DATA = Path(__file__).parent / "data"
TABLE25 = DATA / "table25_relation_samples.tsv"

LEFT, RIGHT, FRONT, BEHIND = "to the left of", "to the right of", "in front of", "behind"


@pytest.fixture(scope="module")
def table25():
    return read_relation_samples(TABLE25)


def ring_samples(radius=300.0, near_radius=120.0):
    """Clean samples in the thesis's conventions: +x left, -x right, -z front, +z behind."""
    samples = []
    for r, jitter in ((radius, 0), (radius * 1.2, 10)):
        samples += [(LEFT, (r, 0, jitter)), (RIGHT, (-r, 0, -jitter)),
                    (BEHIND, (jitter, 0, r)), (FRONT, (-jitter, 0, -r))]
    for angle in range(0, 360, 45):
        a = np.radians(angle)
        samples.append(("near", (near_radius * np.cos(a), 0, near_radius * np.sin(a))))
    return samples


def test_counterpart_table_is_the_thesis_data():
    table = load_counterparts()
    assert table[LEFT] == RIGHT and table[RIGHT] == LEFT
    assert table[FRONT] == BEHIND and table[BEHIND] == FRONT
    assert table["near"] == "near" and table["close to"] == "close to"
    assert len(table) == 6


@pytest.mark.parametrize("text, message", [
    ("relation\tcounterpart\nabove\tbelow\n", "symmetric"),
    ("relation\tother\nabove\tbelow\n", "header"),
    ("relation\tcounterpart\nabove below\n", "tab"),
    ("", "empty"),
])
def test_bad_counterpart_table_names_file(tmp_path, text, message):
    path = tmp_path / "relations.tsv"
    path.write_text(text)
    with pytest.raises(GrammarError) as info:
        load_counterparts(path)
    assert str(path) in str(info.value) and message in str(info.value)


def test_samples_with_counterparts_adds_reversed_vectors():
    X, y = samples_with_counterparts([(LEFT, (100, 5, 10)), ("near", (20, 0, 30)),
                                      ("above", (0, -200, 0))])
    assert list(y) == [LEFT, RIGHT, "near", "near", "above"]   # above: not in the table
    np.testing.assert_allclose(X[1], [-100, -5, -10])
    np.testing.assert_allclose(X[3], [-20, 0, -30])


def test_groups_follow_the_counterpart_table_and_data():
    X = np.array([[300, 0, 0], [0, 0, 100], [-100, 0, 0], [0, 0, -100], [200, 0, 5]])
    y = np.array(["beside", "around", "around", "around", "beside"])
    groups = relation_groups([LEFT, "near", "around", "beside"], X, y)
    assert groups == {LEFT: "directional", "near": "topological",
                      "around": "topological", "beside": "directional"}


def test_loo_on_table25_beats_the_thesis_baseline(table25, capsys):
    # One run of the command: both models scored by leave-one-out in the same run.
    assert main(["eval", "relations", "--data", str(TABLE25), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("loo_accuracy", "baseline_loo_accuracy", "merged_loo_accuracy",
                "confusion_matrix", "labels"):
        assert key in result
    assert result["loo_accuracy"] > result["baseline_loo_accuracy"]
    # The baseline is the thesis setup (LinearSVC on raw x, y, z): 0.625 here.
    assert result["baseline_loo_accuracy"] == pytest.approx(0.625)
    assert result["merged_loo_accuracy"] >= result["loo_accuracy"]
    assert sum(map(sum, result["confusion_matrix"])) == 48
    # Early on (one taught sample per relation) the gap is widest.
    one = result["few_sample_accuracy"]["1"]
    assert one["kille_voice"] > one["baseline"]


def test_leave_one_out_holds_the_sample_out(table25):
    # A model that remembers its training set exactly would score 1.0 on re-substitution;
    # leave-one-out must never see the held-out vector.
    class Memory:
        def fit(self, X, y):
            self.seen = {tuple(np.round(x, 6)): label for x, label in zip(X, y)}
            return self

        def predict(self, X):
            return ["?" if tuple(np.round(x, 6)) not in self.seen else self.seen[tuple(np.round(x, 6))]
                    for x in X]

    assert set(leave_one_out(table25[:10], Memory, None)) == {"?"}


def test_one_sample_of_one_relation_predicts_it():
    model = RelationModel().fit([[120.0, 3.0, 10.0]], [LEFT])
    assert list(model.classes_) == [LEFT]
    assert model.predict([[-500, 0, 300]])[0] == LEFT
    np.testing.assert_allclose(model.predict_proba([[1, 2, 3]]), [[1.0]])
    assert model.applicable((1, 2, 3)) == [LEFT]


def test_first_sample_with_counterpart_answers_both_ways():
    model = model_from_samples([(LEFT, (150.0, 0.0, 10.0))])
    assert set(model.classes_) == {LEFT, RIGHT}
    assert model.predict([[140, 0, 0], [-140, 0, 0]]).tolist() == [LEFT, RIGHT]


def test_probabilities_cover_every_taught_relation():
    model = model_from_samples(ring_samples())
    proba = model.predict_proba([[310, 0, 0], [0, 0, -280], [40, 0, 60]])
    assert proba.shape == (3, len(model.classes_))
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert model.predict([[310, 0, 0], [0, 0, -280], [40, 0, 60]]).tolist() == \
        [LEFT, FRONT, "near"]
    assert next(iter(model.confidences((310, 0, 0)))) == LEFT


def test_reversed_roles_give_the_counterpart():
    # Taught only one way round; asked about the objects in reversed roles.
    taught = [(LEFT, (300, 0, 10)), (LEFT, (350, 5, -20)), (BEHIND, (10, 0, 300)),
              (BEHIND, (-20, 0, 330)), ("near", (60, 0, 40)), ("near", (-50, 0, 70))]
    model = model_from_samples(taught)
    assert model.predict([[-320, 0, 0]])[0] == RIGHT
    assert model.predict([[0, 0, -310]])[0] == FRONT
    assert model.predict([[-55, 0, -50]])[0] == "near"


def test_relations_are_not_mutually_exclusive():
    model = model_from_samples(ring_samples())
    close_left = (125.0, 0.0, 0.0)
    assert model.predict([close_left])[0] == "near"
    found = model.applicable(close_left, threshold=0.5)
    assert found[0] == "near" and LEFT in found
    assert RIGHT not in found
    far_left = (330.0, 0.0, 0.0)
    assert model.applicable(far_left, threshold=0.5) == [LEFT]
    diagonal = (280.0, 0.0, 280.0)
    assert {LEFT, BEHIND} <= set(model.applicable(diagonal, threshold=0.3))


def test_height_can_be_ignored():
    taught = ring_samples()
    model = model_from_samples(taught, settings=RelationSettings(use_height=False))
    assert model.predict([[300, 400, 0]])[0] == LEFT
    with pytest.raises(ValueError):
        RelationSettings(C=0)


def test_any_relation_names_the_tutor_taught():
    model = RelationModel().fit([[0, -200, 0], [10, -250, 5], [0, 200, 0], [5, 240, -5]],
                                ["Above", "above", "below", "below"])
    assert model.predict([[0, -220, 0]])[0] == "above"
    assert model.predict([[0, 220, 0]])[0] == "below"


def test_untrained_and_bad_input():
    with pytest.raises(UntrainedRelationsError):
        RelationModel().predict([[1, 2, 3]])
    with pytest.raises(UntrainedRelationsError):
        model_from_samples([])
    with pytest.raises(ValueError):
        RelationModel().fit([[1, 2]], [LEFT])
    with pytest.raises(ValueError):
        RelationModel().fit([[1, 2, np.nan]], [LEFT])


def test_thesis_model_contract():
    X, y = samples_with_counterparts(ring_samples())
    model = ThesisRelationModel().fit(X, y)
    proba = model.predict_proba([[300, 0, 0]])
    np.testing.assert_allclose(proba.sum(), 1.0)
    assert model.predict([[300, 0, 0]])[0] == LEFT
    assert ThesisRelationModel().fit([[1, 2, 3]], ["near"]).predict([[9, 9, 9]])[0] == "near"


def test_thesis_keypoint_centre_uses_the_twenty_best():
    rng = np.random.default_rng(0)
    good = rng.normal([100, 0, 800], 5, size=(20, 3))
    bad = rng.normal([400, 0, 900], 5, size=(30, 3))
    points = np.vstack([good, bad, [[0, 0, 0]]])
    distances = np.concatenate([np.full(20, 0.1), np.full(30, 0.9), [0.0]])  # z=0: no depth
    np.testing.assert_allclose(thesis_keypoint_centre(points, distances), good.mean(axis=0))
    with pytest.raises(PerceptionError):
        thesis_keypoint_centre(np.zeros((3, 3)), np.zeros(3))


# ----------------------------------------------------------------------------- describe

@pytest.fixture(scope="module")
def ring_model():
    return model_from_samples(ring_samples())


def test_describe_two_objects_picks_the_central_landmark(ring_model):
    # The box is in the middle of the view, the cup 30 cm to its +x side.
    objects = [("cup", (300.0, 50.0, 850.0)), ("box", (0.0, 40.0, 850.0))]
    assert describe(objects, ring_model) == ("cup", LEFT, "box")


def test_describe_prefers_the_tutors_usual_landmark(ring_model):
    objects = [("cup", (300.0, 50.0, 850.0)), ("box", (0.0, 40.0, 850.0))]
    assert describe(objects, ring_model, landmark_counts={"cup": 3}) == ("box", RIGHT, "cup")


def test_describe_focus_uses_the_nearest_other_object(ring_model):
    # From the book: the car is 27 cm away (behind it), the cup 30 cm, the apple 60 cm.
    objects = [("book", (0.0, 0.0, 850.0)), ("cup", (-300.0, 0.0, 860.0)),
               ("car", (10.0, 0.0, 1120.0)), ("apple", (600.0, 0.0, 850.0))]
    assert describe(objects, ring_model, focus="book") == ("book", FRONT, "car")
    assert describe(objects, ring_model, focus="Apple") == ("apple", LEFT, "book")


def test_describe_bad_scenes(ring_model):
    with pytest.raises(PerceptionError, match="only see one"):
        describe([("cup", (0.0, 0.0, 800.0))], ring_model)
    with pytest.raises(PerceptionError, match="don't see the shoe"):
        describe([("cup", (0.0, 0.0, 800.0)), ("box", (200.0, 0.0, 800.0))], ring_model,
                 focus="shoe")


# ----------------------------------------------------------------------- eval relations

def test_eval_relations_text(tmp_path, capsys):
    lines = TABLE25.read_text().splitlines()
    small = tmp_path / "small.tsv"
    small.write_text("\n".join(lines[:1] + lines[1:49:4]) + "\n")   # 12 samples
    assert main(["eval", "relations", "--data", str(small)]) == 0
    out = capsys.readouterr().out
    assert "Relation samples: 12" in out
    assert "thesis baseline" in out and "near and close to merged" in out


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    ("relation\tx\ty\n" "near\t1\t2\n", "lacks the column(s) z"),
    ("relation\tx\ty\tz\n" "near\t1\tabc\t3\n", ":2: x, y and z must be numbers"),
    ("relation\tx\ty\tz\n" "near\t1\t2\n", ":2: expected 4"),
    ("relation\tx\ty\tz\n", "no samples"),
])
def test_malformed_sample_files(tmp_path, capsys, text, message):
    path = tmp_path / "samples.tsv"
    path.write_text(text)
    with pytest.raises(DataFileError) as info:
        read_relation_samples(path)
    assert message in str(info.value) and str(path) in str(info.value)
    assert main(["eval", "relations", "--data", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("kille-voice: ") and "Traceback" not in err
    assert err.count("\n") == 1


def test_missing_sample_file(tmp_path):
    with pytest.raises(DataFileError, match="no such sample file"):
        read_relation_samples(tmp_path / "nothing.tsv")


def test_describe_many_objects_without_focus(ring_model):
    # The box is the most central, so it is the landmark; the cup is nearest to it.
    objects = [("apple", (-500.0, 0.0, 850.0)), ("cup", (20.0, 0.0, 1150.0)),
               ("box", (5.0, 0.0, 850.0)), ("shoe", (450.0, 0.0, 850.0))]
    assert describe(objects, ring_model) == ("cup", BEHIND, "box")


def test_model_rebuilt_from_a_real_store_across_sessions(tmp_path):
    from kille_voice.knowledge.store import KnowledgeStore
    from kille_voice.messages import Features

    rng = np.random.default_rng(0)
    features = Features(points=rng.random((5, 2), dtype=np.float32) * 100,
                        points_mm=rng.random((5, 3), dtype=np.float32) * 100 + 800,
                        descriptors=rng.random((5, 128), dtype=np.float32))
    path = tmp_path / "knowledge.sqlite3"
    with KnowledgeStore(path) as store:
        store.learn("bottle", features)
        store.learn("book", features)
        store.add_relation_sample(LEFT, "bottle", "book", (250.0, -10.0, 15.0))
        store.add_relation_sample(BEHIND, "bottle", "book", (-5.0, -30.0, 260.0))
    with KnowledgeStore(path) as store:     # a new session: the model is rebuilt
        model = model_from_samples(store.relation_samples())
    assert set(model.classes_) == {LEFT, RIGHT, BEHIND, FRONT}
    # The book relative to the bottle: the counterparts answer for reversed roles.
    assert model.predict([[-240.0, 5.0, -10.0]])[0] == RIGHT
    assert model.predict([[0.0, 20.0, -250.0]])[0] == FRONT


def test_a_lesson_against_the_model_names_the_counterpart_it_prefers():
    from kille_voice.perception.relations import opposite_preferred

    table = load_counterparts()
    model = model_from_samples(ring_samples(), table)
    # +x is "to the left of" in these samples: "right" said there is contradicted ...
    assert opposite_preferred(model, RIGHT, (300, 0, 0), table, 0.9) == LEFT
    assert opposite_preferred(model, LEFT, (300, 0, 0), table, 0.9) is None
    # ... but a direction on another axis, and a relation without a counterpart, are not.
    assert opposite_preferred(model, FRONT, (300, 0, 0), table, 0.9) is None
    assert opposite_preferred(model, "near", (300, 0, 0), table, 0.9) is None
    # A relation the model was never taught is never contradicted.
    left_only = model_from_samples([(LEFT, (300, 0, 0))], table)
    assert opposite_preferred(left_only, BEHIND, (0, 0, -300), table, 0.9) is None
    with pytest.raises(ValueError):
        opposite_preferred(model, RIGHT, (300, 0, 0), table, 0.5)


def test_eval_contradictions_catches_swapped_lessons_more_than_honest_ones(capsys):
    assert main(["eval", "relations", "--data", str(TABLE25), "--contradictions",
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["samples"] == 48
    every = result["by_share"]["0.9"]["all"]
    assert every["honest"] == every["swapped"] > 0
    assert every["swapped_caught"] > 10 * every["honest_asked"]
    assert result["picked_share"] is not None
    # the side check as the dialogue runs it, beside the model, catches at least as many
    dialogue = result["by_side"][result["dialogue_side"]]["with_model"]["all"]
    assert dialogue["swapped_caught"] >= every["swapped_caught"]
    assert dialogue["honest"] == every["honest"]


def test_the_side_of_the_earlier_lessons_tells_a_swapped_word():
    from kille_voice.perception.relations import load_counterparts, side_against_lessons

    table = load_counterparts()
    # this tutor's "left of" lies along +x (their own left, facing the camera), a little
    # in front or behind; "right of" lessons count for the same side, reversed
    lessons = [("to the left of", (120.0, 5.0, 30.0)), ("to the left of", (90.0, -4.0, -20.0)),
               ("to the right of", (-150.0, 2.0, 10.0))]
    assert side_against_lessons(lessons, "to the left of", (-100.0, 0.0, 0.0), table, 30.0,
                                3) == "to the right of"
    assert side_against_lessons(lessons, "to the left of", (100.0, 0.0, 0.0), table, 30.0,
                                3) is None
    # within the margin of the middle: no verdict
    assert side_against_lessons(lessons, "to the left of", (-20.0, 0.0, 0.0), table, 30.0,
                                3) is None
    # too few lessons, lessons that disagree, or a relation without a counterpart: none
    assert side_against_lessons(lessons[:2], "to the left of", (-100.0, 0.0, 0.0), table,
                                30.0, 3) is None
    mixed = lessons + [("to the left of", (-110.0, 0.0, 0.0))]
    assert side_against_lessons(mixed, "to the left of", (-100.0, 0.0, 0.0), table, 30.0,
                                3) is None
    assert side_against_lessons(lessons, "near", (-100.0, 0.0, 0.0), table, 30.0, 1) is None
    with pytest.raises(ValueError):
        side_against_lessons(lessons, "to the left of", (0.0, 0.0, 0.0), table, 0.0, 3)
