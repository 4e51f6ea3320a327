"""Object-recognition evaluation: the thesis's measures and its three protocols.

The thesis (section 5.1) judged its recogniser with a score matrix (Table 4: one row per object
shown, one column per object scored) and the *correct–next* measure (section 5.1.2): the score
of the correct object minus the best score of any incorrect one, positive exactly when the
recognition was right. The same two functions compute the thesis's own published tables
(``thesis_tables``) and the protocols here, so the numbers are comparable.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Mapping, Sequence

import cv2
import numpy as np

from kille_voice.eval.dataset import TEST_ANGLES, check_protocol
from kille_voice.messages import Features, Recognition
from kille_voice.perception.describe import BackGuesser, appearance
from kille_voice.perception.match import MatcherSettings, ObjectMatcher, ThesisMatcher
from kille_voice.perception.pipeline import Perceiver
from kille_voice.perception.views import select_views


def correct_next(scores: Mapping[str, float], correct: str) -> float:
    """Score of ``correct`` minus the highest score of any other name (thesis section 5.1.2).

    A name the recogniser did not score counts as 0; with no other name scored the
    correct score itself is returned (nothing competed with it).
    """
    right = float(scores.get(correct, 0.0))
    others = [float(v) for k, v in scores.items() if k != correct]
    return right - max(others, default=0.0)


@dataclass(frozen=True, eq=False)
class ScoreMatrix:
    """Scores in the thesis's Table 4 layout: ``values[i, j]`` = score of ``scored[j]``
    when ``shown[i]`` was shown. ``shown`` names are the correct answers of their rows."""

    shown: tuple[str, ...]
    scored: tuple[str, ...]
    values: np.ndarray

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=float)
        if values.shape != (len(self.shown), len(self.scored)):
            raise ValueError("values must have one row per shown and one column per scored name")
        object.__setattr__(self, "shown", tuple(self.shown))
        object.__setattr__(self, "scored", tuple(self.scored))
        object.__setattr__(self, "values", values)

    @classmethod
    def from_rows(cls, rows: Sequence[tuple[str, Mapping[str, float]]],
                  scored: Sequence[str]) -> "ScoreMatrix":
        """Build from (shown name, {scored name: score}) pairs; unscored names count 0."""
        values = [[float(scores.get(name, 0.0)) for name in scored] for _, scores in rows]
        return cls(tuple(n for n, _ in rows), tuple(scored),
                   np.array(values, dtype=float).reshape(len(rows), len(scored)))

    @classmethod
    def mean(cls, matrices: Sequence["ScoreMatrix"]) -> "ScoreMatrix":
        """Element-wise average of matrices with the same rows and columns (thesis Table 4)."""
        if not matrices:
            raise ValueError("no score matrices to average")
        first = matrices[0]
        for m in matrices[1:]:
            if m.shown != first.shown or m.scored != first.scored:
                raise ValueError("score matrices to average must have the same rows and columns")
        return cls(first.shown, first.scored, np.mean([m.values for m in matrices], axis=0))

    def row(self, i: int) -> dict[str, float]:
        return {name: float(v) for name, v in zip(self.scored, self.values[i])}

    def correct_next(self) -> list[float]:
        """Correct–next of every row, in row order."""
        return [correct_next(self.row(i), name) for i, name in enumerate(self.shown)]

    def recognised(self) -> list[str]:
        """The best-scoring name of every row (the thesis's bold-face cell); "" when
        nothing scored above zero."""
        return [self.scored[int(np.argmax(row))] if len(row) and row.max() > 0 else ""
                for row in self.values]

    def correct_count(self) -> int:
        """Rows whose correct name strictly beats every other name (correct–next > 0)."""
        return sum(1 for cn in self.correct_next() if cn > 0)

    def accuracy(self) -> float:
        return self.correct_count() / len(self.shown) if self.shown else 0.0

    def row_averages(self) -> list[float]:
        """Mean score of each row (the 'average' column of thesis Table 5)."""
        return [float(np.mean(r)) if len(r) else 0.0 for r in self.values]

    def to_dict(self) -> dict:
        return {"shown": list(self.shown), "scored": list(self.scored),
                "values": [[round(float(v), 6) for v in r] for r in self.values]}

    def to_markdown(self, digits: int = 3) -> str:
        """The matrix as a Markdown table; the correct cell is underlined, the best in bold."""
        lines = ["| shown \\ scored | " + " | ".join(self.scored) + " |",
                 "|---|" + "---|" * len(self.scored)]
        best = self.recognised()
        for i, name in enumerate(self.shown):
            cells = []
            for j, col in enumerate(self.scored):
                text = f"{self.values[i, j]:.{digits}f}"
                if col == name:
                    text = f"<u>{text}</u>"
                if col == best[i]:
                    text = f"**{text}**"
                cells.append(text)
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        return "\n".join(lines)


# --- recognisers under test ---------------------------------------------------------------
#
# A recogniser is taught with a *presentation* (the frames of one teaching act: a single
# frame in the baseline protocol, a few seconds of the object turning in the rotation one)
# and scores one test view. Each wraps a matcher from kille_voice.perception.match and
# refits it lazily, only when it is asked to score after being taught something new.


@dataclass(frozen=True, eq=False)
class Observation:
    """One view of an object as the recognisers see it: the frame and the object's features
    (and its appearance, what the back guess compares: kept when the frame is let go)."""

    frame: object          # kille_voice.frames.Frame
    features: object       # kille_voice.messages.Features of the object's region
    appearance: object = None   # perception.describe.Appearance, or None


def _scores(recognition) -> dict[str, float]:
    return {s.name: float(s.score) for s in recognition.ranked}


class _TaughtRecogniser:
    """Samples taught so far and a matcher fitted on them when first needed."""

    def __init__(self) -> None:
        self._samples: list[tuple[str, object]] = []
        self._matcher = None

    def _new_matcher(self):
        raise NotImplementedError

    def _store(self, name: str, features) -> None:
        self._samples.extend((name, f) for f in features if len(f))
        self._matcher = None

    def samples(self) -> int:
        return len(self._samples)

    def fresh(self) -> "_TaughtRecogniser":
        """A recogniser of the same kind and settings that has been taught nothing."""
        raise NotImplementedError

    def recognise(self, observation: Observation):
        if not self._samples:
            return Recognition(ranked=(), verdict="unknown")
        if self._matcher is None:
            self._matcher = self._new_matcher().fit(self._samples)
        return self._matcher.predict(observation.features)


class ThesisRecogniser(_TaughtRecogniser):
    """The thesis's Algorithm 1 (``ThesisMatcher``), taught one frame or every frame.

    ``frames="one"`` learns the middle frame of a presentation (the object facing the
    camera, as the thesis's tutors showed it); ``frames="all"`` learns every frame of it as a
    separate sample, the obvious way to feed the thesis algorithm a turning object.
    """

    def __init__(self, frames: str = "one") -> None:
        if frames not in ("one", "all"):
            raise ValueError("frames must be 'one' or 'all'")
        super().__init__()
        self.frames = frames
        self.label = "thesis" if frames == "one" else "thesis-all-frames"

    def _new_matcher(self):
        return ThesisMatcher()

    def fresh(self) -> "ThesisRecogniser":
        return ThesisRecogniser(self.frames)

    def teach(self, name: str, presentation: Sequence[Observation]) -> None:
        chosen = presentation if self.frames == "all" else [presentation[len(presentation) // 2]]
        self._store(name, [o.features for o in chosen])


# --- protocols ----------------------------------------------------------------------------

GOAL_ANGLES = (45, 90, 270, 315)     # the rotation goal: these four views together
ROTATION_GOAL = 0.85
BACK_ANGLES = (135, 180, 225)        # the backs: the second goal, >= 50% of them
BACKS_GOAL = 0.5


@dataclass(frozen=True, eq=False)
class RecogniserResult:
    """One recogniser's score matrices, one per condition (round, angle or variant)."""

    label: str
    matrices: Mapping[str, ScoreMatrix]
    samples: int                        # samples it had stored at the end
    # per condition, the recogniser's verdict for each shown object: a name, or None for
    # "unknown" (ObjectMatcher's calibrated threshold; the thesis's algorithm always answers)
    answers: Mapping[str, tuple] = field(default_factory=dict)
    # per condition, what the recogniser said an unknown view looks like (None: nothing)
    hedges: Mapping[str, tuple] = field(default_factory=dict)
    # per condition, the taught object it guessed an unknown view is, seen from a side it
    # was never shown (Recognition.back_guess; None: no guess)
    back_guesses: Mapping[str, tuple] = field(default_factory=dict)

    def _quads(self, conditions: Sequence[str]) -> list[tuple]:
        """(verdict, hedge, back guess, shown) of every view of ``conditions``."""
        out = []
        for c in conditions:
            answers = self.answers.get(c, ())
            hedges = self.hedges.get(c, ()) or (None,) * len(answers)
            guesses = self.back_guesses.get(c, ()) or (None,) * len(answers)
            out.extend(zip(answers, hedges, guesses, self.matrices[c].shown))
        return out

    def back_guessed_correctly(self, conditions: Sequence[str]) -> float:
        """Share of views named right, or called unknown with a back guess naming the
        right object (tests/measure_back_guess.py's count)."""
        quads = self._quads(conditions)
        return (sum(a == s or (a is None and g == s) for a, _, g, s in quads) / len(quads)
                if quads else 0.0)

    def back_guessed(self, conditions: Sequence[str]) -> tuple[int, int]:
        """(views called unknown with a back guess, of them the right object)."""
        quads = [q for q in self._quads(conditions) if q[0] is None and q[2] is not None]
        return len(quads), sum(g == s for _, _, g, s in quads)

    def said_correctly(self, conditions: Sequence[str]) -> float:
        """Share of views where what the dialogue says names the right object: the name;
        for an unknown view the back guess, or when there is none the kind's hedge."""
        quads = self._quads(conditions)
        return (sum(a == s or (a is None and (g if g is not None else h) == s)
                    for a, h, g, s in quads) / len(quads) if quads else 0.0)

    def hedged_correctly(self, conditions: Sequence[str]) -> float:
        """Share of views named right, or called unknown but "looks like" the right one
        (the category protocol's kind: its test objects are other members of it)."""
        triples = [(a, h, s) for c in conditions
                   for a, h, s in zip(self.answers.get(c, ()), self.hedges.get(c, ()),
                                      self.matrices[c].shown)]
        return (sum(a == s or (a is None and h == s) for a, h, s in triples) / len(triples)
                if triples else 0.0)

    def answered_correctly(self, conditions: Sequence[str]) -> float:
        """Share of views where the recogniser's verdict named the right object."""
        pairs = [(a, s) for c in conditions
                 for a, s in zip(self.answers.get(c, ()), self.matrices[c].shown)]
        return sum(a == s for a, s in pairs) / len(pairs) if pairs else 0.0

    def correct(self, conditions: Sequence[str]) -> tuple[int, int]:
        hits = sum(self.matrices[c].correct_count() for c in conditions)
        return hits, sum(len(self.matrices[c].shown) for c in conditions)

    def accuracy(self, conditions: Sequence[str]) -> float:
        hits, total = self.correct(conditions)
        return hits / total if total else 0.0

    def mean_correct_next(self, conditions: Sequence[str]) -> float:
        values = [v for c in conditions for v in self.matrices[c].correct_next()]
        return float(np.mean(values)) if values else 0.0

    def per_object_correct_next(self, condition: str) -> dict[str, float]:
        m = self.matrices[condition]
        return dict(zip(m.shown, m.correct_next()))


@dataclass(frozen=True, eq=False)
class NeverTaught:
    """Views of objects a recogniser was never taught, and which of them it named anyway.

    ``named`` lists (object shown, view, name answered) for every such view that got a name
    instead of "unknown"; every name it can answer is wrong, since the object shown was not
    among those taught.
    """

    views: int
    named: tuple[tuple[str, str, str], ...]
    # (object shown, view, name guessed) for every such view called unknown but given a
    # back guess ("perhaps it is the book, from a side I haven't seen"): a name too
    back_guessed: tuple[tuple[str, str, str], ...] = ()

    def to_dict(self) -> dict:
        return {"named": len(self.named), "views": self.views,
                "named_as": [{"object": o, "view": v, "answered": a} for o, v, a in self.named],
                "back_guessed": len(self.back_guessed),
                "named_or_back_guessed": len(self.named) + len(self.back_guessed),
                "back_guessed_as": [{"object": o, "view": v, "guessed": g}
                                    for o, v, g in self.back_guessed]}


@dataclass(frozen=True, eq=False)
class UnknownResult:
    """The rotation protocol's never-taught-objects check (issue 14: "unknown objects
    still refused"), on the same presentations and test views as the protocol.

    ``left_out``: each object in turn is left out of the taught set (the others are taught
    their presentations); its test views should all be answered "unknown".
    ``one_taught``: only one object is taught, in turn; the other objects' test views
    should not be named as it (with no other taught object, the matcher has no impostors
    to calibrate its threshold on, so only its floor stands between them and a name).
    """

    recogniser: str
    left_out: NeverTaught
    one_taught: NeverTaught

    def to_dict(self) -> dict:
        return {"recogniser": self.recogniser, "left_out": self.left_out.to_dict(),
                "one_taught": self.one_taught.to_dict()}


def never_taught(recogniser, presentations: Mapping[str, Sequence[Observation]],
                 tests: Mapping[str, Mapping[str, Observation]]) -> UnknownResult:
    """Both never-taught variants for fresh copies of ``recogniser`` (see UnknownResult).

    ``presentations`` are the observations each object is taught from, ``tests`` each
    object's test observations by view; both come from the protocol's own run, so nothing
    is perceived again.
    """
    names = tuple(presentations)

    def named_views(taught: Sequence[str], shown: Sequence[str]) -> tuple[int, list]:
        cv2.setRNGSeed(0)    # each taught set's FLANN trees as a run of its own would build
        r = recogniser.fresh()
        for name in taught:
            r.teach(name, presentations[name])
        views, named, guessed = 0, [], []
        for name in shown:
            for view, obs in tests[name].items():
                recognition = r.recognise(obs)
                answer = recognition.name
                views += 1
                if answer is not None:
                    named.append((name, view, answer))
                elif getattr(recognition, "back_guess", None) is not None:
                    guessed.append((name, view, recognition.back_guess))
        return views, named, guessed

    variants = {}
    for variant, sets in (
            ("left_out", [([n for n in names if n != left], [left]) for left in names]),
            ("one_taught", [([only], [n for n in names if n != only]) for only in names])):
        views, named, guessed = 0, [], []
        for taught, shown in sets:
            v, n, g = named_views(taught, shown)
            views += v
            named += n
            guessed += g
        variants[variant] = NeverTaught(views, tuple(named), tuple(guessed))
    return UnknownResult(recogniser.label, **variants)


@dataclass(frozen=True, eq=False)
class ProtocolResult:
    """Everything one protocol run measured, for every recogniser side by side.

    ``conditions`` are the columns of the thesis's figures (rounds, angles, variants);
    ``scored`` the ones that count towards ``accuracy`` (category: the other objects only,
    its ``baseline`` condition is the trained object itself, for comparison).
    """

    protocol: str
    dataset: str
    objects: tuple[str, ...]
    conditions: tuple[str, ...]
    scored: tuple[str, ...]
    results: Mapping[str, RecogniserResult]     # by label; the first is the project's
    primary: str
    baseline: str
    unknown: UnknownResult | None = None        # rotation: never-taught objects (see there)

    def shown_in(self, condition: str) -> tuple[str, ...]:
        """The objects shown in ``condition`` (one per view)."""
        return self.results[self.primary].matrices[condition].shown

    def condition_key(self, condition: str) -> str:
        """JSON key of a condition: "45" for yaw045, the name itself otherwise."""
        if condition.startswith("yaw"):
            return str(int(condition[3:]))
        return condition

    def _per_object(self, name: str) -> dict:
        def mean_cn(r: RecogniserResult) -> float:
            return float(np.mean([r.per_object_correct_next(c)[name] for c in self.scored]))
        return {
            "correct_next": mean_cn(self.results[self.primary]),
            "baseline_correct_next": mean_cn(self.results[self.baseline]),
            "by_condition": {label: {self.condition_key(c): r.per_object_correct_next(c)[name]
                                     for c in self.conditions}
                             for label, r in self.results.items()},
        }

    def to_dict(self) -> dict:
        primary, baseline = self.results[self.primary], self.results[self.baseline]
        others = [r for label, r in self.results.items() if label not in (self.primary, self.baseline)]
        hits, total = primary.correct(self.scored)
        out: dict = {
            "protocol": self.protocol, "dataset": self.dataset, "objects": list(self.objects),
            "recogniser": self.primary, "baseline_recogniser": self.baseline,
            "accuracy": primary.accuracy(self.scored),
            "baseline_accuracy": baseline.accuracy(self.scored),
            "correct": hits, "total": total,
            "baseline_correct": baseline.correct(self.scored)[0],
            "correct_next": primary.mean_correct_next(self.scored),
            "baseline_correct_next": baseline.mean_correct_next(self.scored),
            # the verdict (a name or "I don't know") was the right name
            "answered_accuracy": primary.answered_correctly(self.scored),
            "baseline_answered_accuracy": baseline.answered_correctly(self.scored),
            # right name, or "I don't know this one; it looks like a <right name>". In the
            # rotation protocol this is no figure for the backs: the same size-and-shape
            # hedge is given to most never-taught objects' views too (65 of 80 left out,
            # studio seed 0); the backs' figure is the back guess's (``backs``,
            # ``back_guess_accuracy``: perception/describe.py's BackGuesser).
            "hedged_accuracy": primary.hedged_correctly(self.scored),
            # right name, or "unknown" with a back guess naming the right object ("perhaps
            # it is the book, from a side I haven't seen"); what the dialogue says (the
            # name, else the back guess, else the kind's hedge) named the right object
            "back_guess_accuracy": primary.back_guessed_correctly(self.scored),
            "back_guessed": primary.back_guessed(self.scored)[0],
            "back_guessed_right": primary.back_guessed(self.scored)[1],
            "said_accuracy": primary.said_correctly(self.scored),
        }
        for r in others:
            out[f"{r.label.replace('-', '_')}_accuracy"] = r.accuracy(self.scored)
        per_key = {"baseline": "per_round", "rotation": "per_angle", "category": "per_variant"}
        per: dict = {}
        for c in self.conditions:
            entry = {"accuracy": primary.accuracy([c]), "baseline_accuracy": baseline.accuracy([c]),
                     "correct_next": primary.mean_correct_next([c]),
                     "baseline_correct_next": baseline.mean_correct_next([c]),
                     "answered_accuracy": primary.answered_correctly([c]),
                     "hedged_accuracy": primary.hedged_correctly([c]),
                     "back_guess_accuracy": primary.back_guessed_correctly([c]),
                     "back_guessed": primary.back_guessed([c])[0],
                     "said_accuracy": primary.said_correctly([c])}
            for r in others:
                entry[f"{r.label.replace('-', '_')}_accuracy"] = r.accuracy([c])
            per[self.condition_key(c)] = entry
        out[per_key[self.protocol]] = per
        out["per_object"] = {name: self._per_object(name) for name in self.objects}
        if self.protocol == "rotation":
            goal = [c for c in self.conditions if int(self.condition_key(c)) in GOAL_ANGLES]
            out["goal"] = {"angles": list(GOAL_ANGLES), "target": ROTATION_GOAL,
                           "accuracy": primary.accuracy(goal),
                           "baseline_accuracy": baseline.accuracy(goal),
                           "answered_accuracy": primary.answered_correctly(goal),
                           "met": primary.accuracy(goal) >= ROTATION_GOAL}
            for r in others:
                out["goal"][f"{r.label.replace('-', '_')}_accuracy"] = r.accuracy(goal)
            backs = [c for c in self.conditions if int(self.condition_key(c)) in BACK_ANGLES]
            views = sum(len(self.shown_in(c)) for c in backs)
            answered = round(primary.answered_correctly(backs) * views)
            with_guess = round(primary.back_guessed_correctly(backs) * views)
            out["backs"] = {"angles": list(BACK_ANGLES), "target": BACKS_GOAL, "views": views,
                            "accuracy": primary.accuracy(backs),
                            "answered": answered, "back_guess_answered": with_guess,
                            "back_guess_accuracy": primary.back_guessed_correctly(backs),
                            "met": primary.back_guessed_correctly(backs) >= BACKS_GOAL}
        if self.unknown is not None:
            out["unknown"] = self.unknown.to_dict()
        if self.protocol == "baseline":
            out["goal"] = {"target": total, "correct": hits, "met": hits == total}
        out["recognisers"] = {
            label: {"samples": r.samples, "accuracy": r.accuracy(self.scored),
                    "matrices": {self.condition_key(c): r.matrices[c].to_dict()
                                 for c in self.conditions}}
            for label, r in self.results.items()}
        return out


def observe(frame, perceiver) -> Observation:
    """The features of the object in focus in ``frame`` (empty when nothing is in the band)
    and its appearance (sizes, shape, colours: what the back guess compares)."""
    view = perceiver.perceive(frame)
    index = view.focus()
    if index is None:
        return Observation(frame, Features.empty())
    features = view.features[index]
    return Observation(frame, features, appearance(frame, view.regions[index], features))


def default_recognisers(protocol: str) -> list:
    recognisers = [ProjectRecogniser(), ThesisRecogniser("one")]
    if protocol == "rotation":
        # the other protocols teach single frames, where "all frames" is the same as "one"
        recognisers.append(ThesisRecogniser("all"))
    return recognisers


def run_protocol(dataset, protocol: str, recognisers: Sequence | None = None,
                 perceiver=None, progress=None, unknown: bool = True) -> ProtocolResult:
    """Run one protocol on an ``ObjectDataset``; ``progress(n)`` is told of every n views done.

    With ``unknown`` the rotation protocol also runs the never-taught check
    (``UnknownResult``) for the first recogniser, on the features it already perceived.
    """
    check_protocol(protocol)
    dataset.check(protocol)
    cv2.setRNGSeed(0)    # FLANN's randomised kd-trees: the same run gives the same numbers
    recognisers = list(recognisers) if recognisers is not None else default_recognisers(protocol)
    perceiver = perceiver or Perceiver()
    step = progress or (lambda n: None)
    names = dataset.objects
    matrices: dict[str, dict[str, ScoreMatrix]] = {r.label: {} for r in recognisers}
    answers: dict[str, dict[str, list]] = {r.label: {} for r in recognisers}
    hedges: dict[str, dict[str, list]] = {r.label: {} for r in recognisers}
    guesses: dict[str, dict[str, list]] = {r.label: {} for r in recognisers}

    # features of every view read, by (object, view): the never-taught check reuses them
    observed: dict[tuple[str, str], Observation] = {}

    def look(name: str, view: str) -> Observation:
        obs = observe(dataset.frame(name, view), perceiver)
        observed[(name, view)] = Observation(None, obs.features, obs.appearance)
        step(1)
        return obs

    def test(condition: str, views: Mapping[str, str]) -> None:
        rows: dict[str, list] = {r.label: [] for r in recognisers}
        for name in names:
            seen = look(name, views[name])
            obs = Observation(None, seen.features, seen.appearance)   # frame no longer needed
            for r in recognisers:
                recognition = r.recognise(obs)
                rows[r.label].append((name, _scores(recognition)))
                # what the agent would say: the name, or "I don't know" below its threshold
                answers[r.label].setdefault(condition, []).append(recognition.name)
                hedges[r.label].setdefault(condition, []).append(
                    getattr(recognition, "looks_like", None))
                guesses[r.label].setdefault(condition, []).append(
                    getattr(recognition, "back_guess", None))
        for r in recognisers:
            matrices[r.label][condition] = ScoreMatrix.from_rows(rows[r.label], names)

    def teach_rounds(test_each_round: bool) -> None:
        for rnd in range(1, 5):
            for name in names:
                obs = look(name, f"round{rnd}")
                for r in recognisers:
                    r.teach(name, [obs])
            if test_each_round:
                test(f"round{rnd}", {n: f"test{rnd}" for n in names})

    if protocol == "baseline":
        teach_rounds(test_each_round=True)
        conditions = scored = tuple(f"round{r}" for r in range(1, 5))
    elif protocol == "category":
        teach_rounds(test_each_round=False)
        test("baseline", {n: "test4" for n in names})
        count = min(len(dataset.series(n, "other")) for n in names)
        variants = tuple(f"other{i}" for i in range(1, count + 1))
        for v in variants:
            test(v, {n: dataset.series(n, "other")[int(v[5:]) - 1] for n in names})
        conditions, scored = ("baseline",) + variants, variants
    else:
        for name in names:
            presentation = [look(name, v) for v in dataset.series(name, "turn")]
            for r in recognisers:
                r.teach(name, presentation)
        conditions = scored = tuple(f"yaw{a:03d}" for a in TEST_ANGLES)
        for c in conditions:
            test(c, {n: c for n in names})
    never = None
    if protocol == "rotation" and unknown:
        never = never_taught(
            recognisers[0],
            {n: [observed[(n, v)] for v in dataset.series(n, "turn")] for n in names},
            {n: {c: observed[(n, c)] for c in conditions} for n in names})
    results = {r.label: RecogniserResult(r.label, matrices[r.label], r.samples(),
                                         {c: tuple(a) for c, a in answers[r.label].items()},
                                         {c: tuple(h) for c, h in hedges[r.label].items()},
                                         {c: tuple(g) for c, g in guesses[r.label].items()})
               for r in recognisers}
    return ProtocolResult(protocol=protocol, dataset=str(dataset.root), objects=tuple(names),
                          conditions=conditions, scored=scored, results=results,
                          primary=recognisers[0].label,
                          baseline=recognisers[1].label if len(recognisers) > 1 else recognisers[0].label,
                          unknown=never)


def protocol_views(dataset, protocol: str) -> int:
    """How many views a protocol run reads (for a progress bar's total)."""
    per_object = {"baseline": 8, "category": 5, "rotation": 8}[protocol]
    total = 0
    for name in dataset.objects:
        total += per_object
        if protocol == "rotation":
            total += len(dataset.series(name, "turn"))
        if protocol == "category":
            total += min(len(dataset.series(n, "other")) for n in dataset.objects)
    return total


class ProjectRecogniser(_TaughtRecogniser):
    """kille-voice's recogniser: views captured automatically from a presentation
    (``kille_voice.perception.views``) and stored as samples of an ``ObjectMatcher``."""

    label = "kille-voice"

    def __init__(self, matcher_settings=None, select_views=None) -> None:
        super().__init__()
        self.matcher_settings = matcher_settings
        self._select = select_views
        # the stored views' appearances, as the agent keeps them in each sample's view
        # metadata; a view without one (no frame, no depth) takes no part in the guess
        self._appearances: list[tuple[str, object]] = []
        self._guesser: BackGuesser | None = None

    def _views(self, presentation: Sequence[Observation]) -> list:
        if len(presentation) == 1:
            return [presentation[0].features]
        if self._select is not None:
            return list(self._select(presentation))
        return list(select_views(presentation))

    def _new_matcher(self):
        return ObjectMatcher(self.matcher_settings or MatcherSettings())

    def fresh(self) -> "ProjectRecogniser":
        return ProjectRecogniser(self.matcher_settings, self._select)

    def teach(self, name: str, presentation: Sequence[Observation]) -> None:
        chosen = self._views(presentation)
        self._store(name, chosen)
        for features in chosen:
            if not len(features):
                continue
            seen = next((o for o in presentation if o.features is features), None)
            if seen is not None and seen.appearance is not None:
                self._appearances.append((name, seen.appearance))
        self._guesser = None

    def recognise(self, observation: Observation):
        if not self._samples:
            return Recognition(ranked=(), verdict="unknown")
        if self._matcher is None:
            self._matcher = self._new_matcher().fit(self._samples)
        if self._guesser is None:
            self._guesser = BackGuesser(self._appearances)
        guesser, seen = self._guesser, observation.appearance
        # a view short of acceptance is named where its appearance agrees with the one
        # name its weak matches support (ObjectMatcher's weak geometry plus appearance)
        recognition = self._matcher.predict(observation.features,
                                            agreeing=lambda: guesser.agreeing(seen))
        if recognition.name is not None or seen is None:
            return recognition
        guess = guesser.guess(seen)
        return replace(recognition, back_guess=guess) if guess is not None else recognition
