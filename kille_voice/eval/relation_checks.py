"""``eval relations --contradictions``: would the agent ask about a relation lesson that
contradicts the tutor's earlier ones, and how often would it ask about an honest one?

A tutor teaches the samples one at a time, in a random order (``orders`` seeded orders).
Before each lesson the relation model is fitted on the lessons so far, with their
counterparts, as the dialogue fits it (``perception.relations.model_from_samples``); the
lesson is then checked twice, as ``opposite_preferred`` checks it (one ``pair_shares``
prediction for both): as taught (an honest lesson: asking about it costs the tutor a "yes")
and with its relation swapped for the counterpart
("to the right of" for "to the left of": a misheard word or a slip, which the store should
not take unasked). Only relations with a distinct counterpart can be contradicted ("near"
never is), so the counts are over those lessons.

Reported per ``share`` (the counterpart's share of the pair's probability from which the
dialogue asks), over every lesson and by how many lessons came before (1-4, 5-16, 17 or
more): a model fitted on one or two lessons is easily sure and easily wrong.

Also per margin and number of lessons of ``perception.relations.side_against_lessons``
(``by_side``: the side the earlier lessons of the pair give, alone and together with the
model at the dialogue's share), and the pair picked the same way (``picked_side``).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.perception.relations import (UntrainedRelationsError, load_counterparts,
                                              model_from_samples, pair_shares,
                                              side_against_lessons)

SHARES = (0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.999)
ORDERS = 20
# The dialogue's share (DialogueSettings.relation_contradiction_share) is the one catching
# the most swapped lessons while asking about at most this share of the honest ones.
MAX_HONEST_ASKED = 0.01
# Lessons taught before the checked one, as (label, first, last) buckets.
BUCKETS = (("1-4", 1, 4), ("5-16", 5, 16), ("17+", 17, 10**9))
# The side check's margins (mm) and numbers of lessons tried (``by_side``).
SIDE_MARGINS = (10.0, 20.0, 30.0, 50.0, 80.0)
SIDE_LESSONS = (1, 2, 3)


def _empty() -> dict[str, int]:
    return {"honest": 0, "honest_asked": 0, "swapped": 0, "swapped_caught": 0}


def contradiction_rates(samples: Sequence[tuple[str, Sequence[float]]],
                        shares: Sequence[float] = SHARES, orders: int = ORDERS,
                        seed: int = 0) -> dict[str, Any]:
    """Counts and rates per share (see the module docstring); ``samples`` are (relation,
    target - landmark vector in mm) pairs."""
    if not 1 <= orders <= 1000:
        raise ValueError("orders must be between 1 and 1000")
    if not all(0.5 < share <= 1.0 for share in shares):
        raise ValueError("every share must lie above 0.5 and at most 1")
    table = load_counterparts()
    counts = {share: {"all": _empty(), **{b: _empty() for b, _, _ in BUCKETS}}
              for share in shares}
    model_share = dialogue_share()
    sides = {(margin, lessons): {kind: {"all": _empty(), **{b: _empty() for b, _, _ in BUCKETS}}
                                 for kind in ("alone", "with_model")}
             for margin in SIDE_MARGINS for lessons in SIDE_LESSONS}
    for order in range(orders):
        index = np.random.default_rng([seed, order]).permutation(len(samples))
        for step in range(1, len(index)):
            relation, vector = samples[int(index[step])]
            opposite = table.get(relation)
            if not opposite or opposite == relation:
                continue
            try:
                model = model_from_samples([samples[int(i)] for i in index[:step]], table)
            except (UntrainedRelationsError, ValueError):
                continue
            bucket = next(b for b, low, high in BUCKETS if low <= step <= high)
            # the lesson as taught and swapped weigh the same pair: one prediction for both
            pair = pair_shares(model, relation, vector, table)
            said_share, opposite_share = pair[1:] if pair is not None else (0.0, 0.0)
            for share in shares:
                asked = opposite_share >= share          # the honest lesson asked about
                caught = said_share >= share             # the swapped one caught
                _count(counts[share], bucket, asked, caught)
            earlier = [samples[int(i)] for i in index[:step]]
            for (margin, lessons), by_kind in sides.items():
                # the lesson as taught, and with its relation swapped for the counterpart
                asked = side_against_lessons(earlier, relation, vector, table, margin,
                                             lessons) is not None
                caught = side_against_lessons(earlier, opposite, vector, table, margin,
                                              lessons) is not None
                _count(by_kind["alone"], bucket, asked, caught)
                _count(by_kind["with_model"], bucket, asked or opposite_share >= model_share,
                       caught or said_share >= model_share)
    result = {"samples": len(samples), "orders": orders, "seed": seed,
              "by_share": {str(share): {key: _with_rates(c) for key, c in by.items()}
                           for share, by in counts.items()}}
    result["picked_share"] = pick_share(result, MAX_HONEST_ASKED)
    result["by_side"] = {f"{margin:g}mm/{lessons}": {
        "margin_mm": margin, "lessons": lessons,
        **{kind: {key: _with_rates(c) for key, c in by.items()} for kind, by in by_kind.items()}}
        for (margin, lessons), by_kind in sides.items()}
    result["picked_side"] = _pick_side(result["by_side"], MAX_HONEST_ASKED)
    settings = DialogueSettings()
    result["dialogue_side"] = f"{settings.relation_side_margin_mm:g}mm/" \
                              f"{settings.relation_side_lessons}"
    return result


def dialogue_share() -> float:
    return DialogueSettings().relation_contradiction_share


def _count(by_bucket: dict, bucket: str, asked: bool, caught: bool) -> None:
    for key in ("all", bucket):
        c = by_bucket[key]
        c["honest"] += 1
        c["honest_asked"] += asked
        c["swapped"] += 1
        c["swapped_caught"] += caught


def _with_rates(c: dict[str, int]) -> dict:
    return {**c, "honest_asked_rate": _rate(c["honest_asked"], c["honest"]),
            "swapped_caught_rate": _rate(c["swapped_caught"], c["swapped"])}


def _pick_side(by_side: dict, max_honest_asked: float) -> str | None:
    """The margin and number of lessons whose side check, with the model, catches the most
    swapped lessons while asking about at most ``max_honest_asked`` of the honest ones; of
    equals the larger margin, then the more lessons (the more careful check)."""
    best = None
    for key, side in by_side.items():
        c = side["with_model"]["all"]
        if c["honest"] and c["honest_asked_rate"] <= max_honest_asked:
            rank = (c["swapped_caught_rate"] or 0.0, side["margin_mm"], side["lessons"])
            if best is None or rank > best[0]:
                best = (rank, key)
    return best[1] if best else None


def _rate(part: int, whole: int) -> float | None:
    return round(part / whole, 4) if whole else None


def pick_share(result: dict[str, Any], max_honest_asked: float) -> float | None:
    """The share catching the most swapped lessons while asking about at most
    ``max_honest_asked`` of the honest ones (over all lessons); the larger share of equals."""
    best: tuple[float, float] | None = None
    for share, by in result["by_share"].items():
        c = by["all"]
        if c["honest"] and c["honest_asked_rate"] <= max_honest_asked:
            key = (c["swapped_caught_rate"] or 0.0, float(share))
            if best is None or key > best:
                best = key
    return best[1] if best else None


def format_contradictions(result: dict[str, Any], source: str) -> str:
    lines = [f"Relation lessons against the earlier ones ({source}: {result['samples']} "
             f"samples, {result['orders']} random orders): honest lessons asked about / "
             "swapped lessons caught"]
    for share, by in result["by_share"].items():
        parts = [f"{key} {c['honest_asked']}/{c['honest']} asked, "
                 f"{c['swapped_caught']}/{c['swapped']} caught" for key, c in by.items()]
        lines.append(f"  share {share}: " + "; ".join(parts))
    for key, side in result["by_side"].items():
        alone, both = side["alone"]["all"], side["with_model"]["all"]
        lines.append(f"  side {key}: alone {alone['honest_asked']}/{alone['honest']} asked, "
                     f"{alone['swapped_caught']}/{alone['swapped']} caught; with the model "
                     f"{both['honest_asked']}/{both['honest']} asked, "
                     f"{both['swapped_caught']}/{both['swapped']} caught")
    lines.append(f"  most caught with at most {MAX_HONEST_ASKED:.0%} of the honest lessons "
                 f"asked about: share {result['picked_share']}, side {result['picked_side']} "
                 f"(the dialogue's: share {dialogue_share()}, side {result['dialogue_side']})")
    return "\n".join(lines)
