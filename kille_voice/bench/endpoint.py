"""``kille-voice bench endpoint``: what ending an utterance early costs and saves.

With voice activity the live session decodes an utterance once its audio is settled
(``EndpointerSettings.settle_silence_ms`` of silence after the speech) and, when that
decode is a whole sentence that no longer sentence of the grammar starts with and the turn
acts on it without asking (``live.prehear.is_final``), ends the utterance there instead of
after ``end_silence_ms`` (``capture.utterances``' ``ends_early``). The risk is a tutor who
pauses inside a sentence: if the words before the pause decode as such a sentence, the
rest of it becomes a second utterance.

Each clip is played through ``capture.utterances`` twice (``WavPlayback``, 30 ms blocks, as
the microphone delivers them), with early ends off and on, and every utterance is decoded
with ``transcribe`` as the session does (by its decode in advance when it is that audio). The decode in advance is made at once here, before
the next block is read; live it takes 0.1-0.3 s of audio during which resumed speech
still cancels the early end, so the figures here are an upper bound on the cuts.

Reported per clip set: clips, clips with an early end, clips whose heard sentences
changed (``changed``: what the agent would have acted on differs; each is listed), and the
closing silence the early ends saved.

And the gap between a take and its file (issue 18): each clip is also decoded whole, as
``transcribe`` and ``bench asr`` decode it, beside the take the endpointer cut from it
(early ends off): ``agrees_with_file`` counts the clips heard exactly as their file
(``clean_agrees_with_file`` of the ``clean_clips``, spoken sentences without added noise
that are not marked off-grammar), and where the manifest gives intent and slots,
``right_from_file`` / ``right_from_take`` count the grammar sentences heard right each way
and ``off_grammar_from_file`` / ``off_grammar_from_take`` the off-grammar clips accepted as
some sentence. The gate was fitted on files, whose silence differs from a take's.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from kille_voice.audio.capture import EndpointerSettings, WavPlayback, utterances
from kille_voice.audio.wavio import read_wav
from kille_voice.bench.asr import fixtures_dir, load_manifest, voices_dir
from kille_voice.bench.asr_scoring import same_intent_and_slots
from kille_voice.dialogue.confirm import asks_when_unsure
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.errors import DataFileError
from kille_voice.language.grammar import Grammar
from kille_voice.live.prehear import is_final

BLOCK_MS = 30
_FILE_AGAINST_TAKE = ("agrees_with_file", "clean_clips", "clean_agrees_with_file",
                      "right_from_file", "right_from_take", "off_grammar_from_file",
                      "off_grammar_from_take")


def acts_without_asking(intent: str) -> bool:
    """As the live session decides, with the dialogue's default settings."""
    return not asks_when_unsure(intent, DialogueSettings().confirm_unsure_questions)


def clip_sets(fixtures: Path | None = None) -> list[dict]:
    """The clip sets measured: name, grammar file (None: the project's), files and their
    manifest rows (``rows``, in the same order)."""
    base = fixtures or fixtures_dir()
    out: list[dict] = []

    def rows(manifest: Path) -> list[dict]:
        """A further set's rows (none when it is not there): a list of objects with a file."""
        if not manifest.is_file():
            return []
        try:
            found = json.loads(manifest.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise DataFileError(f"{manifest} is not valid JSON.") from None
        if not isinstance(found, list) or not all(isinstance(r, dict) and "file" in r
                                                  for r in found):
            raise DataFileError(f"{manifest} is not a list of objects with a 'file'.")
        return found

    spoken = [r for r in load_manifest(base) if r.get("kind") in ("in_grammar",
                                                                 "off_grammar")]
    out.append({"name": "fixtures", "grammar": None,
                "files": [base / r["file"] for r in spoken], "rows": spoken})
    voices = voices_dir(base)
    if voices is not None:
        for name in ("known", "offgrammar"):
            chosen = [r for r in rows(voices / "manifest.json") if r.get("set") == name]
            out.append({"name": f"voices/{name}", "grammar": None,
                        "files": [voices / r["file"] for r in chosen], "rows": chosen})
    human = base / "human"
    by_grammar: dict[str, list[dict]] = {}
    for r in rows(human / "manifest.json"):
        if r.get("grammar"):
            by_grammar.setdefault(r["grammar"], []).append(r)
    for grammar, chosen in by_grammar.items():
        out.append({"name": f"human/{Path(grammar).parent}", "grammar": human / grammar,
                    "files": [human / r["file"] for r in chosen], "rows": chosen})
    paused = rows(base / "paused" / "manifest.json")
    if paused:
        out.append({"name": "paused", "grammar": None,
                    "files": [base / "paused" / r["file"] for r in paused], "rows": paused})
    return [s for s in out if s["files"]]


def _clean(row: dict) -> bool:
    """A clip without added noise."""
    return row.get("snr_db") is None and row.get("noise") in (None, "none")


def count_file_against_take(tally: dict, grammar, row: dict, from_file: str,
                            from_take: list[str]) -> None:
    """Add one clip to ``tally``: whether its take (the endpointer's utterances, heard as
    ``from_take``) was heard as its file (``from_file``), and, for a manifest row with
    intent and slots, whether each way got it right (a grammar sentence) or accepted it
    (an off-grammar one)."""
    same = from_take == [from_file]
    tally["agrees_with_file"] += same
    if _clean(row) and row.get("kind") != "off_grammar":
        tally["clean_clips"] += 1
        tally["clean_agrees_with_file"] += same
    if row.get("kind") == "in_grammar" and "slots" in row and "intent" in row:
        tally["right_from_file"] += same_intent_and_slots(grammar, from_file, row)
        tally["right_from_take"] += (len(from_take) == 1
                                     and same_intent_and_slots(grammar, from_take[0], row))
    elif row.get("kind") == "off_grammar":
        tally["off_grammar_from_file"] += bool(from_file)
        tally["off_grammar_from_take"] += any(from_take)


def heard(engine, path: Path, settings: EndpointerSettings) -> tuple[list[str], int]:
    """The sentences heard in ``path`` and how many utterances ended early.

    As in the live session, an utterance whose samples are the settled audio takes the
    decode made in advance (the same text as decoding it again); others are decoded."""
    last: list = []            # [settled segment, its decode], the latest only
    early = 0

    def decode_in_advance(segment) -> None:
        last[:] = [segment, engine.transcribe(segment.pcm16k())]

    def ends_early(segment) -> bool:
        return bool(last) and last[0] is segment and is_final(last[1], engine.grammar,
                                                              acts_without_asking)

    texts = []
    for segment in utterances(WavPlayback(str(path), block_ms=BLOCK_MS), settings,
                              on_settled=decode_in_advance, ends_early=ends_early):
        early += segment.ended_early
        if last and np.array_equal(last[0].samples, segment.samples):
            texts.append(last[1].text)
        else:
            texts.append(engine.transcribe(segment.pcm16k()).text)
    return texts, early


def run_endpoint_bench(fixtures: Path | None = None,
                       settings: EndpointerSettings = EndpointerSettings(),
                       sphinx_settings=None) -> dict:
    """The report below; the recogniser runs with ``sphinx_settings``, by default those in
    effect (``[sphinx]`` of the settings file, KILLE_CONFIG), as ``bench asr``'s does."""
    from kille_voice.asr.factory import open_engine   # lazy: heavy (PocketSphinx)

    if sphinx_settings is None:
        from kille_voice.settings import load_settings  # lazy: it gathers every stage
        sphinx_settings = load_settings()[0].sphinx

    late = replace(settings, end_on_final_sentence=False)
    early = replace(settings, end_on_final_sentence=True)
    report = {"settle_silence_ms": settings.settle_silence_ms,
              "end_silence_ms": settings.end_silence_ms, "sets": []}
    for clip_set in clip_sets(fixtures):
        grammar = Grammar.load(clip_set["grammar"]) if clip_set["grammar"] else Grammar.load()
        row = {"set": clip_set["name"], "clips": 0, "ended_early": 0, "changed": 0,
               "changes": [], **dict.fromkeys(_FILE_AGAINST_TAKE, 0)}
        with open_engine("sphinx", grammar=grammar, settings=sphinx_settings) as engine:
            for path, manifest_row in zip(clip_set["files"], clip_set["rows"]):
                before, _ = heard(engine, path, late)
                after, ended = heard(engine, path, early)
                count_file_against_take(row, grammar, manifest_row,
                                        engine.transcribe(read_wav(path)).text, before)
                row["clips"] += 1
                row["ended_early"] += bool(ended)
                if before != after:
                    row["changed"] += 1
                    row["changes"].append({"file": str(path.relative_to(
                        fixtures or fixtures_dir())), "heard": before, "early": after})
        row["silence_saved_ms"] = row["ended_early"] * (settings.end_silence_ms
                                                        - settings.settle_silence_ms)
        report["sets"].append(row)
    return report


def format_report(report: dict) -> str:
    lines = [f"Ending on a final sentence acted on without asking, after "
             f"{report['settle_silence_ms']} ms of silence instead of "
             f"{report['end_silence_ms']} ms:",
             f"  {'set':<20} {'clips':>5} {'ended early':>11} {'changed':>7}"]
    for row in report["sets"]:
        lines.append(f"  {row['set']:<20} {row['clips']:>5} {row['ended_early']:>11} "
                     f"{row['changed']:>7}")
    lines.append("Each clip's take (cut by the endpointer) against its whole file:")
    lines.append(f"  {'set':<20} {'as file':>7} {'clean':>9} {'right file/take':>15} "
                 f"{'off-grammar file/take':>21}")
    for row in report["sets"]:
        lines.append(f"  {row['set']:<20} {row['agrees_with_file']:>7} "
                     f"{row['clean_agrees_with_file']:>4}/{row['clean_clips']:<4} "
                     f"{row['right_from_file']:>7}/{row['right_from_take']:<7} "
                     f"{row['off_grammar_from_file']:>10}/{row['off_grammar_from_take']:<10}")
    for row in report["sets"]:
        for change in row["changes"]:
            lines.append(f"  changed {change['file']}: {change['heard']} -> {change['early']}")
    return "\n".join(lines)
