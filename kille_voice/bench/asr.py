"""``kille-voice bench asr``: recognition and rejection over audio_fixtures/, per engine.

For each engine: sentence accuracy (the words exactly), intent-and-slot accuracy (what the
agent would do), both also for noisy and clean takes; false acceptance of non-speech and of
off-grammar sentences (any non-empty text counts as accepted: the agent would act on it);
real-time factor (decoding seconds per second of audio: ``rtf`` by the wall clock, under
whatever else the machine is doing; ``rtf_cpu`` by this process's CPU time).
"sphinx-plain" is PocketSphinx with the JSGF and nothing else (no padding, no phone-loop
gate, default settings): the baseline the project's engine is measured against.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

from kille_voice.errors import DataFileError, KilleError

GOALS = {"intent_slot_accuracy_noisy": 0.95, "intent_slot_accuracy_varied": 0.95,
         "non_speech_accepted": 0, "off_grammar_accept_rate": 0.10, "rtf": 0.10}
DEFAULT_ENGINES = ("sphinx", "sphinx-plain", "vosk")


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
        plain = replace(SphinxSettings(), pad_seconds=0.0, topn=4, score_gate=False, nbest=0,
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


def bench_engine(engine, grammar, rows: list[dict], directory: Path) -> dict:
    from kille_voice.asr.grammar import normalize_words
    from kille_voice.audio.wavio import read_wav

    counts = {k: [0, 0] for k in ("sentence", "intent", "intent_noisy", "intent_clean",
                                  "intent_varied")}
    accepted = {"non_speech": [0, 0], "off_grammar": [0, 0]}
    rejected_in_grammar = 0
    by_voice: dict[str, list[int]] = {}
    decode_s = audio_s = cpu_s = 0.0
    errors = []
    for row in rows:
        pcm = read_wav(directory / row["file"])
        t0, c0 = time.perf_counter(), time.process_time()
        utterance = engine.transcribe(pcm)
        decode_s += time.perf_counter() - t0
        cpu_s += time.process_time() - c0
        audio_s += len(pcm) / 16000
        text = utterance.text
        kind = row["kind"]
        if kind in ("non_speech", "silence"):
            accepted["non_speech"][0] += bool(text)
            accepted["non_speech"][1] += 1
            continue
        if kind == "off_grammar":
            accepted["off_grammar"][0] += bool(text)
            accepted["off_grammar"][1] += 1
            continue
        intent = grammar.match(text) if text else None
        same_words = normalize_words(text) == normalize_words(row["text"])
        same_intent = (intent is not None and intent.name == row["intent"]
                       and dict(intent.slots) == dict(row["slots"]))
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
    settings = getattr(engine, "settings", None)
    if settings is not None and hasattr(settings, "min_confidence"):
        result["reject_threshold"] = {k: v for k, v in vars(settings).items()
                                      if k in ("min_confidence", "confidence_centre",
                                               "confidence_scale", "score_gate",
                                               "voicing_gate")}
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


def run_asr_bench(engines=DEFAULT_ENGINES, directory: Path | None = None, grammar=None,
                  vosk_model=None) -> dict:
    from kille_voice.asr.grammar import Grammar

    directory = Path(directory) if directory is not None else fixtures_dir()
    rows = load_manifest(directory)
    grammar = grammar if grammar is not None else Grammar.load()
    report = {"fixtures": str(directory), "files": len(rows),
              "kinds": {k: sum(r["kind"] == k for r in rows)
                        for k in ("in_grammar", "off_grammar", "non_speech", "silence")},
              "goals": GOALS, "engines": {}}
    for kind in engines:
        engine, why_not = open_bench_engine(kind, grammar, vosk_model)
        if engine is None:
            report["engines"][kind] = {"skipped": why_not}
            continue
        with engine:
            report["engines"][kind] = bench_engine(engine, grammar, rows, directory)
    return report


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
    lines.append(f"goals: {report['goals']}")
    return "\n".join(lines)
