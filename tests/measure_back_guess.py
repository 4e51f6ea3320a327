"""Would a size-and-shape guess name the backs of taught objects (issue 14.1, 135-225 degrees)?

The rotation protocol teaches each object one presentation (-60..+60 degrees); at 135-225
degrees the instance matcher mostly answers "unknown", since the backs share no texture
with the front. A box or cylinder turned 180 degrees fills the same space, so its view at
yaw + 180 has the width, height, depth extent and shape of the stored view at yaw. The
rule measured here, for a view the matcher calls unknown: the taught name whose nearest
*stored view* (not its combined description) is within a distance of the view, by

    width_weight * |log width ratio| + |log height ratio|
        + depth_weight * |log ratio of (depth + 30 mm)|,

the shapes equal (box / cylinder / other), guessed as "perhaps the X, seen from a side I
have not been shown". Its second form also asks the stored view's colours to overlap the
view's (hue x saturation histograms of the region, intersection at least a share); its
third, the agent's (``perception.describe.BackGuessSettings``), also asks their main
colours to agree: the commonest hue of each, give or take one bin, covers at least a
share of the other's pixels (``describe.dominant_hue_shares``). Here the colour of the
stored views is measured on the presentation's own frames; the agent keeps it in each
sample's view metadata (``perception.describe.Appearance``) and applies the settings
picked here, and ``eval objects --protocol rotation`` counts it (``backs``,
``unknown.*.back_guessed``). Both renderers paint every face of an object from one hue
family (synthetic: the name's base hue; studio: the kind's colour family, with panels of
other colours), so this form is checked against that, not against real packaging.

A guess counts right when its name is the object shown, as the category protocol counts
its hedged answers; a guess for a never-taught object counts as naming it (the protocol's
``unknown.left_out`` and ``unknown.one_taught`` variants, the same taught sets).

    python tests/measure_back_guess.py [--tune] [--keep DIR]

renders the held-out rotation datasets (studio seeds 0, 4 and 5, synthetic seeds 2 and 3;
with ``--tune`` the tuning ones too, with ``--second`` the second tuning sets, studio seeds
8-10 and synthetic 5-6, with ``--third`` the third, studio seeds 11-14 and synthetic 7-8; 1-2 minutes each on 2 cores; ``--keep DIR`` keeps them
and reuses what is there), then prints, per dataset and rule, the backs, 45/90/270/315 and
never-taught figures without and with the guess (``left_out`` and ``one_taught``: named by
the matcher or guessed; ``*_guessed``: by the guess alone). ``--tune`` picks each form's
rule on synthetic seeds 0-1 and studio seeds 1-3 (the matcher's own tuning sets): for the
first two the most backs (mean share over the two renderers) with never-taught views
guessed or named at most 3 per 80 (left_out) and 3 per 720 (one_taught) on average per
set; for the third the most backs with no never-taught view guessed, at the rule and at
its grid neighbours along max_distance and min_dominant_share (``tune_dominant``, which
also prints the trade-off). Without it, the rules it picked (``PICKED``) are scored.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from kille_voice.eval.dataset import (TEST_ANGLES, ObjectDataset,  # noqa: E402
                                      SyntheticSettings, write_synthetic_dataset)
from kille_voice.eval.objects import Observation, ProjectRecogniser  # noqa: E402
from kille_voice.messages import Features  # noqa: E402
from kille_voice.perception.describe import (Description, colour_histogram as  # noqa: E402
                                             region_colour_counts, describe_points,
                                             dominant_hue_shares)
from kille_voice.perception.pipeline import Perceiver  # noqa: E402
from kille_voice.perception.views import select_view_indices  # noqa: E402
from kille_voice.sources.studio import write_dataset  # noqa: E402

TUNING = (("synthetic", 0), ("synthetic", 1), ("studio", 1), ("studio", 2), ("studio", 3))
# studio 0 and 4, synthetic 2: scored once for the colour form and once for the dominant
# form; studio 5 and synthetic 3 were first rendered to score the dominant form, once
HELD_OUT = (("studio", 0), ("studio", 4), ("synthetic", 2), ("studio", 5), ("synthetic", 3))
# rendered for the never-taught refusal (issue 14): the first tuning sets guess no
# never-taught view, so the main colours' share (0.35 -> 0.4) was chosen on these
TUNING2 = (("studio", 8), ("studio", 9), ("studio", 10), ("synthetic", 5), ("synthetic", 6))
# rendered for the never-taught refusal's next round (h14b, --third): on them every rule
# that refuses the second sets' 2 never-taught guesses loses 14 or more of the 360 backs of
# all three tuning sets (BackGuessSettings unchanged; MatcherSettings.very_unlike_check_below
# says what was tried)
TUNING3 = (("studio", 11), ("studio", 12), ("studio", 13), ("studio", 14), ("synthetic", 7),
           ("synthetic", 8))
BACKS, GOAL = (135, 180, 225), (45, 90, 270, 315)


@dataclass(frozen=True)
class Rule:
    """Guess the nearest stored view's name within ``max_distance`` (shapes equal); with
    ``min_colour_overlap``, only stored views whose colour histogram shares at least that
    much with the view's count; with ``min_dominant_share``, only those whose commonest hue
    and the view's each cover at least that share of the other's pixels
    (``describe.dominant_hue_shares``)."""

    max_distance: float
    width_weight: float
    depth_weight: float
    min_colour_overlap: float | None = None
    min_dominant_share: float | None = None

    def guess(self, compared: "Comparison | None") -> str | None:
        if compared is None:
            return None
        distance = (self.width_weight * compared.width + compared.height
                    + self.depth_weight * compared.depth)
        near = compared.same_shape & (distance <= self.max_distance)
        if self.min_colour_overlap is not None:
            near &= compared.overlap >= self.min_colour_overlap
        if self.min_dominant_share is not None:
            near &= compared.dominant >= self.min_dominant_share
        if not near.any():
            return None
        # the nearest; on a tie the first name in order, as min over (distance, name)
        return min((float(distance[i]), compared.names[i]) for i in np.nonzero(near)[0])[1]


@dataclass(frozen=True, eq=False)
class Comparison:
    """A view against every stored view of the taught names, computed once per view so that
    a grid of rules is cheap: |log ratios| of width, height and (depth + 30 mm), whether the
    shapes are equal, the colour overlap and the dominant-hue share (1 where either view has
    no colour, so that it is judged by size and shape alone)."""

    names: tuple[str, ...]
    same_shape: np.ndarray
    width: np.ndarray
    height: np.ndarray
    depth: np.ndarray
    overlap: np.ndarray
    dominant: np.ndarray

    @classmethod
    def of(cls, view: "Seen", stored: dict[str, list["Seen"]]) -> "Comparison | None":
        if view.description is None:
            return None
        pairs = [(name, s) for name, views in stored.items() for s in views]

        def ratios(size) -> np.ndarray:
            return np.array([abs(math.log(max(size(view.description), 1.0)
                                          / max(size(s.description), 1.0))) for _, s in pairs])
        dominant = [1.0 if view.colour is None or s.colour is None
                    else float(dominant_hue_shares(view.colour, s.colour[None, :])[0])
                    for _, s in pairs]
        return cls(tuple(n for n, _ in pairs),
                   np.array([s.description.shape == view.description.shape for _, s in pairs],
                            bool),
                   ratios(lambda d: d.width_mm), ratios(lambda d: d.height_mm),
                   ratios(lambda d: d.depth_mm + 30.0),
                   np.array([colour_overlap(view.colour, s.colour) for _, s in pairs]),
                   np.array(dominant))


@dataclass(frozen=True, eq=False)
class Seen:
    """What one view gives the rule: its description and its colour histogram."""

    features: object
    description: Description | None
    colour: np.ndarray | None


def colour_histogram(frame, mask: np.ndarray) -> np.ndarray | None:
    """Hue (18 bins) x saturation (4 bins) of the mask's pixels, shrunk by 3 pixels as
    ``describe.region_colour`` does, as shares summing to 1 (None for no pixels): the
    agent's own ``describe.colour_histogram`` counts, as shares."""
    counts = region_colour_counts(frame, mask)
    return None if counts is None else counts / counts.sum()


def colour_overlap(a: np.ndarray | None, b: np.ndarray | None) -> float:
    """Histogram intersection (1: the same colours); 1 when either is unknown, so a view
    without colour is judged by size and shape alone."""
    if a is None or b is None:
        return 1.0
    return float(np.minimum(a, b).sum())


@dataclass(frozen=True)
class Answer:
    shown: str
    angle: int
    named: str | None                 # the matcher's verdict (None: unknown)
    view: Seen
    stored: dict                      # taught name -> its stored views (Seen)
    compared: Comparison | None       # the view against those stored views


def record(dataset: ObjectDataset) -> dict[str, list[Answer]]:
    """The matcher's verdicts on the protocol's test views, and on the never-taught
    variants' (each object left out in turn; one object taught in turn)."""
    perceiver = Perceiver()
    names = dataset.objects

    def look(name: str, view: str) -> Seen:      # the frame itself is not kept
        frame = dataset.frame(name, view)
        scene = perceiver.perceive(frame)
        index = scene.focus()
        if index is None:
            return Seen(Features.empty(), None, None)
        features = scene.features[index]
        return Seen(features, describe_points(features.points_mm) if len(features) else None,
                    colour_histogram(frame, scene.regions[index].mask))
    turns = {n: [look(n, v) for v in dataset.series(n, "turn")] for n in names}
    tests = {(n, a): look(n, f"yaw{a:03d}") for n in names for a in TEST_ANGLES}

    def run(taught, shown) -> list[Answer]:
        cv2.setRNGSeed(0)          # the protocol's own FLANN trees
        recogniser = ProjectRecogniser()
        stored = {}
        for n in taught:
            presentation = [Observation(None, s.features) for s in turns[n]]
            recogniser.teach(n, presentation)     # stores select_views(presentation)
            stored[n] = [turns[n][i] for i in select_view_indices(presentation)
                         if turns[n][i].description is not None]
        return [Answer(n, a, recogniser.recognise(Observation(None, tests[(n, a)].features)).name,
                       tests[(n, a)], stored, Comparison.of(tests[(n, a)], stored))
                for n in shown for a in TEST_ANGLES]

    return {"protocol": run(names, names),
            "left_out": [x for left in names
                         for x in run([n for n in names if n != left], [left])],
            "one_taught": [x for only in names
                           for x in run([only], [n for n in names if n != only])]}


def score(answers: dict[str, list[Answer]], rule: Rule | None) -> dict[str, tuple[int, int]]:
    """Backs and 45/90/270/315 right; for the never-taught variants the views given a name
    by the matcher or the guess (``left_out``, ``one_taught``) and of them the guess's alone
    (``*_guessed``: what the rule can change)."""
    def said(a: Answer) -> str | None:
        if a.named is not None or rule is None:
            return a.named
        return rule.guess(a.compared)
    out = {}
    for label, angles in (("backs", BACKS), ("goal", GOAL)):
        views = [a for a in answers["protocol"] if a.angle in angles]
        out[label] = (sum(said(a) == a.shown for a in views), len(views))
    for variant in ("left_out", "one_taught"):
        views = answers[variant]
        out[variant] = (sum(said(a) is not None for a in views), len(views))
        out[f"{variant}_guessed"] = (sum(a.named is None and said(a) is not None
                                         for a in views), len(views))
    return out


def _line(figures: dict[str, tuple[int, int]]) -> str:
    return ", ".join(f"{k} {h}/{n}" for k, (h, n) in figures.items())


def load(generator: str, seed: int, keep: Path) -> ObjectDataset:
    root = keep / f"{generator}{seed}"
    if any(root.glob("*/yaw000.rgb.png")):      # kept from an earlier run
        return ObjectDataset.open(root)
    if generator == "studio":
        return ObjectDataset.open(write_dataset(root, "rotation", seed=seed))
    return write_synthetic_dataset(root, SyntheticSettings(protocols=("rotation",), seed=seed))


SIZE_ONLY_GRID = [Rule(limit, width, depth) for width, depth, limit in itertools.product(
    (0.5, 1.0), (0.0, 0.25, 0.5),
    (0.03, 0.035, 0.04, 0.045, 0.05, 0.055, 0.06, 0.065, 0.07, 0.075, 0.08))]
COLOUR_GRID = [Rule(limit, width, depth, overlap)
               for width, depth, limit, overlap in itertools.product(
                   (0.5, 1.0), (0.0, 0.25), (0.1, 0.15, 0.2, 0.25, 0.3), (0.2, 0.3, 0.4, 0.5))]
# The dominant form's grid, by axis; its pick must guess no never-taught view on the tuning
# sets, at the rule and at its neighbours along the two thresholds that trade backs
# against strangers (max_distance and min_dominant_share), so that it is not a lone zero.
DOMINANT_AXES = {"max_distance": (0.1, 0.15, 0.2, 0.25, 0.3), "width_weight": (0.5, 1.0),
                 "min_colour_overlap": (0.0, 0.2, 0.3, 0.4),
                 "min_dominant_share": (0.0, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5)}
DOMINANT_NEIGHBOURS = ("max_distance", "min_dominant_share")
# What --tune picks from each grid (the defaults, so that a run without it scores them);
# the last is the agent's describe.BackGuessSettings: the third with the main colours'
# share raised on the second tuning sets (--second; describe.BackGuessSettings says why).
PICKED = (Rule(0.05, 0.5, 0.25), Rule(0.25, 1.0, 0.0, 0.3), Rule(0.25, 1.0, 0.0, 0.3, 0.35),
          Rule(0.25, 1.0, 0.0, 0.3, 0.4))


def _by_generator(recorded: dict, rule: Rule) -> dict[str, list[dict]]:
    by_generator: dict[str, list] = {}
    for (generator, _), answers in recorded.items():
        by_generator.setdefault(generator, []).append(score(answers, rule))
    return by_generator


def _backs_share(by_generator: dict[str, list[dict]]) -> float:
    """The backs right, as the mean of the two renderers' shares."""
    shares = [sum(f["backs"][0] for f in figures) / sum(f["backs"][1] for f in figures)
              for figures in by_generator.values()]
    return sum(shares) / len(shares)


def tune(recorded: dict, grid: list[Rule]) -> Rule:
    """The rule of ``grid`` with the most backs (mean share of the two renderers) that
    guesses or names at most 3 never-taught views per set in both variants."""
    best = None
    for rule in grid:
        by_generator = _by_generator(recorded, rule)
        allowed = True
        for figures in by_generator.values():
            sets = len(figures)
            allowed &= sum(f["left_out"][0] for f in figures) <= 3 * sets
            allowed &= sum(f["one_taught"][0] for f in figures) <= 3 * sets
        mean = _backs_share(by_generator)
        if allowed and (best is None or mean > best[0]):
            best = (mean, rule)
    if best is None:
        raise SystemExit("no rule keeps never-taught views at 3 per set on the tuning sets")
    return best[1]


def tune_dominant(recorded: dict) -> Rule:
    """The rule of ``DOMINANT_AXES`` with the most backs (mean share of the two renderers)
    whose guess names no never-taught view on the tuning sets (either variant), nor does
    the guess of any neighbour along ``DOMINANT_NEIGHBOURS``; on a tie the first in grid
    order. Prints the trade-off: the most backs per number of never-taught guesses."""
    names = list(DOMINANT_AXES)
    figures = {}
    for index in itertools.product(*(range(len(DOMINANT_AXES[n])) for n in names)):
        values = {n: DOMINANT_AXES[n][i] for n, i in zip(names, index)}
        rule = Rule(values["max_distance"], values["width_weight"], 0.0,
                    values["min_colour_overlap"], values["min_dominant_share"])
        by_generator = _by_generator(recorded, rule)
        guessed = sum(f["left_out_guessed"][0] + f["one_taught_guessed"][0]
                      for fs in by_generator.values() for f in fs)
        figures[index] = (rule, _backs_share(by_generator), guessed)

    def neighbours(index):
        for axis in (names.index(n) for n in DOMINANT_NEIGHBOURS):
            for step in (-1, 1):
                moved = list(index)
                moved[axis] += step
                if 0 <= moved[axis] < len(DOMINANT_AXES[names[axis]]):
                    yield tuple(moved)
    curve: dict[int, tuple[float, Rule]] = {}
    for rule, share, guessed in figures.values():
        if guessed not in curve or share > curve[guessed][0]:
            curve[guessed] = (share, rule)
    for guessed in sorted(curve)[:6]:
        share, rule = curve[guessed]
        print(f"  trade-off on the tuning sets: {guessed} never-taught views guessed, "
              f"backs {share:.3f} ({rule})")
    best = None
    for index, (rule, share, guessed) in figures.items():
        if guessed == 0 and all(figures[n][2] == 0 for n in neighbours(index)):
            if best is None or share > best[0]:
                best = (share, rule)
    if best is None:
        raise SystemExit("no rule of the dominant grid guesses no never-taught view on the "
                         "tuning sets with its neighbours")
    return best[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tune", action="store_true")
    parser.add_argument("--keep", type=Path)
    parser.add_argument("--second", action="store_true",
                        help="also the second tuning sets (studio 8-10, synthetic 5-6)")
    parser.add_argument("--third", action="store_true",
                        help="also the third tuning sets (studio 11-14, synthetic 7-8)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="kille-back-guess-") as tmp:
        keep = args.keep or Path(tmp)
        sets = (TUNING + HELD_OUT) if args.tune else HELD_OUT
        sets = sets + (TUNING2 if args.second else ()) + (TUNING3 if args.third else ())
        recorded = {}
        for generator, seed in sets:
            recorded[(generator, seed)] = record(load(generator, seed, keep))
            print(f"recorded {generator} seed {seed}", file=sys.stderr, flush=True)
    rules = list(PICKED)
    if args.tune:
        tuning = {k: v for k, v in recorded.items() if k in TUNING}
        rules = [tune(tuning, SIZE_ONLY_GRID), tune(tuning, COLOUR_GRID),
                 tune_dominant(tuning)]
    for rule in rules:
        print(f"rule: {rule}")
        for (generator, seed), answers in recorded.items():
            role = ("tuning" if (generator, seed) in TUNING else
                    "second tuning" if (generator, seed) in TUNING2 else
                    "third tuning" if (generator, seed) in TUNING3 else "held out")
            print(f"  {generator} seed {seed} ({role}): today {_line(score(answers, None))}; "
                  f"with the guess {_line(score(answers, rule))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
