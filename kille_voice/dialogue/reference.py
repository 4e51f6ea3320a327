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
    """Names given to regions of the current scene, by the regions' centres (mm)."""

    same_region_mm: float = 60.0
    regions: int = 0
    named: list[tuple[tuple[float, float, float], str]] = field(default_factory=list)

    def follow(self, view) -> None:
        """Start a new scene when the number of regions changes (or nothing is in view)."""
        count = len(view.regions) if view is not None else 0
        if count != self.regions:
            self.regions = count
            self.named = []

    def name_of(self, region: Any) -> str | None:
        found = self._find(region)
        return None if found is None else self.named[found][1]

    def remember(self, region: Any, name: str) -> None:
        self.remember_centre(_centre(region), name)

    def remember_centre(self, centre: Sequence[float], name: str) -> None:
        centre = tuple(float(v) for v in centre)
        found = self._find_centre(centre)
        entry = (centre, name)
        if found is None:
            self.named.append(entry)
        else:
            self.named[found] = entry
            # The latest naming is last: "the other one" is measured from it.
            self.named.append(self.named.pop(found))

    def forget_name(self, name: str) -> None:
        self.named = [(c, n) for c, n in self.named if n != name]

    def last_named(self, regions: Sequence[Any]) -> int | None:
        """Index in ``regions`` of the region named most recently in this scene."""
        if not self.named:
            return None
        centre = self.named[-1][0]
        for i, region in enumerate(regions):
            if _distance(_centre(region), centre) <= self.same_region_mm:
                return i
        return None

    def forget_centre(self, centre: Sequence[float]) -> None:
        found = self._find_centre(tuple(float(v) for v in centre))
        if found is not None:
            del self.named[found]

    def _find(self, region: Any) -> int | None:
        return self._find_centre(_centre(region))

    def _find_centre(self, centre: tuple[float, float, float]) -> int | None:
        for k, (c, _) in enumerate(self.named):
            if _distance(centre, c) <= self.same_region_mm:
                return k
        return None


def _centre(region: Any) -> tuple[float, float, float]:
    x, y, z = region.centroid_mm
    return (float(x), float(y), float(z))


def _distance(a, b) -> float:
    d = math.dist(a, b)
    return d if math.isfinite(d) else math.inf
