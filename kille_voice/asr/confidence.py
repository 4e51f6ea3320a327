"""A recogniser confidence that carries over to voices it was not calibrated on (issue 13.2).

The grammar path's acoustic score per frame says as much about the voice and the channel as
about whether the sentence fits: a voice the model scores low is refused even when its
decode is right. Here the score is normalised by a speaker-independent reference computed
on the same audio: PocketSphinx's all-phone search (an unconstrained phone loop, uniform
phone transitions), whose best path fits any speech about as well as the voice allows. The
normalised score is the difference of the two per frame, in the log domain (log of their
likelihood ratio): near the phone loop when the sentence fits, far below it when the grammar
forced other words (or noise) onto a sentence. The voice moves both scores together and
largely cancels.

Three bands (``band``): ``high`` is accepted; ``middle`` is accepted with
``Utterance.unsure`` (the dialogue asks "Did you say ...?"); ``low`` is refused, and the
refused sentence is kept as the engine's ``last_candidate`` with its ``last_scores``.

``calibrate_bands`` fits the two thresholds on some voice families; ``cross_validate``
fits them with one family held out at a time and scores that family (``bench asr``).

Measured (``kille-voice bench asr``; tuned and scored as said beside each figure):
- the absolute score per frame with a centre fitted on the espeak-ng fixtures (the gate
  before this one): fitted on all families, it keeps about as many right sentences as the
  normalised score (192 vs 195 of 279), but its threshold is not stable across families
  (fitted with one family held out it moves between -24.6 and -27.1, the normalised one
  between -14.95 and -15.0, held there by one whistle; -16.44..-15.91 since the retry
  change below), and scored on held-out families it keeps fewer right
  sentences (espeak 74 vs 90 of 152, flite 47 vs 48 of 63, festival 56 vs 56 of 64);
  with its shipped centre it let 11 of 36 off-grammar sentences and 1 of 5 non-speech
  clips of the new voices through. Kept as ``normalised_gate=False``.
- the phone loop with PocketSphinx's phone language model (en-us-phone.lm.bin) as the
  reference: 66 instead of 70 of the 88 fixture sentences kept at 1 of 12 off-grammar
  (both fitted and scored on the espeak-ng fixtures). Dropped.
- the lattice posterior of the best path (``Hypothesis.prob``): no threshold on it keeps a
  single fixture sentence with at most 1 in 10 off-grammar sentences through; forced
  sentences get posteriors as high as right ones (a small grammar leaves few competing
  paths). Dropped.
- the same difference per frame of *speech* (the frames the phone loop puts on phones, not
  on SIL), so that an endpointed take and its file, which differ in silence only, score
  alike (issue 18): they then fall on the same side of the fitted threshold for 30 of 30
  clean fixtures (23 of 30 per frame of input), but the bands keep 91 instead of 194 of 279
  right sentences (fitted on all families; a whistle scores like speech once its silence no
  longer dilutes it, and no sentence under it may pass). Over speech frames plus a fixed
  allowance of K frames, as if every input had the same silence: 120 (K=60), 136 (K=150)
  of 279, file and take agreeing on 28-29 of 30. Dropped; the file/microphone gap stays
  (tests/test_capture.py keeps it as a strict xfail).
- N-best agreement was not tried here; the engine already searches the 10 best paths for
  a whole sentence, and N-best voting on intents gained 1 of 88 earlier (sphinx_engine.py).
- Why the gate fell below the plain decoder held out (espeak-ng 89 vs 94 of 152, festival
  56 vs 57 of 64): every fold's refuse_below was pinned at -15.0 by one whistle that the
  unpadded retry's N-best fallback made "the middle one" (-15.02); the sentences lost were
  right decodes refused between -15.0 and -22 (``bench asr``: ``against_plain``). The retry
  now takes no N-best path. Re-checked after that, on the same folds (fitted on the two
  other families, scored on the third), and dropped because no variant kept every family
  at or above the plain decoder within the off-grammar goal: the score per frame of speech
  (espeak-ng 75 of 152; with a 100-frame allowance 94, but 3 of 24 off-grammar through);
  a second term beside the score, its weight fitted on the training families (the speech
  frames per phone of the sentence, the phone loop's edit distance to the sentence's
  pronunciation, N-best agreement, the absolute score): weights chosen by an inner
  leave-one-family-out fell to 0 or let 3 of 12 festival off-grammar through. One logistic
  regression (this score and frames per phone) met every goal on the decodes before the
  retry change and not after it (flite 46 of 63, plain 47); picked among 18 variants by
  their held-out figures, it would be tuned on them.
- The score per frame of speech once more (issue 18's file/microphone gap), the speech now
  the grammar path's own (its first word's first frame to its last word's last frame)
  plus a fixed allowance of K frames: (grammar path - phone loop, over the whole input) /
  (speech + K). Over the silence the two paths differ by next to nothing (both put it on
  the silence model: a file's total difference minus its take's, same sentence, median 5
  for clean clips and 82 for noisy ones, on totals near -3,000), so only the denominator
  depended on how much silence there was. On the same decodes, bands refitted by
  calibrate_bands each time, files against the same 279 + 48 + 15 clips played through
  capture.utterances (``bench endpoint``'s takes): K=0 keeps 185 of 279 files right (per
  frame of input 203); K=60, the engine's own padding and also the best K fitted on all
  families, keeps 207 files and 212 takes right (203 and 188), and 27 of the 30 clean
  fixtures come out as their file does (26); 0 of 15 non-speech either way. Held out by
  family (``bench asr``, K=60, bands fitted on the two other families), against the shipped
  gate's: right espeak-ng 100 of 152 (96), festival 58 of 64 (57), flite 47 of 63 (47), but
  asked about first 37 / 23 / 20 (12 / 25 / 17); wrong acted on unasked 14 / 1 / 1 (18 / 1 /
  1); off-grammar 3 of 24 (2), 0 of 12 (2), 1 of 12 (1); non-speech 0; no wrong name stored
  unasked and none of the 222 new names stored as a known one. With K fitted beside the
  bands on the two other families (K 140 / 50 / 60): 103 / 58 / 47 right, 15 / 1 / 1 acted
  on wrongly, off-grammar 3 / 0 / 1. Every K from 60 to 200 lets a third espeak-ng
  off-grammar sentence through ("this soup is too hot" as "this is the book", at K=60 0.06
  over its fold's refusal); only K=50 keeps every fold at or under the shipped gate, and
  choosing it by these held-out figures would tune on them. The words' own frames alone
  (the pauses between them left out) do the same: K=60 100 / 58 / 47 right, off-grammar 3
  / 0 / 1; K fitted beside the bands 106 / 58 / 47, off-grammar 3 / 0 / 1 (K=40 and 50
  keep every fold, 60 to 200 do not). Not in: off-grammar through rises in the espeak-ng
  fold, over the 1-in-10 goal. Nor would it make tests/test_capture.py pass: in-03a's take
  decodes as "it is an apple" (its file as "this is an apple"), so that gap is the
  decode's as well as the score's.
- Without PocketSphinx's lattice (issue 18's latency; ``SphinxSettings.lattice`` off): the
  Viterbi path's score in place of the lattice's rescored one, and ``word_fit`` (a word's
  acoustic score over its frames against the phone loop's over the same frames, per frame)
  through ``fit_word_logistic`` in place of the lattice's word posteriors. The bands,
  refitted with each family held out (``bench asr``), kept espeak-ng 93 instead of 96 of
  152 right (the plain decoder 94) and acted on 2 instead of 1 flite wrong decodes; the
  word fit tells right names from wrong ones far better than the posterior (fitted with a
  family held out it let 0/0/3 of 37/66/63 wrong names (espeak-ng/festival/flite) through
  unasked, the posterior 24/28/36 of 33/58/56) but asked about 28 of 30 right espeak-ng
  names. Kept as an option; figures in sphinx_engine.py.
- A name confidence for the engine with its lattice (rule 1, issues 12/13.2/18), tried on
  the "this is a NAME" decodes of ``bench asr``'s clips (fixtures, voices, new_names; 176
  with word fits: right/wrong espeak-ng 27/30, festival 8/56, flite 5/50), every logistic
  fitted on two families and scored on the third, as right names asked / wrong names not
  asked under ``confirm_below`` (goal: at most 1 wrong, at most 1 in 5 right):
  the posterior as run 3/27, 24/30 | 0/8, 28/56 | 0/5, 35/50; the word fit 25/27, 0/30 |
  3/8, 0/56 | 0/5, 4/50; the name's fit minus the other words' of the same sentence
  ("this is a": frame-weighted) 27/27, 0/30 | 8/8, 2/56 | 5/5, 0/50; with the posterior as
  a second feature 24/27, 1/30 | 7/8, 2/56 | 5/5, 1/50. Of 23 variants (the other words'
  median, best, longer-than-0.1 s words, the sentence's normalised score; each alone, with
  the posterior, or beside the fit with free weights; classes weighted or not), the one an
  inner leave-one-family-out on the two training families chose scored 20/27, 1/30
  (espeak-ng), 8/8, 1/56 (festival), 5/5, 2/50 (flite). The same voice's other accepted
  decodes as the reference (the median fit of their words: a session's history) moved the
  medians most (right/wrong -2.2/-15.7, -2.5/-22.2, 4.9/-22.0) and scored 19/27, 0/30 |
  4/8, 3/56 | 0/5, 1/50. No feature meets the goal even with its cut tuned on the scored
  family itself (at most 1 wrong through: espeak-ng asks 12 of 27 right names at best):
  right espeak-ng names fit as badly as wrong ones of the other voices, and the carrier's
  few short words ("a" 6-12 frames, -20..-88 per frame) fit too unevenly to say what the
  voice can do. The same on the lattice-free decodes (pure acoustic fits): the fit 28/30,
  0/37 | 3/8, 0/66 | 0/5, 3/63, name minus carrier 30/30, 0/37 | 8/8, 2/66 | 5/5, 0/63.
  The lattice's segments are no acoustic score either: their ``ascore`` is the link's
  acoustic plus language score, the next filler's penalty folded in, shifted by
  SENSCR_SHIFT ("book": -1178 = -893 acoustic - 26 language - 259 for the silence after
  it), so the last word fits 7-11 per frame worse than on the Viterbi path, by a language
  score that grows with the names taught. What keeps rule 1 with the lattice is the
  sentence's band: of these decodes 0 / 0 / 1 (right) were sure for a storing intent, the
  rest asked "Did you say 'this is a ...'?" or refused, so no wrong name was stored without
  a question (``name_check_by_family``'s ``wrong_stored_unasked``; new_names:
  ``wrong_known_stored`` 0 of 222). Nothing changed in the engine.
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence

import numpy as np

HIGH, MIDDLE, LOW = "high", "middle", "low"
# Intents whose sentence writes a name into the store: they are sure only over a stricter
# threshold (``sure_above_storing``), since a wrong one is stored without a question.
STORING_INTENTS = ("learn", "relabel", "merge", "rename")


def normalised_score(grammar_per_frame: float, phone_loop_per_frame: float) -> float:
    """The grammar path's score against the phone loop's on the same frames (log ratio)."""
    return grammar_per_frame - phone_loop_per_frame


def word_fit(acoustic: float, first: int, last: int,
             loop_segments: Sequence[tuple[int, int, float]]) -> float | None:
    """A word's acoustic log score over its frames ``first``..``last`` against the phone
    loop's over the same frames, per frame (the normalised score of one word). A loop phone
    that only overlaps the word counts with its share of frames; None when the loop covers
    none of them."""
    frames = last - first + 1
    if frames <= 0:
        return None
    reference, covered = 0.0, 0
    for start, end, score in loop_segments:
        overlap = min(end, last) - max(start, first) + 1
        if overlap > 0 and end >= start:
            reference += score * overlap / (end - start + 1)
            covered += overlap
    if covered < frames:
        return None
    return (acoustic - reference) / frames


def band(score: float, refuse_below: float, sure_above: float) -> str:
    """``low`` under ``refuse_below``; ``high`` at or over ``sure_above``; else ``middle``."""
    if score < refuse_below:
        return LOW
    return HIGH if score >= sure_above else MIDDLE


def _cuts(scores: Sequence[float]) -> list[float]:
    ordered = sorted(set(scores))
    if not ordered:
        return [0.0]
    return ([ordered[0] - 1.0] + [(a + b) / 2 for a, b in zip(ordered, ordered[1:])]
            + [ordered[-1] + 1.0])


def calibrate_bands(samples: Iterable[dict], max_off_grammar_rate: float = 0.10,
                    max_sure_error_rate: float = 0.05) -> tuple[float, float]:
    """(refuse_below, sure_above) fitted on ``samples``: dicts with ``kind``
    ("in_grammar", "off_grammar", "non_speech"), ``score`` (normalised, or None when no
    sentence came out) and ``correct`` (the candidate has the right intent and slots).

    refuse_below keeps the most correct sentences while at most ``max_off_grammar_rate``
    of the off-grammar sentences (rounded down) and no non-speech pass; of equally good
    cuts, the middle one. sure_above is the lowest cut over which at most
    ``max_sure_error_rate`` of what passes is wrong (an off-grammar sentence or a wrong
    decode): below it, the dialogue asks first.
    """
    samples = [s for s in samples if s.get("score") is not None or s["kind"] == "off_grammar"]
    scored = [s for s in samples if s.get("score") is not None]
    n_off = sum(s["kind"] == "off_grammar" for s in samples)
    allowed = int(max_off_grammar_rate * n_off + 1e-9)
    cuts = _cuts([s["score"] for s in scored])
    best: list[float] = []
    best_kept = -1
    for cut in cuts:
        passed = [s for s in scored if s["score"] >= cut]
        if (sum(s["kind"] == "off_grammar" for s in passed) > allowed
                or any(s["kind"] == "non_speech" for s in passed)):
            continue
        kept = sum(s["kind"] == "in_grammar" and s["correct"] for s in passed)
        if kept > best_kept:
            best, best_kept = [cut], kept
        elif kept == best_kept:
            best.append(cut)
    refuse_below = best[len(best) // 2] if best else cuts[-1]
    sure_above = cuts[-1]
    for cut in cuts:
        if cut < refuse_below:
            continue
        passed = [s for s in scored if s["score"] >= cut]
        wrong = sum(not (s["kind"] == "in_grammar" and s["correct"]) for s in passed)
        if not passed or wrong <= max_sure_error_rate * len(passed):
            sure_above = cut
            break
    return refuse_below, max(sure_above, refuse_below)


def outcome(samples: Iterable[dict], refuse_below: float, sure_above: float) -> dict:
    """What the bands do to ``samples``, counted as the dialogue acts on them.

    A sentence at or over ``sure_above`` is acted on at once. One in the middle band is
    unsure: when its sample's ``asks`` is true (the default) the dialogue asks "Did you say
    ...?" first, so a right one is right after one confirmation (the tutor's "yes") and a
    wrong one costs a turn ("no") but does nothing; when ``asks`` is false (a question, which
    dialogue/confirm.py answers at once) it is acted on at once like a sure one.
    ``correct_accepted`` counts every right sentence that passes, of which
    ``correct_at_once`` without a question and ``correct_after_confirmation`` after one;
    ``wrong_accepted`` every wrong decode that passes, of which ``wrong_acted`` is acted on
    without a question; ``off_grammar_accepted`` likewise, of which ``off_grammar_acted``."""
    samples = list(samples)
    ins = [s for s in samples if s["kind"] == "in_grammar"]
    off = [s for s in samples if s["kind"] == "off_grammar"]
    non = [s for s in samples if s["kind"] == "non_speech"]

    def passes(s):
        return s.get("score") is not None and s["score"] >= refuse_below

    def asked(s):
        return s["score"] < sure_above and s.get("asks", True)

    right = [s for s in ins if s["correct"] and passes(s)]
    wrong = [s for s in ins if not s["correct"] and passes(s)]
    return {"refuse_below": round(refuse_below, 3), "sure_above": round(sure_above, 3),
            "in_grammar_files": len(ins), "correct_accepted": len(right),
            "correct_unsure": sum(s["score"] < sure_above for s in right),
            "correct_at_once": sum(not asked(s) for s in right),
            "correct_after_confirmation": sum(asked(s) for s in right),
            "intent_slot_accuracy": round(len(right) / len(ins), 4) if ins else None,
            "wrong_accepted": len(wrong), "wrong_acted": sum(not asked(s) for s in wrong),
            "off_grammar_accepted": sum(passes(s) for s in off), "off_grammar_files": len(off),
            "off_grammar_acted": sum(passes(s) and not asked(s) for s in off),
            "non_speech_accepted": sum(passes(s) for s in non), "non_speech_files": len(non)}


def cross_validate(samples: Sequence[dict], families: Sequence[str] | None = None) -> dict:
    """Leave one voice family out: fit the bands on the others, score the held-out one.
    Non-speech belongs to no family and is scored in every fold."""
    if families is None:
        families = sorted({s["family"] for s in samples if s.get("family")})
    folds = {}
    for held in families:
        fit = [s for s in samples if s.get("family") not in (held, None)
               or s["kind"] == "non_speech"]
        test = [s for s in samples if s.get("family") == held or s["kind"] == "non_speech"]
        if not any(s["kind"] == "in_grammar" for s in fit):
            continue
        refuse_below, sure_above = calibrate_bands(fit)
        folds[held] = {"fitted_on": sorted({s["family"] for s in fit if s.get("family")}),
                       "test": outcome(test, refuse_below, sure_above)}
    return folds


def fit_word_logistic(fits: Sequence[float], right: Sequence[bool]) -> tuple[float, float]:
    """(centre, scale) of the logistic regression P(right) = 1 / (1 + exp(-(fit - centre) /
    scale)) of whether a heard name was the name said on its words' ``word_fit``, by
    Newton's method (a tiny ridge keeps it finite when the classes do not overlap)."""
    x = np.asarray(fits, dtype=float)
    y = np.asarray(right, dtype=float)
    if len(x) < 2 or y.min() == y.max():
        raise ValueError("fitting a word confidence needs both right and wrong names")
    design = np.column_stack([x, np.ones_like(x)])
    w = np.zeros(2)
    for _ in range(100):
        p = 1.0 / (1.0 + np.exp(-design @ w))
        gradient = design.T @ (y - p) - 1e-6 * w
        hessian = -(design.T * (p * (1 - p))) @ design - 1e-6 * np.eye(2)
        step = np.linalg.solve(hessian, gradient)
        w = w - step
        if np.abs(step).max() < 1e-9:
            break
    slope, intercept = w
    if slope <= 0:
        raise ValueError("right names do not fit better than wrong ones here")
    return float(-intercept / slope), float(1.0 / slope)


def word_confidence(fit: float | None, centre: float, scale: float) -> float:
    """The 0..1 confidence of a word whose ``word_fit`` is ``fit`` (0.5 without one)."""
    if fit is None:
        return 0.5
    return 1.0 / (1.0 + math.exp(-(fit - centre) / scale))


def cross_validate_names(samples: Sequence[dict], confirm_below: float,
                         families: Sequence[str] | None = None) -> dict:
    """Leave one voice family out for the lattice-free name confidence: fit
    ``fit_word_logistic`` on the other families' "this is a NAME" decodes (dicts with
    ``family``, ``name_fit`` and ``correct``: the name heard was the one said; a new-name
    clip is never correct) and count, on the held-out family, the right names the dialogue
    would still ask about (confidence under ``confirm_below``) and the wrong names it would
    not."""
    usable = [s for s in samples if s.get("family") and s.get("name_fit") is not None]
    if families is None:
        families = sorted({s["family"] for s in usable})
    folds = {}
    for held in families:
        fit = [s for s in usable if s["family"] != held]
        test = [s for s in usable if s["family"] == held]
        try:
            centre, scale = fit_word_logistic([s["name_fit"] for s in fit],
                                              [bool(s["correct"]) for s in fit])
        except ValueError:
            continue
        right = [s for s in test if s["correct"]]
        wrong = [s for s in test if not s["correct"]]
        folds[held] = {
            "centre": round(centre, 3), "scale": round(scale, 3),
            "right": len(right), "wrong": len(wrong),
            "right_asked": sum(word_confidence(s["name_fit"], centre, scale) < confirm_below
                               for s in right),
            "wrong_not_asked": sum(word_confidence(s["name_fit"], centre, scale)
                                   >= confirm_below for s in wrong)}
    return folds
