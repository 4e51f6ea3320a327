"""Spatial relations: learn them from target - landmark vectors, describe what is seen.

A relation sample is the vector from the landmark's centre to the target's centre in camera
coordinates (mm; x to the camera's right, y down, z away from the camera), labelled with the
relation the tutor said ("the bottle is to the left of the book": bottle = target).

``ThesisRelationModel`` is the thesis baseline (section 4.2, Algorithm 2): a LinearSVC on raw
(dx, dy, dz). ``RelationModel`` is the project's model. Why it does better:

* Direction and distance are separate features: the horizontal angle in the x-z plane as
  (cos, sin) and the log of the horizontal distance. A raw-coordinate linear model has to
  separate "near" from "to the left of" with planes through the origin's neighbourhood,
  which cannot express "short vector in any direction".
* Relations come in two groups (thesis 5.2.1, after Dobnik 2009): directional ones ("to the
  left of") depend on the angle, topological ones ("near") only on proximity. A relation
  that is its own counterpart (grammars/relations.tsv) cannot depend on direction, because
  swapping target and landmark reverses the vector and keeps the relation: so self-counterpart
  relations are topological, all others directional. The model is hierarchical,
  P(relation) = P(group | distance, height) * P(relation | group, features), which gives
  a confidence for every relation and lets ``applicable`` list the best relation of each
  group - a placement can be "near" and "to the left of" at once.
* Features are standardised and every classifier is an L2-regularised logistic regression,
  whose probabilities are usable on eight samples per relation. Height (dy) is one feature
  among four: where it carries nothing the regularisation keeps its weight small (the
  thesis hoped its SVC would learn that); ``RelationSettings(use_height=False)`` drops it.

Leave-one-out on the thesis's 48 samples (``kille-voice eval relations``): this model 0.6875,
the baseline 0.625.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from kille_voice.errors import ErrorCode, KilleError, PerceptionError
from kille_voice.language.names import plain_name as normalise_relation
from kille_voice.language.relations import read_counterparts

DIRECTIONAL = "directional"
TOPOLOGICAL = "topological"
THESIS_KEYPOINTS = 20
_EPS_MM = 1e-6


class UntrainedRelationsError(KilleError):
    """A relation was asked for before any relation was taught."""

    default_code = ErrorCode.RELATIONS_NONE_KNOWN


# --------------------------------------------------------------------------- counterparts

def load_counterparts(path: str | Path | None = None) -> dict[str, str]:
    """relation -> counterpart from grammars/relations.tsv (kille_voice.language.relations,
    the reader the grammar uses too): symmetric, errors name the file and line."""
    return read_counterparts(path)


def _sample_fields(sample: Any) -> tuple[str, Sequence[float]]:
    if hasattr(sample, "relation") and hasattr(sample, "vector"):
        return sample.relation, sample.vector
    relation, vector = sample
    return relation, vector


def samples_with_counterparts(samples: Iterable[Any],
                              counterparts: Mapping[str, str] | None = None
                              ) -> tuple[np.ndarray, np.ndarray]:
    """(X, y) from relation samples, each followed by its counterpart sample.

    A sample is a ``RelationSample`` (``.relation``, ``.vector``) or a (relation, (dx, dy, dz))
    pair. "A is to the left of B" (vector B->A) also teaches "B is to the right of A" (the
    reversed vector). Relations missing from the table get no counterpart: guessing one
    (e.g. treating "above" as symmetric) would teach something false.
    """
    table = load_counterparts() if counterparts is None else counterparts
    vectors: list[Sequence[float]] = []
    labels: list[str] = []
    for sample in samples:
        relation, vector = _sample_fields(sample)
        relation = normalise_relation(relation)
        v = np.asarray(vector, dtype=float).reshape(3)
        vectors.append(v)
        labels.append(relation)
        if relation in table:
            vectors.append(-v)
            labels.append(table[relation])
    X = np.asarray(vectors, dtype=float).reshape(-1, 3)
    return X, np.asarray(labels, dtype=object)


def relation_groups(relations: Iterable[str], X: np.ndarray | None = None,
                    y: np.ndarray | None = None,
                    counterparts: Mapping[str, str] | None = None) -> dict[str, str]:
    """Which group (directional / topological) each relation belongs to.

    In the counterpart table: a relation that is its own counterpart is topological (see the
    module docstring). A relation the table does not know (the tutor taught a new word) is
    judged from its samples: if their horizontal directions point every way (mean resultant
    length below 0.5, with at least three samples) it is topological, else directional.
    """
    table = load_counterparts() if counterparts is None else counterparts
    groups: dict[str, str] = {}
    for relation in relations:
        if relation in table:
            groups[relation] = TOPOLOGICAL if table[relation] == relation else DIRECTIONAL
            continue
        groups[relation] = DIRECTIONAL
        if X is not None and y is not None:
            rows = X[np.asarray(y) == relation]
            if len(rows) >= 3:
                angles = np.arctan2(rows[:, 2], rows[:, 0])
                spread = math.hypot(np.cos(angles).mean(), np.sin(angles).mean())
                if spread < 0.5:
                    groups[relation] = TOPOLOGICAL
    return groups


# --------------------------------------------------------------------------- features

def relation_features(X: np.ndarray, use_height: bool = True) -> np.ndarray:
    """(cos, sin) of the horizontal angle, log horizontal distance, and optionally dy (mm)."""
    X = np.asarray(X, dtype=float).reshape(-1, 3)
    dx, dy, dz = X[:, 0], X[:, 1], X[:, 2]
    horizontal = np.hypot(dx, dz)
    safe = np.maximum(horizontal, _EPS_MM)
    # log(10 mm + d): distances matter relatively ("near" for a cup is not near for a table)
    # and the 10 mm keeps touching objects from running off to minus infinity.
    columns = [dx / safe, dz / safe, np.log(10.0 + horizontal)]
    if use_height:
        columns.append(dy)
    return np.column_stack(columns)


_DIRECTION_COLUMNS = (0, 1, 3)   # cos, sin, dy
_GROUP_COLUMNS = (2, 3)          # log distance, dy


class _Constant:
    """A classifier for a training set with one class: it is always that class."""

    def __init__(self, label: str):
        self.classes_ = np.asarray([label], dtype=object)

    def predict_proba(self, F: np.ndarray) -> np.ndarray:
        return np.ones((len(F), 1))


def _logistic(F: np.ndarray, y: np.ndarray, C: float):
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    labels = np.unique(y)
    if len(labels) == 1:
        return _Constant(str(labels[0]))
    # newton-cholesky: the same optimum as lbfgs, ten times faster on a few features.
    model = make_pipeline(StandardScaler(),
                          LogisticRegression(C=C, solver="newton-cholesky", max_iter=200))
    return model.fit(F, y)


def _check_training(X: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError("X must be an (n, 3) array of target - landmark vectors in mm")
    y = np.asarray([normalise_relation(v) for v in y], dtype=object)
    if len(X) != len(y) or len(X) == 0:
        raise ValueError("X and y must be non-empty and of the same length")
    if not np.all(np.isfinite(X)):
        raise ValueError("relation vectors must be finite numbers")
    return X, y


def _as_queries(X: Any) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X.reshape(1, -1)
    if X.shape[1] != 3:
        raise ValueError("queries must be (n, 3) target - landmark vectors in mm")
    return X


# --------------------------------------------------------------------------- models

@dataclass(frozen=True)
class RelationSettings:
    C: float = 1.0                  # inverse L2 strength; 1.0 is best in LOO on table25
    use_height: bool = True

    def __post_init__(self) -> None:
        if not (self.C > 0 and math.isfinite(self.C)):
            raise ValueError("C must be a positive number")


class RelationModel:
    """The project's relation classifier (see the module docstring).

    ``fit(X, y)`` with X (n, 3) target - landmark vectors in mm and y relation names (any
    names the tutor taught); ``classes_`` are the names, sorted. Refit after every new sample:
    well under a second for a hundred samples (three small logistic regressions).
    """

    def __init__(self, settings: RelationSettings = RelationSettings(),
                 counterparts: Mapping[str, str] | None = None):
        self.settings = settings
        self.counterparts = counterparts

    def fit(self, X: Any, y: Any) -> "RelationModel":
        X, y = _check_training(X, y)
        table = load_counterparts() if self.counterparts is None else self.counterparts
        self.groups_ = relation_groups(np.unique(y), X, y, table)
        F = relation_features(X, use_height=True)
        if not self.settings.use_height:
            F[:, 3] = 0.0
        topological = np.asarray([self.groups_[v] == TOPOLOGICAL for v in y])
        self._group = _logistic(F[:, _GROUP_COLUMNS], topological.astype(int),
                                self.settings.C)
        self._within: dict[bool, Any] = {}
        if (~topological).any():
            self._within[False] = _logistic(F[~topological][:, _DIRECTION_COLUMNS],
                                            y[~topological], self.settings.C)
        if topological.any():
            self._within[True] = _logistic(F[topological], y[topological], self.settings.C)
        self.classes_ = np.asarray(sorted(self.groups_), dtype=object)
        self.n_samples_ = len(X)
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "classes_"):
            raise UntrainedRelationsError()

    def _features(self, X: Any) -> np.ndarray:
        F = relation_features(_as_queries(X), use_height=True)
        if not self.settings.use_height:
            F[:, 3] = 0.0
        return F

    def _group_probability(self, F: np.ndarray) -> np.ndarray:
        """P(the tutor would use a topological relation) for each row."""
        if isinstance(self._group, _Constant):
            return np.full(len(F), float(self._group.classes_[0]))
        proba = self._group.predict_proba(F[:, _GROUP_COLUMNS])
        return proba[:, list(self._group.classes_).index(1)]

    def _within_proba(self, F: np.ndarray, topological: bool) -> np.ndarray:
        """(n, k) P(relation | group) in classes_ order, zero outside the group."""
        out = np.zeros((len(F), len(self.classes_)))
        model = self._within.get(topological)
        if model is None:
            return out
        columns = slice(None) if topological else list(_DIRECTION_COLUMNS)
        proba = model.predict_proba(F[:, columns])
        index = {name: i for i, name in enumerate(self.classes_)}
        for j, name in enumerate(model.classes_):
            out[:, index[str(name)]] = proba[:, j]
        return out

    def predict_proba(self, X: Any) -> np.ndarray:
        self._check_fitted()
        F = self._features(X)
        p_topological = self._group_probability(F)[:, None]
        return ((1.0 - p_topological) * self._within_proba(F, False)
                + p_topological * self._within_proba(F, True))

    def predict(self, X: Any) -> np.ndarray:
        proba = self.predict_proba(X)
        return self.classes_[proba.argmax(axis=1)]

    def confidences(self, x: Sequence[float]) -> dict[str, float]:
        """relation -> probability for one vector, most likely first."""
        proba = self.predict_proba(x)[0]
        order = np.argsort(-proba, kind="stable")
        return {str(self.classes_[i]): float(proba[i]) for i in order}

    def applicable(self, x: Sequence[float], threshold: float = 0.5) -> list[str]:
        """Every relation that applies to one vector, the best one first.

        Within each group a relation applies when P(relation | group) >= threshold (a
        diagonal placement can be both "to the left of" and "behind" at threshold 0.4); the
        topological relations also need P(topological) >= threshold, since "near" applies
        only to close placements while every placement has some direction.
        """
        if not 0.0 < threshold <= 1.0:
            raise ValueError("threshold must be in (0, 1]")
        self._check_fitted()
        F = self._features(x)[:1]
        best = str(self.predict(x)[0])
        p_topological = float(self._group_probability(F)[0])
        found = [best]
        for topological, gate in ((False, 1.0 - p_topological), (True, p_topological)):
            if topological and gate < threshold:
                continue
            within = self._within_proba(F, topological)[0]
            for i in np.argsort(-within, kind="stable"):
                name = str(self.classes_[i])
                if within[i] >= threshold and name not in found:
                    found.append(name)
        return found


class ThesisRelationModel:
    """The thesis baseline: LinearSVC (sklearn defaults) on raw (dx, dy, dz).

    LinearSVC gives no probabilities; ``predict_proba`` is the softmax of its decision
    function, which ranks like the SVC but is not calibrated.
    """

    def fit(self, X: Any, y: Any) -> "ThesisRelationModel":
        from sklearn.svm import LinearSVC

        X, y = _check_training(X, y)
        labels = np.unique(y)
        self.classes_ = np.asarray(sorted(labels), dtype=object)
        self._svc = None if len(labels) == 1 else LinearSVC().fit(X, y)
        return self

    def predict_proba(self, X: Any) -> np.ndarray:
        if not hasattr(self, "classes_"):
            raise UntrainedRelationsError()
        X = _as_queries(X)
        if self._svc is None:
            return np.ones((len(X), 1))
        scores = self._svc.decision_function(X)
        if scores.ndim == 1:   # two classes: one signed score for classes_[1]
            scores = np.column_stack([-scores, scores])
        scores = scores - scores.max(axis=1, keepdims=True)
        exp = np.exp(scores)
        proba = exp / exp.sum(axis=1, keepdims=True)
        order = [list(self._svc.classes_).index(c) for c in self.classes_]
        return proba[:, order]

    def predict(self, X: Any) -> np.ndarray:
        return self.classes_[self.predict_proba(X).argmax(axis=1)]

    def applicable(self, x: Sequence[float], threshold: float = 0.5) -> list[str]:
        proba = self.predict_proba(x)[0]
        best = str(self.classes_[proba.argmax()])
        return [best] + [str(c) for c, p in zip(self.classes_, proba)
                         if p >= threshold and str(c) != best]


def model_from_samples(samples: Iterable[Any], counterparts: Mapping[str, str] | None = None,
                       settings: RelationSettings = RelationSettings()) -> RelationModel:
    """A RelationModel fitted on stored samples and their counterparts (what the dialogue
    does after every new relation sample; the samples live in the KnowledgeStore)."""
    table = load_counterparts() if counterparts is None else counterparts
    X, y = samples_with_counterparts(samples, table)
    if len(X) == 0:
        raise UntrainedRelationsError()
    return RelationModel(settings, counterparts=table).fit(X, y)


def pair_shares(model: Any, relation: str, vector: Sequence[float],
                counterparts: Mapping[str, str]) -> tuple[str, float, float] | None:
    """(counterpart, relation's share, counterpart's share) of the two relations'
    probability that the fitted ``model`` gives ``vector`` (target - landmark, mm); None
    for a relation without a distinct counterpart, or one of the two the model was not
    taught (``opposite_preferred``). One prediction serves a lesson and its swap."""
    opposite = counterparts.get(relation)
    classes = [str(c) for c in getattr(model, "classes_", ())]
    if not opposite or opposite == relation or relation not in classes \
            or opposite not in classes:
        return None
    proba = model.predict_proba(np.asarray(vector, dtype=float).reshape(1, 3))[0]
    p_said = float(proba[classes.index(relation)])
    p_opposite = float(proba[classes.index(opposite)])
    total = p_said + p_opposite
    return (opposite, p_said / total, p_opposite / total) if total > 0 else None


def opposite_preferred(model: Any, relation: str, vector: Sequence[float],
                       counterparts: Mapping[str, str], share: float) -> str | None:
    """The counterpart of ``relation`` ("to the right of" for "to the left of") when the
    fitted ``model`` gives it at least ``share`` of the two relations' probability for
    ``vector`` (target - landmark, mm), else None.

    A relation lesson against the tutor's own earlier lessons: a left/right or front/behind
    word misheard, or a slip. Only a relation with a distinct counterpart is checked: a
    placement "to the left of" may also be "in front of" or "near" (those are no
    contradiction), but it is never also "to the right of". A relation or counterpart the
    model was not taught is never contradicted (``eval relations --contradictions`` has the
    figures behind the dialogue's share).
    """
    if not 0.5 < share <= 1.0:
        raise ValueError("share must lie above 0.5 and at most 1")
    shares = pair_shares(model, relation, vector, counterparts)
    return shares[0] if shares is not None and shares[2] >= share else None


def side_against_lessons(samples: Iterable[Any], relation: str, vector: Sequence[float],
                         counterparts: Mapping[str, str], margin_mm: float,
                         min_lessons: int) -> str | None:
    """The counterpart of ``relation`` when the tutor's earlier lessons of the pair say
    which side it is and ``vector`` (target - landmark, mm) lies on the other; else None.

    The earlier lessons of ``relation`` and of its counterpart (whose vectors are reversed:
    "A left of B" is "B right of A") are the pair's lessons. Their axis is the camera axis
    along which their mean points furthest (x for left and right, z for front and behind,
    in the usual case; nothing here names an axis), and their side the sign of that mean.
    The side is known when at least ``min_lessons`` of them lie ``margin_mm`` or more along
    that axis, all on that side. A lesson ``margin_mm`` or more on the other side is then
    against them: which way a tutor's "left" points (the camera's or their own, facing it)
    comes from their lessons, so one lesson of the pair can tell a swapped word, where the
    relation model of a few lessons is seldom sure (``opposite_preferred``).
    """
    if margin_mm <= 0 or min_lessons < 1:
        raise ValueError("margin_mm must be above 0 and min_lessons at least 1")
    opposite = counterparts.get(relation)
    if not opposite or opposite == relation:
        return None
    along = []
    for sample in samples:
        said, v = _sample_fields(sample)
        said = normalise_relation(said)
        if said == relation or said == opposite:
            v = np.asarray(v, dtype=float).reshape(3)
            along.append(v if said == relation else -v)
    if len(along) < min_lessons:
        return None
    lessons = np.array(along)
    mean = lessons.mean(axis=0)
    axis = int(np.argmax(np.abs(mean)))
    side = float(np.sign(mean[axis]))
    clear = lessons[np.abs(lessons[:, axis]) >= margin_mm, axis]
    if side == 0 or len(clear) < min_lessons or np.any(np.sign(clear) != side):
        return None                 # too few lessons clear of the middle, or they disagree
    return opposite if side * float(vector[axis]) <= -margin_mm else None


# --------------------------------------------------------------------------- centres

def region_centre(region: Any) -> np.ndarray:
    """The centre used for relation samples: the segmented region's ``centroid_mm``.

    Perception computes it as the per-axis median of every depth pixel of the region,
    back-projected to camera mm. That uses the object's whole visible surface (thousands of
    points) instead of the 20 best-matched keypoints of the thesis, whose choice changes with
    every match and which cluster on textured patches (the noise the thesis saw, section
    5.2.3), and the median ignores the flying pixels a Kinect leaves on silhouette edges.
    Both estimates see only the front surface, so a centre sits about half the object's
    depth in front of the true one; for target - landmark vectors this mostly cancels.
    ``centre_of_regions`` does the same for an object split into several regions.
    """
    centre = np.asarray(region.centroid_mm, dtype=float).reshape(3)
    if not np.all(np.isfinite(centre)) or centre[2] <= 0:
        raise PerceptionError(code=ErrorCode.PERCEPTION_NO_DEPTH)
    return centre


def centre_of_regions(frame: Any, masks: Sequence[np.ndarray]) -> np.ndarray:
    """Median camera position (mm) of the depth pixels of several masks of one object
    (an object partly hidden by a nearer one is cut in two by segmentation)."""
    mask = np.zeros(np.asarray(frame.depth).shape, bool)
    for m in masks:
        mask |= np.asarray(m, dtype=bool)
    mask &= np.asarray(frame.depth) > 0
    if not mask.any():
        raise PerceptionError(code=ErrorCode.PERCEPTION_NO_DEPTH)
    vs, us = np.nonzero(mask)
    points = frame.intrinsics.backproject(us, vs, frame.depth[vs, us])
    return np.median(np.asarray(points, dtype=float), axis=0)


def thesis_keypoint_centre(points_mm: np.ndarray, match_distances: np.ndarray,
                           k: int = THESIS_KEYPOINTS) -> np.ndarray:
    """The thesis's centre (Algorithm 2): mean 3-D position of the k best-matched keypoints.

    ``match_distances`` are the SIFT descriptor distances of each keypoint to its match in
    the object model (smaller is better); keypoints without depth (NaN, or z == 0) are
    skipped, as are unmatched ones (infinite distance).
    Kept for comparison with ``region_centre``.
    """
    points = np.asarray(points_mm, dtype=float).reshape(-1, 3)
    distances = np.asarray(match_distances, dtype=float).reshape(-1)
    if len(points) != len(distances):
        raise ValueError("points_mm and match_distances must have the same length")
    valid = np.isfinite(points).all(axis=1) & np.isfinite(distances)
    valid[valid] = points[valid, 2] > 0
    if not valid.any():
        raise PerceptionError(code=ErrorCode.PERCEPTION_NO_DEPTH)
    points, distances = points[valid], distances[valid]
    best = np.argsort(distances, kind="stable")[:k]
    return points[best].mean(axis=0)


def nearest_descriptor_distances(descriptors: np.ndarray, model_descriptors: np.ndarray
                                 ) -> np.ndarray:
    """For each perceived SIFT descriptor, the distance to its nearest model descriptor."""
    a = np.asarray(descriptors, dtype=np.float64)
    b = np.asarray(model_descriptors, dtype=np.float64)
    if len(a) == 0 or len(b) == 0:
        return np.full(len(a), np.inf)
    squared = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return np.sqrt(np.maximum(squared.min(axis=1), 0.0))


def thesis_centre(features: Any, model_descriptors: np.ndarray,
                  k: int = THESIS_KEYPOINTS) -> np.ndarray:
    """The thesis's centre of a perceived object (``Features``) matched against the
    descriptors of its learned model: the mean position of the k best-matched keypoints."""
    distances = nearest_descriptor_distances(features.descriptors, model_descriptors)
    if not np.isfinite(distances).any():
        raise PerceptionError(code=ErrorCode.PERCEPTION_NO_CENTRE)
    return thesis_keypoint_centre(features.points_mm, distances, k)


def relation_vector(target_centre: Sequence[float], landmark_centre: Sequence[float]
                    ) -> tuple[float, float, float]:
    """The relation sample: target - landmark, in mm."""
    t = np.asarray(target_centre, dtype=float).reshape(3)
    l = np.asarray(landmark_centre, dtype=float).reshape(3)
    return tuple(float(v) for v in (t - l))  # type: ignore[return-value]


# --------------------------------------------------------------------------- describing

def describe(objects: Sequence[tuple[str, Sequence[float]]], model: Any,
             focus: str | None = None,
             landmark_counts: Mapping[str, int] | None = None) -> tuple[str, str, str]:
    """(target, relation, landmark) for a scene of known objects and their centres (mm).

    Choosing the roles:
    * ``focus`` ("where is the book?"): the book is the target, the landmark is the nearest
      other object (3-D distance between centres) - the most informative reference.
    * otherwise the landmark is the object the tutor has used most as a landmark
      (``landmark_counts``, from the stored relation samples: people keep a landmark and move
      things around it, as in the thesis's evaluation), then the object nearest the middle of
      the view (|x| smallest: a tutor sets the landmark in front of the camera and places
      the target around it). The target is the object nearest that landmark.
    Ties are broken by name so the same scene always gives the same answer.
    """
    if len(objects) < 2:
        raise PerceptionError(code=ErrorCode.PERCEPTION_ONE_OBJECT)
    names = [normalise_relation(name) for name, _ in objects]
    if len(set(names)) != len(names):
        raise PerceptionError(code=ErrorCode.PERCEPTION_SAME_NAME)
    centres = {name: np.asarray(c, dtype=float).reshape(3) for name, (_, c) in
               zip(names, objects)}

    def nearest_to(anchor: str) -> str:
        others = [n for n in names if n != anchor]
        return min(others, key=lambda n: (float(np.linalg.norm(centres[n] - centres[anchor])),
                                          n))

    if focus is not None:
        target = normalise_relation(focus)
        if target not in centres:
            raise PerceptionError(code=ErrorCode.PERCEPTION_NOT_IN_VIEW, name=target)
        landmark = nearest_to(target)
    else:
        counts = Counter({normalise_relation(k): v for k, v in (landmark_counts or {}).items()})
        landmark = min(names, key=lambda n: (-counts[n], abs(float(centres[n][0])), n))
        target = nearest_to(landmark)
    vector = centres[target] - centres[landmark]
    relation = str(model.predict(vector.reshape(1, 3))[0])
    return target, relation, landmark
