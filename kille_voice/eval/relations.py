"""``eval relations``: leave-one-out accuracy of the relation models on a sample file.

The file has the layout of the thesis's Table 25 (tests/data/table25_relation_samples.tsv):
a tab-separated header ``relation  x  y  z`` (more columns are allowed and ignored) and one
target - landmark vector in mm per line.

Leave-one-out: each sample is classified by a model trained on all the others. The
project's model is trained as the agent trains it, with the counterpart of every training
sample added (grammars/relations.tsv); the held-out sample's own counterpart is left out
with it. The thesis baseline is trained as the thesis trained it, on the raw samples; its
score with counterparts added is reported too, so the two improvements can be told apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from kille_voice.errors import DataFileError, PerceptionError
from kille_voice.eval.tsv import read_tsv
from kille_voice.perception.features import extract_features
from kille_voice.perception.relations import (RelationModel, ThesisRelationModel,
                                              centre_of_regions, load_counterparts,
                                              model_from_samples, relation_vector,
                                              samples_with_counterparts, thesis_centre)
from kille_voice.perception.segment import DepthBand, segment
from kille_voice.sources.synthetic import SceneObject, make_catalog_object, render_scene

REQUIRED_COLUMNS = ("relation", "x", "y", "z")
# Thesis 5.2.3: the tutor had no clear concept of a difference between these two.
MERGED_RELATIONS = {"near": "close/near", "close to": "close/near", "close": "close/near"}

RelationSamples = list[tuple[str, tuple[float, float, float]]]


def read_relation_samples(path: str | Path) -> RelationSamples:
    """(relation, (x, y, z)) per line; DataFileError (one sentence naming the file) if bad."""
    path = Path(path)
    header, rows = read_tsv(path, "sample")
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise DataFileError(f"{path}: the header lacks the column(s) {', '.join(missing)} "
                            "(expected relation, x, y, z separated by tabs).")
    where = {c: header.index(c) for c in REQUIRED_COLUMNS}
    samples: RelationSamples = []
    for number, row in enumerate(rows, start=2):
        if len(row) < len(header):
            raise DataFileError(f"{path}:{number}: expected {len(header)} tab-separated "
                                f"fields, found {len(row)}.")
        relation = " ".join(row[where["relation"]].lower().split())
        if not relation:
            raise DataFileError(f"{path}:{number}: the relation name is empty.")
        try:
            vector = tuple(float(row[where[c]]) for c in ("x", "y", "z"))
        except ValueError:
            raise DataFileError(f"{path}:{number}: x, y and z must be numbers.") from None
        if not all(math.isfinite(v) for v in vector):
            raise DataFileError(f"{path}:{number}: x, y and z must be finite numbers.")
        samples.append((relation, vector))  # type: ignore[arg-type]
    if not samples:
        raise DataFileError(f"{path}: the sample file has a header but no samples.")
    return samples


def leave_one_out(samples: RelationSamples, make_model: Callable[[], Any],
                  counterparts: dict[str, str] | None) -> list[str]:
    """Predicted relation for each sample by a model trained on all the others.

    ``counterparts`` None = train on the raw samples (the thesis); a table = add the
    counterpart of every training sample (the project).
    """

    predictions = []
    for i, (_, vector) in enumerate(samples):
        training = samples[:i] + samples[i + 1:]
        X, y = samples_with_counterparts(training, counterparts or {})
        model = make_model().fit(X, y)
        predictions.append(str(model.predict(np.asarray(vector).reshape(1, 3))[0]))
    return predictions


def merged(labels: Sequence[str]) -> list[str]:
    return [MERGED_RELATIONS.get(label, label) for label in labels]


def accuracy(truth: Sequence[str], predicted: Sequence[str]) -> float:
    return float(np.mean([t == p for t, p in zip(truth, predicted)])) if truth else 0.0


def confusion(truth: Sequence[str], predicted: Sequence[str],
              labels: Sequence[str]) -> list[list[int]]:
    """Rows: the taught relation; columns: the predicted one."""
    index = {label: i for i, label in enumerate(labels)}
    matrix = [[0] * len(labels) for _ in labels]
    for t, p in zip(truth, predicted):
        matrix[index[t]][index[p]] += 1
    return matrix


FEW_SAMPLE_SIZES = (1, 2, 3)
FEW_SAMPLE_DRAWS = 20


def few_sample_accuracy(samples: RelationSamples, table: dict[str, str],
                        sizes: Sequence[int] = FEW_SAMPLE_SIZES,
                        draws: int = FEW_SAMPLE_DRAWS) -> dict[str, dict[str, float]]:
    """Accuracy after k taught samples of every relation (the rest tested), averaged over
    seeded random draws: how well each model does early on, when a tutor has shown only a
    few placements. Keys: k as a string."""

    relations = sorted({relation for relation, _ in samples})
    out: dict[str, dict[str, float]] = {}
    for k in sizes:
        scores: dict[str, list[float]] = {"kille_voice": [], "baseline": [],
                                          "baseline_with_counterparts": []}
        for draw in range(draws):
            rng = np.random.default_rng([k, draw])
            train, test = [], []
            for relation in relations:
                index = [i for i, (r, _) in enumerate(samples) if r == relation]
                rng.shuffle(index)
                train += [samples[i] for i in index[:k]]
                test += [samples[i] for i in index[k:]]
            if not test:
                continue
            X_test = np.asarray([v for _, v in test])
            truth = [r for r, _ in test]
            for name, model, counterparts in (
                    ("kille_voice", RelationModel(counterparts=table), table),
                    ("baseline", ThesisRelationModel(), {}),
                    ("baseline_with_counterparts", ThesisRelationModel(), table)):
                model.fit(*samples_with_counterparts(train, counterparts))
                scores[name].append(accuracy(truth, [str(v) for v in model.predict(X_test)]))
        if scores["kille_voice"]:
            out[str(k)] = {name: float(np.mean(v)) for name, v in scores.items()}
    return out


def evaluate_samples(samples: RelationSamples) -> dict[str, Any]:

    if len(samples) < 2:
        raise DataFileError("leave-one-out needs at least two samples.")
    table = load_counterparts()
    truth = [relation for relation, _ in samples]
    ours = leave_one_out(samples, lambda: RelationModel(counterparts=table), table)
    ours_raw = leave_one_out(samples, lambda: RelationModel(counterparts=table), None)
    baseline = leave_one_out(samples, ThesisRelationModel, None)
    baseline_cp = leave_one_out(samples, ThesisRelationModel, table)
    labels = sorted(set(truth) | set(ours) | set(baseline))
    return {
        "n_samples": len(samples),
        "relations": {label: truth.count(label) for label in sorted(set(truth))},
        "loo_accuracy": accuracy(truth, ours),
        "baseline_loo_accuracy": accuracy(truth, baseline),
        "merged_loo_accuracy": accuracy(merged(truth), merged(ours)),
        "baseline_merged_loo_accuracy": accuracy(merged(truth), merged(baseline)),
        "loo_accuracy_without_counterparts": accuracy(truth, ours_raw),
        "baseline_loo_accuracy_with_counterparts": accuracy(truth, baseline_cp),
        "few_sample_accuracy": few_sample_accuracy(samples, table),
        "labels": labels,
        "confusion_matrix": confusion(truth, ours, labels),
        "baseline_confusion_matrix": confusion(truth, baseline, labels),
    }


def evaluate_file(path: str | Path) -> dict[str, Any]:
    result = evaluate_samples(read_relation_samples(path))
    result["data"] = str(path)
    return result


def format_matrix(labels: Sequence[str], matrix: Sequence[Sequence[int]],
                  corner: str = "taught \\ said") -> str:
    width = max([len(corner)] + [len(label) for label in labels]) + 2
    cell = max(6, max(len(label) for label in labels) + 1)
    lines = [corner.ljust(width) + "".join(label.rjust(cell) for label in labels)]
    for label, row in zip(labels, matrix):
        lines.append(label.ljust(width) + "".join(str(v).rjust(cell) for v in row))
    return "\n".join(lines)


def format_report(result: dict[str, Any]) -> str:
    lines = [f"Relation samples: {result['n_samples']} "
             + "(" + ", ".join(f"{k} {v}" for k, v in result["relations"].items()) + ")",
             "",
             "Leave-one-out accuracy           kille-voice   thesis baseline (LinearSVC x,y,z)",
             f"  exact relation                 {result['loo_accuracy']:11.3f}"
             f"   {result['baseline_loo_accuracy']:.3f}",
             f"  near and close to merged       {result['merged_loo_accuracy']:11.3f}"
             f"   {result['baseline_merged_loo_accuracy']:.3f}",
             f"  (ours without counterparts {result['loo_accuracy_without_counterparts']:.3f};"
             f" baseline with counterparts {result['baseline_loo_accuracy_with_counterparts']:.3f})",
             "",
             f"After k samples of every relation (the rest tested, mean of "
             f"{FEW_SAMPLE_DRAWS} random draws):",
             "  k   kille-voice   thesis baseline   baseline with counterparts"]
    for k, row in result["few_sample_accuracy"].items():
        lines.append(f"  {k:<3} {row['kille_voice']:11.3f}   {row['baseline']:15.3f}"
                     f"   {row['baseline_with_counterparts']:.3f}")
    lines += ["",
             "Confusion matrix, kille-voice (rows taught, columns predicted):",
             format_matrix(result["labels"], result["confusion_matrix"]),
             "",
             "Confusion matrix, thesis baseline:",
             format_matrix(result["labels"], result["baseline_confusion_matrix"])]
    return "\n".join(lines)


# --------------------------------------------------------------------------- --synthetic
#
# Thesis Figure 13 rebuilt with the renderer: a landmark (the thesis's car) and a target (a
# cup: the thesis's standing book would hide the low car completely from in front) on a
# table 20 cm below the camera's axis, the target at 8 directions 45 degrees apart and two
# distances. The tutor's labels follow the conventions of the thesis's tutor as measured in
# Table 25 (tutor opposite the camera): +x (the camera's right, the tutor's left) is "to the
# left of", -x "to the right of", -z (towards the camera) "in front of", +z "behind".
# How the simulated tutor labels a placement (derived from the geometry only):
# * close ring (180 mm between centres, objects 4-9 cm apart): "near" in every direction -
#   proximity is what stands out, and the direction is still known to ``applicable``;
# * far ring (340 mm), on an axis: that axis's word (unambiguous);
# * far ring, diagonal: ambiguous; like a real tutor the label alternates between the two
#   neighbouring words from round to round, and either counts as right in testing.
# Each round re-renders every placement with new sensor noise and jitter (position, angle,
# yaw), segments it, assigns each region to the object whose true centre is nearest (the
# identity is the recogniser's job, evaluated by ``eval objects``), and takes each object's
# centre from the depth pixels of its regions. Teaching uses ``rounds`` rounds, testing
# ``test_rounds`` fresh ones.

AXIS_WORDS = {0: "to the left of", 90: "behind", 180: "to the right of", 270: "in front of"}
NEAR_WORD = "near"


@dataclass(frozen=True)
class SyntheticSettings:
    rounds: int = 3
    test_rounds: int = 3
    seed: int = 0
    landmark: str = "car"
    target: str = "cup"
    close_mm: float = 180.0
    far_mm: float = 340.0
    landmark_z_mm: float = 900.0
    table_y_mm: float = 200.0
    jitter_mm: float = 12.0
    jitter_deg: float = 6.0

    def __post_init__(self) -> None:
        if not 1 <= self.rounds <= 20:
            raise ValueError("rounds must be between 1 and 20")
        if not 1 <= self.test_rounds <= 20:
            raise ValueError("test_rounds must be between 1 and 20")
        if not 0 < self.close_mm < self.far_mm <= 400:
            raise ValueError("the distances need 0 < close_mm < far_mm <= 400")
        if self.jitter_mm < 0 or self.jitter_deg < 0:
            raise ValueError("jitter must not be negative")


@dataclass(frozen=True)
class Placement:
    number: int          # 1..16
    angle_deg: int       # 0 = +x, 90 = +z (away from the camera)
    distance: str        # "close" | "far"

    def labels(self) -> tuple[str, ...]:
        """The relation words a tutor would use; one word = unambiguous."""
        if self.distance == "close":
            return (NEAR_WORD,)
        if self.angle_deg in AXIS_WORDS:
            return (AXIS_WORDS[self.angle_deg],)
        before, after = self.angle_deg - 45, (self.angle_deg + 45) % 360
        return (AXIS_WORDS[before], AXIS_WORDS[after])

    def taught_label(self, round_index: int) -> str:
        words = self.labels()
        return words[round_index % len(words)]

    @property
    def unambiguous(self) -> bool:
        return len(self.labels()) == 1


PLACEMENTS = tuple(Placement(1 + i + 8 * j, 45 * i, distance)
                   for j, distance in enumerate(("close", "far")) for i in range(8))


@dataclass(frozen=True)
class RenderedPlacement:
    """One rendered placement: target - landmark from the region centres (what kille-voice
    uses), from the thesis's 20 best-matched keypoints (None if too few matched), and the
    true offset of the objects' centres."""

    round_index: int
    placement: Placement
    vector: tuple[float, float, float]
    thesis_vector: tuple[float, float, float] | None
    true_vector: tuple[float, float, float]


def _on_table(name: str, x: float, z: float, settings: SyntheticSettings,
              yaw_deg: float = 0.0) -> Any:

    height = make_catalog_object(name).size_mm[1]
    return SceneObject(name, (x, settings.table_y_mm - height / 2, z), yaw_deg=yaw_deg)


def _segment(frame: Any, settings: SyntheticSettings) -> list[Any]:

    far = settings.landmark_z_mm + settings.far_mm + 150
    try:
        return segment(frame, DepthBand(near_mm=450.0, far_mm=far))
    except PerceptionError:
        return []


def learned_descriptors(settings: SyntheticSettings) -> dict[str, np.ndarray]:
    """SIFT descriptors of each object shown alone (the learned model the thesis's
    keypoint centre matches against)."""

    models = {}
    for name in (settings.landmark, settings.target):
        frame = _render([_on_table(name, 0.0, settings.landmark_z_mm, settings)],
                        seed=settings.seed + 7919)
        regions = _segment(frame, settings)
        mask = max(regions, key=lambda r: r.area).mask if regions else None
        models[name] = extract_features(frame, mask).descriptors if mask is not None \
            else np.zeros((0, 128), np.float32)
    return models


def _render_placement(round_index: int, placement: Placement, settings: SyntheticSettings,
                      rng: Any, seed: int, models: dict[str, np.ndarray]
                      ) -> RenderedPlacement | None:
    """Render, segment and measure one placement; None if an object was not seen."""

    lx = float(rng.uniform(-1, 1) * settings.jitter_mm)
    lz = settings.landmark_z_mm + float(rng.uniform(-1, 1) * settings.jitter_mm)
    radius = settings.close_mm if placement.distance == "close" else settings.far_mm
    radius += float(rng.uniform(-1, 1) * settings.jitter_mm)
    angle = math.radians(placement.angle_deg + float(rng.uniform(-1, 1) * settings.jitter_deg))
    objects = [_on_table(settings.landmark, lx, lz, settings, float(rng.uniform(-20, 20))),
               _on_table(settings.target, lx + radius * math.cos(angle),
                         lz + radius * math.sin(angle), settings, float(rng.uniform(-20, 20)))]
    frame = _render(objects, seed)
    masks: dict[int, list[np.ndarray]] = {0: [], 1: []}
    for region in _segment(frame, settings):
        distances = [np.linalg.norm(np.asarray(region.centroid_mm) - np.asarray(o.position_mm))
                     for o in objects]
        masks[int(np.argmin(distances))].append(region.mask)
    if not masks[0] or not masks[1]:
        return None
    try:
        landmark = centre_of_regions(frame, masks[0])
        target = centre_of_regions(frame, masks[1])
    except PerceptionError:
        return None
    thesis_vector = None
    try:
        centres = []
        for index, obj in enumerate(objects):
            features = extract_features(frame, np.logical_or.reduce(masks[index]))
            centres.append(thesis_centre(features, models[obj.name]))
        thesis_vector = relation_vector(centres[1], centres[0])
    except PerceptionError:
        pass
    return RenderedPlacement(round_index, placement, relation_vector(target, landmark),
                             thesis_vector,
                             relation_vector(objects[1].position_mm, objects[0].position_mm))


def _render(objects: Sequence[Any], seed: int) -> Any:

    return render_scene(objects, seed=seed, noise=True)


def synthetic_rounds(settings: SyntheticSettings, first_round: int, count: int,
                     models: dict[str, np.ndarray] | None = None
                     ) -> tuple[list[RenderedPlacement], int]:
    """``count`` rounds of all 16 placements, each round in its own random order (as in
    the thesis), and how many placements were not seen."""
    models = learned_descriptors(settings) if models is None else models
    out, missed = [], 0
    for round_index in range(first_round, first_round + count):
        rng = np.random.default_rng([settings.seed, round_index])
        order = rng.permutation(len(PLACEMENTS))
        for i in order:
            placement = PLACEMENTS[int(i)]
            seed = settings.seed * 1000 + round_index * 100 + placement.number
            rendered = _render_placement(round_index, placement, settings, rng, seed, models)
            if rendered is None:
                missed += 1
            else:
                out.append(rendered)
    return out, missed


def evaluate_synthetic(settings: SyntheticSettings = SyntheticSettings()) -> dict[str, Any]:

    table = load_counterparts()
    models = learned_descriptors(settings)
    taught, missed_taught = synthetic_rounds(settings, 0, settings.rounds, models)
    tested, missed_tested = synthetic_rounds(settings, settings.rounds, settings.test_rounds,
                                             models)
    samples = [(r.placement.taught_label(r.round_index), r.vector) for r in taught]
    if not samples:
        raise DataFileError("no rendered placement showed both objects.")
    model = model_from_samples(samples, table)
    X_raw = np.asarray([v for _, v in samples])
    baseline = ThesisRelationModel().fit(X_raw, [label for label, _ in samples])
    baseline_cp = ThesisRelationModel().fit(*samples_with_counterparts(samples, table))

    seen = [(r.placement, np.asarray(r.vector)) for r in tested]
    X = np.asarray([v for _, v in seen]).reshape(-1, 3)
    ours = [str(v) for v in model.predict(X)] if len(X) else []
    theirs = [str(v) for v in baseline.predict(X)] if len(X) else []
    theirs_cp = [str(v) for v in baseline_cp.predict(X)] if len(X) else []
    reversed_ours = [str(v) for v in model.predict(-X)] if len(X) else []

    # The thesis's centre estimate: how far each estimate's vector is from the true offset,
    # and the whole thesis pipeline (keypoint centres + LinearSVC) on the same placements.
    def error(rows: Sequence[RenderedPlacement], thesis: bool) -> float:
        errs = [np.linalg.norm(np.subtract(r.thesis_vector if thesis else r.vector,
                                           r.true_vector))
                for r in rows if r.thesis_vector is not None]
        return float(np.mean(errs)) if errs else float("nan")

    thesis_taught = [(r.placement.taught_label(r.round_index), r.thesis_vector)
                     for r in taught if r.thesis_vector is not None]
    thesis_tested = [r for r in tested if r.thesis_vector is not None]
    thesis_pipeline = None
    if thesis_taught and thesis_tested:
        pipeline = ThesisRelationModel().fit(np.asarray([v for _, v in thesis_taught]),
                                             [label for label, _ in thesis_taught])
        said = pipeline.predict(np.asarray([r.thesis_vector for r in thesis_tested]))
        hits = [str(p) in r.placement.labels() for r, p in zip(thesis_tested, said)
                if r.placement.unambiguous]
        thesis_pipeline = float(np.mean(hits)) if hits else None
    all_rows = taught + tested

    def score(predicted: Sequence[str], unambiguous: bool) -> float:
        hits = [pred in p.labels() for (p, _), pred in zip(seen, predicted)
                if p.unambiguous == unambiguous]
        return float(np.mean(hits)) if hits else 0.0

    def reversed_score() -> float:
        hits = [pred in {table.get(word, word) for word in p.labels()}
                for (p, _), pred in zip(seen, reversed_ours) if p.unambiguous]
        return float(np.mean(hits)) if hits else 0.0

    # Non-exclusive relations: a close placement on an axis is "near" and also "to the
    # left of" etc.; how often does ``applicable`` name both?
    both = [NEAR_WORD in model.applicable(v, 0.5) and AXIS_WORDS[p.angle_deg]
            in model.applicable(v, 0.5)
            for p, v in seen if p.distance == "close" and p.angle_deg in AXIS_WORDS]
    truth = [p.labels()[0] for p, _ in seen if p.unambiguous]
    said = [pred for (p, _), pred in zip(seen, ours) if p.unambiguous]
    labels = sorted(set(truth) | set(said))
    return {
        "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
        "placements": len(PLACEMENTS),
        "taught_samples": len(samples),
        "tested_placements": len(seen),
        "not_seen": missed_taught + missed_tested,
        "unambiguous_tested": sum(p.unambiguous for p, _ in seen),
        "heldout_accuracy": score(ours, True),
        "baseline_heldout_accuracy": score(theirs, True),
        "ambiguous_heldout_accuracy": score(ours, False),
        "baseline_ambiguous_heldout_accuracy": score(theirs, False),
        "baseline_with_counterparts_heldout_accuracy": score(theirs_cp, True),
        "baseline_with_counterparts_ambiguous_heldout_accuracy": score(theirs_cp, False),
        "reversed_roles_accuracy": reversed_score(),
        "centre_error_mm": {"region": error(all_rows, False),
                            "thesis_keypoints": error(all_rows, True)},
        "thesis_pipeline_heldout_accuracy": thesis_pipeline,
        "near_and_direction_rate": float(np.mean(both)) if both else 0.0,
        "labels": labels,
        "confusion_matrix": confusion(truth, said, labels),
        "errors": [{"placement": p.number, "angle_deg": p.angle_deg, "distance": p.distance,
                    "expected": list(p.labels()), "said": pred,
                    "vector_mm": [round(float(c), 1) for c in v]}
                   for (p, v), pred in zip(seen, ours) if pred not in p.labels()],
    }


def format_synthetic(result: dict[str, Any]) -> str:
    s = result["settings"]
    lines = [f"Rendered placements: {result['placements']} around the {s['landmark']} "
             f"(target {s['target']}, {s['close_mm']:g} and {s['far_mm']:g} mm), "
             f"taught {s['rounds']} rounds ({result['taught_samples']} samples), tested on "
             f"{s['test_rounds']} fresh rounds ({result['tested_placements']} placements, "
             f"{result['not_seen']} not seen)",
             "",
             "Held-out accuracy                kille-voice   thesis baseline",
             f"  unambiguous placements         {result['heldout_accuracy']:11.3f}"
             f"   {result['baseline_heldout_accuracy']:.3f}",
             f"  diagonal (either word right)   {result['ambiguous_heldout_accuracy']:11.3f}"
             f"   {result['baseline_ambiguous_heldout_accuracy']:.3f}",
             f"  (baseline taught counterparts too: "
             f"{result['baseline_with_counterparts_heldout_accuracy']:.3f} unambiguous, "
             f"{result['baseline_with_counterparts_ambiguous_heldout_accuracy']:.3f} diagonal)",
             f"  roles reversed (counterpart)   {result['reversed_roles_accuracy']:11.3f}",
             f"  close and on an axis: 'near' and the direction both applicable "
             f"{result['near_and_direction_rate']:.3f}",
             "  thesis pipeline (20-keypoint centres + LinearSVC), unambiguous: "
             + ("n/a" if result["thesis_pipeline_heldout_accuracy"] is None
                else f"{result['thesis_pipeline_heldout_accuracy']:.3f}"),
             "",
             "Mean error of target - landmark against the true offset of the centres: "
             f"region centres {result['centre_error_mm']['region']:.1f} mm, "
             f"thesis 20-keypoint centres {result['centre_error_mm']['thesis_keypoints']:.1f} mm",
             "",
             "Confusion matrix on unambiguous placements (rows taught, columns said):",
             format_matrix(result["labels"], result["confusion_matrix"])]
    for error in result["errors"]:
        lines.append(f"  placement {error['placement']} ({error['angle_deg']} deg, "
                     f"{error['distance']}): expected {' or '.join(error['expected'])}, "
                     f"said {error['said']}, vector {error['vector_mm']}")
    return "\n".join(lines)
