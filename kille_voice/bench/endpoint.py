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
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from kille_voice.audio.capture import EndpointerSettings, WavPlayback, utterances
from kille_voice.bench.asr import fixtures_dir, load_manifest, voices_dir
from kille_voice.dialogue.confirm import asks_when_unsure
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.errors import DataFileError
from kille_voice.language.grammar import Grammar
from kille_voice.live.prehear import is_final

BLOCK_MS = 30


def acts_without_asking(intent: str) -> bool:
    """As the live session decides, with the dialogue's default settings."""
    return not asks_when_unsure(intent, DialogueSettings().confirm_unsure_questions)


def clip_sets(fixtures: Path | None = None) -> list[dict]:
    """The clip sets measured: name, grammar file (None: the project's) and files."""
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
                "files": [base / r["file"] for r in spoken]})
    voices = voices_dir(base)
    if voices is not None:
        for name in ("known", "offgrammar"):
            files = [voices / r["file"] for r in rows(voices / "manifest.json")
                     if r.get("set") == name]
            out.append({"name": f"voices/{name}", "grammar": None, "files": files})
    human = base / "human"
    by_grammar: dict[str, list[Path]] = {}
    for r in rows(human / "manifest.json"):
        if r.get("grammar"):
            by_grammar.setdefault(r["grammar"], []).append(human / r["file"])
    for grammar, files in by_grammar.items():
        out.append({"name": f"human/{Path(grammar).parent}", "grammar": human / grammar,
                    "files": files})
    paused = rows(base / "paused" / "manifest.json")
    if paused:
        out.append({"name": "paused", "grammar": None,
                    "files": [base / "paused" / r["file"] for r in paused]})
    return [s for s in out if s["files"]]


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
                       settings: EndpointerSettings = EndpointerSettings()) -> dict:
    from kille_voice.asr.factory import open_engine   # lazy: heavy (PocketSphinx)

    late = replace(settings, end_on_final_sentence=False)
    early = replace(settings, end_on_final_sentence=True)
    report = {"settle_silence_ms": settings.settle_silence_ms,
              "end_silence_ms": settings.end_silence_ms, "sets": []}
    for clip_set in clip_sets(fixtures):
        grammar = Grammar.load(clip_set["grammar"]) if clip_set["grammar"] else Grammar.load()
        row = {"set": clip_set["name"], "clips": 0, "ended_early": 0, "changed": 0,
               "changes": []}
        with open_engine("sphinx", grammar=grammar) as engine:
            for path in clip_set["files"]:
                before, _ = heard(engine, path, late)
                after, ended = heard(engine, path, early)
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
    for row in report["sets"]:
        for change in row["changes"]:
            lines.append(f"  changed {change['file']}: {change['heard']} -> {change['early']}")
    return "\n".join(lines)
