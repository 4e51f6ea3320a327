"""The "sphinx-adapted" row of ``bench asr``: each voice's own adapted model.

For every voice in audio_fixtures/enrollment/ the model is adapted on that voice reading
grammars/enrollment.txt (sentences that are not commands, none of them a test sentence),
and then that voice's test takes are decoded with it, as a tutor's would be after
`kille-voice models adapt`. The non-speech files belong to no voice, so each of them goes
through every voice's model: a noise must be rejected whoever has adapted the agent.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from kille_voice.asr.adapt import SpeakerAdapter, read_enrollment
from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings
from kille_voice.bench.asr_scoring import bench_engine

ENROLLMENT_DIR = "enrollment"


def enrolled_voices(directory: Path) -> dict[str, Path]:
    root = directory / ENROLLMENT_DIR
    if not root.is_dir():
        return {}
    return {d.name: d for d in sorted(root.iterdir()) if (d / "prompts.tsv").is_file()}


def bench_adapted(grammar, rows: list[dict], directory: Path) -> dict:
    voices = enrolled_voices(directory)
    spoken = {r["voice"] for r in rows if r.get("voice")}
    if not voices or not spoken <= set(voices):
        missing = ", ".join(sorted(spoken - set(voices))) or "all"
        return {"skipped": f"not run: no enrollment recordings for voices {missing} in "
                           f"{directory / ENROLLMENT_DIR}; run audio_fixtures/make_fixtures.py."}
    expanded = []
    for row in rows:
        if row.get("voice"):
            expanded.append({**row, "adapted_to": row["voice"]})
        else:
            expanded += [{**row, "adapted_to": v} for v in sorted(spoken)]
    engines: dict[str, SphinxEngine] = {}
    adapt_seconds = {}
    takes = {voice: read_enrollment(voices[voice]) for voice in sorted(spoken)}
    with tempfile.TemporaryDirectory(prefix="kille-bench-adapt-") as tmp:
        try:
            for voice in sorted(spoken):
                t0 = time.perf_counter()
                model = SpeakerAdapter().fit(takes[voice], Path(tmp) / voice, speaker=voice)
                adapt_seconds[voice] = round(time.perf_counter() - t0, 1)
                engines[voice] = SphinxEngine(grammar, SphinxSettings(acoustic_model=str(model)))
            first = engines[sorted(engines)[0]]
            result = bench_engine(first, grammar, expanded, directory,
                                  engine_for=lambda row: engines[row["adapted_to"]])
        finally:
            for engine in engines.values():
                engine.close()
    result["engine"] = "sphinx-adapted"
    result["description"] = ("PocketSphinx with the US-English model adapted to each voice "
                             "(MAP, from its reading of grammars/enrollment.txt)")
    result["adaptation"] = {"voices": len(engines), "seconds_per_voice": adapt_seconds,
                            "takes_per_voice": {v: len(t) for v, t in takes.items()}}
    return result
