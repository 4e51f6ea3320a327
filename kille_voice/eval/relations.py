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

import csv
import math
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from kille_voice.errors import DataFileError

REQUIRED_COLUMNS = ("relation", "x", "y", "z")
# Thesis 5.2.3: the tutor had no clear concept of a difference between these two.
MERGED_RELATIONS = {"near": "close/near", "close to": "close/near", "close": "close/near"}

RelationSamples = list[tuple[str, tuple[float, float, float]]]


def read_relation_samples(path: str | Path) -> RelationSamples:
    """(relation, (x, y, z)) per line; DataFileError (one sentence naming the file) if bad."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataFileError(f"{path}: no such sample file.") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{path}: cannot read the sample file "
                            f"({exc.__class__.__name__}).") from None
    lines = [line for line in text.splitlines() if line.strip()]
    if not lines:
        raise DataFileError(f"{path}: the sample file is empty.")
    reader = csv.reader(lines, delimiter="\t")
    header = [h.strip().lower() for h in next(reader)]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise DataFileError(f"{path}: the header lacks the column(s) {', '.join(missing)} "
                            "(expected relation, x, y, z separated by tabs).")
    where = {c: header.index(c) for c in REQUIRED_COLUMNS}
    samples: RelationSamples = []
    for number, row in enumerate(reader, start=2):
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
    from kille_voice.perception.relations import samples_with_counterparts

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


def evaluate_samples(samples: RelationSamples) -> dict[str, Any]:
    from kille_voice.perception.relations import (RelationModel, ThesisRelationModel,
                                                  load_counterparts)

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
             "Confusion matrix, kille-voice (rows taught, columns predicted):",
             format_matrix(result["labels"], result["confusion_matrix"]),
             "",
             "Confusion matrix, thesis baseline:",
             format_matrix(result["labels"], result["baseline_confusion_matrix"])]
    return "\n".join(lines)
