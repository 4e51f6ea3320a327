"""``kille-voice bench vocabulary``: decoding time against the number of taught names.

Every name the tutor teaches becomes one more alternative of the grammar's <object> rule
(``Grammar.with_vocabulary``), which no loader bound covers: issue 16 measured kille.jsgf
plus 100 taught names at 5.3 s on a 1.1 s off-grammar clip. This benchmark builds the
default grammar with N taught names for each N asked for, opens PocketSphinx on it as the
agent does, and times ``SphinxEngine.transcribe`` on a few fixture clips (in-grammar and
off-grammar, audio_fixtures/voices/): seconds of audio, this process's CPU seconds and wall
seconds, and their ratio to the audio (the real-time factor). CPU time is the figure to
read on a shared machine; wall time is what the tutor waits, and the load average is
reported beside it.

The names are words of PocketSphinx's own dictionary (so the decoder needs no guessed
pronunciation), every 100th plain word of it, so they are not runs of near-identical
neighbours ("abandon", "abandoned", ...), and never a word the grammar already has; the list
for N is a prefix of the list for any larger N, so the runs differ only in how many names
there are. 400 names reach the letter h.
"""

from __future__ import annotations

import os
import re
import statistics
from pathlib import Path

from kille_voice.audio.wavio import read_wav
from kille_voice.bench.asr import fixtures_dir, load_manifest, voices_dir
from kille_voice.bench.common import time_ms
from kille_voice.errors import DataFileError, KilleError
from kille_voice.language.grammar import Grammar
from kille_voice.language.names import grammar_name
from kille_voice.language.pronunciation import default_dictionary_path

DEFAULT_COUNTS = (0, 50, 100, 200, 400)
# Every 100th plain word of cmudict-en-us.dict (about 1,000 of its ~105,000 of 4-10 letters):
# far more than the grammar is allowed to hold.
NAME_STRIDE = 100
_PLAIN_WORD = re.compile(r"[a-z]{4,10}")
# The clips timed: the first of each kind in the manifest, clean 16 kHz speech.
CLIPS_PER_KIND = 2
KINDS = ("in_grammar", "off_grammar")


def taught_names(count: int, grammar: Grammar) -> list[str]:
    """``count`` distinct dictionary words that are not yet words of ``grammar``."""
    if count == 0:
        return []
    path = default_dictionary_path()
    if path is None:
        raise KilleError("pocketsphinx is not installed; pip install pocketsphinx.")
    known = grammar.vocabulary()
    words: list[str] = []
    seen = 0
    with open(path, encoding="utf-8", errors="replace") as handle:
        for line in handle:
            word = line.split(" ", 1)[0]
            if not _PLAIN_WORD.fullmatch(word) or word in known or grammar_name(word) != word:
                continue                 # variants ("word(2)"), short words, grammar words
            seen += 1
            if seen % NAME_STRIDE == 0:
                words.append(word)
                if len(words) == count:
                    return words
    raise KilleError(f"The dictionary has only {len(words)} names at a stride of "
                     f"{NAME_STRIDE}; ask for {len(words)} names or fewer.")


def bench_clips(directory: Path | None = None, per_kind: int = CLIPS_PER_KIND,
                skip: int = 0) -> list[dict]:
    """The manifest rows timed: ``per_kind`` clean 16 kHz clips of each kind, in file order
    after the first ``skip`` (so a bound chosen on some clips can be checked on others)."""
    folder = voices_dir(directory or fixtures_dir())
    if folder is None:
        raise DataFileError("There are no voice fixtures (audio_fixtures/voices/manifest.json); "
                            "run audio_fixtures/make_fixtures.py.")
    rows = load_manifest(folder)
    chosen = []
    for kind in KINDS:
        clean = [r for r in rows if r["kind"] == kind and r.get("noise") == "none"
                 and r.get("format") == "16k_mono_s16"]
        chosen += sorted(clean, key=lambda r: r["file"])[skip:skip + per_kind]
    if not chosen:
        raise DataFileError(f"There are no clean clips after the first {skip} of each kind.")
    return [{**row, "path": folder / row["file"]} for row in chosen]


def _timed(fn, *args):
    """(CPU seconds, wall seconds, result) of ``fn(*args)``."""
    cpu: list[float] = []
    wall_ms, result = time_ms(fn, *args, cpu=cpu)
    return cpu[0] / 1000, wall_ms / 1000, result


def run_vocabulary_bench(counts=DEFAULT_COUNTS, repeats: int = 1,
                         directory: Path | None = None, per_kind: int = CLIPS_PER_KIND,
                         skip: int = 0, progress=None) -> dict:
    """For each N in ``counts``: the default grammar plus N taught names, PocketSphinx opened
    on it, and each clip decoded ``repeats`` times (the median of each is kept)."""
    from kille_voice.asr.sphinx_engine import SphinxEngine  # lazy: heavy (PocketSphinx)

    if repeats < 1:
        raise KilleError("--repeats must be at least 1.")
    counts = sorted(set(int(n) for n in counts))
    if not counts or counts[0] < 0:
        raise KilleError("Give one or more numbers of names, each 0 or more.")
    clips = bench_clips(directory, per_kind, skip)
    audio = [(clip, read_wav(clip["path"])) for clip in clips]
    base = Grammar.load()
    all_names = taught_names(counts[-1], base)
    load_start = os.getloadavg()
    rows = []
    for count in counts:
        grammar = base.with_vocabulary(objects=all_names[:count])
        open_cpu, open_wall, engine = _timed(SphinxEngine, grammar)
        per_clip = []
        for clip, pcm in audio:
            cpu_runs, wall_runs, heard = [], [], ""
            for _ in range(repeats):
                cpu, wall, utterance = _timed(engine.transcribe, pcm)
                cpu_runs.append(cpu)
                wall_runs.append(wall)
                heard = utterance.text
            seconds = len(pcm) / 16000
            cpu, wall = statistics.median(cpu_runs), statistics.median(wall_runs)
            per_clip.append({"file": clip["file"], "kind": clip["kind"], "said": clip.get("text"),
                             "heard": heard, "audio_s": round(seconds, 3),
                             "cpu_s": round(cpu, 3), "wall_s": round(wall, 3),
                             "cpu_rtf": round(cpu / seconds, 3),
                             "wall_rtf": round(wall / seconds, 3)})
        audio_s = sum(c["audio_s"] for c in per_clip)
        cpu_s = sum(c["cpu_s"] for c in per_clip)
        wall_s = sum(c["wall_s"] for c in per_clip)
        row = {"names": count, "objects_in_grammar": len(grammar.objects),
               "open_cpu_s": round(open_cpu, 3), "open_wall_s": round(open_wall, 3),
               "audio_s": round(audio_s, 3), "cpu_s": round(cpu_s, 3),
               "wall_s": round(wall_s, 3), "cpu_rtf": round(cpu_s / audio_s, 3),
               "wall_rtf": round(wall_s / audio_s, 3),
               "worst_cpu_rtf": max(c["cpu_rtf"] for c in per_clip),
               "worst_wall_rtf": max(c["wall_rtf"] for c in per_clip),
               "load_1min": round(os.getloadavg()[0], 2), "clips": per_clip}
        rows.append(row)
        if progress is not None:
            progress(row)
    return {"grammar": base.path, "base_objects": len(base.objects), "repeats": repeats,
            "skipped_per_kind": skip,
            "clips": [c["file"] for c in clips], "cpus": os.cpu_count(),
            "load_before": [round(v, 2) for v in load_start],
            "load_after": [round(v, 2) for v in os.getloadavg()], "rows": rows}


def format_report(report: dict) -> str:
    lines = [f"Decoding time against taught names: {report['grammar']} "
             f"({report['base_objects']} object names of its own), {len(report['clips'])} clips "
             f"({', '.join(KINDS)}), median of {report['repeats']} per clip; load average "
             f"{' '.join(map(str, report['load_before']))} before, "
             f"{' '.join(map(str, report['load_after']))} after, on {report['cpus']} CPUs.",
             "  names   open s   audio s   cpu s   wall s   cpu RTF   wall RTF   worst cpu RTF"
             "   worst wall RTF   load"]
    for row in report["rows"]:
        lines.append(f"  {row['names']:>5}   {row['open_wall_s']:>6.2f}   {row['audio_s']:>7.2f}"
                     f"   {row['cpu_s']:>5.2f}   {row['wall_s']:>6.2f}   {row['cpu_rtf']:>7.3f}"
                     f"   {row['wall_rtf']:>8.3f}   {row['worst_cpu_rtf']:>13.3f}"
                     f"   {row['worst_wall_rtf']:>14.3f}   {row['load_1min']:>4}")
    return "\n".join(lines)
