"""Scoring one engine over fixture rows, for ``bench asr``, and the sphinx reject gate's
re-calibration (fitted on one half of the sentences, scored on the other).

Kept apart from asr.py so that the adapted-model row (asr_adapted.py) can score its
engines the same way without asr.py and asr_adapted.py importing each other: asr.py
imports both, asr_adapted.py imports this. The names stay importable from
``kille_voice.bench.asr``.
"""

from __future__ import annotations

import time
from pathlib import Path

from kille_voice.audio.wavio import read_wav
from kille_voice.bench.common import ratio
from kille_voice.dialogue.confirm import asks_when_unsure
from kille_voice.dialogue.repair import name_confidence
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.language.grammar import normalize_words

GOALS = {"intent_slot_accuracy_noisy": 0.95, "intent_slot_accuracy_varied": 0.95,
         "non_speech_accepted": 0, "off_grammar_accept_rate": 0.10, "rtf": 0.10}


def bench_engine(engine, grammar, rows: list[dict], directory: Path, engine_for=None) -> dict:
    """Score ``engine`` over ``rows``; ``engine_for(row)``, when given, picks the engine of
    each row instead (the adapted models, one per voice; ``engine`` then describes them)."""
    counts = {k: [0, 0] for k in ("sentence", "intent", "intent_noisy", "intent_clean",
                                  "intent_varied")}
    accepted = {"non_speech": [0, 0], "off_grammar": [0, 0]}
    rejected_in_grammar = 0
    by_voice: dict[str, list[int]] = {}
    decode_s = audio_s = cpu_s = 0.0
    errors = []
    gate_samples: list[dict] = []
    band_samples: list[dict] = []
    families: dict[str, dict[str, int]] = {}
    unsure = 0
    for row in rows:
        pcm = read_wav(directory / row["file"])
        used = engine_for(row) if engine_for is not None else engine
        t0, c0 = time.perf_counter(), time.process_time()
        utterance = used.transcribe(pcm)
        decode_s += time.perf_counter() - t0
        cpu_s += time.process_time() - c0
        audio_s += len(pcm) / 16000
        text = utterance.text
        kind = row["kind"]
        score = getattr(used, "last_scores", {}).get("per_frame")
        candidate = getattr(used, "last_candidate", "")
        if score is not None and candidate:
            gate_samples.append({"file": row["file"], "kind": kind, "score": score,
                                 "fold": _fold(row["file"]),
                                 "correct": kind == "in_grammar" and same_intent_and_slots(
                                     grammar, candidate, row)})
        elif kind in ("in_grammar", "off_grammar"):
            gate_samples.append({"file": row["file"], "kind": kind, "score": None,
                                 "fold": _fold(row["file"]), "correct": False})
        family = family_of(row)
        normalised = getattr(used, "last_scores", {}).get("normalised")
        band_samples.append({"file": row["file"],
                             "kind": kind if kind != "silence" else "non_speech",
                             "family": family, "score": normalised if candidate else None,
                             "absolute": score if candidate else None,
                             "correct": kind == "in_grammar" and bool(candidate)
                             and same_intent_and_slots(grammar, candidate, row),
                             "asks": _asks_when_unsure(grammar, candidate),
                             "accepted": bool(text), "unsure": bool(text) and utterance.unsure,
                             **heard_name(grammar, candidate, utterance,
                                          getattr(used, "last_scores", {})),
                             **({"word_fit": used.last_scores["word_fit"]}
                                if "word_fit" in getattr(used, "last_scores", {}) else {})})
        tally_f = families.setdefault(family or "non-speech", dict.fromkeys(
            ("in_grammar_files", "intent_slot_right", "unsure", "in_grammar_rejected",
             "off_grammar_files", "off_grammar_accepted", "non_speech_files",
             "non_speech_accepted"), 0))
        if kind in ("non_speech", "silence"):
            tally_f["non_speech_files"] += 1
            tally_f["non_speech_accepted"] += bool(text)
        elif kind == "off_grammar":
            tally_f["off_grammar_files"] += 1
            tally_f["off_grammar_accepted"] += bool(text)
        else:
            tally_f["in_grammar_files"] += 1
            tally_f["intent_slot_right"] += same_intent_and_slots(grammar, text, row)
            tally_f["unsure"] += bool(text) and utterance.unsure
            tally_f["in_grammar_rejected"] += not text
            unsure += bool(text) and utterance.unsure
        if kind in ("non_speech", "silence"):
            accepted["non_speech"][0] += bool(text)
            accepted["non_speech"][1] += 1
            continue
        if kind == "off_grammar":
            accepted["off_grammar"][0] += bool(text)
            accepted["off_grammar"][1] += 1
            continue
        same_words = normalize_words(text) == normalize_words(row["text"])
        same_intent = same_intent_and_slots(grammar, text, row)
        rejected_in_grammar += not text
        noisy = row.get("snr_db") is not None
        varied = row.get("voice") != "en-us" or row.get("wpm") != 175
        for key, applies in (("sentence", True), ("intent", True), ("intent_noisy", noisy),
                             ("intent_clean", not noisy), ("intent_varied", varied)):
            if applies:
                counts[key][0] += same_words if key == "sentence" else same_intent
                counts[key][1] += 1
        tally = by_voice.setdefault(str(row.get("voice")), [0, 0])
        tally[0] += same_intent
        tally[1] += 1
        if not same_intent:
            errors.append({"file": row["file"], "expected": row["text"], "heard": text})
    result = {
        "engine": engine.name,
        "description": engine.describe(),
        "in_grammar_files": counts["sentence"][1],
        "sentence_accuracy": ratio(*counts["sentence"]),
        "intent_slot_accuracy": ratio(*counts["intent"]),
        "intent_slot_accuracy_noisy": ratio(*counts["intent_noisy"]),
        "intent_slot_accuracy_clean": ratio(*counts["intent_clean"]),
        "intent_slot_accuracy_varied": ratio(*counts["intent_varied"]),
        "intent_slot_accuracy_by_voice": {v: ratio(*c) for v, c in sorted(by_voice.items())},
        "in_grammar_rejected": rejected_in_grammar,
        "in_grammar_unsure": unsure,
        "by_family": {f: _family_row(t) for f, t in sorted(families.items())},
        "non_speech_accepted": accepted["non_speech"][0],
        "non_speech_files": accepted["non_speech"][1],
        "off_grammar_accepted": accepted["off_grammar"][0],
        "off_grammar_files": accepted["off_grammar"][1],
        "off_grammar_accept_rate": ratio(*accepted["off_grammar"]),
        "rtf": round(decode_s / audio_s, 4) if audio_s else None,
        "rtf_cpu": round(cpu_s / audio_s, 4) if audio_s else None,
        "audio_seconds": round(audio_s, 1),
        "errors": errors,
    }
    if any(x["score"] is not None for x in band_samples):
        result["band_samples"] = band_samples
    settings = getattr(engine, "settings", None)
    if getattr(settings, "score_gate", False) and gate_samples:
        result["gate_calibration"] = gate_report(gate_samples, engine.confidence_centre)
    if settings is not None and hasattr(settings, "min_confidence"):
        result["reject_threshold"] = {k: v for k, v in vars(settings).items()
                                      if k in ("min_confidence", "confidence_scale",
                                               "score_gate", "voicing_gate",
                                               "normalised_gate", "refuse_below",
                                               "sure_above", "sure_above_storing")}
        result["reject_threshold"]["confidence_centre"] = getattr(engine, "confidence_centre",
                                                                  None)
    result["goals_met"] = {
        "intent_slot_accuracy_noisy": (result["intent_slot_accuracy_noisy"] or 0)
        >= GOALS["intent_slot_accuracy_noisy"],
        "intent_slot_accuracy_varied": (result["intent_slot_accuracy_varied"] or 0)
        >= GOALS["intent_slot_accuracy_varied"],
        "non_speech_accepted": result["non_speech_accepted"] <= GOALS["non_speech_accepted"],
        "off_grammar_accept_rate": (result["off_grammar_accept_rate"] or 0)
        <= GOALS["off_grammar_accept_rate"],
        "rtf": (result["rtf"] or 0) < GOALS["rtf"],
    }
    return result


def heard_name(grammar, candidate: str, utterance, scores: dict) -> dict:
    """For a candidate that teaches a name ("this is a NAME", the dialogue's check_name):
    the name, its confidence as the dialogue reads it (repair.name_confidence; under
    ``confirm_below`` it asks "Did you say NAME?" before storing) and the engine's
    per-frame fit of its words (``word_fit``, the lattice-free engine's raw word score);
    nothing for any other candidate."""
    intent = grammar.match(candidate) if candidate else None
    if intent is None or intent.name != "learn" or not intent.slots.get("object"):
        return {}
    name = str(intent.slots["object"])
    fits = [f for w, f, *_ in scores.get("word_fit", ()) if w.lower() in name.lower().split()]
    return {"name": name, "name_confidence": round(name_confidence(utterance, name), 4),
            "name_fit": min(fits) if fits and None not in fits else None}


def family_of(row: dict) -> str | None:
    """The synthesizer (or speaker) family of a row: its ``family``, else "espeak" for the
    espeak-ng fixtures; None for non-speech."""
    if row.get("family"):
        return str(row["family"])
    return "espeak" if row.get("voice") else None


def _family_row(t: dict) -> dict:
    row = dict(t)
    row["intent_slot_accuracy"] = ratio(t["intent_slot_right"], t["in_grammar_files"])
    row["off_grammar_accept_rate"] = ratio(t["off_grammar_accepted"], t["off_grammar_files"])
    return row


def _asks_when_unsure(grammar, text: str) -> bool:
    """Whether the dialogue, with its default settings, asks "Did you say ...?" before
    acting on an unsure decode of ``text`` (dialogue/confirm.asks_when_unsure)."""
    intent = grammar.match(text) if text else None
    return intent is None or asks_when_unsure(
        intent.name, DialogueSettings().confirm_unsure_questions)


def same_intent_and_slots(grammar, text: str, row: dict) -> bool:
    """Whether ``text`` reads as the manifest ``row``'s intent with its slots."""
    intent = grammar.match(text) if text else None
    return (intent is not None and intent.name == row["intent"]
            and dict(intent.slots) == dict(row["slots"]))


def _fold(file_name: str) -> int:
    """0 or 1 by the sentence number in a fixture name ("in-07a-...", "off-08-..."), so
    both takes of a sentence fall in the same half."""
    parts = file_name.split("-")
    digits = "".join(c for c in (parts[1] if len(parts) > 1 else "") if c.isdigit())
    return int(digits) % 2 if digits else 0


def gate_outcome(samples: list[dict], threshold: float) -> dict:
    """What a gate at ``threshold`` (accept a sentence scoring at least this) does."""
    ins = [s for s in samples if s["kind"] == "in_grammar"]
    off = [s for s in samples if s["kind"] == "off_grammar"]
    passes = [s for s in off if s["score"] is not None and s["score"] >= threshold]
    kept = sum(s["correct"] and s["score"] >= threshold for s in ins)
    return {"threshold": round(threshold, 3), "intent_slot_accuracy": ratio(kept, len(ins)),
            "correct_kept": kept, "in_grammar_files": len(ins),
            "off_grammar_accepted": len(passes), "off_grammar_files": len(off)}


def calibrate_gate(samples: list[dict], max_off_grammar_rate: float = 0.10) -> float:
    """The score threshold that keeps the most correct sentences while at most
    ``max_off_grammar_rate`` of the off-grammar ones pass (rounded down: 1 of 12, 0 of 6);
    of equally good thresholds, the middle one (the widest margin on both sides)."""
    scored = sorted({s["score"] for s in samples if s["score"] is not None})
    if not scored:
        return 0.0
    n_off = sum(s["kind"] == "off_grammar" for s in samples)
    allowed = int(max_off_grammar_rate * n_off + 1e-9)
    cuts = [scored[0] - 1.0] + [(a + b) / 2 for a, b in zip(scored, scored[1:])] + [
        scored[-1] + 1.0]
    best: list[float] = []
    best_kept = -1
    for cut in cuts:
        outcome = gate_outcome(samples, cut)
        if outcome["off_grammar_accepted"] > allowed:
            continue
        if outcome["correct_kept"] > best_kept:
            best, best_kept = [cut], outcome["correct_kept"]
        elif outcome["correct_kept"] == best_kept and best and cut == _next_cut(cuts, best[-1]):
            best.append(cut)
    if not best:
        return cuts[-1]
    return best[len(best) // 2]


def _next_cut(cuts: list[float], cut: float) -> float | None:
    i = cuts.index(cut)
    return cuts[i + 1] if i + 1 < len(cuts) else None


def gate_report(samples: list[dict], shipped_centre: float) -> dict:
    """The shipped centre, the centre fitted on all fixtures, and two-fold cross-validation
    (fit on one half of the sentences, score the other)."""
    folds = []
    for held_out in (0, 1):
        fit = [s for s in samples if s["fold"] != held_out]
        test = [s for s in samples if s["fold"] == held_out]
        threshold = calibrate_gate(fit)
        folds.append({"fitted_on": f"sentences numbered {'odd' if held_out == 0 else 'even'}",
                      "fit": gate_outcome(fit, threshold), "test": gate_outcome(test, threshold)})
    tested = [f["test"] for f in folds]
    kept = sum(t["correct_kept"] for t in tested)
    n_in = sum(t["in_grammar_files"] for t in tested)
    return {"shipped": gate_outcome(samples, shipped_centre),
            "fitted_on_all": gate_outcome(samples, calibrate_gate(samples)),
            "cross_validated": {
                "intent_slot_accuracy": ratio(kept, n_in),
                "off_grammar_accepted": sum(t["off_grammar_accepted"] for t in tested),
                "off_grammar_files": sum(t["off_grammar_files"] for t in tested),
                "folds": folds}}
