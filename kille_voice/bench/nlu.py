"""``kille-voice bench nlu``: the intent parser on sentences it was not trained or tuned on.

The held-out split (tests/data/nlu_heldout/, one TSV per author: text, intent, slots as
``key=value;key=value``) was written by people who never saw the parser's training data
(grammars/kille.jsgf, grammars/paraphrases.txt) nor its dev split (tests/data/nlu_dev.tsv,
on which its settings were tuned). Rows whose intent is "ood" (or "none", "-", empty) are
not meant for the agent: the parser must return None for them. Reported per author and
overall: intent+slot accuracy on in-domain rows, intent-only accuracy, out-of-domain false
accepts and the harmful ones (read as a reading that changes knowledge), and the time per
sentence (parser warm: classifier trained and spaCy loaded before the clock runs).
"""

from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from kille_voice import config
from kille_voice.bench.common import time_ms
from kille_voice.dialogue.confirm import ANSWERS
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.errors import DataFileError
from kille_voice.nlu.doubt import NEW_NAME_SLOT
from kille_voice.nlu.parse import IntentParser
from kille_voice.nlu.templates import default_paraphrases_path

OOD_LABELS = frozenset({"ood", "none", "-", "", "null", "out_of_domain", "oos"})
HARMFUL = frozenset({"learn", "forget", "merge", "rename", "relabel"})
MAX_ROWS = 100_000


@dataclass(frozen=True)
class Row:
    text: str
    intent: str | None               # None: out of domain
    slots: dict
    source: str                      # file:line


def default_heldout_dir() -> Path:
    return config.PROJECT_DIR / "tests" / "data" / "nlu_heldout"


def default_dev_file() -> Path:
    return config.PROJECT_DIR / "tests" / "data" / "nlu_dev.tsv"


def read_rows(path: str | Path) -> list[Row]:
    """Rows of one TSV (text, intent, slots); a header line and # comments are skipped."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise DataFileError(f"{path}: no such file") from None
    except UnicodeDecodeError:
        raise DataFileError(f"{path}: the file is not UTF-8 text") from None
    except OSError as exc:
        raise DataFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    rows = []
    for number, line in enumerate(lines, start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = line.split("\t")
        if [f.strip().lower() for f in fields[:2]] == ["text", "intent"]:
            continue
        if len(fields) < 2:
            raise DataFileError(f"{path}:{number}: expected text<TAB>intent<TAB>slots")
        text, intent = fields[0].strip(), fields[1].strip()
        slots = {}
        raw = fields[2].strip() if len(fields) > 2 else ""
        if raw and raw != "-":
            for pair in raw.split(";"):
                if not pair.strip():
                    continue
                key, eq, value = pair.partition("=")
                if not eq:
                    raise DataFileError(f"{path}:{number}: slot {pair[:40]!r} is not key=value")
                slots[key.strip()] = " ".join(value.strip().casefold().split())
        rows.append(Row(text, None if intent.lower() in OOD_LABELS else intent, slots,
                        f"{path.name}:{number}"))
        if len(rows) > MAX_ROWS:
            raise DataFileError(f"{path}: more than {MAX_ROWS} rows")
    return rows


# The slots that name something taught before the sentence is said: in a session the
# agent knows these names (``--session``). New names (a lesson's, a rename's or merge's
# target, a relabel's) are not known before.
REFERRING_SLOTS = {"forget": ("object",), "where_is": ("object",), "merge": ("source",),
                   "rename": ("source",), "relation": ("target", "landmark")}


def session_names(rows: Sequence[Row]) -> tuple[str, ...]:
    """The names ``rows`` refer to as already taught, in first-seen order."""
    names = [row.slots[slot] for row in rows if row.intent in REFERRING_SLOTS
             for slot in REFERRING_SLOTS[row.intent] if slot in row.slots]
    return tuple(dict.fromkeys(names))


def score(parser, rows: Sequence[Row], keep_errors: int = 0,
          known: Sequence[str] = ()) -> dict:
    """Accuracy, out-of-domain accepts and time per sentence of ``parser`` on ``rows``;
    ``known``: names the agent knows beside the grammar's."""
    in_domain = [r for r in rows if r.intent is not None]
    ood = [r for r in rows if r.intent is None]
    right = intent_right = accepted = harmful = wrong_changes_unasked = 0
    # relation lessons read wrong (in-domain) or from a remark (out-of-domain) at a
    # confidence the dialogue acts on: it confirms a relation below it since 2026-12-17
    relations_unasked = {"wrong": 0, "ood": 0}
    # yes / no / "that is not what I said" (dialogue.confirm.ANSWERS): they reinforce or
    # take a sample back in some contexts; asked about first below the floor
    answers_below = [0, 0]           # [count, meant so]
    ood_answers_unasked = 0
    harmful_confidences: list[float] = []
    confirm_below = _confirm_threshold()
    bands = {"above": [0, 0], "below": [0, 0]}       # free readings: [count, right]
    millis = []
    errors = []
    for row in rows:
        # The name a sentence teaches is not known while it is being taught.
        taught = {row.slots.get(NEW_NAME_SLOT[row.intent])} if row.intent in NEW_NAME_SLOT \
            else set()
        ms, intent = time_ms(parser.parse, row.text,
                             [name for name in known if name not in taught] if taught else known)
        millis.append(ms)
        if intent is not None and intent.name in ANSWERS:
            if intent.confidence < confirm_below:
                answers_below[0] += 1
                answers_below[1] += row.intent == intent.name
            elif row.intent is None:
                ood_answers_unasked += 1
        if row.intent is None:
            if intent is not None:
                accepted += 1
                if intent.name in HARMFUL:
                    harmful += 1
                    harmful_confidences.append(intent.confidence)
                if intent.name == "relation" and intent.confidence >= confirm_below:
                    relations_unasked["ood"] += 1
                if len(errors) < keep_errors:
                    errors.append({"row": row.source, "text": row.text, "expected": "ood",
                                   "got": intent.to_dict()})
            continue
        got = (intent.name, dict(intent.slots)) if intent is not None else None
        intent_right += got is not None and got[0] == row.intent
        if intent is not None and intent.confidence < 0.95:       # a free-text reading
            band = "above" if intent.confidence >= confirm_below else "below"
            bands[band][0] += 1
            bands[band][1] += got == (row.intent, row.slots)
        if got == (row.intent, row.slots):
            right += 1
            continue
        # Rule 1: a change the tutor did not mean (a wrong name, a wrong intent) that the
        # dialogue would carry out without asking writes a guess into the store.
        if intent is not None and intent.name in HARMFUL and intent.confidence >= confirm_below:
            wrong_changes_unasked += 1
        if intent is not None and intent.name == "relation" and \
                intent.confidence >= confirm_below:
            relations_unasked["wrong"] += 1
        if len(errors) < keep_errors:
            errors.append({"row": row.source, "text": row.text,
                           "expected": {"name": row.intent, "slots": row.slots},
                           "got": intent.to_dict() if intent is not None else None})
    report = {
        "sentences": len(rows), "in_domain": len(in_domain), "out_of_domain": len(ood),
        "intent_slot_accuracy": round(right / len(in_domain), 4) if in_domain else None,
        "intent_accuracy": round(intent_right / len(in_domain), 4) if in_domain else None,
        "ood_false_accepts": accepted, "ood_harmful_readings": harmful,
        # The dialogue confirms a knowledge-changing reading below this confidence, so only
        # these would change the store without a question.
        "confirm_changes_below": confirm_below,
        "ood_harmful_unconfirmed": sum(c >= confirm_below for c in harmful_confidences),
        "ood_harmful_max_confidence": max(harmful_confidences, default=None),
        # In-domain sentences read as a change they did not mean (wrong intent or slots) at a
        # confidence the dialogue acts on without asking: guesses that reach the store.
        "wrong_changes_unasked": wrong_changes_unasked,
        "relations_unasked": relations_unasked,
        "answers_below_threshold": {"count": answers_below[0], "right": answers_below[1]},
        "ood_answers_unasked": ood_answers_unasked,
        # Is the confidence meaningful? Free-text readings of in-domain rows (not grammar
        # sentences or exact paraphrase lines) at or above the threshold, and below it.
        "free_readings_at_or_above_threshold": {"count": bands["above"][0],
                                                "right": bands["above"][1]},
        "free_readings_below_threshold": {"count": bands["below"][0],
                                          "right": bands["below"][1]},
        "ms_per_sentence": round(statistics.fmean(millis), 3) if millis else None,
        "ms_p95": round(sorted(millis)[int(0.95 * (len(millis) - 1))], 3) if millis else None,
    }
    if keep_errors:
        report["errors"] = errors
    return report


def _summed(reports: list[dict]) -> dict:
    """The overall figures of per-author reports (each read with its own known names)."""
    def total(key):
        return sum(r[key] for r in reports)
    in_domain = total("in_domain")
    harmful = [r["ood_harmful_max_confidence"] for r in reports
               if r["ood_harmful_max_confidence"] is not None]
    return {
        "sentences": total("sentences"), "in_domain": in_domain,
        "out_of_domain": total("out_of_domain"),
        "intent_slot_accuracy": round(sum(r["intent_slot_accuracy"] * r["in_domain"]
                                          for r in reports if r["in_domain"]) / in_domain, 4)
        if in_domain else None,
        "intent_accuracy": round(sum(r["intent_accuracy"] * r["in_domain"]
                                     for r in reports if r["in_domain"]) / in_domain, 4)
        if in_domain else None,
        "ood_false_accepts": total("ood_false_accepts"),
        "ood_harmful_readings": total("ood_harmful_readings"),
        "confirm_changes_below": reports[0]["confirm_changes_below"],
        "ood_harmful_unconfirmed": total("ood_harmful_unconfirmed"),
        "ood_harmful_max_confidence": max(harmful, default=None),
        "wrong_changes_unasked": total("wrong_changes_unasked"),
        "relations_unasked": {k: sum(r["relations_unasked"][k] for r in reports)
                              for k in ("wrong", "ood")},
        "answers_below_threshold": {k: sum(r["answers_below_threshold"][k] for r in reports)
                                    for k in ("count", "right")},
        "ood_answers_unasked": total("ood_answers_unasked"),
        "free_readings_at_or_above_threshold": {
            k: sum(r["free_readings_at_or_above_threshold"][k] for r in reports)
            for k in ("count", "right")},
        "free_readings_below_threshold": {
            k: sum(r["free_readings_below_threshold"][k] for r in reports)
            for k in ("count", "right")},
        "ms_per_sentence": round(sum(r["ms_per_sentence"] * r["sentences"] for r in reports)
                                 / total("sentences"), 3),
        "ms_p95": max(r["ms_p95"] for r in reports),
    }


def _confirm_threshold() -> float:
    # Settings without the field (an older dialogue package): every change is confirmed.
    return float(getattr(DialogueSettings(), "confirm_changes_below", 1.0))


def run_nlu_bench(heldout: str | Path | None = None, nlp: str = "auto",
                  keep_errors: int = 0, session: bool = False) -> dict:
    """``session``: each file is one tutor's session, whose sentences that refer to a name
    taught before (``REFERRING_SLOTS``) find it known, as the agent would after the
    lessons; without it only the grammar's names are known (the figures before
    2026-12-16 were measured so)."""
    folder = Path(heldout) if heldout is not None else default_heldout_dir()
    if folder.is_file():
        files = [folder]
    else:
        files = sorted(folder.glob("*.tsv")) if folder.is_dir() else []
    if not files:
        raise DataFileError(f"{folder}: no held-out TSV files (text<TAB>intent<TAB>slots)")
    parser = IntentParser(nlp=nlp)
    started = time.perf_counter()
    parser.parse("this is a kettle and more")           # trains the model, loads spaCy
    warm_up = time.perf_counter() - started
    by_author = {}
    for f in files:
        rows = read_rows(f)
        by_author[f.stem] = score(parser, rows, keep_errors,
                                  session_names(rows) if session else ())
    overall = _summed(list(by_author.values())) if session else \
        score(parser, [row for f in files for row in read_rows(f)])
    templates = parser.templates
    return {
        "heldout": str(folder), "backend": parser.backend,
        "trained_on": {
            "grammar": parser.grammar.path,
            "grammar_templates": sum(t.source == "grammar" for t in templates),
            "paraphrases": str(default_paraphrases_path()),
            "paraphrase_templates": sum(t.source == "paraphrases" for t in templates),
            "classifier_samples": parser.classifier.samples,
        },
        "tuned_on": str(default_dev_file()),
        "session": session,
        "scored_on": [str(f) for f in files],
        "warm_up_seconds": round(warm_up, 2),
        # Timings depend on what else the machine runs: the 1-minute load average beside them.
        "load_average": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "cpus": os.cpu_count(),
        "authors": by_author, "overall": overall,
        "goals": {"intent_slot_accuracy": ">= 0.85", "ood_harmful_readings": "0",
                  "wrong_changes_unasked": "0", "ms_per_sentence": "< 5"},
    }


def format_report(report: dict) -> str:
    lines = [f"Intent parser ({report['backend']}) on {report['heldout']}",
             f"  trained on {report['trained_on']['grammar']} "
             f"({report['trained_on']['grammar_templates']} templates) and "
             f"{report['trained_on']['paraphrases']} "
             f"({report['trained_on']['paraphrase_templates']} templates); "
             f"tuned on {report['tuned_on']}; "
             + ("each author's referred-to names known (--session); "
                if report.get("session") else "") +
             f"warm-up {report['warm_up_seconds']} s; "
             f"load average {report['load_average']} on {report['cpus']} CPUs",
             f"  {'split':12s} {'rows':>5s} {'intent+slots':>13s} {'intent':>7s} "
             f"{'ood':>4s} {'ood accepted':>13s} {'harmful':>8s} {'ms/sent':>8s}"]

    def row(name: str, r: dict) -> str:
        acc = "-" if r["intent_slot_accuracy"] is None else f"{100 * r['intent_slot_accuracy']:.1f}%"
        ia = "-" if r["intent_accuracy"] is None else f"{100 * r['intent_accuracy']:.1f}%"
        return (f"  {name:12s} {r['sentences']:5d} {acc:>13s} {ia:>7s} {r['out_of_domain']:4d} "
                f"{r['ood_false_accepts']:13d} {r['ood_harmful_readings']:8d} "
                f"{r['ms_per_sentence']:8.2f}")

    for name, r in report["authors"].items():
        lines.append(row(name, r))
    lines.append(row("overall", report["overall"]))
    o = report["overall"]
    lines.append(f"  harmful out-of-domain readings the dialogue would act on without asking "
                 f"(confidence >= {o['confirm_changes_below']}): {o['ood_harmful_unconfirmed']}"
                 + (f" (highest harmful confidence {o['ood_harmful_max_confidence']})"
                    if o["ood_harmful_max_confidence"] is not None else ""))
    lines.append(f"  in-domain sentences read as a change they did not mean, acted on without "
                 f"asking: {o['wrong_changes_unasked']}")
    r = o["relations_unasked"]
    lines.append(f"  relation lessons acted on without asking that the writer did not mean: "
                 f"{r['wrong']} in-domain, {r['ood']} out-of-domain")
    a = o["answers_below_threshold"]
    lines.append(f"  yes / no / 'not what I said' read below {o['confirm_changes_below']} "
                 f"(asked about first where they would change the store): {a['count']}, "
                 f"{a['right']} of them meant so; out-of-domain read as one of them at or "
                 f"above: {o['ood_answers_unasked']}")
    hi, lo = o["free_readings_at_or_above_threshold"], o["free_readings_below_threshold"]
    lines.append(f"  free-text readings at or above {o['confirm_changes_below']}: "
                 f"{hi['right']} of {hi['count']} right; below: {lo['right']} of {lo['count']}")
    lines.append("  goals: intent+slots >= 85%, 0 harmful out-of-domain readings, < 5 ms a sentence")
    return "\n".join(lines)
