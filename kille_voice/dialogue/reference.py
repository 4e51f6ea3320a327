"""Which object is meant, when several are in view (issue 12 B).

"This is a cup" with a cup and a book in view names one of them. The policy names the
only region it does not know yet, or the one already known under that name; when that
leaves more than one candidate it asks "Which one do you mean - the left one or the right
one?" and this module reads the answer ("the left one", "the one on the right", "the
middle one", "the bigger one", "the other one").

It also remembers which region got which name in the current scene (``SceneNames``), so a
region is never stored under two names in one scene without asking. A scene is the run
of views with the same number of regions; a region is the same one when its centre stays
within ``same_region_mm`` (objects on a table do not move between two turns; a tutor who
moves one starts, in effect, a new scene for it).

Tried and dropped: pointing by the central region alone (the thesis's "object in focus").
With two objects placed symmetrically it picked one at random, and both names ended up on
the same region, so neither was recognised afterwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

from kille_voice.dialogue.replies import phrase
from kille_voice.perception.views import similarity

WHICH = ("left", "right", "middle", "bigger", "smaller", "other")


def left_to_right(regions: Sequence[Any]) -> list[int]:
    """Indices of ``regions`` ordered by the horizontal centre of their boxes."""
    return sorted(range(len(regions)), key=lambda i: regions[i].bbox[0] + regions[i].bbox[2] / 2)


def position_word(rank: int, count: int) -> str:
    """'the left one', 'the middle one', 'the right one', 'the 2nd one from the left'."""
    if count <= 1:
        return phrase("position_only")
    if rank == 0:
        return phrase("position_left")
    if rank == count - 1:
        return phrase("position_right")
    if count == 3:
        return phrase("position_middle")
    return phrase("position_nth", nth=_ordinal(rank + 1))


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def metric_size(region: Any) -> float:
    """Pixel area times depth squared: proportional to the area in mm^2 the region covers,
    so a near small object is not "bigger" than a far large one."""
    z = float(region.centroid_mm[2])
    if not math.isfinite(z) or z <= 0:
        return float(region.area)
    return float(region.area) * z * z


def resolve(which: str, regions: Sequence[Any], candidates: Sequence[int],
            named_last: int | None) -> int | None:
    """The index ``which`` picks among ``regions`` (None: it does not pick exactly one).

    ``candidates``: the indices that can be meant (enough detail to learn from).
    ``named_last``: the region named most recently in this scene ("the other one" is
    then the candidate that is not it).
    """
    order = [i for i in left_to_right(regions) if i in candidates]
    if not order:
        return None
    if which == "left":
        return order[0]
    if which == "right":
        return order[-1]
    if which == "middle":
        return order[len(order) // 2] if len(order) % 2 == 1 and len(order) >= 3 else None
    if which in ("bigger", "smaller"):
        sizes = sorted(order, key=lambda i: metric_size(regions[i]), reverse=which == "bigger")
        if len(sizes) >= 2 and metric_size(regions[sizes[0]]) == metric_size(regions[sizes[1]]):
            return None
        return sizes[0]
    if which == "other":
        others = [i for i in order if i != named_last]
        return others[0] if named_last is not None and len(others) == 1 else None
    return None


def choice_question(regions: Sequence[Any], candidates: Sequence[int]) -> str:
    """"Which one do you mean - the left one or the right one?" over the candidates."""
    order = left_to_right(regions)
    words = [position_word(order.index(i), len(order)) for i in order if i in candidates]
    if len(words) > 3:
        words = words[:2] + [phrase("position_others")]
    return phrase("which_one", options=" or ".join([", ".join(words[:-1]), words[-1]])
                  if len(words) > 1 else words[0])


@dataclass
class SceneNames:
    """Names given to regions of the current scene.

    A region is the one named before when its centre is within ``same_region_mm`` of it
    AND its SIFT features still look alike (``perception.views.similarity`` at least
    ``same_object_above``, the threshold ``Presentation`` uses for "the same object"): a
    different object put down in the same place is not taken for the named one.
    """

    same_region_mm: float = 60.0
    same_object_above: float = 0.05
    regions: int = 0
    named: list[tuple[tuple[float, float, float], Any, str]] = field(default_factory=list)

    def follow(self, view) -> None:
        """Start a new scene when the number of regions changes (or nothing is in view)."""
        count = len(view.regions) if view is not None else 0
        if count != self.regions:
            self.regions = count
            self.named = []

    def name_of(self, region: Any, features: Any) -> str | None:
        found = self._find(_centre(region), features)
        return None if found is None else self.named[found][2]

    def remember(self, centre: Sequence[float], features: Any, name: str) -> None:
        """``name`` for the region at ``centre``; the latest naming goes last ("the other
        one" is measured from it)."""
        centre = tuple(float(v) for v in centre)
        found = self._find(centre, features)
        if found is not None:
            del self.named[found]
        self.named.append((centre, features, name))

    def forget(self, centre: Sequence[float], features: Any) -> None:
        found = self._find(tuple(float(v) for v in centre), features)
        if found is not None:
            del self.named[found]

    def forget_name(self, name: str) -> None:
        """A name forgotten, merged or renamed: its regions are unnamed again."""
        self.named = [entry for entry in self.named if entry[2] != name]

    def last_named(self, view) -> int | None:
        """Index in ``view`` of the region named most recently in this scene."""
        if not self.named:
            return None
        centre, features, _ = self.named[-1]
        for i, (region, seen) in enumerate(zip(view.regions, view.features)):
            if self._same(centre, features, _centre(region), seen):
                return i
        return None

    def _find(self, centre, features) -> int | None:
        for k, (c, f, _) in enumerate(self.named):
            if self._same(c, f, centre, features):
                return k
        return None

    def _same(self, centre_a, features_a, centre_b, features_b) -> bool:
        if _distance(centre_a, centre_b) > self.same_region_mm:
            return False
        return similarity(features_a, features_b) >= self.same_object_above


def _centre(region: Any) -> tuple[float, float, float]:
    x, y, z = region.centroid_mm
    return (float(x), float(y), float(z))


def _distance(a, b) -> float:
    d = math.dist(a, b)
    return d if math.isfinite(d) else math.inf
