"""``kille-voice bench turn``: end of speech to reply text, with many learned objects.

A scratch database gets ``objects`` learned objects (the thesis objects, then more names,
each rendered and perceived like a real teaching turn). A rendered scene is in view, and a
spoken "what is this" (a WAV fixture) is handed to the agent as the endpointer would hand
it over: complete, 16 kHz int16. The clock runs from that hand-over to the reply text (ASR,
parsing, recognition against every learned object, the dialogue decision). The endpointer's
own wait for the closing silence is a setting, not a cost of the pipeline, and is reported
beside the figures (``vad_end_silence_ms``); push-to-talk has no such wait.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from kille_voice.agent import Agent
from kille_voice.asr.factory import open_engine
from kille_voice.audio.capture import EndpointerSettings
from kille_voice.audio.wavio import read_wav
from kille_voice.bench.common import percentile
from kille_voice.config import PROJECT_DIR
from kille_voice.errors import KilleError
from kille_voice.events import EventRecorder
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.language.grammar import Grammar
from kille_voice.perception.pipeline import Perceiver
from kille_voice.sources.synthetic import CATALOG, SceneObject, render_scene
from kille_voice.tts.wav_sink import render_speech

EXTRA_NAMES = (
    "lamp mug pen pencil phone remote spoon fork knife plate bowl glass jar kettle teapot "
    "clock watch wallet key lock candle vase bucket basket bag hat glove sock scarf belt "
    "ball doll robot truck train plane boat rocket drum guitar piano flute trumpet violin "
    "camera radio speaker mouse keyboard monitor laptop tablet charger battery torch hammer "
    "wrench pliers saw drill brush comb mirror towel soap sponge bottle opener tape glue "
    "stapler ruler eraser marker crayon notebook folder envelope stamp coin card dice puzzle "
    "kite sled helmet racket bat glider lemon orange pear peach plum melon carrot potato onion"
).split()


@dataclass(frozen=True)
class TurnBenchSettings:
    objects: int = 100
    turns: int = 30
    warmup: int = 2
    engine: str = "auto"
    wav: str | None = None

    def __post_init__(self) -> None:
        if not 1 <= self.objects <= 500:
            raise ValueError("objects must be between 1 and 500")
        if not 1 <= self.turns <= 10000:
            raise ValueError("turns must be between 1 and 10000")
        if self.warmup < 0:
            raise ValueError("warmup must not be negative")


def object_names(count: int) -> list[str]:
    names = list(dict.fromkeys(list(CATALOG) + EXTRA_NAMES))
    if count > len(names):
        names += [f"{a} {b}" for a in EXTRA_NAMES for b in ("box", "cup", "car")]
    names = [n for n in dict.fromkeys(names)]
    return names[:count]


def fixture_wav(explicit: str | None = None, text: str = "what is this") -> tuple[Path, str]:
    """The WAV to speak: ``explicit``, else the cleanest fixture of ``text``, else espeak-ng."""
    if explicit:
        return Path(explicit), "given"

    manifest = PROJECT_DIR / "audio_fixtures" / "manifest.json"
    if manifest.is_file():
        rows = [r for r in json.loads(manifest.read_text()) if r.get("text") == text]
        rows.sort(key=lambda r: (r.get("snr_db") is not None, r.get("file", "")))
        if rows and (manifest.parent / rows[0]["file"]).is_file():
            return manifest.parent / rows[0]["file"], rows[0]["file"]

    path = Path(tempfile.mkdtemp(prefix="kille-bench-")) / "what-is-this.wav"
    return render_speech(text, path, words_per_minute=150), "espeak-ng (no fixture found)"


def run_turn_bench(settings: TurnBenchSettings = TurnBenchSettings()) -> dict:
    wav, wav_label = fixture_wav(settings.wav)
    pcm = read_wav(wav)
    names = object_names(settings.objects)
    perceiver = Perceiver()
    with tempfile.TemporaryDirectory(prefix="kille-bench-turn-") as scratch:
        with KnowledgeStore(Path(scratch) / "bench.sqlite3") as store:
            started = time.perf_counter()
            for i, name in enumerate(names):
                view = perceiver.perceive(render_scene([SceneObject(name)], seed=i))
                try:
                    store.learn(name, view.focus_features(), {"bench": True})
                except KilleError:
                    continue                 # a texture too plain to learn: fewer objects
            learn_s = time.perf_counter() - started
            learned = len(store.objects())
            grammar = Grammar.load().with_taught_names(store.names_newest_first())
            recorder = EventRecorder()
            with open_engine(settings.engine, grammar=grammar) as engine, \
                    Agent(store, engine=engine, events=recorder) as agent:
                scene = perceiver.perceive(render_scene(
                    [SceneObject("book", (30.0, 0.0, 860.0), yaw_deg=10.0)], seed=999))
                agent.set_view(scene)
                timings, texts, replies = [], [], []
                stages: dict[str, list[float]] = {}
                for i in range(settings.warmup + settings.turns):
                    recorder.events.clear()
                    t0 = time.perf_counter()
                    result = agent.handle_audio(pcm)
                    elapsed = (time.perf_counter() - t0) * 1000.0
                    if i < settings.warmup:
                        continue
                    timings.append(elapsed)
                    texts.append(_asr_text(recorder))
                    for stage, ms in _stage_durations(recorder).items():
                        stages.setdefault(stage, []).append(ms)
                    replies.append(result.replies[-1].text if result.replies else "")
                    agent.set_view(scene)
                engine_name = getattr(engine, "name", settings.engine)

    return {
        "objects": learned,
        "turns": len(timings),
        "engine": engine_name,
        "wav": wav_label,
        "speech_seconds": round(len(pcm) / 16000.0, 3),
        "heard": max(set(texts), key=texts.count) if texts else "",
        "reply": max(set(replies), key=replies.count) if replies else "",
        "median_ms": round(statistics.median(timings), 1),
        "p95_ms": round(percentile(timings, 95), 1),
        "max_ms": round(max(timings), 1),
        # Median time inside each stage (start to end event); the rest is glue.
        "stages_median_ms": {k: round(statistics.median(v), 1) for k, v in stages.items()},
        "vad_end_silence_ms": EndpointerSettings().end_silence_ms,
        "learn_seconds": round(learn_s, 1),
        "goal_ms": 300,
        **({"warning": "the recogniser heard nothing in the WAV, so recognition and the "
                       "dialogue were not exercised"} if not any(texts) else {}),
    }


def _asr_text(recorder) -> str:
    for event in recorder.events:
        if event.stage.value == "asr" and event.type == "end" and "text" in event.payload:
            return str(event.payload["text"])
    return ""


def _stage_durations(recorder) -> dict[str, float]:
    """Milliseconds from each stage's start to its end (or error), summed per stage.

    A stage's start carries its ``op`` (perception:recognize, asr:set_grammar); its end is
    matched to the latest open start of the same stage, as the stages nest.
    """
    open_starts: dict[str, list[tuple[float, str]]] = {}
    spent: dict[str, float] = {}
    for event in recorder.events:
        stage = event.stage.value
        if event.type == "start":
            op = event.payload.get("op")
            open_starts.setdefault(stage, []).append((event.time, f"{stage}:{op}" if op else stage))
        elif event.type in ("end", "error") and open_starts.get(stage):
            started, name = open_starts[stage].pop()
            spent[name] = spent.get(name, 0.0) + (event.time - started) * 1000.0
    return spent


def format_report(report: dict) -> str:
    lines = [
        f"bench turn: {report['turns']} spoken turns ({report['speech_seconds']} s of speech, "
        f"{report['wav']}) with {report['objects']} learned objects, engine {report['engine']}",
        f"  heard: {report['heard']!r}  reply: {report['reply']!r}",
        f"  end of speech -> reply text: median {report['median_ms']} ms, "
        f"p95 {report['p95_ms']} ms, max {report['max_ms']} ms (goal < {report['goal_ms']} ms)",
        "  inside the stages (median ms): " + ", ".join(
            f"{k} {v}" for k, v in sorted(report["stages_median_ms"].items())),
        f"  voice-activity endpointing waits {report['vad_end_silence_ms']} ms of silence "
        "before the turn is handed over; push-to-talk does not",
    ]
    return "\n".join(lines)
