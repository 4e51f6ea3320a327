"""What the policy sees: the regions of a view, each with its recognition.

Recognisers are refitted lazily from the knowledge store whenever its revision moves, so a
sample learned one turn is recognised the next (the thesis retrained its SVC on every sample
for the same reason). Fitting is the perception and relations owners' business; this module
only decides *when* to refit and which region the tutor means.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

from kille_voice.messages import Features, Recognition
from kille_voice.perception.describe import Appearance, BackGuesser, appearance
from kille_voice.perception.match import ObjectMatcher
from kille_voice.perception.pipeline import MIN_KEYPOINTS
from kille_voice.perception.relations import (RelationModel, load_counterparts,
                                              opposite_preferred, samples_with_counterparts,
                                              side_against_lessons)
from kille_voice.perception.relations import describe as describe_relation
from kille_voice.perception.views import similarity


@dataclass(frozen=True)
class SeenObject:
    """One region of the current view and what the recogniser makes of it."""

    index: int
    region: Any                      # perception.segment.Region
    features: Features
    recognition: Recognition | None  # None: too little detail to recognise

    @property
    def name(self) -> str | None:
        return self.recognition.name if self.recognition is not None else None

    @property
    def back_guess(self) -> str | None:
        """The taught object an unrecognised view may be from a side never shown (never
        an instance match: None whenever ``name`` is given)."""
        if self.recognition is None or self.name is not None:
            return None
        return self.recognition.back_guess

    @property
    def score(self) -> float:
        if self.recognition is None or not self.recognition.ranked:
            return 0.0
        return float(self.recognition.ranked[0].score)

    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)  # mm, for relation vectors
    # the frame the region is of: a view stored from it ("correct") keeps its appearance
    frame: Any = None


def appearance_meta(frame, region, features) -> dict:
    """``{"appearance": ...}`` for a view's metadata (empty when it cannot be described):
    what the back guess compares a later view with (perception.describe.Appearance)."""
    seen = appearance(frame, region, features)
    return {"appearance": seen.to_dict()} if seen is not None else {}


def view_regions(view) -> list[tuple[Any, Features]]:
    """(region, features) pairs of a SceneView; empty for None or an empty view."""
    if view is None:
        return []
    return list(zip(view.regions, view.features))


def central_index(view) -> int | None:
    """The region the tutor is presenting: the one nearest the optical axis, then nearest.

    With one object in the depth band this is simply that object; when a hand or a second
    object intrudes, the thesis's "object in focus" is the one in the middle.
    """
    pairs = view_regions(view)
    if not pairs:
        return None

    def off_axis(i: int) -> tuple[float, float]:
        x, y, z = pairs[i][0].centroid_mm
        lateral = math.hypot(float(x), float(y))
        return (lateral if math.isfinite(lateral) else math.inf, float(z))

    return min(range(len(pairs)), key=off_axis)


def _centre(region) -> tuple[float, float, float]:
    """The region's centre from its depth pixels (perception's ``centroid_mm``) rather than
    the thesis's 20 best-matched keypoints, whose choice changes with every match and made
    its relation samples noisy (thesis section 5.2.3)."""
    x, y, z = region.centroid_mm
    return (float(x), float(y), float(z))


def min_keypoints() -> int:
    return int(MIN_KEYPOINTS)


class StoreRecognizer:
    """Recognises features against everything in a KnowledgeStore, refitting on change."""

    def __init__(self, store, matcher_factory: Callable[[], Any] | None = None) -> None:
        self._store = store
        self._factory = matcher_factory
        self._matcher = None
        self._revision: int | None = None
        # Each sample's appearance from its view metadata, by sample id (None: stored
        # without one, so it takes no part in the back guess), read once per sample.
        self._appearances: dict[int, Appearance | None] = {}
        # (id, name) of every sample at the matcher's revision, and the back guesser made
        # from them when a guess is first asked for at that revision (``_back_guesser``).
        self._listing: list[tuple[int, str]] = []
        self._guesser: BackGuesser | None = None

    def _fitted(self):
        revision = self._store.revision
        if revision == self._revision:
            return self._matcher
        listing = self._store.sample_names()
        if self._matcher is not None and hasattr(self._matcher, "sync"):
            # Learning without a refit (issue 14.3): only new samples are read and added,
            # gone ones removed, relabelled ones renamed; a refit of 1,000 objects took 17 s.
            self._matcher.sync(listing, self._load)
        else:
            stored = self._store.samples()
            self._appearances = {s.id: Appearance.from_dict(s.view.get("appearance"))
                                 for s in stored}
            samples = [(s.id, s.name, s.features) for s in stored]
            if samples:
                factory = ObjectMatcher if self._factory is None else self._factory
                matcher = factory()
                pairs = [(n, f) for _, n, f in samples]
                if hasattr(matcher, "sync"):     # keyed by sample id, so sync can follow
                    matcher.fit(pairs, [i for i, _, _ in samples])
                else:                            # the thesis's matcher, or a test's own
                    matcher.fit(pairs)
                self._matcher = matcher
            else:
                self._matcher = None
        self._listing = list(listing)
        self._guesser = None
        self._revision = revision
        return self._matcher

    def _back_guesser(self) -> BackGuesser:
        """The back guesser of the stored samples at the matcher's revision, made on the
        first guess asked for after a change, not at every lesson: built over every
        stored view, it took 12 ms at 1,000 objects x 4 views and 71 ms at 5,000, which
        the first recognition after each lesson would otherwise wait for."""
        if self._guesser is None:
            listing = self._listing
            missing = [i for i, _ in listing if i not in self._appearances]
            if missing:                 # samples the matcher did not read (it skipped them)
                self._read_samples(missing)
            present = {i for i, _ in listing}
            self._appearances = {i: a for i, a in self._appearances.items() if i in present}
            self._guesser = BackGuesser([(n, self._appearances.get(i)) for i, n in listing])
        return self._guesser

    def _load(self, ids):
        """(name, Features) for the sample ``ids`` (the new ones, read once)."""
        ids = list(ids)
        if not ids:
            return []
        got = self._read_samples(ids)
        return [(got[i].name, got[i].features) for i in ids]

    def _read_samples(self, ids) -> dict:
        """The samples ``ids`` by id, each one's appearance remembered (None: none kept,
        or the sample is gone), so that no sample is read for it twice."""
        wanted = set(ids)
        got = {s.id: s for s in self._store.samples(since=min(wanted) - 1) if s.id in wanted}
        for i in wanted:
            sample = got.get(i)
            self._appearances[i] = (Appearance.from_dict(sample.view.get("appearance"))
                                    if sample is not None else None)
        return got

    def _with_back_guess(self, recognition: Recognition, looked_at,
                         seen: Appearance | None = None) -> Recognition:
        """``recognition`` with the back guess for a view no instance matched;
        ``looked_at``: (frame, region, features) of the view, or None (no guess); ``seen``
        its appearance, where already taken."""
        if recognition.name is not None or looked_at is None:
            return recognition
        guesser = self._back_guesser()
        if not len(guesser):
            return recognition
        guess = guesser.guess(seen if seen is not None else appearance(*looked_at))
        return replace(recognition, back_guess=guess) if guess is not None else recognition

    def predict(self, features: Features, looked_at=None) -> Recognition:
        """The recognition of one region's features; with ``looked_at`` (frame, region,
        features) a view the matcher would refuse is named where its weak matches and its
        appearance agree on one taught name (``ObjectMatcher.predict``'s ``agreeing``), and
        an unknown verdict also gets the back guess."""
        matcher = self._fitted()
        if matcher is None:
            return Recognition(ranked=(), verdict="unknown")
        if looked_at is None or not isinstance(matcher, ObjectMatcher):
            return self._with_back_guess(matcher.predict(features), looked_at)
        seen = appearance(*looked_at)
        recognition = matcher.predict(
            features, agreeing=lambda: self._back_guesser().agreeing(seen))
        return self._with_back_guess(recognition, looked_at, seen)

    def predict_frames(self, frames: Sequence[Features], looked_at=None) -> Recognition:
        """One recognition from several frames of the same object (mean score per name);
        ``looked_at`` as for ``predict`` (the latest frame's region)."""
        matcher = self._fitted()
        if matcher is None:
            return Recognition(ranked=(), verdict="unknown")
        return self._with_back_guess(matcher.predict_frames(list(frames)), looked_at)

    def see(self, view, back_guess: bool = False) -> list[SeenObject]:
        """Every region of ``view`` with its recognition, left to right; with
        ``back_guess`` an unknown region also gets the back guess (6-12 ms a region, so
        only where an answer says it: "what is this" about one object)."""
        seen = []
        floor = min_keypoints()
        frame = getattr(view, "frame", None)
        for i, (region, features) in enumerate(view_regions(view)):
            looked_at = (frame, region, features) if back_guess else None
            recognition = (self.predict(features, looked_at)
                           if len(features) >= floor else None)
            seen.append(SeenObject(i, region, features, recognition,
                                   _centre(region), frame))
        return seen


class StoreRelations:
    """The relation model of a KnowledgeStore's relation samples, refitted on change.

    Every taught sample also teaches its counterpart ("left of" <-> "right of"), as
    perception.relations.samples_with_counterparts does (thesis section 6.1).
    """

    def __init__(self, store, model_factory: Callable[[], Any] | None = None) -> None:
        self._store = store
        self._factory = model_factory
        self._model = None
        self._landmarks: dict[str, int] = {}
        self._counterparts: dict[str, str] = {}     # relations.tsv, read at each refit
        self._lessons: list[tuple[str, tuple]] = []  # (relation, vector) of every sample
        self._revision: int | None = None

    def _refit(self) -> None:
        revision = self._store.revision
        if revision == self._revision:
            return
        self._model = None
        samples = self._store.relation_samples()
        self._lessons = [(s.relation, tuple(s.vector)) for s in samples]
        self._landmarks = {}
        for s in samples:
            self._landmarks[s.landmark] = self._landmarks.get(s.landmark, 0) + 1
        if samples:
            self._counterparts = load_counterparts()
            X, y = samples_with_counterparts(samples, self._counterparts)
            factory = RelationModel if self._factory is None else self._factory
            self._model = factory().fit(X, y)
        self._revision = revision

    @property
    def known(self) -> bool:
        self._refit()
        return self._model is not None

    def probability(self, relation: str, vector: tuple[float, float, float]) -> float | None:
        """P(``relation``) for one target - landmark vector; None for a relation the
        model was never taught (nor its counterpart)."""
        import numpy as np

        self._refit()
        if self._model is None:
            return None
        classes = [str(c) for c in self._model.classes_]
        if relation not in classes:
            return None
        proba = self._model.predict_proba(np.asarray(vector, dtype=float).reshape(1, 3))[0]
        return float(proba[classes.index(relation)])

    def opposite(self, relation: str, vector: tuple[float, float, float],
                 share: float) -> str | None:
        """The counterpart of ``relation`` when the model of the lessons so far prefers it
        for ``vector`` by ``share`` of the pair (``opposite_preferred``), else None."""
        self._refit()
        if self._model is None:
            return None
        return opposite_preferred(self._model, relation, vector, self._counterparts, share)

    def other_side(self, relation: str, vector: tuple[float, float, float],
                   margin_mm: float, lessons: int) -> str | None:
        """The counterpart of ``relation`` when the earlier lessons of the pair put it on
        the other side of ``vector`` (``side_against_lessons``), else None."""
        self._refit()
        if self._model is None:
            return None
        return side_against_lessons(self._lessons, relation, vector, self._counterparts,
                                    margin_mm, lessons)

    def describe(self, objects: Sequence[tuple[str, tuple[float, float, float]]],
                 focus: str | None = None) -> tuple[str, str, str]:
        """(target, relation, landmark) for the named centres; call only when known."""
        self._refit()
        target, relation, landmark = describe_relation(list(objects), self._model, focus=focus,
                                              landmark_counts=self._landmarks)
        return (str(target), str(relation), str(landmark))


class Presentation:
    """The recent views of one object being presented (turned, moved) in front of the camera.

    A view continues the presentation when its central region still looks like the last
    one (SIFT similarity above ``continues_above``: consecutive frames of one object share
    many features, another object shares almost none); an empty view or a different object
    starts over. Learning stores a few diverse views of it (perception.views.select_views),
    so one presentation covers more than one side; recognition averages its last frames.
    """

    def __init__(self, max_views: int = 30, continues_above: float = 0.05) -> None:
        if max_views < 1:
            raise ValueError("max_views must be at least 1")
        self.max_views = max_views
        self.continues_above = continues_above
        self.views: list = []

    def add(self, view) -> None:
        index = central_index(view)
        if index is None:
            self.views = []
            return
        if self.views and view is self.views[-1]:
            return                            # the same view handed over again
        if self.views and not self._continues(self.views[-1], view, index):
            self.views = []
        self.views = (self.views + [view])[-self.max_views:]

    def clear(self) -> None:
        self.views = []

    def _continues(self, last, view, index: int) -> bool:
        if len(last.regions) != len(view.regions):
            return False
        last_index = central_index(last)
        return similarity(last.features[last_index], view.features[index]) >= self.continues_above


def central_views(views: Sequence, floor: int) -> list[tuple[Any, int]]:
    """(view, index of its central region) of every view whose central region has enough
    detail, in order (``central_features`` are their features)."""
    out = []
    for view in views:
        index = central_index(view)
        if index is not None and len(view.features[index]) >= floor:
            out.append((view, index))
    return out


def central_features(views: Sequence, floor: int) -> list[Features]:
    """Features of the central region of every view with enough detail, in order."""
    return [view.features[index] for view, index in central_views(views, floor)]
