"""Fitting a sentence to a template: which words fill which slot, and at what cost.

A word-level edit distance in which a slot marker of the template takes a run of the
sentence's words. Fixed words cost nothing when they match, one unit when they are
missing, extra or replaced (politeness words such as "please" and "kindly" less); a slot
costs nothing, except that a {relation} slot must be one known relation (collapsed into a
single token beforehand) or a phrase that starts with a preposition (a relation not taught
yet), and no other slot may swallow a known relation. The cheapest way through gives the
slot spans; cost over the template's fixed words says how loosely the sentence fits. The
words the fit skipped or replaced are kept (``Fit.skipped``): a preposition skipped before
a slot makes its name the object of another phrase ("i said to my daughter", see doubt.py).

This is the slot half of hassil's fuzzy matching (templates with slot runs, closest
template wins); the intent half is the classifier in ``model.py``. Tried and dropped:
taking a name from the noun chunk nearest the end of the sentence (wrong for "forget the
cup on the table please" and for every two-name intent).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from kille_voice.nlu.names import PHRASE_ENDS
from kille_voice.nlu.templates import MARKERS

RELATION_MARK = "\x00"                # prefix of a token that stands for a known relation
MAX_SLOT_WORDS = 8
MAX_NEW_RELATION_WORDS = 5
SUBSTITUTE = 1.0
MISSING = 1.0
EXTRA = 1.0
# Words a tutor adds to any command without changing it: cheap to skip.
POLITE = frozenset("please kindly just now actually really so okay ok well then maybe um uh "
                   "erm hmm oh hey again".split())
EXTRA_POLITE = 0.3
NEW_RELATION = 0.5                    # a relation not taught yet is a weaker reading
# A known relation left out of the reading is a phrase ignored, not one word: "the apple
# and the banana are near each other" is not a merge.
SKIPPED_RELATION = 2.0
PREPOSITIONS = frozenset(
    "above below under over on in inside into onto at beside behind near next between "
    "underneath beneath outside around against across left right far close to before "
    "after among along amid beyond upon within atop by".split())
_INF = float("inf")
# How ``align`` reached a cell, besides a slot's start: a word matched or replaced, a
# template word missing, a sentence word extra, or not at all.
_DIAGONAL, _MISSING, _EXTRA, _NOWHERE = -1, -2, -3, -4


@dataclass(frozen=True)
class Fit:
    cost: float                       # missing, extra and replaced words, and command
                                      # words inside slots
    spans: dict                       # slot name -> (start, end) word indices
    fixed_words: int
    # Indices of the sentence's words the fit skipped or replaced (not a template word's
    # match, not in a slot): "to" in "i said to my daughter" fitted to "i said {object}".
    skipped: frozenset = frozenset()

    @property
    def looseness(self) -> float:
        """Cost per fixed word of the template (0 = the sentence is the template)."""
        return self.cost / (self.fixed_words + 1)


# A word that the commands themselves use ("forget", "you", "is") is unlikely to be part of
# a name, so a slot that takes one pays a little: "would you kindly forget the kettle" fits
# "forget {object}" with the kettle as the name, not with "you kindly forget the kettle".
COMMAND_WORD_IN_SLOT = 1.0
# Past one of these a slot's words are a relative clause or a prepositional phrase ("the
# cup that i bought"), which the name leaves out, so they cost nothing.
CLAUSE_STARTS = PHRASE_ENDS - frozenset("i you we he she they please now again too here "
                                        "there not".split())


def _slot_cost(marker: str, words: list[str], start: int, end: int,
               command_words: frozenset[str], has_relation: bool | None = None) -> float:
    if has_relation is None:
        has_relation = any(w.startswith(RELATION_MARK) for w in words[start:end])
    if marker == "{relation}":
        if end - start == 1 and has_relation:
            return 0.0
        if (not has_relation and end - start <= MAX_NEW_RELATION_WORDS
                and words[start] in PREPOSITIONS):
            return NEW_RELATION
        return _INF
    if has_relation:
        return _INF
    if marker == "{any}":
        return 0.001 * (end - start)
    penalty = 0.0
    for k in range(start, end):
        word = words[k]
        if k > start and word in CLAUSE_STARTS:
            break                     # a relative clause or prepositional phrase follows
        if word in command_words or word in POLITE:
            penalty += COMMAND_WORD_IN_SLOT
    return 0.001 * (end - start) + penalty


@lru_cache(maxsize=8192)
def _template_shape(template: tuple[str, ...]) -> tuple[tuple[bool, ...], int]:
    """Which tokens of ``template`` are slots, and how many are fixed words (worked out
    once per template, not per fit)."""
    is_slot = tuple(t in MARKERS for t in template)
    return is_slot, is_slot.count(False)


def align(words: list[str], template: tuple[str, ...],
          command_words: frozenset[str] = frozenset(),
          slot_cache: dict | None = None, above: float | None = None) -> Fit | None:
    """The cheapest fit of ``words`` to ``template``; None when there is none.

    ``command_words``: words that cost something inside a slot (see COMMAND_WORD_IN_SLOT).
    ``slot_cache``: a dict kept across the templates tried on one sentence (with the same
    command words), so each slot cost is worked out once.
    ``above``: None as well once the fit is sure to cost more than this (every step adds a
    cost of 0 or more, so no cell of a column is cheaper than the cheapest of the one before,
    and the fit costs at least the cheapest cell of any column).
    """
    n, m = len(words), len(template)
    # Per word, what skipping or replacing it costs (looked up, not recomputed per cell).
    is_relation = [w.startswith(RELATION_MARK) for w in words]
    extra_cost = [EXTRA_POLITE if w in POLITE else SKIPPED_RELATION
                  if r else EXTRA for w, r in zip(words, is_relation)]
    replace_cost = [SKIPPED_RELATION if r else SUBSTITUTE for r in is_relation]
    # Relations among the first k words: whether a slot's words hold one, without a scan.
    relations_before = [0]
    for r in is_relation:
        relations_before.append(relations_before[-1] + r)
    if slot_cache is None:
        slot_cache = {}
    # The table is filled column by column (template token by token; each cell needs only
    # its own column and the one before, so the cells are the same as row by row); the
    # cheapest cost of each cell is also its edit cost (the same sums, in the same order).
    is_slot, fixed = _template_shape(template)
    first = [0.0]
    for i in range(n):
        first.append(first[-1] + extra_cost[i])
    columns = [first]
    # How each cell was reached: a slot's start (0 or more) or one of the steps below.
    steps: list[list[int]] = [[_NOWHERE] + [_EXTRA] * n]
    for j in range(1, m + 1):
        token = template[j - 1]
        previous = columns[-1]
        column = [_INF] * (n + 1)
        step_of = [_NOWHERE] * (n + 1)
        if is_slot[j - 1]:
            # Per end of the slot, its possible starts (nearest first) and finite costs:
            # worked out once per sentence and slot kind, shared by every template tried.
            choices = slot_cache.get(token)
            if choices is None:
                choices = slot_cache[token] = [
                    [(start, extra)
                     for start in range(i - 1, max(-1, i - MAX_SLOT_WORDS - 1), -1)
                     for extra in (_slot_cost(token, words, start, i, command_words,
                                              relations_before[i] > relations_before[start]),)
                     if extra < _INF]
                    for i in range(n + 1)]
            for i in range(n + 1):
                best, step = _INF, _NOWHERE
                for start, extra in choices[i]:
                    c = previous[start] + extra
                    if c < best:
                        best, step = c, start
                if i > 0:
                    c = column[i - 1] + extra_cost[i - 1]
                    if c < best:
                        best, step = c, _EXTRA
                column[i], step_of[i] = best, step
        else:
            if previous[0] < _INF:
                column[0], step_of[0] = previous[0] + MISSING, _MISSING
            for i in range(1, n + 1):
                best = previous[i - 1] + (0.0 if words[i - 1] == token else replace_cost[i - 1])
                step = _DIAGONAL if best < _INF else _NOWHERE
                c = previous[i] + MISSING
                if c < best:
                    best, step = c, _MISSING
                c = column[i - 1] + extra_cost[i - 1]
                if c < best:
                    best, step = c, _EXTRA
                column[i], step_of[i] = best, step
        if above is not None and min(column) > above:
            return None
        columns.append(column)
        steps.append(step_of)
    if columns[m][n] == _INF:
        return None
    spans: dict[str, tuple[int, int]] = {}
    skipped: set[int] = set()
    i, j = n, m
    while (i, j) != (0, 0):
        step = steps[j][i]
        if step >= 0:
            # Walking backwards: a slot named twice keeps its first place in the sentence.
            spans[template[j - 1][1:-1]] = (step, i)
            i, j = step, j - 1
        elif step == _DIAGONAL:
            if words[i - 1] != template[j - 1]:
                skipped.add(i - 1)
            i, j = i - 1, j - 1
        elif step == _MISSING:
            j -= 1
        elif step == _EXTRA:
            skipped.add(i - 1)
            i -= 1
        else:
            return None
    return Fit(columns[m][n], spans, fixed, frozenset(skipped))
