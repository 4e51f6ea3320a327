"""``kille-voice bench asr``: recognition and rejection over audio_fixtures/, per engine.

For each engine: sentence accuracy (the words exactly), intent-and-slot accuracy (what the
agent would do), both also for noisy and clean takes; false acceptance of non-speech and of
off-grammar sentences (any non-empty text counts as accepted: the agent would act on it);
real-time factor (decoding seconds per second of audio: ``rtf`` by the wall clock, under
whatever else the machine is doing; ``rtf_cpu`` by this process's CPU time).
The sphinx engine's reject gate (its path score per frame against a centre) is also
re-calibrated here, honestly: ``calibrate_gate`` picks the centre that keeps the most correct
sentences with at most 1 in 10 off-grammar sentences through; it is fitted on one half of the
sentences (even or odd sentence number) and scored on the other half, both ways round, beside
the centre fitted on all fixtures and the one the engine ships with.
"sphinx-plain" is PocketSphinx with the JSGF and nothing else (no padding, no score
gate, default settings): the baseline the project's engine is measured against.
"sphinx-adapted" is the project's engine after speaker adaptation (asr_adapted.py): each
voice's takes decoded with a model adapted on that voice's enrollment recordings.

When audio_fixtures/voices/ exists (other synthesizer families: flite, festival, more
espeak-ng voices), each engine also runs over it: ``by_family`` is the per-family table
(the fixtures count as the espeak family), ``voices`` the set's own figures under the
usual keys, ``gate_by_family`` the normalised gate's bands as shipped, fitted on all
families, and fitted with each family held out and scored on it (``held_out_family``;
``absolute_held_out_family`` is the same for the old absolute score), and ``new_names``
what becomes of the clips whose name the grammar lacks (asked first, refused, stored
under a known name). The keys above stay the fixtures' own.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

from kille_voice.errors import DataFileError, KilleError

GOALS = {"intent_slot_accuracy_noisy": 0.95, "intent_slot_accuracy_varied": 0.95,
         "non_speech_accepted": 0, "off_grammar_accept_rate": 0.10, "rtf": 0.10}
DEFAULT_ENGINES = ("sphinx", "sphinx-adapted", "sphinx-plain", "vosk")
VOICES_DIR = "voices"          # audio_fixtures/voices/: other synthesizer families
NEW_NAMES_SET = "new_names"    # its clips whose name is none of the grammar's


def fixtures_dir() -> Path:
    from kille_voice import config

    return config.PROJECT_DIR / "audio_fixtures"


def load_manifest(directory: Path) -> list[dict]:
    path = directory / "manifest.json"
    try:
        rows = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataFileError(f"{path} does not exist; run audio_fixtures/make_fixtures.py.") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise DataFileError(f"{path} is not valid JSON.") from None
    if not isinstance(rows, list) or not all(isinstance(r, dict) and "file" in r and "kind" in r
                                             for r in rows):
        raise DataFileError(f"{path} is not a fixture manifest (a list of file/kind objects).")
    return rows


def open_bench_engine(kind: str, grammar, vosk_model=None):
    """The engine under test, or a sentence saying why it cannot run here."""
    from kille_voice.asr.engine import find_vosk_model, open_engine
    from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings

    if kind == "sphinx":
        return SphinxEngine(grammar), None
    if kind == "sphinx-plain":
        plain = replace(SphinxSettings(), pad_seconds=0.0, topn=4, language_weight=6.5,
                        score_gate=False, nbest=0,
                        retry_unpadded=False,
                        espeak_variants=False, voicing_gate=False)
        return SphinxEngine(grammar, plain), None
    if kind == "vosk":
        try:
            model = find_vosk_model(vosk_model)
        except KilleError as exc:
            return None, str(exc)
        if model is None:
            return None, ("not run: no English Vosk model is installed (models/, "
                          "KILLE_VOSK_MODEL, ~/.cache/vosk); `kille-voice models download`.")
        return open_engine("vosk", grammar, vosk_model=model), None
    raise KilleError(f"Unknown engine {kind!r} for the benchmark; use "
                     f"{', '.join(DEFAULT_ENGINES)}.")


def _ratio(num: int, den: int) -> float | None:
    return round(num / den, 4) if den else None


def bench_engine(engine, grammar, rows: list[dict], directory: Path, engine_for=None) -> dict:
    """Score ``engine`` over ``rows``; ``engine_for(row)``, when given, picks the engine of
    each row instead (the adapted models, one per voice; ``engine`` then describes them)."""
    from kille_voice.language.grammar import normalize_words
    from kille_voice.audio.wavio import read_wav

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
                                 "correct": kind == "in_grammar" and _same_intent(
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
                             and _same_intent(grammar, candidate, row)})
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
            tally_f["intent_slot_right"] += _same_intent(grammar, text, row)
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
        same_intent = _same_intent(grammar, text, row)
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
        "sentence_accuracy": _ratio(*counts["sentence"]),
        "intent_slot_accuracy": _ratio(*counts["intent"]),
        "intent_slot_accuracy_noisy": _ratio(*counts["intent_noisy"]),
        "intent_slot_accuracy_clean": _ratio(*counts["intent_clean"]),
        "intent_slot_accuracy_varied": _ratio(*counts["intent_varied"]),
        "intent_slot_accuracy_by_voice": {v: _ratio(*c) for v, c in sorted(by_voice.items())},
        "in_grammar_rejected": rejected_in_grammar,
        "in_grammar_unsure": unsure,
        "by_family": {f: _family_row(t) for f, t in sorted(families.items())},
        "non_speech_accepted": accepted["non_speech"][0],
        "non_speech_files": accepted["non_speech"][1],
        "off_grammar_accepted": accepted["off_grammar"][0],
        "off_grammar_files": accepted["off_grammar"][1],
        "off_grammar_accept_rate": _ratio(*accepted["off_grammar"]),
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


def family_of(row: dict) -> str | None:
    """The synthesizer (or speaker) family of a row: its ``family``, else "espeak" for the
    espeak-ng fixtures; None for non-speech."""
    if row.get("family"):
        return str(row["family"])
    return "espeak" if row.get("voice") else None


def _family_row(t: dict) -> dict:
    row = dict(t)
    row["intent_slot_accuracy"] = _ratio(t["intent_slot_right"], t["in_grammar_files"])
    row["off_grammar_accept_rate"] = _ratio(t["off_grammar_accepted"], t["off_grammar_files"])
    return row


def _same_intent(grammar, text: str, row: dict) -> bool:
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
    return {"threshold": round(threshold, 3), "intent_slot_accuracy": _ratio(kept, len(ins)),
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
                "intent_slot_accuracy": _ratio(kept, n_in),
                "off_grammar_accepted": sum(t["off_grammar_accepted"] for t in tested),
                "off_grammar_files": sum(t["off_grammar_files"] for t in tested),
                "folds": folds}}


def voices_dir(directory: Path) -> Path | None:
    """The voice-family set beside the fixtures (audio_fixtures/voices/), when present."""
    d = directory / VOICES_DIR
    return d if (d / "manifest.json").is_file() else None


def run_asr_bench(engines=DEFAULT_ENGINES, directory: Path | None = None, grammar=None,
                  vosk_model=None, voices: Path | None | bool = True,
                  keep_samples: bool = False) -> dict:
    """The benchmark over ``directory`` (default audio_fixtures/) and, with ``voices``
    (True: ``directory``/voices when it exists; or a directory; False: none), over the
    voice-family set too: each engine's ``by_family`` table then covers both, the
    existing keys stay the fixtures' own, and ``voices`` holds the set's own figures.
    New-name clips (``set`` = new_names) are scored apart, in ``new_names``. With
    ``keep_samples`` each engine keeps its per-file ``band_samples`` (score, family, right
    or not): what calibrating the bands needs."""
    from kille_voice.language.grammar import Grammar

    directory = Path(directory) if directory is not None else fixtures_dir()
    rows = [r for r in load_manifest(directory) if r.get("set") != NEW_NAMES_SET]
    grammar = grammar if grammar is not None else Grammar.load()
    extra_dir = voices_dir(directory) if voices is True else (Path(voices) if voices else None)
    extra = load_manifest(extra_dir) if extra_dir is not None else []
    report = {"fixtures": str(directory), "files": len(rows),
              "kinds": {k: sum(r["kind"] == k for r in rows)
                        for k in ("in_grammar", "off_grammar", "non_speech", "silence")},
              "goals": GOALS, "engines": {}}
    if extra_dir is not None:
        report["voices"] = {"directory": str(extra_dir), "files": len(extra),
                            "families": sorted({f for f in map(family_of, extra) if f})}
    for kind in engines:
        if kind == "sphinx-adapted":
            from kille_voice.bench.asr_adapted import bench_adapted

            report["engines"][kind] = bench_adapted(grammar, rows, directory)
            continue
        engine, why_not = open_bench_engine(kind, grammar, vosk_model)
        if engine is None:
            report["engines"][kind] = {"skipped": why_not}
            continue
        with engine:
            result = bench_engine(engine, grammar, rows, directory)
            if extra:
                known = [r for r in extra if r.get("set") != NEW_NAMES_SET]
                more = bench_engine(engine, grammar, known, extra_dir)
                result["voices"] = {k: v for k, v in more.items()
                                    if k not in ("band_samples", "description", "engine")}
                result["by_family"] = merge_families(result["by_family"], more["by_family"])
                result["band_samples"] = (result.get("band_samples", [])
                                          + more.get("band_samples", []))
                new = [r for r in extra if r.get("set") == NEW_NAMES_SET]
                if new:
                    result["new_names"] = bench_new_names(engine, grammar, new, extra_dir)
        samples = (result.get("band_samples") if keep_samples
                   else result.pop("band_samples", None))
        if samples and getattr(getattr(engine, "settings", None), "score_gate", False):
            result["gate_by_family"] = family_gate_report(samples, engine.settings)
        report["engines"][kind] = result
    return report


NAMING_INTENTS = ("learn", "relabel", "merge", "rename")


def bench_new_names(engine, grammar, rows: list[dict], directory: Path) -> dict:
    """Clips of command frames holding a name the grammar lacks (``new_name`` rows):
    ``guess_right`` (the engine's ``new_names`` guess is the name), ``detected_new`` (any
    new_names), ``asked_first`` (accepted as unsure: the dialogue asks "Did you say ...?"
    before acting), ``refused`` (no text), ``confident_known`` (accepted, sure, as a known
    name) and, of those, ``wrong_known_stored`` (a naming intent: the agent would store a
    known name for the new object without asking)."""
    from kille_voice.audio.wavio import read_wav

    tally = dict.fromkeys(("guess_right", "detected_new", "asked_first", "refused",
                           "confident_known", "wrong_known_stored"), 0)
    by_family: dict[str, dict[str, int]] = {}
    stored = []
    for row in rows:
        utterance = engine.transcribe(read_wav(directory / row["file"]))
        name = str(row.get("name") or next(iter((row.get("slots") or {}).values()), ""))
        guesses = set(utterance.new_names.values())
        outcome = ("detected_new" if utterance.new_names else "refused" if not utterance.text
                   else "asked_first" if utterance.unsure else "confident_known")
        fam = by_family.setdefault(family_of(row) or "?", dict.fromkeys(tally, 0))
        for t in (tally, fam):
            t[outcome] += 1
            t["guess_right"] += name in guesses
        if outcome == "confident_known":
            intent = grammar.match(utterance.text)
            if intent is not None and intent.name in NAMING_INTENTS:
                for t in (tally, fam):
                    t["wrong_known_stored"] += 1
                stored.append({"file": row["file"], "said": row.get("text"),
                               "heard": utterance.text})
    return {"files": len(rows), **tally, "by_family": by_family,
            "wrong_known_stored_files": stored,
            "right_after_one_confirmation": _ratio(tally["detected_new"], len(rows))}


def merge_families(a: dict, b: dict) -> dict:
    """Two ``by_family`` tables as one (a family in both is counted once over both)."""
    out = {}
    for family in sorted(set(a) | set(b)):
        rows = [t for t in (a.get(family), b.get(family)) if t]
        counts = {k: sum(t[k] for t in rows) for k in rows[0]
                  if k not in ("intent_slot_accuracy", "off_grammar_accept_rate")}
        out[family] = _family_row(counts)
    return out


def family_gate_report(samples: list[dict], settings) -> dict:
    """The bands as shipped, fitted on all families, and fitted with each family held out
    and scored on it (confidence.cross_validate), for the normalised score."""
    from kille_voice.asr.confidence import calibrate_bands, cross_validate, outcome

    shipped = outcome(samples, settings.refuse_below, settings.sure_above)
    fitted = calibrate_bands(samples)
    folds = cross_validate(samples)
    held = [f["test"] for f in folds.values()]
    # The same with the absolute score per frame (the gate before this one), for comparison.
    absolute = [{**x, "score": x.get("absolute")} for x in samples]
    absolute_folds = cross_validate(absolute)
    return {"absolute_held_out_family": {f: v["test"] for f, v in absolute_folds.items()},
            "score": "normalised (grammar path minus phone loop, per frame)",
            "shipped": shipped, "fitted_on_all": outcome(samples, *fitted),
            "held_out_family": folds,
            "held_out_total": {
                "correct_accepted": sum(t["correct_accepted"] for t in held),
                "in_grammar_files": sum(t["in_grammar_files"] for t in held),
                "off_grammar_accepted": sum(t["off_grammar_accepted"] for t in held),
                "off_grammar_files": sum(t["off_grammar_files"] for t in held)}}


def format_report(report: dict) -> str:
    names = list(report["engines"])
    keys = ("sentence_accuracy", "intent_slot_accuracy", "intent_slot_accuracy_noisy",
            "intent_slot_accuracy_clean", "intent_slot_accuracy_varied", "in_grammar_rejected",
            "non_speech_accepted", "off_grammar_accepted", "off_grammar_accept_rate", "rtf", "rtf_cpu")
    lines = [f"ASR benchmark over {report['files']} fixtures in {report['fixtures']} "
             f"({', '.join(f'{v} {k}' for k, v in report['kinds'].items())})", ""]
    lines.append(f"{'':30s}" + "".join(f"{n:>16s}" for n in names))
    for key in keys:
        cells = []
        for n in names:
            value = report["engines"][n].get(key, "-")
            cells.append(f"{value if value is not None else '-':>16}")
        lines.append(f"{key:30s}" + "".join(cells))
    for n in names:
        e = report["engines"][n]
        if "skipped" in e:
            lines.append(f"{n}: {e['skipped']}")
        elif "reject_threshold" in e:
            lines.append(f"{n}: reject threshold {e['reject_threshold']}")
        adapted = e.get("adaptation")
        if adapted:
            seconds = list(adapted["seconds_per_voice"].values())
            lines.append(f"{n}: {adapted['voices']} voices, each adapted on its own "
                         f"{max(adapted['takes_per_voice'].values())} enrollment takes in "
                         f"{min(seconds)}-{max(seconds)} s")
        gate = e.get("gate_calibration")
        if gate:
            cv = gate["cross_validated"]
            lines.append(f"{n}: gate centre {gate['shipped']['threshold']} (fitted on all "
                         f"fixtures: {gate['fitted_on_all']['threshold']}); fitted on half the "
                         f"sentences and scored on the other half: intent-and-slot accuracy "
                         f"{cv['intent_slot_accuracy']}, off-grammar accepted "
                         f"{cv['off_grammar_accepted']}/{cv['off_grammar_files']}")
    lines += family_table(report)
    for n in names:
        gate = report["engines"][n].get("gate_by_family")
        if gate:
            for family, fold in gate["held_out_family"].items():
                t = fold["test"]
                lines.append(f"{n}: bands fitted without {family} and scored on it: "
                             f"{t['correct_accepted']}/{t['in_grammar_files']} right "
                             f"({t['correct_unsure']} of them unsure), off-grammar accepted "
                             f"{t['off_grammar_accepted']}/{t['off_grammar_files']}, "
                             f"non-speech accepted {t['non_speech_accepted']}")
        new = report["engines"][n].get("new_names")
        if new:
            lines.append(f"{n}: new names ({new['files']} clips): guess right "
                         f"{new['guess_right']}, "
                         f"detected as new {new['detected_new']}, asked first "
                         f"{new['asked_first']}, refused {new['refused']}, wrong known name "
                         f"stored {new['wrong_known_stored']}")
    lines.append(f"goals: {report['goals']}")
    return "\n".join(lines)


def family_table(report: dict) -> list[str]:
    """Per voice family and engine: intent-and-slot accuracy (unsure decodes among the
    right ones), in-grammar refused, off-grammar and non-speech accepted."""
    names = [n for n, e in report["engines"].items() if e.get("by_family")]
    if not names:
        return []
    families = sorted({f for n in names for f in report["engines"][n]["by_family"]})
    lines = ["", "per voice family: intent-and-slot accuracy (unsure) / refused / "
                 "off-grammar accepted / non-speech accepted",
             f"{'':16s}" + "".join(f"{n:>28s}" for n in names)]
    for family in families:
        cells = []
        for n in names:
            t = report["engines"][n]["by_family"].get(family)
            if t is None:
                cells.append(f"{'-':>28s}")
            elif family == "non-speech":
                cells.append((f"{t['non_speech_accepted']}/{t['non_speech_files']} "
                             "accepted").rjust(28))
            else:
                acc = t["intent_slot_accuracy"]
                cells.append((f"{acc if acc is not None else '-'} ({t['unsure']}) / "
                              f"{t['in_grammar_rejected']} / "
                              f"{t['off_grammar_accepted']}/{t['off_grammar_files']}").rjust(28))
        lines.append(f"{family:16s}" + "".join(cells))
    return lines
