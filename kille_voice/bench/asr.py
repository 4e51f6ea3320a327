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
``absolute_held_out_family`` is the same for the old absolute score; ``against_plain`` that
fold's right sentences beside the plain decoder's, and the files either one alone gets
right). A right sentence in the middle band counts as right: the dialogue asks "Did you say
...?" and acts on the tutor's "yes"; these are counted apart (``correct_after_confirmation``),
and an unsure question is answered at once (``correct_at_once``), as the dialogue does. And
``new_names``
what becomes of the clips whose name the grammar lacks (asked first, refused, stored
under a known name). The keys above stay the fixtures' own.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from kille_voice import config
from kille_voice.asr.confidence import (calibrate_bands, cross_validate,
                                        cross_validate_names, outcome)
from kille_voice.asr.factory import find_vosk_model, open_engine
from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings
from kille_voice.audio.wavio import read_wav
from kille_voice.bench.asr_adapted import bench_adapted
from kille_voice.bench.asr_scoring import (  # noqa: F401  (calibrate_gate, gate_outcome:
    GOALS, _family_row, bench_engine, calibrate_gate, family_of, gate_outcome,  # public here)
    heard_name)
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.bench.common import ratio
from kille_voice.errors import DataFileError, KilleError
from kille_voice.language.grammar import Grammar

DEFAULT_ENGINES = ("sphinx", "sphinx-adapted", "sphinx-plain", "vosk")
VOICES_DIR = "voices"          # audio_fixtures/voices/: other synthesizer families
NEW_NAMES_SET = "new_names"    # its clips whose name is none of the grammar's


def fixtures_dir() -> Path:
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


def open_bench_engine(kind: str, grammar, vosk_model=None,
                      sphinx_settings: SphinxSettings | None = None):
    """The engine under test, or a sentence saying why it cannot run here. "sphinx" runs
    with ``sphinx_settings``, by default those in effect (``[sphinx]`` of the settings file,
    KILLE_CONFIG: kille_voice/settings.py), so a variant is measured as it would be run."""
    if kind == "sphinx":
        if sphinx_settings is None:
            from kille_voice.settings import load_settings  # lazy: it gathers every stage
            sphinx_settings = load_settings()[0].sphinx
        return SphinxEngine(grammar, sphinx_settings), None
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


def voices_dir(directory: Path) -> Path | None:
    """The voice-family set beside the fixtures (audio_fixtures/voices/), when present."""
    d = directory / VOICES_DIR
    return d if (d / "manifest.json").is_file() else None


def run_asr_bench(engines=DEFAULT_ENGINES, directory: Path | None = None, grammar=None,
                  vosk_model=None, voices: Path | None | bool = True,
                  keep_samples: bool = False,
                  sphinx_settings: SphinxSettings | None = None) -> dict:
    """The benchmark over ``directory`` (default audio_fixtures/) and, with ``voices``
    (True: ``directory``/voices when it exists; or a directory; False: none), over the
    voice-family set too: each engine's ``by_family`` table then covers both, the
    existing keys stay the fixtures' own, and ``voices`` holds the set's own figures.
    New-name clips (``set`` = new_names) are scored apart, in ``new_names``. With
    ``keep_samples`` each engine keeps its per-file ``band_samples`` (score, family, right
    or not): what calibrating the bands needs, and ``new_names`` its ``samples``.
    ``name_check_by_family``: what the dialogue's name check does to names heard.
    ``sphinx_settings``: those of the "sphinx" engine (default: the settings in effect)."""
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
    gated_samples: dict[str, list[dict]] = {}
    for kind in engines:
        if kind == "sphinx-adapted":
            report["engines"][kind] = bench_adapted(grammar, rows, directory)
            continue
        engine, why_not = open_bench_engine(kind, grammar, vosk_model,
                                            sphinx_settings if kind == "sphinx" else None)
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
                    if result["band_samples"]:     # an engine with a score gate
                        result["name_check_by_family"] = name_check_by_family(
                            result["band_samples"] + result["new_names"]["samples"])
                    if not keep_samples:
                        del result["new_names"]["samples"]
            if kind == "sphinx":
                result["settings_changed"] = {
                    k: v for k, v in vars(engine.settings).items()
                    if v != getattr(SphinxSettings(), k)}
        samples = (result.get("band_samples") if keep_samples
                   else result.pop("band_samples", None))
        if samples and getattr(getattr(engine, "settings", None), "score_gate", False):
            result["gate_by_family"] = family_gate_report(samples, engine.settings)
            gated_samples[kind] = samples
        report["engines"][kind] = result
    plain = report["engines"].get("sphinx-plain")
    if plain and "by_family" in plain:
        for kind, samples in gated_samples.items():
            gate = report["engines"][kind]["gate_by_family"]
            gate["against_plain"] = against_plain(samples, gate["held_out_family"], plain)
    return report


def against_plain(samples: list[dict], folds: dict, plain: dict) -> dict:
    """Per held-out family: right sentences of the gate fitted without it (at once and
    after one confirmation) beside the plain decoder's, and the files each gets right that
    the other does not, with why the gate lost them (``refused``: a right sentence under
    the fold's refuse_below; ``wrong``: another sentence; ``none``: no whole sentence)."""
    plain_errors = plain.get("errors", []) + plain.get("voices", {}).get("errors", [])
    plain_wrong = {e["file"] for e in plain_errors}
    plain_heard_wrong = {e["file"] for e in plain_errors if e.get("heard")}
    out = {}
    for family, fold in folds.items():
        refuse_below = fold["test"]["refuse_below"]
        ins = [x for x in samples if x.get("family") == family and x["kind"] == "in_grammar"]
        lost, gained = [], []
        for x in ins:
            gate_right = (x["correct"] and x["score"] is not None
                          and x["score"] >= refuse_below)
            plain_right = x["file"] not in plain_wrong
            if plain_right and not gate_right:
                why = ("none" if x["score"] is None else "refused" if x["correct"]
                       else "wrong")
                lost.append({"file": x["file"], "why": why, "score": x["score"]})
            elif gate_right and not plain_right:
                gained.append(x["file"])
        counts = plain["by_family"].get(family, {})
        test = fold["test"]
        out[family] = {"gate_right": test["correct_accepted"],
                       "gate_right_at_once": test["correct_at_once"],
                       "gate_right_after_confirmation": test["correct_after_confirmation"],
                       "plain_right": counts.get("intent_slot_right"),
                       "in_grammar_files": test["in_grammar_files"],
                       "gate_wrong_acted": test["wrong_acted"],
                       "plain_wrong_acted": sum(x["file"] in plain_heard_wrong for x in ins),
                       "gate_off_grammar_accepted": test["off_grammar_accepted"],
                       "gate_off_grammar_acted": test["off_grammar_acted"],
                       "plain_off_grammar_accepted": counts.get("off_grammar_accepted"),
                       "off_grammar_files": test["off_grammar_files"],
                       "lost_to_plain": lost, "gained_over_plain": gained}
    return out


NAMING_INTENTS = ("learn", "relabel", "merge", "rename")


def name_check_by_family(samples: list[dict]) -> dict:
    """Per family, what the dialogue's name check (repair.check_name: a name whose word
    confidence is under ``confirm_below`` is asked about first) does to the "this is a
    NAME" decodes, accepted or not, of known names (``band_samples``) and of new names
    (``new_names`` samples, never right): with the engine's own word confidences
    (``as_run``; of its wrong names not asked, ``wrong_stored_unasked`` were also accepted
    as sure, so no "Did you say ...?" about the sentence catches them either), and, when
    the engine gave each word's fit (the lattice-free option), with the fit's logistic
    fitted on the other families (``held_out_family``, confidence.cross_validate_names)."""
    confirm_below = DialogueSettings().confirm_below
    named = [{**x, "correct": bool(x.get("correct"))} for x in samples
             if x.get("name") and x.get("family")]
    as_run = {}
    for family in sorted({x["family"] for x in named}):
        mine = [x for x in named if x["family"] == family]
        as_run[family] = {
            "right": sum(x["correct"] for x in mine),
            "wrong": sum(not x["correct"] for x in mine),
            "right_asked": sum(x["correct"] and x["name_confidence"] < confirm_below
                               for x in mine),
            "wrong_not_asked": sum(not x["correct"] and x["name_confidence"] >= confirm_below
                                   for x in mine),
            # What rule 1 is about: a wrong name acted on with no question at all, neither
            # the sentence's (an unsure decode: "Did you say 'this is a cap'?") nor the
            # name's; a refused decode stores nothing either.
            "wrong_stored_unasked": sum(
                not x["correct"] and x.get("accepted", True) and not x.get("unsure")
                and x["name_confidence"] >= confirm_below for x in mine)}
    out = {"confirm_below": confirm_below, "as_run": as_run}
    if any(x.get("name_fit") is not None for x in named):
        out["held_out_family"] = cross_validate_names(named, confirm_below)
    return out


def bench_new_names(engine, grammar, rows: list[dict], directory: Path) -> dict:
    """Clips of command frames holding a name the grammar lacks (``new_name`` rows):
    ``guess_right`` (the engine's ``new_names`` guess is the name), ``detected_new`` (any
    new_names), ``asked_first`` (accepted as unsure: the dialogue asks "Did you say ...?"
    before acting), ``refused`` (no text), ``confident_known`` (accepted, sure, as a known
    name) and, of those, ``wrong_known_stored`` (a naming intent: the agent would store a
    known name for the new object without asking); of those, ``name_asked`` the ones whose
    name the dialogue would still confirm first, its word confidence being under
    ``confirm_below`` (repair.check_name: "Did you say NAME?"); ``samples`` each clip's
    outcome, candidate and name fields (as in bench_engine's band samples)."""
    tally = dict.fromkeys(("guess_right", "detected_new", "asked_first", "refused",
                           "confident_known", "wrong_known_stored", "name_asked"), 0)
    confirm_below = DialogueSettings().confirm_below
    samples = []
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
        candidate = getattr(engine, "last_candidate", "") or utterance.text
        heard = heard_name(grammar, candidate, utterance, getattr(engine, "last_scores", {}))
        samples.append({"file": row["file"], "family": family_of(row), "outcome": outcome,
                        "candidate": candidate, "correct": False,
                        "accepted": bool(utterance.text),
                        "unsure": bool(utterance.text) and utterance.unsure,
                        "score": getattr(engine, "last_scores", {}).get("normalised"),
                        **heard,
                        **({"word_fit": engine.last_scores["word_fit"]}
                           if "word_fit" in getattr(engine, "last_scores", {}) else {})})
        if outcome == "confident_known":
            intent = grammar.match(utterance.text)
            if intent is not None and intent.name in NAMING_INTENTS:
                asked = heard.get("name_confidence", 1.0) < confirm_below
                for t in (tally, fam):
                    t["wrong_known_stored"] += 1
                    t["name_asked"] += asked
                stored.append({"file": row["file"], "said": row.get("text"),
                               "heard": utterance.text, "name_asked": asked})
    return {"files": len(rows), **tally, "by_family": by_family,
            "wrong_known_stored_files": stored, "samples": samples,
            "right_after_one_confirmation": ratio(tally["detected_new"], len(rows))}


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
    refuse_below, sure_above, _ = settings.bands()
    shipped = outcome(samples, refuse_below, sure_above)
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
                versus = gate.get("against_plain", {}).get(family)
                beside = (f"; plain decoder {versus['plain_right']}/{t['in_grammar_files']}, "
                          f"{len(versus['lost_to_plain'])} of its right ones lost, "
                          f"{len(versus['gained_over_plain'])} gained" if versus else "")
                lines.append(f"{n}: bands fitted without {family} and scored on it: "
                             f"{t['correct_accepted']}/{t['in_grammar_files']} right "
                             f"({t['correct_at_once']} at once, "
                             f"{t['correct_after_confirmation']} after one \"Did you say\"), "
                             f"off-grammar accepted "
                             f"{t['off_grammar_accepted']}/{t['off_grammar_files']}, "
                             f"non-speech accepted {t['non_speech_accepted']}{beside}")
        names = report["engines"][n].get("name_check_by_family")
        if names:
            for family, t in names["as_run"].items():
                held = names.get("held_out_family", {}).get(family)
                fitted = (f"; word logistic fitted without {family}: "
                          f"{held['right_asked']} right asked, {held['wrong_not_asked']} "
                          "wrong not asked" if held else "")
                lines.append(f"{n}: name check (\"Did you say NAME?\" under "
                             f"{names['confirm_below']}) on {family}: {t['right_asked']} of "
                             f"{t['right']} right names asked, {t['wrong_not_asked']} of "
                             f"{t['wrong']} wrong ones not asked, of them "
                             f"{t['wrong_stored_unasked']} sure as a sentence too{fitted}")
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
